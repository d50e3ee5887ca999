"""Codecs between a stamped record dataclass and XCDR1 bytes, with fields matched by name.

A record is a dataclass with ``stamp_ns`` (integer nanoseconds, → ``header.stamp``) and one attribute per
message field (same name, or renamed in ``names``). Each field's conversion follows the record's type
hint: ``NDArray`` ↔ float64 array (decoded as views of one buffer per run of array fields), ``tuple`` ↔
array, ``float``/``int``/``bool`` ↔ scalar. The leaf positions come from
:class:`~borea_msgs_schema.flatcdr.FlatCodec` (by name), and the mapping is compiled once into plain
Python functions (as cyclonedds and rosbags compile their own serializers), so addressing by name costs
nothing per message. A message field without a record attribute, or a record attribute without a
message field, is a ``ValueError`` when the codec is built: adding a field to one side only fails at
import, not on the wire.

Usage::

    NAV = RecordCodec(NavState, NavEstimate, frame_id="map")
    data = NAV.encode(estimate)      # bytes, == cdr.serialize(<mirror of estimate>)
    estimate = NAV.decode(data)
"""

from __future__ import annotations

import dataclasses
import typing
from collections.abc import Callable, Iterable, Mapping
from typing import Any

import numpy as np

from borea_msgs_schema.cdr import header, stamp_ns
from borea_msgs_schema.flatcdr import FlatCodec
from borea_msgs_schema.idl.std_msgs import Header
from borea_msgs_schema.members import Member, members

__all__ = ["RecordCodec"]

_NS = 1_000_000_000
_FLOATS = ("float32", "float64")


def _kind(hint: Any) -> str:
    """``"ndarray"``, ``"tuple"`` or the scalar type name of a record field's type hint."""
    origin = typing.get_origin(hint) or hint
    if origin is np.ndarray:
        return "ndarray"
    if origin is tuple:
        return "tuple"
    if hint in (float, int, bool):
        return hint.__name__
    raise ValueError(f"record field type {hint!r} has no message mapping (ndarray, tuple, float, int, bool)")


def _scalar_cast(m: Member) -> str:
    if m.type_name == "bool":
        return "bool"
    return "float" if m.type_name in _FLOATS else "int"


class RecordCodec:
    """Encode/decode ``record_type`` instances as ``idl_type`` messages (XCDR1, by field name).

    Parameters
    ----------
    idl_type : type
        A fixed-layout mirror whose first field is ``std_msgs/Header header``.
    record_type : type
        A dataclass with ``stamp_ns`` and an attribute for every other message field.
    frame_id : str
        The ``header.frame_id`` written on encode (ignored on decode).
    names : mapping, optional
        ``{message field: record attribute}`` where the names differ.
    not_sent : iterable of str, optional
        Record attributes that are not on the wire (they must have a default; decode leaves it).

    Raises
    ------
    ValueError
        The two sides do not have the same fields, or a field has no mapping.
    """

    def __init__(self, idl_type: type, record_type: type, frame_id: str,
                 names: Mapping[str, str] | None = None, not_sent: Iterable[str] = ()) -> None:
        self.idl_type = idl_type
        self.record_type = record_type
        self.flat = FlatCodec(idl_type)
        fields = members(idl_type)
        where = f"{idl_type.__name__} ↔ {record_type.__name__}"
        if not fields or fields[0][0] != "header" or fields[0][1].struct is not Header:
            raise ValueError(f"{where}: the message does not start with a std_msgs/Header header")
        names = dict(names or {})
        hints = typing.get_type_hints(record_type)
        local = set(not_sent)
        defaulted = {f.name for f in dataclasses.fields(record_type)
                     if f.default is not dataclasses.MISSING or f.default_factory is not dataclasses.MISSING}
        if not local <= defaulted:
            raise ValueError(f"{where}: not_sent attributes without a default {sorted(local - defaulted)}")
        attrs = [f.name for f in dataclasses.fields(record_type)]
        mapped = {name: names.get(name, name) for name, _ in fields[1:]}
        missing = sorted(n for n, a in mapped.items() if a not in hints or a in local)
        extra = sorted(set(attrs) - set(mapped.values()) - {"stamp_ns"} - local)
        if missing or extra or attrs[:1] != ["stamp_ns"]:
            raise ValueError(f"{where}: message fields without a record attribute {missing}, record "
                             f"attributes without a message field {extra} (stamp_ns must come first)")
        stamp = self.flat.span("header.stamp")
        frame = self.flat.index("header.frame_id")
        if (stamp.start, stamp.stop, frame) != (0, 2, 2):
            raise ValueError(f"{where}: unexpected header layout")
        enc = ["*_divmod(r.stamp_ns, _NS)", "_frame"]
        by_attr: dict[str, str] = {}  # record attribute -> its decode expression
        arrays: dict[str, slice] = {}
        blocks: list[tuple[int, int, list[str]]] = []  # runs of adjacent ndarray fields: one buffer each
        for name, m in fields[1:]:
            attr, span = mapped[name], self.flat.span(name)
            kind = _kind(hints[attr])
            if m.kind == "array" and m.element.kind == "primitive":
                if kind == "ndarray":  # tolist() is the fast path; tuples/lists are taken as they are
                    enc.append(f"*(r.{attr}.tolist() if r.{attr}.__class__ is _ndarray else r.{attr})")
                    if blocks and blocks[-1][1] == span.start:
                        blocks[-1] = (blocks[-1][0], span.stop, [*blocks[-1][2], attr])
                    else:
                        blocks.append((span.start, span.stop, [attr]))
                    arrays[attr] = span
                elif kind == "tuple":
                    enc.append(f"*r.{attr}")  # struct packs any real number as the wire type
                    by_attr[attr] = f"tuple(v[{span.start}:{span.stop}])"
                else:
                    raise ValueError(f"{where}: {name} is an array, {attr} a {kind}")
            elif m.kind == "primitive" and kind in ("float", "int", "bool"):
                enc.append(f"{_scalar_cast(m)}(r.{attr})")
                by_attr[attr] = f"v[{span.start}]"
            else:
                raise ValueError(f"{where}: no mapping from {m.kind} {name} to {kind} {attr}")
        self._frame_id = frame_id
        self._plan = [(name, mapped[name], m, _kind(hints[mapped[name]])) for name, m in fields[1:]]
        pre: list[str] = []
        for k, (start, stop, block_attrs) in enumerate(blocks):
            pre.append(f"    a{k} = _array(v[{start}:{stop}], dtype=_f64)")
            for attr in block_attrs:
                by_attr[attr] = f"a{k}[{arrays[attr].start - start}:{arrays[attr].stop - start}]"
        sent = [a for a in attrs[1:] if a not in local]
        positional = attrs[1:attrs.index(min(local, key=attrs.index))] if local else attrs[1:]
        args = ", ".join(["v[0] * _NS + v[1]", *(by_attr[a] for a in positional),
                          *(f"{a}={by_attr[a]}" for a in sent if a not in positional)])
        self.source = "\n".join([
            "def to_leaves(r):", f"    return [{', '.join(enc)}]", "",
            "def from_leaves(v):", *pre, f"    return _record({args})", "",
            "def encode(r):", f"    return _pack([{', '.join(enc)}])", "",
            "def decode(data):", "    v = _unpack(data)", *pre, f"    return _record({args})", ""])
        env: dict[str, Any] = {"_divmod": divmod, "_NS": _NS, "_frame": frame_id, "_array": np.array,
                               "_f64": np.float64, "_ndarray": np.ndarray, "_record": record_type,
                               "_pack": self.flat.encode, "_unpack": self.flat.decode}
        exec(compile(self.source, f"<RecordCodec {where}>", "exec", dont_inherit=True), env)  # our own source
        #: record → XCDR1 bytes (``cdr.serialize`` of the equivalent mirror, byte for byte)
        self.encode: Callable[[Any], bytes] = env["encode"]
        #: XCDR1 bytes → record. Raises ValueError on malformed data (from :meth:`FlatCodec.decode`).
        self.decode: Callable[[bytes], Any] = env["decode"]
        #: record → flat leaf list / flat leaf list → record (for sequences of this message)
        self.to_leaves: Callable[[Any], list] = env["to_leaves"]
        self.from_leaves: Callable[[list], Any] = env["from_leaves"]

    # --- the mirror path (cyclonedds objects; the reference the byte tests compare the fast path with) ---
    def to_msg(self, record: Any) -> Any:
        """The ``idl_type`` mirror of ``record`` (slow; ``cdr.serialize`` of it equals :meth:`encode`)."""
        kwargs: dict[str, Any] = {"header": header(record.stamp_ns, self._frame_id)}
        for name, attr, m, _ in self._plan:
            value = getattr(record, attr)
            if m.kind == "array":
                cast = float if m.element.type_name in _FLOATS else int
                kwargs[name] = [cast(x) for x in value]
            else:
                kwargs[name] = {"bool": bool, "float": float, "int": int}[_scalar_cast(m)](value)
        return self.idl_type(**kwargs)

    def from_msg(self, msg: Any) -> Any:
        """The record held by the mirror ``msg`` (slow; equals :meth:`decode` of its bytes)."""
        values: dict[str, Any] = {"stamp_ns": stamp_ns(msg.header.stamp)}
        for name, attr, _, kind in self._plan:
            value = getattr(msg, name)
            if kind == "ndarray":
                values[attr] = np.array(value, dtype=np.float64)
            elif kind == "tuple":
                values[attr] = tuple(float(x) for x in value)
            else:
                values[attr] = {"bool": bool, "float": float, "int": int}[kind](value)
        return self.record_type(**values)
