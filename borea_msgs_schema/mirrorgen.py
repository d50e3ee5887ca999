"""Generate the message definitions the DDS mirrors are built from, and the CMake list, from ``.msg``.

Run ``python -m borea_msgs_schema.mirrorgen`` (or ``make msgs``) after editing a ``.msg`` file of
``borea_msgs`` or :data:`STANDARD_TYPES`; ``--check`` only reports whether the committed files are
current (``tests/test_mirrorgen.py`` does the same, so CI fails on a stale definition).

Sources: the custom types are the ``borea_msgs_schema/borea_msgs/msg/*.msg`` files and the PX4 types of
``borea_msgs_schema/px4_msgs/msg/*.msg`` (parsed by rosbags);
the standard ones come from rosbags' ROS 2 Jazzy type store (the real Jazzy definitions, and every type
they contain). Output: ``borea_msgs_schema/idl/definitions.json`` (fields, constants, defaults and the
``.msg`` description of every mirrored type), from which :mod:`borea_msgs_schema.idl` builds the
cyclonedds classes at import (``idl/_build.py``: the ROS → IDL mapping), and the ``.msg`` list of
``borea_msgs/CMakeLists.txt``. The output is committed rather than computed at import: importing
rosbags and building its Jazzy store costs ~0.4 s, parsing the ``.msg`` files ~0.3 s, in every node
process; reading the JSON costs about a millisecond.
"""

from __future__ import annotations

import argparse
import json
import re
import sys
from pathlib import Path
from typing import Any

from rosbags.interfaces import Nodetype
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.msg import MSGParser

from borea_msgs_schema.typestore import (
    borea_type_definitions,
    msg_files,
    package_dir,
    px4_msg_files,
    px4_type_definitions,
)

__all__ = ["STANDARD_TYPES", "Definition", "definition_json", "definitions", "main", "msg_definition",
           "render", "stale_files"]

#: The standard ROS 2 types Borea uses (topics, diagnostics, discovery, tf); their dependencies are
#: mirrored too. The borea_msgs types are every ``.msg`` file of the package.
STANDARD_TYPES = (
    "builtin_interfaces/msg/Duration",
    "diagnostic_msgs/msg/DiagnosticArray",
    "geometry_msgs/msg/PointStamped",
    "geometry_msgs/msg/PoseStamped",
    "geometry_msgs/msg/TwistWithCovarianceStamped",
    "geometry_msgs/msg/Vector3Stamped",
    "nav_msgs/msg/Odometry",
    "nav_msgs/msg/Path",
    "rcl_interfaces/msg/Log",
    "rmw_dds_common/msg/ParticipantEntitiesInfo",
    "rosgraph_msgs/msg/Clock",
    "sensor_msgs/msg/BatteryState",
    "sensor_msgs/msg/Imu",
    "sensor_msgs/msg/MagneticField",
    "sensor_msgs/msg/NavSatFix",
    "sensor_msgs/msg/Range",
    "std_msgs/msg/String",
    "tf2_msgs/msg/TFMessage",
)

#: Field defaults of the Jazzy ``.msg`` files that rosbags' type store does not keep (it drops default
#: values). Jazzy geometry_msgs/msg/Quaternion.msg: ``float64 w 1`` (the identity).
JAZZY_DEFAULTS: dict[str, dict[str, Any]] = {"geometry_msgs/msg/Quaternion": {"w": 1.0}}

DEFINITIONS = Path(__file__).resolve().parent / "idl" / "definitions.json"
MARKER = "python -m borea_msgs_schema.mirrorgen (do not edit; tests/test_mirrorgen.py checks it is current)"


class Definition:
    """One message: ROS name, constants, fields (rosbags form), defaults by field name, docstring."""

    def __init__(self, name: str, consts: list, fields: list, defaults: dict[str, Any], doc: str) -> None:
        self.name = name
        self.package = name.split("/", 1)[0]
        self.short = name.rsplit("/", 1)[1]
        self.consts = consts
        self.fields = fields
        self.defaults = defaults
        self.doc = doc

    def dependencies(self) -> list[str]:
        out = []
        for _, desc in self.fields:
            inner = desc
            while inner[0] in (Nodetype.ARRAY, Nodetype.SEQUENCE):
                inner = inner[1][0]
            if inner[0] == Nodetype.NAME and inner[1] not in out:
                out.append(inner[1])
        return out


def _msg_doc(text: str) -> str:
    """The leading comment block of a ``.msg`` file (its description)."""
    lines = []
    for line in text.splitlines():
        if not line.startswith("#"):
            break
        lines.append(line[1:].strip())
    return " ".join(lines)


def _msg_defaults(text: str, name: str) -> dict[str, Any]:
    """Field defaults written in a ``.msg`` (rosbags' public typesdict drops them; its parser keeps them)."""
    (message,) = MSGParser(f"MSG: {name}\n{text}").specification()
    return {f.name: f.value for f in message.fields if f.value is not None}


def msg_definition(name: str, text: str) -> Definition:
    """The :class:`Definition` of the ``.msg`` ``text`` of type ``name`` (``"pkg/msg/Name"``)."""
    consts, fields = get_types_from_msg(text, name)[name]
    return Definition(name, consts, fields, _msg_defaults(text, name), f"``{name}``: {_msg_doc(text)}")


def definitions() -> dict[str, Definition]:
    """Every mirrored type: the closure of :data:`STANDARD_TYPES` in the Jazzy store, plus borea_msgs.

    Raises
    ------
    ValueError
        A ``.msg`` file does not parse, or a type is neither a Jazzy type nor a ``borea_msgs`` one.
    """
    store = get_typestore(Stores.ROS2_JAZZY)
    borea_type_definitions()  # one-line ValueError naming the file if a .msg does not parse
    px4_type_definitions()
    own = {**msg_files(), **px4_msg_files()}
    out = {name: msg_definition(name, path.read_text(encoding="utf-8")) for name, path in own.items()}
    todo = list(STANDARD_TYPES) + [d for defn in list(out.values()) for d in defn.dependencies()]
    while todo:
        name = todo.pop(0)
        if name in out:
            continue
        if name not in store.fielddefs:
            raise ValueError(f"{name}: not a ROS 2 Jazzy type")
        consts, fields = store.fielddefs[name]
        defn = Definition(name, consts, fields, JAZZY_DEFAULTS.get(name, {}), f"``{name}`` (ROS 2 Jazzy).")
        out[name] = defn
        todo += defn.dependencies()
    return out


# --- output ----------------------------------------------------------------------------------------
def _json_desc(desc: tuple) -> list:
    kind, rest = desc
    if kind == Nodetype.BASE:
        return ["base", rest[0], rest[1]]
    if kind == Nodetype.NAME:
        return ["name", rest]
    return ["array" if kind == Nodetype.ARRAY else "sequence", _json_desc(rest[0]), rest[1]]


def definition_json(defn: Definition) -> dict:
    """The ``definitions.json`` entry of one definition (what :mod:`borea_msgs_schema.idl._build` reads)."""
    return {"name": defn.name, "doc": defn.doc,
            "constants": [[n, str(typ), value] for n, typ, value in defn.consts],
            "fields": [[n, _json_desc(desc), defn.defaults.get(n)] for n, desc in defn.fields]}


def _render_definitions(defs: dict[str, Definition]) -> str:
    """JSON with one line per field and constant (readable diffs when a ``.msg`` changes)."""
    def dump(x: Any) -> str:
        return json.dumps(x, ensure_ascii=False)

    entries = []
    for name in sorted(defs):
        d = definition_json(defs[name])
        rows = [f'  {{"name": {dump(d["name"])},', f'   "doc": {dump(d["doc"])},',
                '   "constants": [' + ",\n                 ".join(dump(c) for c in d["constants"]) + "],",
                '   "fields": [' + ",\n              ".join(dump(f) for f in d["fields"]) + "]}"]
        entries.append("\n".join(rows))
    return f'{{"generated_by": {dump(MARKER)},\n "definitions": [\n' + ",\n".join(entries) + "\n]}\n"


def _render_cmake(text: str) -> str:
    listed = "".join(f'  "msg/{p.name}"\n' for p in msg_files().values())
    new, n = re.subn(r"(rosidl_generate_interfaces\(\$\{PROJECT_NAME\}\n)(?:\s*\"msg/[^\"]+\"\n)*",
                     lambda m: m.group(1) + listed, text)
    if n != 1:
        raise ValueError("CMakeLists.txt: no rosidl_generate_interfaces(${PROJECT_NAME} ...) block")
    return new


def render() -> dict[Path, str]:
    """``{path: text}`` of every generated file: ``idl/definitions.json`` and ``CMakeLists.txt``."""
    cmake = package_dir() / "CMakeLists.txt"
    return {DEFINITIONS: _render_definitions(definitions()),
            cmake: _render_cmake(cmake.read_text(encoding="utf-8"))}


def stale_files(rendered: dict[Path, str]) -> list[Path]:
    """The generated files whose content differs from ``rendered``."""
    return [p for p, text in rendered.items() if not p.exists() or p.read_text(encoding="utf-8") != text]


def main(argv: list[str] | None = None) -> int:
    """Write the generated files (``--check``: only list the stale ones; exit 1 if any)."""
    parser = argparse.ArgumentParser(prog="python -m borea_msgs_schema.mirrorgen",
                                     description=__doc__.split("\n")[0])
    parser.add_argument("--check", action="store_true", help="do not write; exit 1 if a file is not current")
    args = parser.parse_args(argv)
    try:
        rendered = render()
    except ValueError as exc:
        print(f"mirrorgen: {exc}", file=sys.stderr)
        return 2
    stale = stale_files(rendered)
    if args.check:
        for p in stale:
            print(f"stale: {p}")
        return 1 if stale else 0
    for p in stale:
        p.write_text(rendered[p], encoding="utf-8")
        print(f"wrote {p}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
