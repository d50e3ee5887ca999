"""The ``borea_msgs`` ament package: real ``.msg`` files, their DDS mirrors, package.xml, CMakeLists.txt.

The ``.msg`` files are parsed by rosbags (an independent ROS 2 .msg parser), registered into a Jazzy
typestore, and compared with the generated mirrors field by field (tests/test_msgs_schema.py checks the
bytes of every type, tests/test_mirrorgen.py that the mirrors are what the generator writes).
"""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET

import numpy as np
import pytest
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from borea_msgs_schema import introspect as ins
from borea_msgs_schema.cdr import deserialize, header, serialize
from borea_msgs_schema.idl import IDL_TYPES
from borea_msgs_schema.idl.borea_msgs import GuidanceState, LockstepSync, NavState, RotorCommand
from borea_msgs_schema.typestore import (
    borea_type_definitions,
    jazzy_typestore,
    msg_files,
    package_dir,
    rihs01,
)

BOREA = sorted(n for n in IDL_TYPES if n.startswith("borea_msgs/"))


@pytest.fixture(scope="module")
def store():
    """Jazzy typestore with the .msg files registered here, by hand (not via jazzy_typestore)."""
    ts = get_typestore(Stores.ROS2_JAZZY)
    for name, path in msg_files().items():
        ts.register(get_types_from_msg(path.read_text(encoding="utf-8"), name))
    return ts


def test_every_msg_file_has_a_mirror():
    assert sorted(msg_files()) == BOREA
    assert BOREA and all(re.fullmatch(r"borea_msgs/msg/[A-Z][A-Za-z0-9]*", n) for n in BOREA)


@pytest.mark.parametrize("ros_type", BOREA)
def test_msg_file_matches_mirror(ros_type, store):
    """The .msg parsed by rosbags (registered here by hand) equals the generated mirror."""
    assert ins.idl_fielddefs(IDL_TYPES[ros_type]) == ins.store_fielddefs(store, ros_type)
    assert ins.idl_constants(IDL_TYPES[ros_type]) == ins.store_constants(store, ros_type)
    assert ins.store_fielddefs(store, ros_type)[0] == ("header", (ins.Nodetype.NAME, "std_msgs/msg/Header"))


def test_rotor_command_known_bytes(store):
    msg = RotorCommand(header=header(20_000_000, "base_link"), speed_rad_s=[400.0, 410.0, 420.0, 430.0],
                       normalized=[0.5, 0.5125, 0.525, 0.5375], armed=True)
    raw = serialize(msg)
    # 4 header + 8 stamp + 4 + "base_link\0" (10) = 26 → float64 array 8-aligned (rel. 24) at 28.
    assert raw[-1:] == b"\x01" and len(raw) == 28 + 64 + 1
    assert np.frombuffer(raw[28:60], "<f8").tolist() == [400.0, 410.0, 420.0, 430.0]
    decoded = store.deserialize_cdr(raw, "borea_msgs/msg/RotorCommand")
    assert decoded.armed is True and decoded.normalized.tolist() == [0.5, 0.5125, 0.525, 0.5375]


def test_defaults_are_sensible():
    assert NavState().orientation_wxyz == [1.0, 0.0, 0.0, 0.0]
    assert NavState().valid is False
    assert GuidanceState.PHASE_HOLD == 0 and GuidanceState.PHASE_MANOEUVRE == 1
    sync = LockstepSync(step=2**64 - 1, imu_count=2**32 - 1)
    assert deserialize(serialize(sync), LockstepSync) == sync


def test_jazzy_typestore_helper_registers_the_package():
    ts = jazzy_typestore()
    assert set(BOREA) <= set(ts.fielddefs)
    assert set(borea_type_definitions()) == set(BOREA)
    for name in BOREA:
        assert re.fullmatch(r"RIHS01_[0-9a-f]{64}", rihs01(name, ts))
    # the hash function is the real REP-2011 one: std_msgs/String's Jazzy hash
    assert rihs01("std_msgs/msg/String", ts) == (
        "RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18"
    )
    with pytest.raises(ValueError, match="neither"):
        rihs01("borea_msgs/msg/Nope", ts)


@pytest.mark.parametrize("ros_type", BOREA)
def test_msg_files_follow_rosidl_naming_rules(ros_type):
    path = msg_files()[ros_type]
    assert re.fullmatch(r"[A-Z][A-Za-z0-9]*", path.stem)
    for line in path.read_text(encoding="utf-8").splitlines():
        line = line.split("#", 1)[0].strip()
        if not line:
            continue
        typ, rest = line.split(None, 1)
        if "=" in rest:
            name = rest.split("=", 1)[0].strip()
            assert re.fullmatch(r"[A-Z]([A-Z0-9_]*[A-Z0-9])?", name), name
        else:
            name = rest.split()[0]  # a default value may follow
            assert re.fullmatch(r"(?!.*__)(?!.*_$)[a-z][a-z0-9_]*", name), name
        pkg = typ.split("/", 1)[0] if "/" in typ else None
        assert pkg in (None, "borea_msgs", *_depends()), f"{ros_type}: {pkg} is not a <depend> of package.xml"


def _depends() -> set[str]:
    return {e.text for e in ET.parse(package_dir() / "package.xml").getroot().findall("depend")}


def test_package_xml():
    root = ET.parse(package_dir() / "package.xml").getroot()
    assert root.tag == "package" and root.get("format") == "3"
    assert root.findtext("name") == "borea_msgs"
    assert re.fullmatch(r"\d+\.\d+\.\d+", root.findtext("version"))
    assert root.findtext("license") and root.find("maintainer").get("email")
    assert {e.text for e in root.findall("buildtool_depend")} == {"ament_cmake", "rosidl_default_generators"}
    assert {e.text for e in root.findall("depend")} == {"builtin_interfaces", "std_msgs"}
    assert {e.text for e in root.findall("exec_depend")} == {"rosidl_default_runtime"}
    assert root.findtext("member_of_group") == "rosidl_interface_packages"
    assert root.find("export").findtext("build_type") == "ament_cmake"


def test_cmakelists():
    text = (package_dir() / "CMakeLists.txt").read_text(encoding="utf-8")
    assert re.search(r"^project\(borea_msgs\)$", text, re.M)
    for dep in ("ament_cmake", "rosidl_default_generators", "builtin_interfaces", "std_msgs"):
        assert re.search(rf"^find_package\({dep} REQUIRED\)$", text, re.M), dep
    block = re.search(r"rosidl_generate_interfaces\(\$\{PROJECT_NAME\}(.*?)\)", text, re.S).group(1)
    listed = re.findall(r'"(msg/[A-Za-z0-9]+\.msg)"', block)
    assert sorted(listed) == sorted(f"msg/{p.name}" for p in msg_files().values())
    assert set(re.search(r"DEPENDENCIES\s+([^)]*)", block).group(1).split()) == _depends()
    assert "ament_export_dependencies(rosidl_default_runtime)" in text
    assert text.rstrip().endswith("ament_package()")
