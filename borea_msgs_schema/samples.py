"""Seeded random messages for any mirror: every field non-trivial (tests, fuzzing, benchmarks).

Values are chosen so that they survive the wire exactly: float32 fields hold float32-representable
numbers, integers span their type's full range (extremes included), strings include non-ASCII UTF-8,
sequences are non-empty.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from borea_msgs_schema.idl import idl_type_for
from borea_msgs_schema.introspect import Nodetype, from_plain, idl_fielddefs

__all__ = ["random_message", "random_plain"]

_INT_RANGE = {
    # ROS byte is an IDL octet (0..255 here); rosbags packs it as a signed int8, so stay in 0..127.
    "byte": (0, 2**7 - 1), "uint8": (0, 2**8 - 1), "int8": (-(2**7), 2**7 - 1),
    "uint16": (0, 2**16 - 1), "int16": (-(2**15), 2**15 - 1),
    "uint32": (0, 2**32 - 1), "int32": (-(2**31), 2**31 - 1),
    "uint64": (0, 2**64 - 1), "int64": (-(2**63), 2**63 - 1),
}
_WORDS = ("borea", "EMC", "ENU→FLU", "ä", "", "nav/state", "µs")


def _scalar(name: str, bound: int, rng: np.random.Generator) -> Any:
    if name == "bool":
        return bool(rng.integers(0, 2))
    if name == "float64":
        return float(rng.normal() * 10.0 ** rng.integers(-6, 7))
    if name == "float32":
        return float(np.float32(rng.normal() * 10.0 ** rng.integers(-3, 4)))
    if name == "string":
        text = "-".join(_WORDS[i] for i in rng.integers(0, len(_WORDS), size=3))
        return text[:bound] if bound else text
    lo, hi = _INT_RANGE[name]
    pick = int(rng.integers(0, 4))
    if pick == 0:
        return lo
    if pick == 1:
        return hi
    return lo + int(rng.random() * (hi - lo))


def _value(desc: tuple, rng: np.random.Generator) -> Any:
    kind, rest = desc
    if kind == Nodetype.BASE:
        return _scalar(rest[0], rest[1], rng)
    if kind == Nodetype.NAME:
        return random_plain(idl_type_for(rest), rng)
    inner, n = rest
    count = n if kind == Nodetype.ARRAY else int(rng.integers(1, min(n or 3, 3) + 1))  # n: sequence bound
    return [_value(inner, rng) for _ in range(count)]


def random_plain(idl_type: type, rng: np.random.Generator) -> dict[str, Any]:
    """Random field values of ``idl_type`` as nested builtins (see :func:`introspect.to_plain`)."""
    return {name: _value(desc, rng) for name, desc in idl_fielddefs(idl_type)}


def random_message(idl_type: type, rng: np.random.Generator) -> Any:
    """A random instance of ``idl_type`` (use a seeded ``numpy.random.default_rng``)."""
    return from_plain(idl_type, random_plain(idl_type, rng))
