"""Introspection of the DDS mirrors against rosbags' typestore, and value conversion between them.

The descriptors use rosbags' own field-definition form so that a mirror can be compared with the real
Jazzy (or ``.msg``) definition with ``==``::

    (Nodetype.BASE, ("float64", 0))                  # primitive; strings carry their bound (0 = none)
    (Nodetype.NAME, "std_msgs/msg/Header")           # nested message
    (Nodetype.ARRAY, (<element>, 9))                 # fixed-size array
    (Nodetype.SEQUENCE, (<element>, 0))              # sequence; bound 0 = unbounded

ROS ``char`` is an IDL ``uint8`` (rosidl mapping), so typestore descriptors are normalised ``char`` →
``uint8``; ROS ``byte`` is an IDL ``octet`` (cyclonedds ``types.byte``) and stays ``byte``.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any

import numpy as np
from cyclonedds.idl import IdlStruct
from rosbags.interfaces import Nodetype
from rosbags.typesys.store import Typestore

from borea_msgs_schema.idl import ros_type_of
from borea_msgs_schema.members import Member, members

__all__ = [
    "Nodetype",
    "from_plain",
    "idl_constants",
    "idl_fielddefs",
    "store_constants",
    "store_fielddefs",
    "to_plain",
    "to_rosbags",
]

_NUMPY_DTYPE = {
    "bool": np.bool_, "byte": np.uint8, "char": np.uint8, "int8": np.int8, "uint8": np.uint8,
    "int16": np.int16, "uint16": np.uint16, "int32": np.int32, "uint32": np.uint32, "int64": np.int64,
    "uint64": np.uint64, "float32": np.float32, "float64": np.float64,
}


def _describe(m: Member) -> tuple:
    """The rosbags descriptor of one member."""
    if m.kind == "primitive":
        return (Nodetype.BASE, (m.type_name, 0))
    if m.kind == "string":
        return (Nodetype.BASE, ("string", m.size))
    if m.kind == "struct":
        return (Nodetype.NAME, ros_type_of(m.struct))
    kind = Nodetype.ARRAY if m.kind == "array" else Nodetype.SEQUENCE
    return (kind, (_describe(m.element), m.size))


def idl_fielddefs(idl_type: type) -> list[tuple[str, tuple]]:
    """``[(field name, descriptor), ...]`` of a mirror class, in wire order."""
    return [(name, _describe(m)) for name, m in members(idl_type)]


def _normalise(desc: tuple) -> tuple:
    kind, rest = desc
    if kind == Nodetype.BASE:
        name, bound = rest
        return (kind, ("uint8" if name == "char" else name, bound))
    if kind in (Nodetype.ARRAY, Nodetype.SEQUENCE):
        inner, n = rest
        return (kind, (_normalise(inner), n))
    return (kind, rest)


def store_fielddefs(store: Typestore, ros_type: str) -> list[tuple[str, tuple]]:
    """The typestore's definition of ``ros_type`` in the same form as :func:`idl_fielddefs`."""
    _, fields = store.fielddefs[ros_type]
    return [(name, _normalise(desc)) for name, desc in fields]


def idl_constants(idl_type: type) -> list[tuple[str, int | float | str]]:
    """The message constants (upper-case class attributes) of a mirror, in definition order."""
    return [
        (k, v) for k, v in vars(idl_type).items()
        if k.isupper() and not k.startswith("_")
        and isinstance(v, int | float | str) and not isinstance(v, bool)
    ]


def store_constants(store: Typestore, ros_type: str) -> list[tuple[str, int | float | str]]:
    """The typestore's constants of ``ros_type`` as ``[(name, value), ...]``."""
    consts, _ = store.fielddefs[ros_type]
    return [(name, value) for name, _typ, value in consts]


def to_plain(value: Any) -> Any:
    """Nested builtins (dict/list/int/float/str/bool) of a mirror or a rosbags message.

    Arrays and ``bytes`` become lists of Python scalars, so a mirror and the rosbags decoding of the
    same bytes compare equal with ``==``.
    """
    if isinstance(value, IdlStruct):
        return {f.name: to_plain(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if dataclasses.is_dataclass(value) and hasattr(value, "__msgtype__"):  # rosbags message
        return {
            f.name: to_plain(getattr(value, f.name)) for f in dataclasses.fields(value)
            if f.name != "__msgtype__" and not f.name.isupper()
        }
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, bytes | bytearray):
        return list(value)
    if isinstance(value, list | tuple):
        return [to_plain(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    return value


def from_plain(idl_type: type, data: Mapping[str, Any]) -> Any:
    """Build a mirror from nested mappings (the inverse of :func:`to_plain`); missing keys default.

    Raises
    ------
    ValueError
        Unknown keys, or a fixed-size array of the wrong length.
    """
    fields = dict(members(idl_type))
    unknown = sorted(set(data) - set(fields))
    if unknown:
        raise ValueError(f"{idl_type.__name__}: unknown field '{unknown[0]}'")
    kwargs = {
        name: _build(fields[name], value, f"{idl_type.__name__}.{name}") for name, value in data.items()
    }
    return idl_type(**kwargs)


def _build(m: Member, value: Any, where: str) -> Any:
    if m.kind == "struct":
        return value if isinstance(value, m.struct) else from_plain(m.struct, value)
    if m.is_container:
        items = [_build(m.element, v, f"{where}[]") for v in to_plain(value)]
        if m.kind == "array" and len(items) != m.size:
            raise ValueError(f"{where}: expected {m.size} items, got {len(items)}")
        return items
    return to_plain(value)


def to_rosbags(msg: IdlStruct, store: Typestore) -> Any:
    """The rosbags message (of ``store``) holding the same values as the mirror ``msg``."""
    return _to_store(to_plain(msg), (Nodetype.NAME, ros_type_of(msg)), store)


def _to_store(value: Any, desc: tuple, store: Typestore) -> Any:
    kind, rest = desc
    if kind == Nodetype.NAME:
        _, fields = store.fielddefs[rest]
        kwargs = {name: _to_store(value[name], fdesc, store) for name, fdesc in fields}
        return store.types[rest](**kwargs)
    if kind in (Nodetype.ARRAY, Nodetype.SEQUENCE):
        inner, _ = rest
        if inner[0] == Nodetype.BASE and inner[1][0] != "string":
            return np.array(value, dtype=_NUMPY_DTYPE[inner[1][0]])
        return [_to_store(v, inner, store) for v in value]
    return value

