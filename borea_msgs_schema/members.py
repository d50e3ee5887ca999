"""The one walker over the cyclonedds field annotations of the DDS mirrors.

A mirror is a dataclass whose annotations are cyclonedds IDL types (``bool``, ``str``, ``t.float64`` =
``Annotated[float, "float64"]``, ``t.array[T, n]``, ``t.sequence[T, bound]``, ``t.bounded_str[n]``,
``t.typedef``, or another ``IdlStruct``). :func:`members` turns a mirror class into a tuple of
``(field name, Member)`` in wire order; every module that needs the layout of a mirror reads it from
here — the flat codecs (:mod:`~borea_msgs_schema.flatcdr`), introspection and value conversion
(:mod:`~borea_msgs_schema.introspect`) and the rclpy backend's message copy
(:mod:`borea_ros.middleware.rclpy_backend`) — so none of them interprets annotations itself.
"""

from __future__ import annotations

import dataclasses
import typing
from functools import cache
from typing import Any, Literal

from cyclonedds.idl import IdlStruct
from cyclonedds.idl import types as t

__all__ = ["PRIMITIVES", "Member", "is_struct", "member", "members"]

#: IDL primitive names as cyclonedds spells them (ROS ``byte`` is ``byte`` = IDL octet, ROS ``char`` is
#: ``uint8``; cyclonedds' ``char`` is a 1-character string and never appears in a ROS mirror).
PRIMITIVES = frozenset({
    "bool", "byte", "int8", "uint8", "int16", "uint16", "int32", "uint32", "int64", "uint64",
    "float32", "float64",
})

Kind = Literal["primitive", "string", "struct", "array", "sequence"]


@dataclasses.dataclass(frozen=True, slots=True)
class Member:
    """The wire shape of one field (or array/sequence element).

    Attributes
    ----------
    kind : "primitive", "string", "struct", "array" or "sequence".
    type_name : the IDL primitive name (``"float64"``, ``"byte"``, ``"bool"``, ...) of a primitive;
        ``"string"`` for a string; ``""`` otherwise.
    size : array length; string or sequence bound (0 = unbounded).
    element : the element of an array or sequence.
    struct : the mirror class of a nested struct.
    """

    kind: Kind
    type_name: str = ""
    size: int = 0
    element: Member | None = None
    struct: type | None = None

    @property
    def is_container(self) -> bool:
        """An array or a sequence."""
        return self.kind in ("array", "sequence")

    @property
    def is_octet(self) -> bool:
        """A ``byte``/``uint8`` primitive (cyclonedds decodes arrays of them as ``bytes``)."""
        return self.kind == "primitive" and self.type_name in ("byte", "uint8")


_BOOL = Member("primitive", "bool")
_STRING = Member("string", "string")
_PYTHON = {bool: _BOOL, str: _STRING, float: Member("primitive", "float64"),
           int: Member("primitive", "int64")}


def is_struct(tp: Any) -> bool:
    """``tp`` is a mirror class (a cyclonedds ``IdlStruct`` subclass)."""
    return isinstance(tp, type) and issubclass(tp, IdlStruct)


def member(annotation: Any, where: str = "field") -> Member:
    """The :class:`Member` of one cyclonedds annotation.

    Raises
    ------
    ValueError
        An annotation with no ROS 2 equivalent (``where`` names the field in the message).
    """
    if is_struct(annotation):
        return Member("struct", struct=annotation)
    simple = _PYTHON.get(annotation) if isinstance(annotation, type) else None
    if simple is not None:
        return simple
    if typing.get_origin(annotation) is typing.Annotated:
        meta = typing.get_args(annotation)[1]
        if isinstance(meta, str) and meta in PRIMITIVES:
            return Member("primitive", meta)
        if isinstance(meta, t.bounded_str):
            return Member("string", "string", meta.max_length)
        if isinstance(meta, t.array):
            return Member("array", size=meta.length, element=member(meta.subtype, f"{where}[]"))
        if isinstance(meta, t.sequence):
            return Member("sequence", size=meta.max_length or 0, element=member(meta.subtype, f"{where}[]"))
        if isinstance(meta, t.typedef):
            return member(meta.subtype, where)
    raise ValueError(f"{where}: annotation {annotation!r} has no ROS 2 equivalent")


@cache
def members(idl_type: type) -> tuple[tuple[str, Member], ...]:
    """``((field name, Member), ...)`` of a mirror class in wire order (cached per class).

    Raises
    ------
    ValueError
        Not a mirror, or a field whose annotation has no ROS 2 equivalent.
    """
    if not (is_struct(idl_type) and dataclasses.is_dataclass(idl_type)):
        raise ValueError(f"{idl_type!r} is not a DDS message mirror (IdlStruct dataclass)")
    hints = typing.get_type_hints(idl_type, include_extras=True)
    return tuple(
        (f.name, member(hints[f.name], f"{idl_type.__name__}.{f.name}")) for f in dataclasses.fields(idl_type)
    )
