"""The ``borea_msgs`` ament package: real ``.msg`` files, their DDS mirrors, package.xml, CMakeLists.txt.

The ``.msg`` files are parsed by rosbags (an independent ROS 2 .msg parser), registered into a Jazzy
typestore, and compared with the mirrors field by field and byte by byte.
"""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET

import numpy as np
import pytest
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from borea_msgs_schema.cdr import deserialize, header, serialize
from borea_msgs_schema.idl import IDL_TYPES
from borea_msgs_schema.idl.borea_msgs import GuidanceState, LockstepSync, NavState, RotorCommand
from borea_msgs_schema.introspect import (
    Nodetype,
    idl_constants,
    idl_fielddefs,
    store_constants,
    store_fielddefs,
    to_plain,
    to_rosbags,
)
from borea_msgs_schema.samples import random_message
from borea_msgs_schema.typestore import (
    borea_type_definitions,
    jazzy_typestore,
    msg_files,
    package_dir,
    rihs01,
)

F64 = (Nodetype.BASE, ("float64", 0))
HEADER = ("header", (Nodetype.NAME, "std_msgs/msg/Header"))


def _base(name: str) -> tuple:
    return (Nodetype.BASE, (name, 0))


def _f64(n: int) -> tuple:
    return (Nodetype.ARRAY, (F64, n))


# The lead's design, written out independently of both the .msg files and the mirrors.
DESIGN = {
    "RotorCommand": [HEADER, ("speed_rad_s", _f64(4)), ("normalized", _f64(4)), ("armed", _base("bool"))],
    "EmcCommand": [HEADER, ("thrust_accel_m_s2", F64), ("u_z_m_s2", F64), ("u_tilt_1_s2", _f64(2)),
                   ("u_yaw_rad_s2", F64)],
    "NavState": [
        HEADER, ("position_m", _f64(3)), ("velocity_m_s", _f64(3)), ("accel_disturbance_m_s2", _f64(3)),
        ("tilt", _f64(2)), ("tilt_rate_1_s", _f64(2)), ("tilt_disturbance_1_s2", _f64(2)),
        ("yaw_rad", F64), ("yaw_rate_rad_s", F64), ("yaw_disturbance_rad_s2", F64),
        ("orientation_wxyz", _f64(4)), ("angular_velocity_rad_s", _f64(3)), ("model_error_m", _f64(3)),
        ("valid", _base("bool")),
    ],
    "GuidanceState": [
        HEADER, ("position_m", _f64(3)), ("velocity_m_s", _f64(3)), ("acceleration_m_s2", _f64(3)),
        ("jerk_m_s3", _f64(3)), ("snap_m_s4", _f64(3)), ("yaw_rad", F64), ("target_m", _f64(3)),
        ("phase_horizontal", _base("uint8")), ("phase_vertical", _base("uint8")),
        ("manoeuvre_time_s", F64),
    ],
    "ArmCommand": [HEADER, ("arm", _base("bool")), ("request_id", _base("uint32")), ("force", _base("bool"))],
    "Failsafe": [HEADER, ("mode", _base("uint8")), ("reason", (Nodetype.BASE, ("string", 0)))],
    "EscTelemetry": [HEADER, ("rpm", _f64(4)), ("voltage_v", _f64(4)), ("current_a", _f64(4)),
                     ("temperature_c", _f64(4)), ("count", _base("uint32"))],
    "LockstepSync": [HEADER, ("step", _base("uint64")), ("imu_count", _base("uint32")),
                     ("gps_count", _base("uint32")), ("range_count", _base("uint32")),
                     ("mag_count", _base("uint32"))],
    "PlantTruth": [HEADER, ("position_m", _f64(3)), ("velocity_m_s", _f64(3)), ("quaternion_wxyz", _f64(4)),
                   ("omega_rad_s", _f64(3)), ("rotor_speed_rad_s", _f64(4)), ("rotor_thrust_n", _f64(4)),
                   ("specific_force_m_s2", _f64(3)), ("wind_m_s", _f64(3)), ("on_ground", _base("bool"))],
    "PlantTruthBatch": [HEADER,
                        ("truths", (Nodetype.SEQUENCE, ((Nodetype.NAME, "borea_msgs/msg/PlantTruth"), 0)))],
}
DESIGN_CONSTANTS = {"GuidanceState": [("PHASE_HOLD", 0), ("PHASE_MANOEUVRE", 1), ("PHASE_IDLE", 2)],
                    "Failsafe": [("MODE_NONE", 0), ("MODE_CUT", 1), ("MODE_DESCEND", 2)]}
BOREA = sorted(f"borea_msgs/msg/{n}" for n in DESIGN)


@pytest.fixture(scope="module")
def store():
    """Jazzy typestore with the .msg files registered here, by hand (not via jazzy_typestore)."""
    ts = get_typestore(Stores.ROS2_JAZZY)
    for name, path in msg_files().items():
        ts.register(get_types_from_msg(path.read_text(encoding="utf-8"), name))
    return ts


def test_msg_files_are_exactly_the_design():
    assert sorted(msg_files()) == BOREA
    assert sorted(n for n in IDL_TYPES if n.startswith("borea_msgs/")) == BOREA


@pytest.mark.parametrize("ros_type", BOREA)
def test_msg_file_matches_design_and_mirror(ros_type, store):
    short = ros_type.rsplit("/", 1)[1]
    assert store_fielddefs(store, ros_type) == DESIGN[short]
    assert idl_fielddefs(IDL_TYPES[ros_type]) == DESIGN[short]
    assert store_constants(store, ros_type) == DESIGN_CONSTANTS.get(short, [])
    assert idl_constants(IDL_TYPES[ros_type]) == DESIGN_CONSTANTS.get(short, [])


@pytest.mark.parametrize("ros_type", BOREA)
@pytest.mark.parametrize("seed", [10, 11, 12])
def test_borea_msgs_byte_roundtrip(ros_type, seed, store):
    msg = random_message(IDL_TYPES[ros_type], np.random.default_rng(seed))
    ours = serialize(msg)
    assert to_plain(store.deserialize_cdr(ours, ros_type)) == to_plain(msg)
    theirs = store.serialize_cdr(to_rosbags(msg, store), ros_type)
    assert theirs == ours
    assert to_plain(deserialize(theirs, type(msg))) == to_plain(msg)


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
            name = rest.strip()
            assert re.fullmatch(r"(?!.*__)(?!.*_$)[a-z][a-z0-9_]*", name), name
        pkg = typ.split("/", 1)[0] if "/" in typ else None
        assert pkg in (None, "std_msgs", "builtin_interfaces"), f"{ros_type}: undeclared dependency {pkg}"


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
    assert re.search(r"DEPENDENCIES\s+builtin_interfaces\s+std_msgs", block)
    assert "ament_export_dependencies(rosidl_default_runtime)" in text
    assert text.rstrip().endswith("ament_package()")
