"""Compiled kernels: ahead-of-time, else numba JIT, else plain Python.

Every kernel is written once, in plain scalar Python on flat ``float64`` arrays, and decorated with
:func:`njit`, which registers it in :data:`KERNELS` and returns, in this order of preference:

1. **AOT**: the function of the extension module ``borea_sim._compiled._kernels_aot``, built by
   ``python -m borea_sim._compiled.aot`` (``make aot``; ``make .venv/.installed`` runs it), when that
   extension is *fresh*: its stored digest equals :func:`source_digest` of the package's sources now
   on disk (any edit of ``borea_sim`` makes it stale). A process then never imports numba (its import
   and CPU-target start-up were half of ``borea sim``'s start-up).
2. **JIT**: ``numba.njit`` with ``cache=True`` (compiled code kept in ``__pycache__``) and
   ``fastmath=False`` (IEEE semantics, no reassociation or FMA contraction), when the extension is
   missing, stale or unusable (said once, at INFO level) or ``BOREA_NO_AOT=1``.
   A cached kernel is recompiled when any package source changes (:mod:`borea_sim._compiled.jit_cache`; numba
   alone keys it on its own file, and kernels call kernels of other modules).
3. **Python**: the undecorated function when ``BOREA_NO_JIT=1`` or numba is not installed: slower, the
   very same algorithm (the test suite checks the modes agree).

The AOT exports are the signatures numba compiled while the build flew a short set of simulations, with
every array in any layout (``'A'``: strides honoured). A kernel with one signature is the extension's
function itself (no per-call cost); one with several goes through a selector on the arguments' dtypes
and dimensions; a call matching none, or a kernel the build did not see, runs as plain Python (said
once). ``BOREA_AOT_CHECK=1`` puts every kernel behind the selector and makes a mismatch a ``TypeError``
(a test mode: an AOT function does not check what it is given beyond the item size).
"""

from __future__ import annotations

import functools
import importlib
import json
import logging
import math
import os
from collections.abc import Callable
from typing import Any, TypeVar

import numpy as np

from borea_sim._compiled.digest import source_digest

__all__ = ["AOT_ENABLED", "AOT_MODULE", "JIT_ENABLED", "KERNELS", "MODE", "arg_kind", "fma", "njit",
           "source_digest"]

_log = logging.getLogger(__name__)

F = TypeVar("F", bound=Callable[..., Any])

#: The extension module the AOT build writes (next to this file; gitignored).
AOT_MODULE = "borea_sim._compiled._kernels_aot"

#: Every kernel decorated with :func:`njit`, by ``module.qualname``: what :func:`njit` returned (the AOT
#: function or selector, the numba dispatcher, or the Python function).
KERNELS: dict[str, Callable[..., Any]] = {}


def _flag(name: str) -> bool:
    return os.environ.get(name, "").strip().lower() in ("1", "true", "yes", "on")


_SCALAR_KINDS: dict[type, str] = {float: "f8", int: "i8", bool: "b1", np.float64: "f8", np.int64: "i8",
                                  np.bool_: "b1", np.float32: "f4", np.int32: "i4"}


def arg_kind(value: Any) -> str:
    """What a selector matches an argument on: ``'f8:2'`` for a 2-D float64 array, ``'i8'`` for an int,
    ``'tuple3'`` for a 3-tuple, …"""
    t = type(value)
    if t is np.ndarray:
        return f"{value.dtype.kind}{value.dtype.itemsize}:{value.ndim}"
    if t is tuple:
        return f"tuple{len(value)}"
    return _SCALAR_KINDS.get(t, t.__name__)


Entries = list[tuple[Callable[..., Any], tuple[str, ...]]]


def _load_aot() -> dict[str, Entries] | None:
    """The fresh extension's kernels, ``key → [(function, argument kinds), …]``; else None (and why)."""
    try:
        ext = importlib.import_module(AOT_MODULE)
    except ImportError:
        _log.debug("no AOT kernels (%s not built: python -m borea_sim._compiled.aot): numba JIT", AOT_MODULE)
        return None
    except Exception as exc:  # a broken file: never used
        _log.info("AOT kernels unusable (%s): numba JIT", exc)
        return None
    try:
        manifest = json.loads(ext.manifest())
        if manifest["digest"] != source_digest():
            _log.info("AOT kernels stale (borea_sim sources changed since the build; make aot rebuilds): "
                      "numba JIT")
            return None
        table = {key: [(getattr(ext, name), tuple(kinds)) for name, kinds in entries]
                 for key, entries in manifest["kernels"].items()}
        _log.debug("AOT kernels: %d from %s", len(table), ext.__file__)
        return table
    except Exception as exc:
        _log.info("AOT kernels unusable (%s): numba JIT", exc)
        return None


_numba: Any = None
_aot: dict[str, Entries] | None = None
if _flag("BOREA_NO_JIT"):
    _log.debug("compiled kernels off (BOREA_NO_JIT): plain Python")
else:
    _aot = None if _flag("BOREA_NO_AOT") else _load_aot()
    if _aot is None:
        try:
            import numba as _numba
        except ImportError as _exc:
            _log.debug("numba JIT off: %s", _exc)
        if _numba is not None:
            try:  # cached kernels recompile when any package source changes, not only their own file
                from borea_sim._compiled import jit_cache as _jit_cache

                _jit_cache.install()
            except (ImportError, AttributeError) as _exc:  # numba's caching internals moved
                _log.debug("numba cache stamps per file only: %s", _exc)

#: ``"aot"``, ``"jit"`` or ``"python"``: how :func:`njit` kernels run in this process.
MODE: str = "aot" if _aot is not None else "jit" if _numba is not None else "python"
#: True when kernels run compiled (AOT or JIT).
JIT_ENABLED: bool = MODE != "python"
#: True when kernels run from the ahead-of-time extension.
AOT_ENABLED: bool = MODE == "aot"
_CHECK = _flag("BOREA_AOT_CHECK")


def _selector(key: str, func: Callable[..., Any], entries: Entries) -> Callable[..., Any]:
    """A call of the export whose argument kinds match, else of ``func`` (plain Python; said once)."""
    warned = []

    def select(*args: Any) -> Any:
        kinds = tuple(arg_kind(a) for a in args)
        for f, k in entries:
            if k == kinds:
                return f(*args)
        if _CHECK:
            raise TypeError(f"AOT kernel {key}: no export for {kinds} (exported: {[k for _, k in entries]})")
        if not warned:
            warned.append(True)
            _log.info("AOT kernel %s: no export for arguments %s: plain Python", key, kinds)
        return func(*args)

    return functools.wraps(func)(select)


def _aot_kernel(key: str, func: Callable[..., Any]) -> Callable[..., Any]:
    assert _aot is not None
    entries = _aot.get(key)
    if not entries:
        _log.info("kernel %s is not in the AOT extension (the build never ran it): plain Python", key)
        return func
    if len(entries) == 1 and not _CHECK:
        return entries[0][0]
    return _selector(key, func, entries)


def njit(*args: Any, **kwargs: Any) -> Any:
    """Register a kernel and compile it (AOT, numba JIT with ``cache=True, fastmath=False``, or Python).

    Usable bare (``@njit``) or with ``numba.njit`` options (``@njit(cache=False)``).
    """
    if len(args) == 1 and callable(args[0]) and not kwargs:
        return njit()(args[0])

    def decorate(func: F) -> F:
        key = f"{func.__module__}.{func.__qualname__}"
        if MODE == "aot":
            out = _aot_kernel(key, func)
        elif MODE == "jit":
            out = _numba.njit(*args, **{"cache": True, "fastmath": False, **kwargs})(func)
        else:
            out = func
        KERNELS[key] = out
        return out  # type: ignore[return-value]

    return decorate


def _fma_exact(a: float, b: float, c: float) -> float:
    """``a·b + c`` rounded once (the Python fallback of :func:`fma`; Python 3.13 has ``math.fma``)."""
    from fractions import Fraction

    if not (math.isfinite(a) and math.isfinite(b) and math.isfinite(c)):
        return a * b + c  # inf/nan propagate as IEEE fma does (no rational value)
    return float(Fraction(a) * Fraction(b) + Fraction(c))


if MODE == "jit":
    from numba.core import types as _types
    from numba.extending import intrinsic as _intrinsic

    @_intrinsic
    def _fma_intrinsic(typingctx, a, b, c):  # type: ignore[no-untyped-def]
        f8 = _types.float64
        sig = f8(a, b, c)

        def codegen(context, builder, signature, args):  # type: ignore[no-untyped-def]
            x, y, z = (context.cast(builder, v, t, f8) for v, t in zip(args, signature.args, strict=True))
            return builder.fma(x, y, z)  # llvm.fma.f64: one rounding (a libm call without FMA hardware)

        return sig, codegen

    @njit
    def fma(a: float, b: float, c: float) -> float:
        """Fused multiply-add ``a·b + c`` with a single rounding (IEEE 754 fusedMultiplyAdd)."""
        return _fma_intrinsic(a, b, c)  # type: ignore[no-any-return]
elif MODE == "aot":
    fma = _aot_kernel(f"{__name__}.fma", _fma_exact)
    KERNELS[f"{__name__}.fma"] = fma
else:
    fma = _fma_exact
