"""Optional numba compilation, switchable off.

The plant kernel is written once, in plain scalar Python on flat ``float64`` arrays, and compiled with
numba when it is available. Setting the environment variable ``BOREA_NO_JIT=1`` (or running without
numba installed) turns :func:`njit` into the identity decorator, so the very same functions run as
ordinary Python: slower, but bit-for-bit the same algorithm (the test suite checks both agree to 1e-12).

Defaults are ``cache=True`` (compiled code is kept in ``__pycache__`` between processes) and
``fastmath=False`` (IEEE semantics, no reassociation, so JIT and Python results stay comparable).
A cached kernel is invalidated when any module of the package that uses this one changes
(:mod:`borea_sim._jit_cache`): kernels call kernels of other modules.
"""

from __future__ import annotations

import logging
import math
import os
from collections.abc import Callable
from typing import Any, TypeVar

__all__ = ["JIT_ENABLED", "fma", "njit"]

_log = logging.getLogger(__name__)

F = TypeVar("F", bound=Callable[..., Any])


def _jit_requested() -> bool:
    return os.environ.get("BOREA_NO_JIT", "").strip().lower() not in ("1", "true", "yes", "on")


try:
    if not _jit_requested():
        raise ImportError("disabled by BOREA_NO_JIT")
    import numba as _numba
except ImportError as _exc:  # numba missing or switched off
    _numba = None
    _log.debug("numba JIT off: %s", _exc)

#: True when :func:`njit` compiles with numba.
JIT_ENABLED: bool = _numba is not None

if _numba is not None:
    try:  # cached kernels are recompiled when any kernel module changes, not only their own file
        from borea_sim import _jit_cache

        _jit_cache.install()
    except (ImportError, AttributeError) as _exc:  # numba's caching internals moved: its default keys
        _log.debug("numba cache stamps per file only: %s", _exc)


def njit(*args: Any, **kwargs: Any) -> Any:
    """``numba.njit`` with ``cache=True, fastmath=False`` defaults, or the identity when JIT is off.

    Usable bare (``@njit``) or with options (``@njit(cache=False)``).
    """
    if len(args) == 1 and callable(args[0]) and not kwargs:
        return njit()(args[0])
    if _numba is None:
        def identity(func: F) -> F:
            return func
        return identity
    kwargs.setdefault("cache", True)
    kwargs.setdefault("fastmath", False)
    return _numba.njit(*args, **kwargs)


def _fma_exact(a: float, b: float, c: float) -> float:
    """``a·b + c`` rounded once (the Python fallback of :func:`fma`; Python 3.13 has ``math.fma``)."""
    from fractions import Fraction

    if not (math.isfinite(a) and math.isfinite(b) and math.isfinite(c)):
        return a * b + c  # inf/nan propagate as IEEE fma does (no rational value)
    return float(Fraction(a) * Fraction(b) + Fraction(c))


if _numba is not None:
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
else:
    fma = _fma_exact
