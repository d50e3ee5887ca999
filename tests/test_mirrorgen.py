"""The DDS mirrors are generated from the .msg definitions: the committed output is current, and the
generator gets the ROS 2 IDL mapping right for every kind of field (checked against rosbags' CDR)."""

from __future__ import annotations

import json
import sys

import numpy as np
import pytest
from rosbags.typesys import Stores, get_typestore

from borea_msgs_schema import mirrorgen
from borea_msgs_schema.cdr import deserialize, serialize
from borea_msgs_schema.idl import IDL_TYPES, _build
from borea_msgs_schema.idl.diagnostic_msgs import DiagnosticStatus
from borea_msgs_schema.idl.geometry_msgs import Quaternion
from borea_msgs_schema.idl.rmw_dds_common import NodeEntitiesInfo
from borea_msgs_schema.introspect import idl_constants, idl_fielddefs, store_fielddefs, to_plain, to_rosbags
from borea_msgs_schema.members import members
from borea_msgs_schema.samples import random_message
from borea_msgs_schema.topics import DISCOVERY_INFO, TOPICS
from borea_msgs_schema.typestore import msg_files


@pytest.fixture(scope="module")
def defs():
    return mirrorgen.definitions()


def test_committed_definitions_and_cmake_list_are_what_the_generator_writes():
    stale = mirrorgen.stale_files(mirrorgen.render())
    assert not stale, f"run `make msgs` (python -m borea_msgs_schema.mirrorgen): stale {stale}"
    assert mirrorgen.main(["--check"]) == 0


def test_mirrored_types_are_the_msg_files_plus_the_standard_closure(defs):
    assert set(IDL_TYPES) == set(defs)
    assert set(msg_files()) <= set(IDL_TYPES)
    assert set(mirrorgen.STANDARD_TYPES) <= set(IDL_TYPES)
    assert "tf2_msgs/msg/TFMessage" in IDL_TYPES and "geometry_msgs/msg/TransformStamped" in IDL_TYPES
    for spec in [*TOPICS.values(), DISCOVERY_INFO]:
        assert spec.ros_type in IDL_TYPES


def test_ros_pitfalls_in_the_generated_standard_types():
    level = dict(members(DiagnosticStatus))["level"]
    assert (level.kind, level.type_name) == ("primitive", "byte")  # ROS byte = IDL octet, not int8/char
    assert DiagnosticStatus.STALE == 3
    assert dict(members(NodeEntitiesInfo))["node_name"].size == 256  # string<=256
    assert Quaternion().w == 1.0  # Jazzy's default, which rosbags' store drops
    assert [n for n, _ in idl_fielddefs(IDL_TYPES["sensor_msgs/msg/Range"])][-1] == "variance"


def test_msg_defaults_reach_the_mirror():
    assert IDL_TYPES["borea_msgs/msg/NavState"]().orientation_wxyz == [1.0, 0.0, 0.0, 0.0]
    assert IDL_TYPES["borea_msgs/msg/PlantTruth"]().quaternion_wxyz == [1.0, 0.0, 0.0, 0.0]


# A package exercising every field kind the generator maps (not part of Borea's interface).
EXAMPLE = {
    "borea_example_msgs/msg/Everything": """# Every kind of field.
# Second line of the description.
byte OCTET_MAX=255
char C=65
int8 SMALL=-3
float64 PI=3.25
string GREETING="hi there"
std_msgs/Header header
byte level 7
char letter 66
bool flag true
int8 i8 -5
uint16 u16 65535
int64 i64 -9000000000
float32 f32 0.5
string name "a 'quoted' default"
string<=8 short_name 'abc'
float64[3] fixed [1.0, 2, 3.5]
int32[2] ints
uint8[4] raw
byte[2] octets
float32[<=3] bounded
string[] names
string<=5[2] short_names
geometry_msgs/Vector3[2] pair
geometry_msgs/Vector3[] vectors
geometry_msgs/Vector3[<=2] few
uint8[] blob
""",
}


def test_generator_maps_every_field_kind_byte_identically_to_rosbags():
    name, text = next(iter(EXAMPLE.items()))
    ex = mirrorgen.msg_definition(name, text)
    entry = json.loads(json.dumps(mirrorgen.definition_json(ex)))  # through JSON, as definitions.json
    cls = _build.build([entry], known=IDL_TYPES)[name]
    assert cls.__idl_typename__ == "borea_example_msgs::msg::dds_::Everything_"
    assert cls.__module__ == "borea_msgs_schema.idl.borea_example_msgs"
    assert cls.__doc__.startswith(f"``{name}``: Every kind of field. Second line")
    assert idl_constants(cls) == [("OCTET_MAX", 255), ("C", 65), ("SMALL", -3), ("PI", 3.25),
                                  ("GREETING", "hi there")]
    m = cls()
    assert (m.level, m.letter, m.flag, m.i8, m.u16, m.f32) == (7, 66, True, -5, 65535, 0.5)
    assert (m.name, m.short_name, m.fixed, m.raw, m.octets) == ("a 'quoted' default", "abc", [1.0, 2.0, 3.5],
                                                                 bytes(4), bytes(2))
    assert len(m.pair) == 2 and m.vectors == [] and m.blob == b""
    assert cls().fixed is not m.fixed and cls().pair[0] is not m.pair[0]  # fresh defaults per instance
    store = get_typestore(Stores.ROS2_JAZZY)
    store.register({name: (ex.consts, ex.fields)})
    assert idl_fielddefs(cls) == store_fielddefs(store, name)
    for seed in range(3):
        msg = random_message(cls, np.random.default_rng(seed))
        for value in (m, msg):
            ours = serialize(value)
            assert store.serialize_cdr(to_rosbags(value, store), name) == ours
            assert to_plain(store.deserialize_cdr(ours, name)) == to_plain(value)
            assert to_plain(deserialize(ours, cls)) == to_plain(value)


def test_package_modules_are_importable_and_picklable():
    import pickle

    from borea_msgs_schema.idl import sensor_msgs, tf2_msgs

    assert sensor_msgs.Imu is IDL_TYPES["sensor_msgs/msg/Imu"] and "Imu" in sensor_msgs.__all__
    assert sys.modules["borea_msgs_schema.idl.tf2_msgs"] is tf2_msgs
    msg = random_message(IDL_TYPES["nav_msgs/msg/Odometry"], np.random.default_rng(1))
    assert pickle.loads(pickle.dumps(msg)) == msg
    with pytest.raises(ValueError, match="unknown or recursive"):
        _build.build([{"name": "a/msg/B", "doc": "", "constants": [],
                       "fields": [["x", ["name", "a/msg/Missing"], None]]}])


def test_generator_errors_are_one_line(monkeypatch, capsys):
    monkeypatch.setattr(mirrorgen, "STANDARD_TYPES", ("sensor_msgs/msg/NoSuchThing",))
    assert mirrorgen.main(["--check"]) == 2
    assert capsys.readouterr().err.strip() == "mirrorgen: sensor_msgs/msg/NoSuchThing: not a ROS 2 Jazzy type"
