"""Named layouts of the flat ``float64`` arrays the compiled kernels work on, each declared once.

A layout lists its fields in order with their widths; the offsets follow (nobody numbers them by hand)::

    STATE = Layout("PlantState", r_L=3, v_L=3, q_LB=4, omega_B=3, omega_rotor=4)
    STATE.q_LB           # 6: the offset of the quaternion, usable inside a kernel
    STATE.size           # 17
    x[STATE.q_LB + 1]    # the quaternion's x component
    STATE.slice("q_LB")  # slice(6, 10), in Python code

The value is a :func:`~collections.namedtuple` of ints (field offsets, then ``size``), so numba freezes it
as a global constant: ``x[STATE.q_LB + 1]`` compiles to the same code as ``x[7]`` (measured,
docs/architecture.md). Widths and, for a table such as ``log.csv``, the column names are kept on the
layout's class (:meth:`widths`, :meth:`columns`); kernels never need them.

Adding a state: add its field where it belongs; every offset after it moves with it and each kernel reads
it by name (the AOT extension and numba's cache rebuild on the source change).
"""

from __future__ import annotations

from collections import namedtuple
from collections.abc import Sequence
from typing import Any

__all__ = ["Layout", "table_layout"]


class _LayoutBase(tuple):  # type: ignore[type-arg]
    """Methods of every layout (the class :func:`Layout` makes also holds the widths and columns)."""

    __slots__ = ()
    _widths: dict[str, int]
    _columns: tuple[str, ...]

    def slice(self, name: str) -> slice:
        start = getattr(self, name)
        return slice(start, start + self._widths[name])

    def width(self, name: str) -> int:
        return self._widths[name]

    def widths(self) -> dict[str, int]:
        return dict(self._widths)

    def columns(self) -> tuple[str, ...]:
        """One name per element (``name`` for a width-1 field, ``name[k]`` otherwise, unless the layout was
        made with column names: :func:`table_layout`)."""
        return self._columns


def Layout(typename: str, **widths: int) -> Any:
    """The layout of fields ``widths`` (name → number of float64 elements), in order."""
    return _make(typename, widths, None)


def table_layout(typename: str, **columns: Sequence[str]) -> Any:
    """A layout whose elements have column names: ``table_layout("Row", t=("t",), r=("x", "y", "z"))``;
    each field is as wide as its names (``log.csv``: :data:`borea_sim.mission.flight_log.ROW`)."""
    return _make(typename, {k: len(v) for k, v in columns.items()},
                 tuple(name for names in columns.values() for name in names))


def _make(typename: str, widths: dict[str, int], columns: tuple[str, ...] | None) -> Any:
    if "size" in widths:
        raise ValueError(f"layout {typename}: 'size' is the layout's length, not a field name")
    for name, w in widths.items():
        if not (isinstance(w, int) and w >= 1):
            raise ValueError(f"layout {typename}: field {name!r} has width {w!r}, expected an int >= 1")
    offsets, at = [], 0
    for w in widths.values():
        offsets.append(at)
        at += w
    if columns is None:
        columns = tuple(n if w == 1 else f"{n}[{k}]" for n, w in widths.items() for k in range(w))
    if len(set(columns)) != len(columns):
        raise ValueError(f"layout {typename}: repeated column names")
    base = namedtuple(typename, [*widths, "size"])  # type: ignore[misc]
    cls = type(typename, (base, _LayoutBase), {"__slots__": (), "_widths": dict(widths), "_columns": columns})
    return cls(*offsets, at)
