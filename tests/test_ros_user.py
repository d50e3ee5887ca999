"""What a ROS user expects of the nodes (issue 8 section 3): parameters, names, /diagnostics, /rosout, tf,
URDF, sensor QoS, setpoints.

The ROS behaviour is checked against real rclpy: node processes on the rclpy backend and a stock rclpy
node in the test (rcl_interfaces parameter services, SensorDataQoS publisher, /clock, /rosout,
/diagnostics). Skipped where rclpy and borea_msgs are not importable, except in CI (``make test`` builds
them). The embedded backend's namespaces are checked with two vehicles in one domain.
"""

from __future__ import annotations

import dataclasses
import os
import subprocess
import sys
import time
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
from procs import stop

from borea_msgs_schema.cdr import header, serialize
from borea_msgs_schema.idl.geometry_msgs import Point, PointStamped
from borea_msgs_schema.topics import TOPICS
from borea_ros.middleware.base import rclpy_status
from borea_ros.middleware.names import normalize_namespace, parse_remap, resolve_topic
from borea_ros.params import NodeParams, load_node_params
from borea_ros.tf import FRAME_TRUTH, static_tf_message, tf_cdr, transform_stamped
from borea_ros.urdf import urdf_from_config

REPO = Path(__file__).resolve().parent.parent
_OK, _WHY = rclpy_status()
needs_rclpy = pytest.mark.skipif(not _OK and not os.environ.get("CI"), reason=f"rclpy unavailable: {_WHY}")


def _domain(k: int) -> int:
    return 20 + (os.getpid() * 17 + 41 * k) % 200


# --- names -------------------------------------------------------------------------------------------
def test_names_namespace_and_remaps_as_rcl():
    assert resolve_topic("/borea/imu") == "/borea/imu"
    assert resolve_topic("/borea/imu", "/uav1") == "/uav1/borea/imu"
    assert resolve_topic("/clock", "/uav1") == "/uav1/clock"
    assert resolve_topic("/diagnostics", "/uav1") == "/diagnostics"  # graph-wide monitors stay global
    assert resolve_topic("/rosout", "/uav1") == "/rosout"
    r = [parse_remap("/borea/imu:=/x"), parse_remap("navigation:borea/range:=sonar")]
    assert resolve_topic("/borea/imu", "/", r, "sensors") == "/x"
    assert resolve_topic("/borea/imu", "/uav1", r, "sensors") == "/uav1/borea/imu"  # rcl: absolute 'from'
    assert resolve_topic("/borea/range", "/uav1", r, "navigation") == "/uav1/sonar"
    assert resolve_topic("/borea/range", "/uav1", r, "sensors") == "/uav1/borea/range"  # other node
    assert normalize_namespace("uav1/") == "/uav1" and normalize_namespace("") == "/"
    for bad in ("1uav", "a//b", "a-b"):
        with pytest.raises(ValueError):
            normalize_namespace(bad)


def test_node_command_line_takes_ros_namespace_and_remaps():
    from borea_ros.node import parse_args

    a = parse_args(["--ros-args", "-r", "__ns:=/uav3", "-r", "/borea/imu:=/x", "-r", "__node:=nav2",
                    "-p", "use_sim_time:=true"], "navigation")
    assert (a.namespace, a.remap, a.node_name, a.param) == ("/uav3", ["/borea/imu:=/x"], "nav2",
                                                            ["use_sim_time:=true"])


# --- parameters (any backend) ------------------------------------------------------------------------
@pytest.mark.parametrize("node", ["plant_sim", "sensors", "navigation", "guidance", "control"])
def test_every_params_file_key_is_declared_and_only_the_status_period_is_live(node, fake_backend):
    from borea_msgs_schema.graph import node_spec
    from borea_ros.params import load_params_file, params_files

    module = __import__(node_spec(node).module, fromlist=["x"])
    cls = next(v for v in vars(module).values() if isinstance(v, type) and v.__module__ == module.__name__
               and hasattr(v, "params_type"))
    params = load_node_params(node, None, ["use_sim_time:=true"], cls.params_type or NodeParams)
    assert params.use_sim_time is True  # accepted (it used to kill the node: "unknown key")
    cls(node, fake_backend, params)
    declared = fake_backend.parameters
    in_files = {k for f in params_files(node) for k in load_params_file(f, node)}
    assert in_files <= set(declared)
    assert {n for n, p in declared.items() if not p.read_only} == {"status_period_s"}
    assert all(p.description for p in declared.values())
    on_set = fake_backend.on_set
    assert on_set("status_period_s", 0.25) is None
    assert "seconds" in on_set("status_period_s", -1.0)


# --- setpoints ---------------------------------------------------------------------------------------
def _setpoint(stamp_ns: int, xyz, frame="map") -> PointStamped:
    return PointStamped(header=header(stamp_ns, frame), point=Point(*map(float, xyz)))


def test_topic_pub_style_setpoints_with_stamp_zero_are_all_applied_and_wrong_frames_rejected(fake_backend):
    from borea_ros.nodes.guidance import GuidanceNode

    params = load_node_params("guidance", None, [])
    g = GuidanceNode("guidance", fake_backend, params)
    fake_backend.deliver_msg("/borea/setpoint", _setpoint(0, (1, 2, 5)))
    assert tuple(g.guidance.target) == (1.0, 2.0, 5.0)
    fake_backend.deliver_msg("/borea/setpoint", _setpoint(0, (3, 4, 6)))  # was dropped: same stamp 0
    assert tuple(g.guidance.target) == (3.0, 4.0, 6.0) and g.ack["setpoint_result"] == "accepted"
    fake_backend.deliver_msg("/borea/setpoint", _setpoint(0, (3, 4, 6), frame=""))  # "" reads as map
    assert g.ack["setpoint_result"] == "accepted"
    fake_backend.deliver_msg("/borea/setpoint", _setpoint(0, (9, 9, 9), frame="base_link"))
    assert tuple(g.guidance.target) == (3.0, 4.0, 6.0)  # never flown
    assert g.level == 1 and "frame_id 'base_link'" in g.message and g.ack["setpoint_result"].startswith(
        "rejected")
    diag = fake_backend.out["/diagnostics"][-1]
    assert diag.status[0].level == 1 and "frame_id" in diag.status[0].message
    assert diag.status[0].hardware_id == "borea_sim"


# --- tf, URDF ----------------------------------------------------------------------------------------
def test_tf_fast_encoding_is_cdr_serialize_and_rosbags():
    from rosbags.typesys import Stores, get_typestore

    from borea_msgs_schema.idl.tf2_msgs import TFMessage

    rng = np.random.default_rng(3)
    store = get_typestore(Stores.ROS2_JAZZY)
    for child in ("base_link", FRAME_TRUTH):
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        xyz, stamp = rng.normal(size=3) * 10, 123_456_789_012
        fast = tf_cdr(stamp, xyz, q, child)
        assert fast == serialize(TFMessage(transforms=[transform_stamped(stamp, "map", child, xyz, q)]))
        m = store.deserialize_cdr(fast, "tf2_msgs/msg/TFMessage")
        t = m.transforms[0]
        assert (t.header.frame_id, t.child_frame_id, t.header.stamp.sec) == ("map", child, 123)
        assert t.transform.rotation.w == q[0] and t.transform.translation.z == xyz[2]


def test_urdf_parses_and_the_tf_tree_is_connected(fake_backend):
    from borea_ros.nodes.navigation import NavigationNode
    from borea_ros.urdf import load_vehicle_spec

    text = urdf_from_config()
    root = ET.fromstring(text)
    links = {e.get("name") for e in root.findall("link")}
    joints = [(j.find("parent").get("link"), j.find("child").get("link")) for j in root.findall("joint")]
    v = load_vehicle_spec()
    assert float(root.find("link/inertial/mass").get("value")) == v.mass_kg
    assert {"base_link", "imu_link", "range_link", "rotor_1", "rotor_4"} <= links
    assert len(links) == len(joints) + 1 and all(p == "base_link" for p, _ in joints)  # a tree, one root
    try:
        from urdf_parser_py.urdf import URDF
    except ImportError:  # pragma: no cover - an independent parser where installable
        pass
    else:
        robot = URDF.from_xml_string(text)
        assert robot.get_root() == "base_link" and len(robot.joints) == len(joints)
    # the nodes' transforms: static under base_link (= the URDF joints), dynamic map -> base_link(_truth)
    params = load_node_params("navigation", None, [])
    NavigationNode("navigation", fake_backend, params)
    static = fake_backend.out["/tf_static"][0].transforms
    assert sorted((t.header.frame_id, t.child_frame_id) for t in static) == sorted(joints)
    assert fake_backend.out["/robot_description"][0].data == text
    rng = next(t for t in static if t.child_frame_id == "range_link").transform.rotation
    w, x, y, z = rng.w, rng.x, rng.y, rng.z
    beam = 1 - 2 * (y * y + z * z), 2 * (x * y + w * z), 2 * (x * z - w * y)  # rotated +x (first column)
    assert np.allclose(beam, (0, 0, -1))  # range_link +x points down (-b3)
    edges = {(t.header.frame_id, t.child_frame_id) for t in static}
    edges |= {("map", "base_link"), ("map", FRAME_TRUTH)}
    reach, frontier = {"map"}, ["map"]
    while frontier:
        f = frontier.pop()
        for p, c in edges:
            if p == f and c not in reach:
                reach.add(c)
                frontier.append(c)
    assert reach == {c for _, c in edges} | {"map"}
    rotor_1 = static_tf_message(v.frame_diameter_m).transforms[4]
    assert rotor_1.child_frame_id == "rotor_1" and rotor_1.transform.translation.x == v.frame_diameter_m / 2


def test_latched_topics_and_tf_qos_are_what_tf2_expects():
    assert TOPICS["/tf_static"].qos.durability == "transient_local" and TOPICS["/tf_static"].qos.depth == 1
    assert TOPICS["/robot_description"].qos.durability == "transient_local"
    assert TOPICS["/tf"].qos.reliability == "reliable" and TOPICS["/tf"].qos.depth == 100  # tf2_ros dynamic


def test_shipped_rviz_and_foxglove_layouts_name_the_graph_topics():
    import json

    import yaml

    rviz = yaml.safe_load((REPO / "rviz" / "borea.rviz").read_text())
    text = (REPO / "rviz" / "borea.rviz").read_text()
    assert rviz["Visualization Manager"]["Global Options"]["Fixed Frame"] == "map"
    for t in ("/robot_description", "/borea/guidance/path", "/borea/nav/odometry", "/borea/truth/odometry"):
        assert t in text and t in TOPICS
    fox = json.loads((REPO / "foxglove" / "borea_layout.json").read_text())
    text = json.dumps(fox)
    for t in ("/borea/guidance/path", "/borea/nav/odometry", "/diagnostics"):
        assert t in text


# --- real rclpy --------------------------------------------------------------------------------------
def _start(module: str, ns: str, domain: int, *params: str) -> subprocess.Popen:
    env = {**os.environ, "BOREA_MIDDLEWARE": "rclpy", "PYTHONUNBUFFERED": "1"}
    args = [a for p in params for a in ("-p", p)]
    return subprocess.Popen([sys.executable, "-m", module, "--domain-id", str(domain), "--ros-args",
                             "-r", f"__ns:={ns}", *args], cwd=REPO, env=env, stdin=subprocess.DEVNULL,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)


def _call(node, ex, srv_type, name, request, timeout=60.0):
    cli = node.create_client(srv_type, name)
    deadline = time.monotonic() + timeout
    while not cli.wait_for_service(timeout_sec=0.5):
        assert time.monotonic() < deadline, f"{name}: no service"
    fut = cli.call_async(request)
    while not fut.done():
        ex.spin_once(timeout_sec=0.1)
        assert time.monotonic() < deadline, f"{name}: no answer"
    return fut.result()


@pytest.mark.slow
@needs_rclpy
def test_rclpy_node_parameters_sim_time_diagnostics_rosout_and_setpoints(stock_node):
    """A stock rclpy node lists, gets and sets the guidance node's parameters through the standard
    rcl_interfaces services; read-only ones refuse with a reason; with use_sim_time the node's
    /diagnostics stamps follow /clock; a setpoint in the wrong frame is a WARN on /diagnostics and on
    /rosout; ros2-topic-pub-style setpoints (stamp 0) are each applied. All in namespace /uav7."""
    from builtin_interfaces.msg import Time
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import PointStamped as RosPointStamped
    from rcl_interfaces.msg import Log, Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import DescribeParameters, GetParameters, ListParameters, SetParameters
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock

    dom = _domain(1)
    proc = _start("borea_ros.nodes.guidance", "/uav7", dom, "use_sim_time:=true")
    try:
        node, ex = stock_node(dom)
        names = _call(node, ex, ListParameters, "/uav7/guidance/list_parameters",
                      ListParameters.Request()).result.names
        assert {f.name for f in dataclasses.fields(NodeParams)} <= set(names) and "use_sim_time" in names
        got = _call(node, ex, GetParameters, "/uav7/guidance/get_parameters",
                    GetParameters.Request(names=["seed", "use_sim_time", "wait_for"])).values
        assert (got[0].integer_value, got[1].bool_value, list(got[2].string_array_value)) == (1, True, [])
        desc = _call(node, ex, DescribeParameters, "/uav7/guidance/describe_parameters",
                     DescribeParameters.Request(names=["seed", "status_period_s"])).descriptors
        assert desc[0].read_only and not desc[1].read_only and desc[0].description

        def setp(name, **value):
            p = Parameter(name=name, value=ParameterValue(**value))
            return _call(node, ex, SetParameters, "/uav7/guidance/set_parameters",
                         SetParameters.Request(parameters=[p])).results[0]

        r = setp("seed", type=ParameterType.PARAMETER_INTEGER, integer_value=5)
        assert not r.successful and "read-only" in r.reason
        r = setp("status_period_s", type=ParameterType.PARAMETER_DOUBLE, double_value=-1.0)
        assert not r.successful and "status_period_s" in r.reason
        assert setp("status_period_s", type=ParameterType.PARAMETER_DOUBLE, double_value=0.2).successful

        diags, logs = [], []
        node.create_subscription(DiagnosticArray, "/diagnostics", diags.append, 10)
        node.create_subscription(Log, "/rosout", logs.append, QoSProfile(
            depth=1000, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL))
        clock = node.create_publisher(Clock, "/uav7/clock", 10)
        sp = node.create_publisher(RosPointStamped, "/uav7/borea/setpoint", 10)

        def spin_until(pred, timeout=60.0, every=None):
            deadline = time.monotonic() + timeout
            while not pred():
                assert time.monotonic() < deadline
                if every:
                    every()
                ex.spin_once(timeout_sec=0.1)

        def ours():
            return [s for d in diags for s in d.status if s.name == "uav7/guidance"]

        def sim_stamped():
            return any(d.header.stamp.sec == 4321 for d in diags if d.status[0].name == "uav7/guidance")

        spin_until(sim_stamped, every=lambda: clock.publish(Clock(clock=Time(sec=4321, nanosec=0))))
        assert ours()[-1].hardware_id == "borea_sim"

        def point(x, y, z, frame="map"):
            m = RosPointStamped()
            m.header.frame_id = frame  # stamp 0, as `ros2 topic pub` sends it
            m.point.x, m.point.y, m.point.z = float(x), float(y), float(z)
            return m

        def target_is(text):
            return any(kv.key == "target_m" and kv.value == text for s in ours()[-2:] for kv in s.values)

        spin_until(lambda: target_is("1,2,5"), every=lambda: sp.publish(point(1, 2, 5)))
        spin_until(lambda: target_is("3,4,6"), every=lambda: sp.publish(point(3, 4, 6)))  # stamp 0 again
        spin_until(lambda: ours() and ours()[-1].level == b"\x01",
                   every=lambda: sp.publish(point(7, 7, 7, "odom")))
        assert "frame_id 'odom'" in ours()[-1].message and target_is("3,4,6")
        spin_until(lambda: any(lg.level == Log.WARN and "frame_id 'odom'" in lg.msg
                               and "guidance" in lg.name for lg in logs))
    finally:
        stop(proc)
    assert "Traceback" not in proc.stderr.read()


@pytest.mark.slow
@needs_rclpy
def test_sensor_readers_match_a_sensordataqos_publisher_in_realtime_only(stock_node):
    """A real IMU driver publishes best effort (SensorDataQoS): navigation in realtime matches it (its sensor
    readers are best effort), in lockstep it does not (reliable readers: lossless graph, documented)."""
    from rclpy.qos import qos_profile_sensor_data
    from sensor_msgs.msg import Imu

    dom = _domain(2)
    rt = _start("borea_ros.nodes.navigation", "/rt", dom, "realtime:=true")
    ls = _start("borea_ros.nodes.navigation", "/ls", dom)
    try:
        node, ex = stock_node(dom)
        p_rt = node.create_publisher(Imu, "/rt/borea/imu", qos_profile_sensor_data)
        p_ls = node.create_publisher(Imu, "/ls/borea/imu", qos_profile_sensor_data)
        deadline = time.monotonic() + 90
        while p_rt.get_subscription_count() < 1:
            assert time.monotonic() < deadline, "realtime navigation never matched a SensorDataQoS publisher"
            ex.spin_once(timeout_sec=0.2)
        while node.count_subscribers("/ls/borea/imu") < 1:  # the lockstep reader exists ...
            assert time.monotonic() < deadline, "lockstep navigation never created its IMU reader"
            ex.spin_once(timeout_sec=0.2)
        assert p_ls.get_subscription_count() == 0  # ... but a reliable reader never matches best effort
    finally:
        stop(rt, ls)


# --- two vehicles in one domain (embedded backend) ---------------------------------------------------
#: Sim time each vehicle flies after its setpoint was acknowledged: a 6 m climb at gnc.yaml's vertical
#: limits (1 m/s², 2.5 m/s) takes under 5 s, so 40 s leaves well over 30 s of settling and hover in the log.
_FLY_AFTER_ACK_S = 40.0


@pytest.mark.slow
@pytest.mark.timeout(900)  # two graphs (12 processes) on a busy 2-core machine
def test_two_vehicles_in_one_domain_fly_independent_setpoints(tmp_path):
    """`borea run sim --namespace uav1` and `--namespace uav2` in one domain (lockstep: the result does not
    depend on how busy the machine is); `borea setpoint --namespace uavN` reaches only that vehicle.

    Each graph is stopped (SIGINT: the runner writes its log) once its own ``/uavN/clock`` shows
    :data:`_FLY_AFTER_ACK_S` of flight after the acknowledgement, instead of flying a fixed long mission."""
    import signal

    from borea_msgs_schema.topics import topic
    from borea_ros.middleware.base import make_backend
    from borea_sim.mission.flight_log import read_log

    dom = _domain(3)
    env = {**os.environ, "BOREA_MIDDLEWARE": "dds"}
    runs = {ns: subprocess.Popen([sys.executable, "-m", "borea_ros.cli", "run", "sim", "--namespace", ns,
                                  "--duration", "1500", "--out", str(tmp_path / ns), "--domain-id", str(dom),
                                  "-q"], cwd=REPO, env=env, stdin=subprocess.DEVNULL,
                                 stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
            for ns in ("uav1", "uav2")}
    targets = {"uav1": 3.0, "uav2": 6.0}
    clock_s = {ns: 0.0 for ns in targets}
    probes = {}

    def on_clock(ns: str, msg) -> None:
        clock_s[ns] = msg.clock.sec + msg.clock.nanosec * 1e-9

    try:
        for ns in targets:
            probes[ns] = make_backend(f"test_clock_{ns}", dom, namespace=f"/{ns}")
            probes[ns].create_subscription(topic("/clock"), lambda m, ns=ns: on_clock(ns, m))
        acked_at = {}
        for ns, z in targets.items():
            args = [sys.executable, "-m", "borea_ros.cli", "setpoint", "0", "0", str(z), "--namespace", ns,
                    "--domain-id", str(dom)]
            for _ in range(10):  # the graph may still be starting on a busy machine
                r = subprocess.run(args, cwd=REPO, env=env, capture_output=True, text=True, timeout=180)
                if r.returncode == 0:
                    break
            assert r.returncode == 0, r.stderr
        for ns in targets:   # the clock read after the acks is at or after each acknowledgement
            probes[ns].spin_until(lambda ns=ns: clock_s[ns] > 0.0, time.monotonic() + 60)
            acked_at[ns] = clock_s[ns]
        deadline = time.monotonic() + 600
        for ns, p in runs.items():
            done = probes[ns].spin_until(lambda ns=ns, p=p: clock_s[ns] >= acked_at[ns] + _FLY_AFTER_ACK_S
                                         or p.poll() is not None, deadline)
            assert done and p.poll() is None, (ns, clock_s, acked_at)
            p.send_signal(signal.SIGINT)
        for p in runs.values():
            _, err = p.communicate(timeout=120)
            assert p.returncode == 0, err[-2000:]
    finally:
        for be in probes.values():
            be.shutdown()
        stop(*runs.values())
    for ns, z in targets.items():
        log = read_log(tmp_path / ns / "log.csv")
        assert abs(log["z"][-1] - z) < 0.3 and np.nanmax(log["z"]) < z + 1.0, (ns, log["z"][-1])


@pytest.mark.slow
@needs_rclpy
def test_embedded_node_logs_reach_a_stock_rclpy_node_on_rosout(stock_node):
    """An embedded (Cyclone DDS) node's log records are on /rosout as rcl_interfaces/Log: a stock rclpy
    node subscribed with rcl's /rosout QoS sees the guidance node's WARN for a wrong-frame setpoint, under
    rcl's logger name ``uav5.guidance``; a subscriber that joins later still gets it (transient local)."""
    from geometry_msgs.msg import PointStamped as RosPointStamped
    from rcl_interfaces.msg import Log
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    dom = _domain(4)
    env = {**os.environ, "BOREA_MIDDLEWARE": "dds", "PYTHONUNBUFFERED": "1"}
    proc = subprocess.Popen([sys.executable, "-m", "borea_ros.nodes.guidance", "--domain-id", str(dom),
                             "--ros-args", "-r", "__ns:=/uav5"], cwd=REPO, env=env, stdin=subprocess.DEVNULL,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        node, ex = stock_node(dom)
        logs = []
        node.create_subscription(Log, "/rosout", logs.append, QoSProfile(
            depth=1000, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL))
        sp = node.create_publisher(RosPointStamped, "/uav5/borea/setpoint", 10)
        bad = RosPointStamped()
        bad.header.frame_id = "odom"
        bad.point.z = 3.0
        deadline = time.monotonic() + 60
        while not any(lg.level == Log.WARN and "frame_id 'odom'" in lg.msg for lg in logs):
            assert time.monotonic() < deadline, [(lg.name, lg.msg) for lg in logs]
            sp.publish(bad)
            ex.spin_once(timeout_sec=0.2)
        warn = next(lg for lg in logs if lg.level == Log.WARN and "frame_id 'odom'" in lg.msg)
        assert warn.name == "uav5.guidance" and warn.file.endswith(".py") and warn.line > 0
        assert abs(warn.stamp.sec - time.time()) < 120  # rcutils' wall-clock stamp
        late = []
        node.create_subscription(Log, "/rosout", late.append, QoSProfile(
            depth=1000, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL))
        deadline = time.monotonic() + 30
        while not any(lg.msg == warn.msg and lg.stamp == warn.stamp for lg in late):
            assert time.monotonic() < deadline, "no transient-local history on /rosout"
            ex.spin_once(timeout_sec=0.2)
    finally:
        stop(proc)
    assert "Traceback" not in proc.stderr.read()
