"""Build the cyclonedds mirror classes from the message definitions in ``definitions.json``.

``definitions.json`` is written by :mod:`borea_msgs_schema.mirrorgen` from the ``borea_msgs`` ``.msg``
files and rosbags' ROS 2 Jazzy type store (a test checks it is current); this module turns each
definition into an ``IdlStruct`` dataclass once, at import, with rosidl's IDL mapping:

* ROS ``byte`` → IDL ``octet`` (``types.byte``), ``char`` → ``uint8``, ``string<=N`` → ``bounded_str[N]``;
* ``T[N]`` → ``array[T, N]``, ``T[]`` / ``T[<=N]`` → ``sequence[T]`` / ``sequence[T, N]``;
* nested messages → their mirror class; ``typename`` = ``pkg::msg::dds_::Name_``;
* constants → un-annotated class attributes (cyclonedds treats every annotated name as a wire field);
* defaults: the ``.msg`` default if it has one, else zeros / ``""`` / ``False`` / empty; arrays of
  octets default to ``bytes`` (what cyclonedds decodes them to).

A definition is ``{"name": "pkg/msg/Name", "doc": str, "constants": [[name, type, value], ...],
"fields": [[name, descriptor, default or null], ...]}`` with descriptors ``["base", type, bound]``,
``["name", "pkg/msg/Name"]``, ``["array", descriptor, n]``, ``["sequence", descriptor, bound]``.
"""

from __future__ import annotations

import dataclasses
import json
import types
from collections.abc import Callable, Iterable
from functools import cache
from pathlib import Path
from typing import Any

from cyclonedds.idl import IdlStruct
from cyclonedds.idl import types as t

from borea_msgs_schema.naming import dds_type_name

__all__ = ["DEFINITIONS", "all_types", "build", "package"]

DEFINITIONS = Path(__file__).with_name("definitions.json")
_INTS = {"byte", "char", "int8", "uint8", "int16", "uint16", "int32", "uint32", "int64", "uint64"}
_OCTETS = {"byte", "char", "uint8"}


def _zero(base: str) -> Any:
    if base == "bool":
        return False
    if base == "string":
        return ""
    return 0 if base in _INTS else 0.0


def _cast(base: str, value: Any) -> Any:
    if base == "bool":
        return bool(value)
    if base == "string":
        return str(value)
    return int(value) if base in _INTS else float(value)


def _annotation(desc: list, classes: dict[str, type]) -> Any:
    kind = desc[0]
    if kind == "base":
        base, bound = desc[1], desc[2]
        if base == "string":
            return t.bounded_str[bound] if bound else str
        if base == "bool":
            return bool
        return t.uint8 if base == "char" else getattr(t, base)
    if kind == "name":
        return classes[desc[1]]
    elem = _annotation(desc[1], classes)
    if kind == "array":
        return t.array[elem, desc[2]]
    return t.sequence[elem, desc[2]] if desc[2] else t.sequence[elem]


def _list_of(values: list) -> Callable[[], list]:
    return lambda: list(values)


def _structs(cls: type, n: int) -> Callable[[], list]:
    return lambda: [cls() for _ in range(n)]


def _default(desc: list, value: Any, classes: dict[str, type]) -> Any:
    kind = desc[0]
    if kind == "base":
        return _cast(desc[1], _zero(desc[1]) if value is None else value)
    if kind == "name":
        return dataclasses.field(default_factory=classes[desc[1]])
    inner, n = desc[1], desc[2]
    if inner[0] == "name":
        cls = classes[inner[1]]
        return dataclasses.field(default_factory=_structs(cls, n) if kind == "array" else list)
    base = inner[1]
    if value is None and base in _OCTETS:
        return bytes(n) if kind == "array" else b""
    if value is None:
        value = [_zero(base)] * n if kind == "array" else []
    return dataclasses.field(default_factory=_list_of([_cast(base, v) for v in value]))


def _dependencies(defn: dict) -> list[str]:
    out = []
    for _, desc, _ in defn["fields"]:
        while desc[0] in ("array", "sequence"):
            desc = desc[1]
        if desc[0] == "name":
            out.append(desc[1])
    return out


def _make(defn: dict, classes: dict[str, type], module: str) -> type:
    name = defn["name"]
    short = name.rsplit("/", 1)[1]
    body: dict[str, Any] = {"__module__": module, "__qualname__": short, "__doc__": defn["doc"],
                            "__annotations__": {}}
    for cname, ctype, value in defn["constants"]:
        body[cname] = _cast(ctype, value)
    for fname, desc, value in defn["fields"]:
        body["__annotations__"][fname] = _annotation(desc, classes)
        body[fname] = _default(desc, value, classes)
    cls = types.new_class(short, (IdlStruct,), {"typename": dds_type_name(name)}, lambda ns: ns.update(body))
    return dataclasses.dataclass(cls)


def build(definitions: Iterable[dict], known: dict[str, type] | None = None,
          module_of: Callable[[str], str] | None = None) -> dict[str, type]:
    """``{ROS type name: mirror class}`` of ``definitions`` (dependencies first; ``known`` may hold more).

    Raises
    ------
    ValueError
        A definition refers to a type that is neither defined nor ``known``.
    """
    defs = {d["name"]: d for d in definitions}
    classes: dict[str, type] = dict(known or {})
    module_of = module_of or (lambda ros: f"borea_msgs_schema.idl.{ros.split('/', 1)[0]}")
    out: dict[str, type] = {}

    def visit(name: str, chain: tuple[str, ...]) -> None:
        if name in classes:
            return
        if name not in defs or name in chain:
            raise ValueError(f"{chain[-1] if chain else name}: unknown or recursive message type {name!r}")
        for dep in _dependencies(defs[name]):
            visit(dep, (*chain, name))
        classes[name] = out[name] = _make(defs[name], classes, module_of(name))

    for name in sorted(defs):
        visit(name, ())
    return out


@cache
def all_types() -> dict[str, type]:
    """Every mirror, built once from ``definitions.json``."""
    return build(json.loads(DEFINITIONS.read_text(encoding="utf-8"))["definitions"])


def package(name: str) -> dict[str, type]:
    """``{class name: mirror}`` of one ROS package (what the ``idl/<package>.py`` modules export)."""
    return {ros.rsplit("/", 1)[1]: cls for ros, cls in all_types().items() if ros.split("/", 1)[0] == name}
