"""Python's scalar semantics inside numba kernels, bit for bit.

A kernel that replaces Python float code must return the very same doubles (``borea sim`` logs are
byte-identical). Plain IEEE arithmetic and the libm functions (``math.sin``, ``atan2``, ``sqrt``, ``pow``
…) agree between CPython and numba without ``fastmath``; these do not, so they are written out here:

* :func:`py_min`, :func:`py_max`: the builtins ``min(a, b)`` / ``max(a, b)``, i.e. the *first* argument
  unless the second compares smaller / larger (a NaN second argument is never taken, a NaN first one is
  kept; ``max(0.0, -0.0)`` is ``0.0``). numba's builtins order their comparisons differently.
* :func:`hypot`: CPython's ``math.hypot`` is not libm's ``hypot`` (numba's): since 3.10 it is the
  correctly rounded ``vector_norm`` of ``Modules/mathmodule.c`` (scaling by a power of two, exact
  squares, compensated sum, one Newton correction of the square root), reproduced operation for
  operation with :func:`borea_sim._compiled.jit.fma` for the exact squares.
* :func:`remainder`: ``math.remainder`` (IEEE 754 remainder, always exact), by CPython's algorithm from
  ``fmod``. Non-finite input gives NaN where Python raises ``ValueError`` (a kernel cannot raise it; the
  caller's finiteness check then reports it).

With ``BOREA_NO_JIT=1`` :func:`hypot` and :func:`remainder` *are* ``math.hypot`` and ``math.remainder``;
the ports stay importable (:func:`hypot_port`, :func:`remainder_port`) so a test can compare them.
A kernel that calls these is compiled with them: numba's cache does not notice an edit of this file in
a caller's cache entry, so after changing one, clear the ``__pycache__/*.nbi``/``*.nbc`` files.
"""

from __future__ import annotations

import math

from borea_sim._compiled.jit import JIT_ENABLED, fma, njit

__all__ = ["hypot", "hypot_port", "py_max", "py_min", "remainder", "remainder_port"]

_DBL_MIN = 2.2250738585072014e-308


@njit
def py_min(a: float, b: float) -> float:
    """The builtin ``min(a, b)``: ``b`` if ``b < a``, else ``a``."""
    return b if b < a else a


@njit
def py_max(a: float, b: float) -> float:
    """The builtin ``max(a, b)``: ``b`` if ``b > a``, else ``a``."""
    return b if b > a else a


@njit
def _norm2(x: float, y: float, m: float) -> float:
    """``vector_norm`` of ``(x, y)`` (non-negative, finite, ``m = max(x, y) > 0``)."""
    _, max_e = math.frexp(m)
    if max_e < -1023:  # m subnormal: ldexp(1, -max_e) would overflow; scale to normal numbers first
        return _DBL_MIN * _norm2(x / _DBL_MIN, y / _DBL_MIN, m / _DBL_MIN)
    scale = math.ldexp(1.0, -max_e)
    csum = 1.0
    frac1 = 0.0
    frac2 = 0.0
    for v in (x, y):
        v *= scale                          # lossless scaling
        hi = v * v                          # lossless squaring: hi + lo = v²
        lo = fma(v, v, -hi)
        s = csum + hi                       # lossless addition (|csum| >= hi)
        frac2 += (csum - s) + hi
        csum = s
        frac1 += lo
    h = math.sqrt(csum - 1.0 + (frac1 + frac2))
    hi = -h * h
    lo = fma(-h, h, -hi)
    s = csum + hi
    frac2 += (csum - s) + hi
    csum = s
    frac1 += lo
    d = csum - 1.0 + (frac1 + frac2)
    h += d / (2.0 * h)                      # differential correction
    return h / scale


@njit
def hypot_port(x: float, y: float) -> float:
    """CPython 3.10+ ``math.hypot(x, y)`` (``vector_norm`` of two coordinates)."""
    x = abs(x)
    y = abs(y)
    if math.isinf(x) or math.isinf(y):
        return math.inf
    if math.isnan(x) or math.isnan(y):
        return math.nan
    m = y if y > x else x
    if m == 0.0:
        return m
    return _norm2(x, y, m)


@njit
def remainder_port(x: float, y: float) -> float:
    """CPython's ``math.remainder(x, y)`` (``m_remainder``): ``x − n y`` with ``n`` the integer nearest
    ``x / y``, ties to even; exact. NaN for non-finite ``x`` or zero ``y`` (Python raises)."""
    if math.isfinite(x) and math.isfinite(y):
        if y == 0.0:
            return math.nan
        absx = abs(x)
        absy = abs(y)
        m = absx % absy                 # fmod: both operands >= 0
        c = absy - m
        if m < c:
            r = m
        elif m > c:
            r = -c
        else:  # half-way: choose the even multiple
            r = m - 2.0 * ((0.5 * (absx - m)) % absy)
        return math.copysign(1.0, x) * r
    if math.isnan(x):
        return x
    if math.isnan(y):
        return y
    if math.isinf(x):
        return math.nan
    return x


if JIT_ENABLED:
    hypot = hypot_port
    remainder = remainder_port
else:
    hypot = math.hypot  # type: ignore[assignment]
    remainder = math.remainder  # type: ignore[assignment]
