"""numba's on-disk cache for the package's kernels, invalidated when *any* package source changes.

numba keys a cached kernel on its own source file only. A kernel that calls kernels of other modules
(the EMC step calls the dispatcher, the feedback linearisation, :mod:`borea_sim._compiled.pymath`, the
frames …;
the plant calls the rotor model) or compiles in another module's constants would otherwise keep the
compiled code of an edited callee and run it silently. The locators here add the digest the AOT
extension is checked against (:func:`borea_sim._compiled.digest.source_digest`: every source of the
package) to the source stamp, so an edit of any of them recompiles the kernels (once). Functions outside the
package are cached as numba does by default.
"""

from __future__ import annotations

import os
from typing import Any

from numba.core import caching

__all__ = ["install", "package_stamp"]

_ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))  # borea_sim
_stamp: str | None = None


def package_stamp() -> str:
    """:func:`borea_sim._compiled.digest.source_digest` of the package (computed once per process)."""
    global _stamp
    if _stamp is None:
        from borea_sim._compiled.digest import source_digest

        _stamp = source_digest()
    return _stamp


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
