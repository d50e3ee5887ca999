"""Byte compatibility of the DDS mirrors with ROS 2 Jazzy (rosbags as the independent CDR), the codec,
the stamp helpers and the topic table."""

from __future__ import annotations

import dataclasses
import math
import struct
from pathlib import Path

import numpy as np
import pytest
from cyclonedds.idl import Endianness

from borea_msgs_schema.cdr import (
    CDR_LE_HEADER,
    deserialize,
    duration_ns,
    header,
    ros_duration,
    ros_time,
    serialize,
    stamp_ns,
)
from borea_msgs_schema.idl import IDL_TYPES, idl_type_for, ros_type_of
from borea_msgs_schema.idl.builtin_interfaces import Duration, Time
from borea_msgs_schema.idl.diagnostic_msgs import DiagnosticArray, DiagnosticStatus, KeyValue
from borea_msgs_schema.idl.geometry_msgs import Point, Quaternion, Vector3
from borea_msgs_schema.idl.nav_msgs import Odometry
from borea_msgs_schema.idl.rmw_dds_common import Gid, NodeEntitiesInfo, ParticipantEntitiesInfo
from borea_msgs_schema.idl.sensor_msgs import BatteryState, Imu, NavSatFix, NavSatStatus, Range
from borea_msgs_schema.introspect import (
    idl_constants,
    idl_fielddefs,
    store_constants,
    store_fielddefs,
    to_plain,
    to_rosbags,
)
from borea_msgs_schema.naming import dds_topic_name, dds_type_name, ros_type_name
from borea_msgs_schema.samples import random_message
from borea_msgs_schema.topics import (
    DISCOVERY_INFO,
    TOPICS,
    QosSpec,
    TopicSpec,
    topic,
)
from borea_msgs_schema.topics import idl_type_for as topics_idl_type_for
from borea_msgs_schema.typestore import jazzy_typestore

ALL_TYPES = sorted(IDL_TYPES)

@pytest.fixture(scope="module")
def store():
    return jazzy_typestore()


def _check_compatible(msg, store) -> bytes:
    """ours → rosbags decodes equal; rosbags encodes byte-identical; ours decodes rosbags' bytes equal."""
    ros_type = ros_type_of(msg)
    ours = serialize(msg)
    assert ours[:4] == CDR_LE_HEADER
    decoded = store.deserialize_cdr(ours, ros_type)
    assert to_plain(decoded) == to_plain(msg)
    theirs = store.serialize_cdr(to_rosbags(msg, store), ros_type)
    assert theirs == ours
    assert to_plain(deserialize(theirs, type(msg))) == to_plain(msg)
    return ours


# --------------------------------------------------------------------------------------------- layout
def test_every_type_the_graph_uses_is_mirrored():
    used = {spec.ros_type for spec in [*TOPICS.values(), DISCOVERY_INFO]}
    assert used <= set(IDL_TYPES)
    assert len(IDL_TYPES) >= 40  # 10 borea_msgs + the standard closure (tests/test_mirrorgen.py: exact set)


@pytest.mark.parametrize("ros_type", ALL_TYPES)
def test_mirror_fields_equal_jazzy_definition(ros_type, store):
    cls = IDL_TYPES[ros_type]
    assert idl_fielddefs(cls) == store_fielddefs(store, ros_type)
    assert idl_constants(cls) == store_constants(store, ros_type)
    assert cls.__idl_typename__ == dds_type_name(ros_type)


def test_range_ends_with_jazzy_variance(store):
    names = [n for n, _ in idl_fielddefs(Range)]
    assert names[-2:] == ["range", "variance"]
    msg = Range(header=header(5, "range_link"), radiation_type=Range.ULTRASOUND, field_of_view=0.5,
                min_range=float(np.float32(0.02)), max_range=4.0, range=1.25, variance=0.0625)
    raw = _check_compatible(msg, store)
    assert struct.unpack("<f", raw[-4:])[0] == 0.0625
    # encapsulation(4) + stamp(8) + "range_link\0" (4 + 11) + uint8 (ends 4-aligned) + 5 float32;
    # Humble's layout (no variance) would be 4 bytes shorter.
    assert len(raw) == 4 + 8 + 4 + 11 + 1 + 5 * 4


# ------------------------------------------------------------------------------------ compatibility
@pytest.mark.parametrize("ros_type", ALL_TYPES)
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_random_message_is_byte_identical_to_rosbags(ros_type, seed, store):
    rng = np.random.default_rng(1000 * seed + ALL_TYPES.index(ros_type))
    _check_compatible(random_message(IDL_TYPES[ros_type], rng), store)


@pytest.mark.parametrize("ros_type", ALL_TYPES)
def test_default_message_is_byte_identical_to_rosbags(ros_type, store):
    _check_compatible(IDL_TYPES[ros_type](), store)


def test_quaternion_defaults_to_identity():
    q = Quaternion()
    assert (q.x, q.y, q.z, q.w) == (0.0, 0.0, 0.0, 1.0)


def test_imu_known_bytes(store):
    msg = Imu(
        header=header(12_345_678_901, "base_link"),
        orientation_covariance=[-1.0] + [0.0] * 8,
        angular_velocity=Vector3(0.01, -0.02, 0.03),
        angular_velocity_covariance=list(np.diag([1e-6, 2e-6, 3e-6]).ravel()),
        linear_acceleration=Vector3(0.1, 0.2, 9.81),
        linear_acceleration_covariance=list(np.diag([1e-3, 2e-3, 3e-3]).ravel()),
    )
    raw = _check_compatible(msg, store)
    assert len(raw) == 324
    assert struct.unpack_from("<iI", raw, 4) == (12, 345_678_901)
    assert struct.unpack_from("<I", raw, 12) == (10,)  # "base_link" + NUL
    assert raw[16:26] == b"base_link\x00"
    # orientation starts 8-aligned after the header: offset 4 + 8 + 4 + 10 = 26 → pad to 28 (rel. 24).
    assert struct.unpack_from("<4d", raw, 28) == (0.0, 0.0, 0.0, 1.0)
    assert struct.unpack_from("<d", raw, 28 + 32) == (-1.0,)
    assert struct.unpack_from("<d", raw, len(raw) - 8) == (3e-3,)
    decoded = store.deserialize_cdr(raw, "sensor_msgs/msg/Imu")
    assert decoded.linear_acceleration.z == 9.81
    assert decoded.orientation_covariance[0] == -1.0


def test_numpy_arrays_serialize_like_lists():
    cov = np.diag([1.0, 2.0, 3.0])
    a = Imu(linear_acceleration_covariance=cov.ravel(), angular_velocity_covariance=list(cov.ravel()))
    b = Imu(linear_acceleration_covariance=list(cov.ravel()), angular_velocity_covariance=list(cov.ravel()))
    assert serialize(a) == serialize(b)


def test_diagnostic_array_with_key_values(store):
    msg = DiagnosticArray(
        header=header(2_000_000_000, ""),
        status=[
            DiagnosticStatus(level=DiagnosticStatus.OK, name="navigation", message="predictors valid",
                             hardware_id="borea", values=[KeyValue("model_error_m", "0.012"),
                                                          KeyValue("rate_hz", "50")]),
            DiagnosticStatus(level=DiagnosticStatus.STALE, name="sensors", message="gps lost ä",
                             hardware_id="borea", values=[]),
        ],
    )
    _check_compatible(msg, store)
    decoded = store.deserialize_cdr(serialize(msg), "diagnostic_msgs/msg/DiagnosticArray")
    assert [s.level for s in decoded.status] == [0, 3]
    assert decoded.status[0].values[1].value == "50"
    assert decoded.status[1].message == "gps lost ä"
    assert DiagnosticStatus.WARN == 1 and DiagnosticStatus.ERROR == 2


def test_byte_field_is_one_unsigned_octet():
    raw = serialize(DiagnosticStatus(level=200))
    assert raw[4] == 200
    assert deserialize(raw, DiagnosticStatus).level == 200


def test_battery_state_nan_and_sequences(store):
    msg = BatteryState(header=header(7, "base_link"), voltage=15.5, temperature=float("nan"), current=-12.25,
                       charge=float("nan"), capacity=float("nan"), design_capacity=5.0, percentage=0.75,
                       power_supply_status=BatteryState.POWER_SUPPLY_STATUS_DISCHARGING,
                       power_supply_health=BatteryState.POWER_SUPPLY_HEALTH_GOOD,
                       power_supply_technology=BatteryState.POWER_SUPPLY_TECHNOLOGY_LIPO, present=True,
                       cell_voltage=[3.875, 3.875, 3.875, 3.875], cell_temperature=[], location="bay",
                       serial_number="B-001")
    ours = serialize(msg)
    theirs = store.serialize_cdr(to_rosbags(msg, store), "sensor_msgs/msg/BatteryState")
    assert ours == theirs
    decoded = store.deserialize_cdr(ours, "sensor_msgs/msg/BatteryState")
    assert math.isnan(decoded.temperature) and decoded.voltage == 15.5 and decoded.current == -12.25
    assert decoded.cell_voltage.tolist() == [3.875] * 4 and decoded.cell_temperature.size == 0
    assert decoded.serial_number == "B-001"


def test_navsatfix_and_odometry(store):
    fix = NavSatFix(header=header(1_500_000_000, "base_link"),
                    status=NavSatStatus(NavSatStatus.STATUS_SBAS_FIX, NavSatStatus.SERVICE_GPS),
                    latitude=45.0625, longitude=7.6625, altitude=239.5,
                    position_covariance=[2.25, 0, 0, 0, 2.25, 0, 0, 0, 9.0],
                    position_covariance_type=NavSatFix.COVARIANCE_TYPE_DIAGONAL_KNOWN)
    decoded = store.deserialize_cdr(_check_compatible(fix, store), "sensor_msgs/msg/NavSatFix")
    assert decoded.status.status == 1 and decoded.latitude == 45.0625
    assert NavSatStatus.STATUS_NO_FIX == -1
    odom = Odometry(header=header(3, "map"), child_frame_id="base_link")
    odom.pose.pose.position = Point(1.0, -2.0, 30.0)
    odom.pose.covariance = [float(i) for i in range(36)]
    odom.twist.twist.angular = Vector3(0.1, 0.2, 0.3)
    decoded = store.deserialize_cdr(_check_compatible(odom, store), "nav_msgs/msg/Odometry")
    assert decoded.pose.pose.position.z == 30.0 and decoded.pose.covariance[35] == 35.0
    assert decoded.child_frame_id == "base_link"


def test_participant_entities_info(store):
    gids = [Gid(bytes(range(i, i + 16))) for i in range(3)]
    msg = ParticipantEntitiesInfo(
        gid=gids[0],
        node_entities_info_seq=[
            NodeEntitiesInfo("/", "navigation", reader_gid_seq=gids[1:], writer_gid_seq=[gids[2]]),
            NodeEntitiesInfo("/borea", "control"),
        ],
    )
    raw = _check_compatible(msg, store)
    decoded = store.deserialize_cdr(raw, "rmw_dds_common/msg/ParticipantEntitiesInfo")
    assert decoded.node_entities_info_seq[0].node_name == "navigation"
    assert decoded.node_entities_info_seq[0].reader_gid_seq[1].data.tolist() == list(range(2, 18))
    assert deserialize(serialize(msg), ParticipantEntitiesInfo).gid.data == bytes(range(16))


# ---------------------------------------------------------------------------------------------- codec
def test_serialize_is_xcdr1_little_endian_even_when_cyclonedds_could_do_otherwise():
    msg = random_message(Imu, np.random.default_rng(3))
    raw = serialize(msg)
    assert raw[:4] == b"\x00\x01\x00\x00"
    v2 = msg.serialize(use_version_2=True, endianness=Endianness.Little)
    assert v2[:2] == b"\x00\x07" and v2 != raw  # XCDR2 aligns float64 to 4: a different payload
    with pytest.raises(ValueError, match="not plain CDR"):
        deserialize(v2, Imu)


def test_big_endian_cdr_decodes_to_the_same_values():
    msg = random_message(Odometry, np.random.default_rng(4))
    be = msg.serialize(use_version_2=False, endianness=Endianness.Big)
    assert be[:2] == b"\x00\x00"
    assert to_plain(deserialize(be, Odometry)) == to_plain(msg)


def test_deserialize_tolerates_rmw_padding_in_options():
    raw = serialize(NavSatStatus(status=-1, service=1))  # 4 + 1 + pad + 2 = 8 bytes
    padded = raw[:2] + b"\x00\x02" + raw[4:] + b"\x00\x00"
    assert deserialize(padded, NavSatStatus) == NavSatStatus(-1, 1)


@pytest.mark.parametrize(
    "data, match",
    [
        (b"\x00\x01", "shorter"),
        (b"\x00\x03\x00\x00" + bytes(8), "not plain CDR"),  # PL_CDR_LE
        (CDR_LE_HEADER + bytes(10), "do not decode"),
    ],
)
def test_deserialize_rejects_bad_input(data, match):
    with pytest.raises(ValueError, match=match):
        deserialize(data, Imu)


def test_deserialize_rejects_truncated_message():
    raw = serialize(random_message(Imu, np.random.default_rng(5)))
    with pytest.raises(ValueError):
        deserialize(raw[:-1], Imu)


def test_serialize_rejects_bad_values_and_non_messages():
    with pytest.raises(ValueError, match="GuidanceState"):
        serialize(IDL_TYPES["borea_msgs/msg/GuidanceState"](phase_vertical=300))
    with pytest.raises(ValueError, match="not a DDS message mirror"):
        serialize({"x": 1.0})
    with pytest.raises(ValueError, match="mirror type"):
        deserialize(b"\x00\x01\x00\x00", dict)


# --------------------------------------------------------------------------------------------- stamps
def test_stamp_roundtrip_and_floor_convention():
    rng = np.random.default_rng(6)
    for t_ns in [0, 1, 999_999_999, 1_000_000_000, -1, -1_000_000_001, *rng.integers(-(2**62), 2**62, 50)]:
        t_ns = int(t_ns)
        if not -(2**31) * 10**9 <= t_ns < 2**31 * 10**9:
            continue
        stamp = ros_time(t_ns)
        assert 0 <= stamp.nanosec < 1_000_000_000
        assert stamp_ns(stamp) == t_ns
        assert duration_ns(ros_duration(t_ns)) == t_ns
    assert ros_time(-1) == Time(sec=-1, nanosec=999_999_999)
    assert ros_time(np.int64(2_500_000_000)) == Time(2, 500_000_000)


def test_stamp_errors():
    with pytest.raises(ValueError, match="integer"):
        ros_time(1.5)
    with pytest.raises(ValueError, match="integer"):
        ros_time(True)
    with pytest.raises(ValueError, match="int32"):
        ros_time(2**31 * 1_000_000_000)
    with pytest.raises(ValueError, match="nanosec"):
        stamp_ns(Time(1, 1_000_000_000))
    with pytest.raises(ValueError, match="Time"):
        stamp_ns(Duration(1, 0))
    with pytest.raises(ValueError, match="frame_id"):
        header(0, None)


def test_header_helper():
    h = header(3_000_000_007, "map")
    assert (h.stamp.sec, h.stamp.nanosec, h.frame_id) == (3, 7, "map")


# ---------------------------------------------------------------------------------------------- names
def test_name_mangling():
    assert dds_type_name("sensor_msgs/msg/Imu") == "sensor_msgs::msg::dds_::Imu_"
    assert ros_type_name("borea_msgs::msg::dds_::NavState_") == "borea_msgs/msg/NavState"
    assert dds_topic_name("/borea/imu") == "rt/borea/imu"
    assert dds_topic_name("ros_discovery_info") == "ros_discovery_info"
    for bad in ["sensor_msgs/Imu", "sensor_msgs/srv/Foo", "Imu", ""]:
        with pytest.raises(ValueError):
            dds_type_name(bad)
    for bad in ["/borea//imu", "/borea/imu/", "rt/x y", "/1abc"]:
        with pytest.raises(ValueError):
            dds_topic_name(bad)
    with pytest.raises(ValueError):
        ros_type_name("sensor_msgs::msg::Imu")


def test_idl_type_for():
    assert idl_type_for("sensor_msgs/msg/Imu") is Imu
    assert topics_idl_type_for("borea_msgs/msg/NavState").__name__ == "NavState"
    with pytest.raises(ValueError, match="no DDS mirror"):
        idl_type_for("sensor_msgs/msg/Image")


# ----------------------------------------------------------------------------------------- topic table
EXPECTED_TOPICS = {  # the fixed interface: name → (ROS type, publisher)
    "/clock": ("rosgraph_msgs/msg/Clock", "plant_sim"),
    "/borea/truth/odometry": ("nav_msgs/msg/Odometry", "plant_sim"),
    "/borea/imu": ("sensor_msgs/msg/Imu", "sensors|mavlink_bridge|px4_bridge"),
    "/borea/gps/fix": ("sensor_msgs/msg/NavSatFix", "sensors|mavlink_bridge"),
    "/borea/gps/velocity": ("geometry_msgs/msg/TwistWithCovarianceStamped", "sensors|mavlink_bridge"),
    "/borea/range": ("sensor_msgs/msg/Range", "sensors|mavlink_bridge"),
    "/borea/mag": ("sensor_msgs/msg/MagneticField", "sensors|mavlink_bridge"),
    "/borea/nav/odometry": ("nav_msgs/msg/Odometry", "navigation"),
    "/borea/nav/model_error": ("geometry_msgs/msg/Vector3Stamped", "navigation"),
    "/borea/nav/state": ("borea_msgs/msg/NavState", "navigation"),
    "/borea/guidance/reference": ("nav_msgs/msg/Odometry", "guidance"),
    "/borea/guidance/state": ("borea_msgs/msg/GuidanceState", "guidance"),
    "/borea/setpoint": ("geometry_msgs/msg/PointStamped", "user"),
    "/borea/guidance/setpoint": ("geometry_msgs/msg/PointStamped", "guidance"),
    "/borea/cmd/rotors": ("borea_msgs/msg/RotorCommand", "control"),
    "/borea/control/emc_command": ("borea_msgs/msg/EmcCommand", "control"),
    "/borea/status": ("diagnostic_msgs/msg/DiagnosticArray", "all"),
    "/borea/battery": ("sensor_msgs/msg/BatteryState", "mavlink_bridge"),
    "/borea/esc": ("borea_msgs/msg/EscTelemetry", "mavlink_bridge"),
    "/borea/board/rotors": ("borea_msgs/msg/BoardOutputs", "mavlink_bridge|plant_sim"),
    "/borea/cmd/arm": ("borea_msgs/msg/ArmCommand", "user"),
    "/borea/failsafe": ("borea_msgs/msg/Failsafe", "mavlink_bridge"),
    "/borea/sensors/sync": ("borea_msgs/msg/LockstepSync", "sensors|mavlink_bridge"),
    "/borea/truth/state": ("borea_msgs/msg/PlantTruth", "plant_sim"),
    "/borea/truth/batch": ("borea_msgs/msg/PlantTruthBatch", "plant_sim"),
    "/borea/recorder/progress": ("rosgraph_msgs/msg/Clock", "recorder"),
    # issue 8 section 3: standard ROS topics
    "/diagnostics": ("diagnostic_msgs/msg/DiagnosticArray", "all"),
    "/rosout": ("rcl_interfaces/msg/Log", "all"),
    "/tf": ("tf2_msgs/msg/TFMessage", "navigation|plant_sim"),
    "/tf_static": ("tf2_msgs/msg/TFMessage", "navigation"),
    "/robot_description": ("std_msgs/msg/String", "navigation"),
    "/borea/guidance/path": ("nav_msgs/msg/Path", "guidance"),
}


def test_topic_table_is_the_fixed_interface():
    assert {n: (s.ros_type, s.publisher) for n, s in TOPICS.items()} == EXPECTED_TOPICS
    assert TOPICS["/borea/imu"].rate_hz == 200.0
    # published once per control tick by the lockstep graph (docs/node_graph.md)
    for name in ("/clock", "/borea/truth/odometry", "/borea/truth/state", "/borea/truth/batch",
                 "/borea/sensors/sync"):
        assert TOPICS[name].rate_hz == 50.0, name


_STANDARD = ("/diagnostics", "/rosout", "/tf", "/tf_static", "/robot_description")


@pytest.mark.parametrize("name", sorted(TOPICS))
def test_topic_spec_consistency(name, store):
    spec = TOPICS[name]
    assert spec.name == name
    assert name in ("/clock", *_STANDARD) or name.startswith("/borea/")
    assert spec.dds_name == "rt" + name
    assert spec.idl_type.__idl_typename__ == spec.dds_type_name == dds_type_name(spec.ros_type)
    assert spec.ros_type in store.fielddefs  # a Jazzy type or a registered borea_msgs type
    assert spec.idl_type is IDL_TYPES[spec.ros_type]
    latched = name in ("/rosout", "/tf_static", "/robot_description", "/borea/guidance/path")
    assert spec.qos.reliability == "reliable"
    assert spec.qos.durability == ("transient_local" if latched else "volatile")
    if spec.rate_hz is not None:  # keep-last depth holds at least 0.05 s of the topic's stream
        assert spec.qos.depth >= spec.rate_hz * 0.05
    assert spec.description


def test_special_qos():
    assert topic("/clock").qos == QosSpec("reliable", "volatile", 100)  # test_lockstep_flow: lag bound
    assert topic("/borea/setpoint").qos == QosSpec("reliable", "volatile", 10)
    assert topic("/borea/imu").qos.depth >= 100
    info = topic("ros_discovery_info")
    assert info is DISCOVERY_INFO
    assert info.dds_name == "ros_discovery_info"
    assert info.dds_type_name == "rmw_dds_common::msg::dds_::ParticipantEntitiesInfo_"
    assert info.qos == QosSpec("reliable", "transient_local", 1)


def test_topic_errors():
    qos = QosSpec("reliable", "volatile", 1)
    with pytest.raises(ValueError, match="unknown topic"):
        topic("/borea/nope")
    with pytest.raises(ValueError, match="depth"):
        QosSpec("reliable", "volatile", 0)
    with pytest.raises(ValueError, match="reliability"):
        QosSpec("keep_all", "volatile", 1)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="does not match"):
        TopicSpec("/borea/x", "sensor_msgs/msg/Imu", Odometry, qos, None, "user", "")
    with pytest.raises(ValueError, match="publisher"):
        TopicSpec("/borea/x", "sensor_msgs/msg/Imu", Imu, qos, None, "nobody", "")
    with pytest.raises(ValueError, match="publisher"):
        TopicSpec("/borea/x", "sensor_msgs/msg/Imu", Imu, qos, None, "sensors|nobody", "")
    assert TOPICS["/borea/sensors/sync"].publishers == ("sensors", "mavlink_bridge")
    with pytest.raises(ValueError, match="rate_hz"):
        TopicSpec("/borea/x", "sensor_msgs/msg/Imu", Imu, qos, 0.0, "user", "")
    with pytest.raises(dataclasses.FrozenInstanceError):
        TOPICS["/clock"].qos.depth = 1  # type: ignore[misc]


def test_docs_topic_table_matches_topics():
    doc = (Path(__file__).resolve().parent.parent / "docs" / "messages.md").read_text(encoding="utf-8")
    for spec in [*TOPICS.values(), DISCOVERY_INFO]:
        q = spec.qos
        rate = "—" if spec.rate_hz is None else f"{spec.rate_hz:g}"
        row = (f"| `{spec.name}` | `{spec.ros_type}` | {q.reliability}, {q.durability}, depth {q.depth} "
               f"| {rate} | {spec.publisher.replace('|', chr(92) + '|')} |")  # GFM escapes | in a cell
        assert row in doc, row
