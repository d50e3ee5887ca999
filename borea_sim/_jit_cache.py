"""numba's on-disk cache for the package's kernels, invalidated when *any* kernel source changes.

numba keys a cached kernel on its own source file only. A kernel that calls kernels of other modules
(the EMC step calls the dispatcher, the feedback linearisation, :mod:`borea_sim.pymath`, the frames …;
the plant calls the rotor model) would otherwise keep the compiled code of an edited callee and run it
silently. The locators here add a digest of every module of ``borea_sim`` that uses
:mod:`borea_sim._jit` to the source stamp, so an edit of any of them recompiles the kernels (once).
Functions outside the package are cached as numba does by default.
"""

from __future__ import annotations

import hashlib
import os
from typing import Any

from numba.core import caching

__all__ = ["install", "package_stamp", "tree_digest"]

_ROOT = os.path.dirname(os.path.abspath(__file__))
_stamp: str | None = None


def package_stamp() -> str:
    """:func:`tree_digest` of the package (computed once per process)."""
    global _stamp
    if _stamp is None:
        _stamp = tree_digest(_ROOT)
    return _stamp


def tree_digest(root: str) -> str:
    """sha256 over the relative path and bytes of each ``*.py`` under ``root`` that uses ``_jit``."""
    h = hashlib.sha256()
    for dirpath, dirnames, filenames in os.walk(root):
        dirnames[:] = sorted(d for d in dirnames if d != "__pycache__")
        for name in sorted(filenames):
            if not name.endswith(".py"):
                continue
            path = os.path.join(dirpath, name)
            with open(path, "rb") as fh:
                data = fh.read()
            if b"_jit" in data:
                h.update(os.path.relpath(path, root).encode())
                h.update(data)
    return h.hexdigest()


class _PackageStamp:
    """Locator mixin: only for files of this package; the stamp includes :func:`package_stamp`."""

    @classmethod
    def from_function(cls, py_func: Any, py_file: str) -> Any:
        if not os.path.abspath(py_file).startswith(_ROOT + os.sep):
            return None
        return super().from_function(py_func, py_file)  # type: ignore[misc]

    def get_source_stamp(self) -> Any:
        return super().get_source_stamp(), package_stamp()  # type: ignore[misc]


class _UserProvided(_PackageStamp, caching.UserProvidedCacheLocator):
    pass


class _InTree(_PackageStamp, caching.InTreeCacheLocator):
    pass


class _UserWide(_PackageStamp, caching.UserWideCacheLocator):
    pass


def install() -> None:
    """Put the package locators first (same precedence as numba's own: ``NUMBA_CACHE_DIR``, the
    module's ``__pycache__``, the user-wide cache). Idempotent."""
    impl = getattr(caching, "CacheImpl", None) or caching._CacheImpl  # renamed in numba 0.61
    classes = impl._locator_classes
    if _InTree not in classes:
        classes[:0] = [_UserProvided, _InTree, _UserWide]
