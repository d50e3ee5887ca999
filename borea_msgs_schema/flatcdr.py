"""Fast XCDR1 codecs for fixed-layout messages: one ``struct`` call instead of cyclonedds' serializer.

cyclonedds' pure-Python (de)serializer costs ~20 µs per message and building the nested mirror objects
another ~5-10 µs; in the lockstep graph that was most of the CPU per control step. A message whose
fields are primitives, fixed-size arrays, nested structs and strings (no sequences) has a byte layout
fixed by the lengths of its strings alone, so it can be packed and unpacked by precompiled
:class:`struct.Struct` objects working on the *flat* list of its leaf values in wire order (a
``std_msgs/Header`` contributes ``sec, nanosec, frame_id``).

Wire rules (OMG XTypes 1.3 §7.4.3, plain CDR / XCDR1, what ROS 2 uses): encapsulation header
``00 01 00 00`` (little endian); every primitive aligned to its size (8 for 64-bit types), counted
from the end of the header; strings are ``uint32`` length including the NUL, the UTF-8 bytes, NUL.
No trailing padding is added (the DDS writer pads to a multiple of 4). The output is byte-identical to
:func:`borea_msgs_schema.cdr.serialize` (``tests/test_convert.py`` checks every hot type).

Usage::

    codec = FlatCodec(Imu)
    data = codec.encode([sec, nanosec, "base_link", qx, qy, ...])   # -> bytes
    values = codec.decode(data)                                      # -> list, same order
"""

from __future__ import annotations

import dataclasses
import struct
from typing import Any

from cyclonedds.idl import IdlStruct

from borea_msgs_schema.cdr import CDR_LE_HEADER
from borea_msgs_schema.members import Member, members

__all__ = ["FlatCodec", "FlatSeqCodec", "flatten", "leaf_formats", "leaf_paths"]

#: ``struct`` format character and alignment of each IDL primitive (XCDR1: alignment = size).
_PRIM = {
    "bool": "?", "byte": "B", "int8": "b", "uint8": "B", "char": "B", "int16": "h", "uint16": "H",
    "int32": "i", "uint32": "I", "int64": "q", "uint64": "Q", "float32": "f", "float64": "d",
}
_STRING = "S"
_HDR = len(CDR_LE_HEADER)


def _leaves(m: Member, where: str) -> list[str]:
    """Format characters of the leaves of one member (``"S"`` for a string)."""
    if m.kind == "primitive":
        return [_PRIM[m.type_name]]
    if m.kind == "string":
        return [_STRING]
    if m.kind == "struct":
        return leaf_formats(m.struct)
    if m.kind == "array":
        return _leaves(m.element, where) * m.size
    raise ValueError(f"{where}: a {m.kind} has no fixed layout (sequences are not supported)")


def leaf_formats(idl_type: type) -> list[str]:
    """The struct format character of every leaf of ``idl_type`` in wire order (``"S"`` = string).

    Raises
    ------
    ValueError
        The type contains a sequence (or another variable-size member): no fixed layout.
    """
    out: list[str] = []
    for name, m in members(idl_type):
        out += _leaves(m, f"{idl_type.__name__}.{name}")
    return out


def _paths(m: Member, prefix: str) -> list[str]:
    if m.kind == "struct":
        return leaf_paths(m.struct, prefix + ".")
    if m.kind == "array":
        return [p for i in range(m.size) for p in _paths(m.element, f"{prefix}[{i}]")]
    return [prefix]


def leaf_paths(idl_type: type, prefix: str = "") -> list[str]:
    """The name of every leaf of ``idl_type`` in wire order: ``"header.stamp.sec"``, ``"tilt[1]"``, ...

    Raises
    ------
    ValueError
        The type has no fixed layout.
    """
    out: list[str] = []
    for name, m in members(idl_type):
        _leaves(m, f"{idl_type.__name__}.{name}")  # same ValueError as leaf_formats for a sequence
        out += _paths(m, prefix + name)
    return out


def flatten(msg: Any) -> list[Any]:
    """The flat leaf values of a mirror instance, in wire order (slow, generic; for tests/fallbacks)."""
    out: list[Any] = []
    for f in dataclasses.fields(msg):
        v = getattr(msg, f.name)
        if isinstance(v, IdlStruct):
            out += flatten(v)
        elif isinstance(v, list | tuple):
            for x in v:
                out += flatten(x) if isinstance(x, IdlStruct) else [x]
        else:
            out.append(v)
    return out


def _segment_struct(fmts: list[str], start: int) -> struct.Struct:
    """One ``Struct`` for the primitives ``fmts`` placed at payload offset ``start`` (pads included)."""
    parts = ["<"]
    off = start
    for c in fmts:
        size = struct.calcsize("<" + c)
        pad = (-off) % size
        if pad:
            parts.append(f"{pad}x")
        parts.append(c)
        off += pad + size
    return struct.Struct("".join(parts))


class FlatCodec:
    """Encode/decode one fixed-layout message type from/to its flat leaf list.

    Parameters
    ----------
    idl_type : type
        A cyclonedds ``IdlStruct`` mirror without sequences.

    Leaves are addressed by name: :meth:`span` (``codec.span("linear_acceleration")`` → ``slice(28, 31)``)
    and :meth:`index` (``codec.index("status.status")``) give where a field's leaves sit in the flat list,
    so codecs built on this one never hard-code leaf positions.

    Raises
    ------
    ValueError
        ``idl_type`` has no fixed layout.
    """

    def __init__(self, idl_type: type, formats: list[str] | None = None) -> None:
        self.idl_type = idl_type
        fmts = leaf_formats(idl_type) if formats is None else list(formats)
        #: the name of every leaf in wire order (see :func:`leaf_paths`); empty for explicit ``formats``
        self.paths: list[str] = leaf_paths(idl_type) if formats is None else []
        self.n_leaves = len(fmts)
        # segments of primitives separated by strings: prims[0] S prims[1] S ... prims[k]
        self._segments: list[list[str]] = [[]]
        for c in fmts:
            if c == _STRING:
                self._segments.append([])
            else:
                self._segments[-1].append(c)
        self._string_at = [i for i, c in enumerate(fmts) if c == _STRING]
        self._n_seg = [len(s) for s in self._segments]
        self._dec: dict[tuple[int, int], struct.Struct] = {}
        self._enc: dict[tuple[int, ...], struct.Struct] = {}

    # --- names ---------------------------------------------------------------------------------
    def span(self, path: str) -> slice:
        """The leaves of field ``path`` (``"pose.pose.position"``, ``"header.stamp"``, ``"tilt"``).

        Raises
        ------
        ValueError
            No such field.
        """
        hits = [i for i, p in enumerate(self.paths)
                if p == path or p.startswith(path + ".") or p.startswith(path + "[")]
        if not hits:
            raise ValueError(f"{self.idl_type.__name__} has no field {path!r}")
        return slice(hits[0], hits[-1] + 1)

    def index(self, path: str) -> int:
        """The position of the single leaf ``path`` (``"latitude"``, ``"position_covariance[8]"``).

        Raises
        ------
        ValueError
            No such leaf (a field of several leaves is a :meth:`span`).
        """
        try:
            return self.paths.index(path)
        except ValueError:
            raise ValueError(f"{self.idl_type.__name__} has no single leaf {path!r}") from None

    def template(self, msg: Any | None = None) -> list[Any]:
        """The flat leaf values of ``msg`` (default: a default-constructed message) to fill by name."""
        return flatten(self.idl_type() if msg is None else msg)

    # --- encode ----------------------------------------------------------------------------------
    def _encoder(self, lengths: tuple[int, ...]) -> struct.Struct:
        parts = ["<"]
        off = 0
        for k, seg in enumerate(self._segments):
            s = _segment_struct(seg, off)
            parts.append(s.format[1:])
            off += s.size
            if k < len(lengths):
                pad = (-off) % 4
                parts.append(f"{pad}xI{lengths[k]}s" if pad else f"I{lengths[k]}s")
                off += pad + 4 + lengths[k]
        return struct.Struct("".join(parts))

    def encode(self, values: list[Any]) -> bytes:
        """XCDR1 bytes (with the ``00 01 00 00`` header) of the flat leaf ``values``.

        Raises
        ------
        ValueError
            Wrong number of values or a value that does not fit its wire type.
        """
        if len(values) != self.n_leaves:
            raise ValueError(f"{self.idl_type.__name__}: expected {self.n_leaves} values, got {len(values)}")
        args = list(values)
        lengths = []
        for i in reversed(self._string_at):
            b = args[i].encode() + b"\0"
            args[i:i + 1] = [len(b), b]
            lengths.append(len(b))
        key = tuple(reversed(lengths))
        st = self._enc.get(key)
        if st is None:
            st = self._enc[key] = self._encoder(key)
        try:
            return CDR_LE_HEADER + st.pack(*args)
        except struct.error as exc:
            raise ValueError(f"cannot serialise {self.idl_type.__name__}: {exc}") from None

    # --- decode ----------------------------------------------------------------------------------
    def _decoder(self, k: int, off: int) -> struct.Struct:
        st = self._dec.get((k, off % 8))
        if st is None:
            st = self._dec[(k, off % 8)] = _segment_struct(self._segments[k], off % 8)
        return st

    def decode(self, data: bytes | memoryview) -> list[Any]:
        """The flat leaf values of XCDR1 little-endian ``data`` (header included).

        Raises
        ------
        ValueError
            Not little-endian plain CDR, or truncated/malformed data.
        """
        if data[:2] != CDR_LE_HEADER[:2]:
            raise ValueError(f"{self.idl_type.__name__}: not little-endian plain CDR (XCDR1)")
        out: list[Any] = []
        off = 0  # payload offset (after the header)
        last = len(self._segments) - 1
        try:
            for k in range(last + 1):
                st = self._decoder(k, off)
                out += st.unpack_from(data, _HDR + off)
                off += st.size
                if k < last:
                    off += (-off) % 4
                    (n,) = struct.unpack_from("<I", data, _HDR + off)
                    start = _HDR + off + 4
                    if n < 1 or start + n > len(data):
                        raise ValueError(f"{self.idl_type.__name__}: bad string length {n}")
                    out.append(bytes(data[start:start + n - 1]).decode())
                    off += 4 + n
        except (struct.error, UnicodeDecodeError) as exc:
            raise ValueError(f"{self.idl_type.__name__}: {len(data)} bytes do not decode: {exc}") from None
        return out


class FlatSeqCodec:
    """Encode/decode a message whose last field is a sequence of one fixed-layout struct.

    Everything before the sequence must have a fixed layout (e.g. ``header`` + ``Item[] items``). On the
    wire (XCDR1) a sequence is its ``uint32`` element count (4-aligned) followed by the elements with
    the usual alignment, so a message of ``n`` elements is the fixed layout ``prefix + [uint32] +
    item * n``: one :class:`FlatCodec` per ``n`` (cached) does the packing. The flat value list is the
    prefix leaves, then the leaves of each element in order (the count is implied).

    Parameters
    ----------
    idl_type : type
        A cyclonedds ``IdlStruct`` mirror ending in ``t.sequence[Item]`` (bounded or not).

    Raises
    ------
    ValueError
        Not of that shape, or ``Item``/the prefix has no fixed layout.
    """

    def __init__(self, idl_type: type) -> None:
        self.idl_type = idl_type
        fields = members(idl_type)
        if not fields:
            raise ValueError(f"{idl_type.__name__}: no fields")
        last_name, last = fields[-1]
        if last.kind != "sequence":
            raise ValueError(f"{idl_type.__name__}.{last_name}: the last field is not a sequence")
        self._prefix: list[str] = []
        for name, m in fields[:-1]:
            self._prefix += _leaves(m, f"{idl_type.__name__}.{name}")
        self._item = _leaves(last.element, f"{idl_type.__name__}.{last_name}")
        self.n_prefix = len(self._prefix)
        self.n_item = len(self._item)
        self.max_length = last.size or None
        self._count = FlatCodec(idl_type, [*self._prefix, "I"])
        self._codecs: dict[int, FlatCodec] = {}

    def _codec(self, n: int) -> FlatCodec:
        codec = self._codecs.get(n)
        if codec is None:
            codec = self._codecs[n] = FlatCodec(self.idl_type, [*self._prefix, "I", *self._item * n])
        return codec

    def encode(self, prefix: list[Any], items: list[list[Any]]) -> bytes:
        """XCDR1 bytes of the prefix leaf values and one flat leaf list per element.

        Raises
        ------
        ValueError
            Wrong number of values, too many elements for a bounded sequence, or a bad value.
        """
        n = len(items)
        if self.max_length is not None and n > self.max_length:
            raise ValueError(f"{self.idl_type.__name__}: {n} elements > bound {self.max_length}")
        flat = [*prefix, n]
        for item in items:
            if len(item) != self.n_item:
                raise ValueError(f"{self.idl_type.__name__}: element of {len(item)} values, "
                                 f"expected {self.n_item}")
            flat += item
        return self._codec(n).encode(flat)

    def decode(self, data: bytes | memoryview) -> tuple[list[Any], list[list[Any]]]:
        """``(prefix values, [element values, ...])`` of XCDR1 little-endian ``data``.

        Raises
        ------
        ValueError
            Not little-endian plain CDR, or truncated/malformed data.
        """
        n = self._count.decode(data)[-1]
        if self.max_length is not None and n > self.max_length:
            raise ValueError(f"{self.idl_type.__name__}: {n} elements > bound {self.max_length}")
        if n * self.n_item > len(data):  # every leaf takes at least 1 byte: reject absurd counts
            raise ValueError(f"{self.idl_type.__name__}: element count {n} exceeds the {len(data)} bytes")
        flat = self._codec(n).decode(data)
        k, m = self.n_prefix + 1, self.n_item
        return flat[:self.n_prefix], [flat[k + i * m:k + (i + 1) * m] for i in range(n)]
