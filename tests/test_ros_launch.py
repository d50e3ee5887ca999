"""A ROS 2 user's own tools (issue 20), the parts that need no fetched code: parameter files in
launch_ros's exact format read as rcl reads them, the middleware of a node started by ROS, guidance the
only subscriber of /borea/setpoint (a `ros2 topic pub --once`-style publisher is never lost), and the
operator's events as INFO lines on /rosout read by a stock rclpy node, on both backends.

The real ros2cli/launch/launch_ros (not on PyPI) were run once by hand: docs/middleware.md section 10.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest
import yaml
from procs import stop

from borea_msgs_schema.graph import graph_nodes
from borea_msgs_schema.topics import RECORDED_TOPICS, TOPICS
from borea_ros.launch_graph import ARGUMENTS, launched_nodes
from borea_ros.middleware.base import rclpy_status, resolve_middleware, ros_started
from borea_ros.node import load_node_parameters, parse_args
from borea_ros.params import load_params_file, node_key_matches, parse_override
from borea_sim.config import ConfigError, config_dir

REPO = Path(__file__).resolve().parent.parent
_OK, _WHY = rclpy_status()
needs_rclpy = pytest.mark.skipif(not _OK and not os.environ.get("CI"), reason=f"rclpy unavailable: {_WHY}")


def _domain(k: int) -> int:
    return 20 + (os.getpid() * 13 + 37 * k) % 200


def _node_class(name: str) -> type:
    import importlib

    from borea_msgs_schema.graph import node_spec

    spec = node_spec(name)
    module = importlib.import_module(spec.module)
    return next(v for v in vars(module).values() if isinstance(v, type) and v.__module__ == spec.module
                and hasattr(v, "params_type"))


def _launch_ros_params_file(path: Path, name: str, namespace: str, params: dict) -> Path:
    """The file launch_ros writes for ``Node(name=..., namespace=..., parameters=[{...}])``
    (``launch_ros.actions.Node._create_params_file_from_dict``): evaluated list values are tuples, the
    key is the full node name when the namespace is given, else ``/**``; written by ``yaml.dump``."""
    evaluated = {k: tuple(v) if isinstance(v, list) else v for k, v in params.items()}
    key = f"/{namespace}/{name}" if namespace else "/**"
    path.write_text(yaml.dump({key: {"ros__parameters": evaluated}}, default_flow_style=False))
    return path


# --- 1. parameter files as ROS tools write them ----------------------------------------------------
@pytest.mark.parametrize("graph", ["sim", "hw"])
@pytest.mark.parametrize("namespace", ["", "uav1"])
def test_launch_files_parameters_in_launch_ros_format(tmp_path, graph, namespace):
    """Every node of sim.launch.py / hw.launch.py reads what launch_ros passes it (`--ros-args -r
    __node:= -r __ns:= --params-file common --params-file own --params-file <yaml.dump of the launch
    parameters>`): plant_sim's `wait_for` arrives as `!!python/tuple`, every value typed and checked."""
    values = {"namespace": namespace, "controller": "pid", "sensor_grade": "gnss"}
    if graph == "sim":
        values.update(scenario="paper", realtime="false", seed="3")
    nodes = launched_nodes(graph, values)
    assert [n.name for n in nodes] == [n.name for n in graph_nodes(graph)]
    for n in nodes:
        f = _launch_ros_params_file(tmp_path / f"launch_params_{n.name}", n.name, n.namespace, n.parameters)
        ns = ["-r", f"__ns:=/{namespace}"] if namespace else []
        argv = ["--ros-args", "-r", f"__node:={n.name}", *ns,
                *(a for p in (*n.params_files, str(f)) for a in ("--params-file", p))]
        cls = _node_class(n.name)
        params = load_node_parameters(cls, parse_args(argv, n.name), n.name)
        assert params.sensor_grade == "gnss" and params.realtime == (graph == "hw")
        if n.name == "control":
            assert params.controller == "pid"
        if graph == "sim":
            assert params.seed == 3 and params.use_sim_time
            assert Path(params.scenario) == config_dir() / "scenarios" / "paper.yaml"
        if n.name == "plant_sim":
            assert "!!python/tuple" in f.read_text()
            assert params.wait_for == tuple(m.name for m in nodes if m.name != "plant_sim")
        if n.name == "navigation" and graph == "hw":
            assert params.home == "first_fix"


def test_launch_arguments_bad_values_are_one_line():
    assert {a.name for a in ARGUMENTS} >= {"namespace", "middleware", "controller", "sensor_grade",
                                           "scenario", "realtime"}
    for values, msg in (({"realtime": "maybe"}, "expected true or false"),
                        ({"scenario": "nope"}, "no scenario of that name"),
                        ({"seed": "x"}, "expected int"),
                        ({"mavlink_url": "udpin:1.2.3.4:5"}, "unknown launch argument")):
        with pytest.raises(ConfigError, match=msg) as exc:
            launched_nodes("sim", values)
        assert "\n" not in str(exc.value)
    nodes = launched_nodes("sim", {"middleware": "dds"})
    assert all(n.env["BOREA_MIDDLEWARE"] == "dds" for n in nodes)
    assert all("BOREA_MIDDLEWARE" not in n.env for n in launched_nodes("sim", {}))  # the ROS default


def test_override_values_as_launch_writes_them():
    """launch_ros passes `-p name:=<yaml.dump(value)>`: a tuple is tagged, a string ends in `...`."""
    assert parse_override("wait_for:=" + yaml.dump(("a", "b"))) == ("wait_for", ["a", "b"])
    assert parse_override("scenario:=" + yaml.dump("x.yaml")) == ("scenario", "x.yaml")
    with pytest.raises(ConfigError, match="values of one type"):
        parse_override("w:=[1, a]")


def test_node_keys_match_as_rclpy():
    assert node_key_matches("/**", "/uav1/guidance") and node_key_matches("/**", "/guidance")
    assert node_key_matches("/**/guidance", "/guidance")
    assert node_key_matches("/**/guidance", "/a/b/guidance")
    assert node_key_matches("/*/guidance", "/uav1/guidance")
    assert not node_key_matches("/*/guidance", "/guidance")
    assert node_key_matches("guidance", "/guidance") and not node_key_matches("guidance", "/uav1/guidance")
    assert node_key_matches("/uav1/guidance", "/uav1/guidance")
    assert not node_key_matches("/uav1/guidance", "/uav2/guidance")
    assert not node_key_matches("/**/guidance", "/uav1/guidance_x")


_RCL_FORMS = {
    "launch_ros": "/**:\n  ros__parameters:\n" + textwrap.indent(yaml.dump(
        {"wait_for": ("a", "b"), "seed": 3, "scenario": "", "gain": 0.5, "on": True}), "    "),
    "nested_namespace": ("uav1:\n  guidance:\n    ros__parameters:\n      seed: 4\n"
                         "      g: {k1: 1.5, k2: [1, 2]}\n"),
    "fqn_and_wildcards": ("/**:\n  ros__parameters: {seed: 1, x: a}\n"
                          "/*/guidance:\n  ros__parameters: {seed: 2}\n"
                          "/uav1/guidance:\n  ros__parameters: {x: b}\n"
                          "/uav2/guidance:\n  ros__parameters: {x: c}\n"),
    "param_dump": ("/uav1/guidance:\n  ros__parameters:\n    use_sim_time: false\n"
                   "    names:\n    - p\n    - q\n"),
}


@needs_rclpy
@pytest.mark.parametrize("form", sorted(_RCL_FORMS))
def test_params_files_read_as_rcl_reads_them(tmp_path, form):
    """Independent check: rcl's own YAML parser (a stock rclpy node given the file with --params-file)
    gives the node `/uav1/guidance` exactly the parameters our loader gives it."""
    import rclpy
    from rclpy.context import Context

    f = tmp_path / "p.yaml"
    f.write_text(_RCL_FORMS[form])
    ctx = Context()
    rclpy.init(args=["--ros-args", "--params-file", str(f)], context=ctx, domain_id=_domain(9))
    try:
        node = rclpy.create_node("guidance", namespace="/uav1", context=ctx,
                                 automatically_declare_parameters_from_overrides=True)
        theirs = {p.name: (list(p.value) if isinstance(p.value, list | tuple) or hasattr(p.value, "tolist")
                           else p.value) for p in node._parameters.values()
                  if p.name not in ("use_sim_time", "start_type_description_service")}
        node.destroy_node()
    finally:
        rclpy.shutdown(context=ctx)
    ours = {k: v for k, v in load_params_file(f, "guidance", "/uav1").items() if k != "use_sim_time"}
    assert ours == theirs


# --- 2. the middleware of a node started by ROS -----------------------------------------------------
def test_middleware_of_a_node_started_by_ros(monkeypatch):
    monkeypatch.delenv("BOREA_MIDDLEWARE", raising=False)
    monkeypatch.delenv("AMENT_PREFIX_PATH", raising=False)
    assert ros_started(["--node-name", "x"]) is None
    assert resolve_middleware(None, ros_env=None) == "dds"  # borea's own default (make run: no ROS needed)
    why = ros_started(["--ros-args", "-r", "__node:=x"])
    assert why and "--ros-args" in why
    assert resolve_middleware(None, ros_env=why) == ("rclpy" if _OK else "dds")
    monkeypatch.setenv("AMENT_PREFIX_PATH", "/opt/ros/jazzy")
    assert "AMENT_PREFIX_PATH" in ros_started([])
    monkeypatch.setenv("BOREA_MIDDLEWARE", "dds")  # the user's choice wins (and `borea run` sets it)
    assert resolve_middleware(None, ros_env=why) == "dds"


def _quiet_domain(stock_node, k: int):
    """A domain no other graph uses now (a shared machine runs many): ``(domain, node, executor)`` of a
    stock node that saw no other node there within 2 s."""
    for j in range(12):
        dom = _domain(k + 10 * j)
        node, ex = stock_node(dom)
        deadline = time.monotonic() + 2.0
        while time.monotonic() < deadline:
            ex.spin_once(timeout_sec=0.1)
        if set(node.get_node_names()) <= {"stock_user"}:
            return dom, node, ex
    pytest.fail("no quiet ROS domain found")


@pytest.mark.slow
@needs_rclpy
def test_node_started_as_ros_run_does_is_an_rclpy_node(stock_node):
    """`ros2 run borea_ros guidance --ros-args -r __ns:=/uav3` without BOREA_MIDDLEWARE: an rclpy node,
    so a stock node reaches its parameter services (the embedded backend serves none)."""
    from rcl_interfaces.srv import GetParameters

    dom = _domain(2)
    env = {k: v for k, v in os.environ.items() if k != "BOREA_MIDDLEWARE"}
    proc = subprocess.Popen([sys.executable, "-m", "borea_ros.nodes.guidance", "--domain-id", str(dom),
                             "--ros-args", "-r", "__ns:=/uav3", "-p", "seed:=7"], cwd=REPO,
                            env={**env, "PYTHONUNBUFFERED": "1"}, stdin=subprocess.DEVNULL,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        node, ex = stock_node(dom)
        cli = node.create_client(GetParameters, "/uav3/guidance/get_parameters")
        deadline = time.monotonic() + 90
        while not cli.wait_for_service(timeout_sec=0.5):
            assert proc.poll() is None, proc.stderr.read()
            assert time.monotonic() < deadline, "no parameter service: not an rclpy node"
        fut = cli.call_async(GetParameters.Request(names=["seed"]))
        while not fut.done():
            ex.spin_once(timeout_sec=0.1)
            assert time.monotonic() < deadline
        assert fut.result().values[0].integer_value == 7
    finally:
        stop(proc)
    err = proc.stderr.read()
    assert "middleware rclpy" in err and "--ros-args" in err and "Traceback" not in err


# --- 3 and 4. one setpoint subscriber; operator events on /rosout --------------------------------------
def test_operator_command_topics_are_not_recorded():
    recorded = {t.name for t in RECORDED_TOPICS}
    assert "/borea/setpoint" not in recorded and "/borea/cmd/arm" not in recorded
    assert "/borea/guidance/setpoint" in recorded
    assert set(TOPICS) - recorded == {"/borea/setpoint", "/borea/cmd/arm"}


@pytest.mark.slow
@needs_rclpy
def test_setpoints_once_and_operator_events_on_rosout(stock_node, tmp_path):
    """A realtime graph with its recorder, plant_sim on rclpy and the other nodes embedded (both
    backends at once): /borea/setpoint has exactly one subscriber, guidance; each setpoint sent the way
    `ros2 topic pub --once` sends it (publish once as soon as one subscriber matches; the writer kept
    alive until it is taken, as `--keep-alive` does) is taken;
    a stock rclpy node reads the flight's INFO lines on /rosout: clock start, arming and disarming
    (plant_sim, rclpy), setpoint accepted, take-off, phase changes, landing (guidance, embedded), a
    refusal with its reason at WARN. (With guidance on rclpy the embedded recorder's bag missed some of
    its /borea/guidance/setpoint samples in 3 of ~8 runs at load ~20, the stock node none: not
    understood, docs/middleware.md section 10.)"""
    from borea_msgs.msg import ArmCommand
    from geometry_msgs.msg import PointStamped
    from rcl_interfaces.msg import Log
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    dom, node, ex = _quiet_domain(stock_node, 3)
    out = tmp_path / "run"
    env = {k: v for k, v in os.environ.items() if k != "BOREA_MIDDLEWARE"}
    runner = subprocess.Popen([sys.executable, "-m", "borea_ros.cli", "run", "sim", "--realtime",
                               "--duration", "600", "--out", str(out), "--domain-id", str(dom), "-q",
                               "--middleware", "plant_sim=rclpy"], cwd=REPO, env=env,
                              stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                              text=True)
    latched = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
    try:
        logs: list = []
        accepted: list = []
        node.create_subscription(Log, "/rosout", logs.append, latched)
        node.create_subscription(PointStamped, "/borea/guidance/setpoint", accepted.append,
                                 QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))

        def spin_until(pred, what, timeout=120.0):
            deadline = time.monotonic() + timeout
            while not pred():
                assert runner.poll() is None, runner.stderr.read()
                assert time.monotonic() < deadline, f"{what}: {[(lg.name, lg.msg) for lg in logs][-15:]}"
                ex.spin_once(timeout_sec=0.1)

        def logged(name, level, text):
            return any(lg.name == name and lg.level == level and text in lg.msg for lg in logs)

        spin_until(lambda: logged("plant_sim", Log.INFO, "clock started"), "plant_sim start")
        # the graph is up: guidance alone listens to /borea/setpoint, the recorder included in the graph
        spin_until(lambda: node.count_subscribers("/borea/setpoint") >= 1, "setpoint subscriber")
        spin_until(lambda: node.count_subscribers("/borea/guidance/setpoint") >= 2, "recorder reader")
        infos = node.get_subscriptions_info_by_topic("/borea/setpoint")
        assert [i.node_name for i in infos] == ["guidance"]

        def pub_once(target, frame="map", until=None):
            """`ros2 topic pub --once`: a new writer, wait for one matching subscriber, publish once. The
            writer stays until ``until()`` (`--keep-alive`): the CLI's 0.1 s can end before a starved
            subscriber has matched the writer in turn, and then the repair never comes (docs/middleware.md
            section 10). Was lost for another reason too: with the recorder also subscribed, the first
            match could be the recorder's, and a volatile sample written before guidance matched never
            reaches guidance, however long the writer stays."""
            pub = node.create_publisher(PointStamped, "/borea/setpoint", 10)
            spin_until(lambda: pub.get_subscription_count() >= 1, "match")
            m = PointStamped()
            m.header.frame_id = frame
            m.point.x, m.point.y, m.point.z = map(float, target)
            pub.publish(m)
            spin_until(until or (lambda: True), f"{target} {frame} taken")
            node.destroy_publisher(pub)

        def taken(t):  # guidance republishes what it accepted (and a re-acquisition hold, in realtime)
            return any(a.header.frame_id == "map" and max(abs(a.point.x - t[0]), abs(a.point.y - t[1]),
                                                          abs(a.point.z - t[2])) < 1e-9 for a in accepted)

        targets = [(0.0, 0.0, 1.0 + 0.1 * k) for k in range(5)]
        for t in targets:
            pub_once(t, until=lambda t=t: taken(t))
        spin_until(lambda: logged("guidance", Log.INFO, "take-off"), "take-off")
        spin_until(lambda: logged("guidance", Log.INFO, "phase takeoff -> mission"), "phase change")
        pub_once((0.0, 0.0, 2.0), frame="odom",
                 until=lambda: logged("guidance", Log.WARN, "setpoint rejected: frame_id 'odom'"))
        assert not taken((0.0, 0.0, 2.0))  # the refused one is not republished
        pub_once((0.0, 0.0, 0.0), until=lambda: taken((0.0, 0.0, 0.0)))
        spin_until(lambda: logged("guidance", Log.INFO, "landed"), "landing", timeout=180)
        arm = node.create_publisher(ArmCommand, "/borea/cmd/arm", 10)
        spin_until(lambda: arm.get_subscription_count() >= 1, "arm subscriber")
        assert arm.get_subscription_count() == 1  # the board alone: not recorded either
        # guidance's touchdown is its estimate's; the board disarms once the plant has ground contact: a
        # disarm just before that is denied with its reason at WARN, as an operator would retry it
        answers = []
        for rid in range(11, 41):
            arm.publish(ArmCommand(arm=False, request_id=rid))
            spin_until(lambda rid=rid: any(f"disarm request {rid} " in lg.msg for lg in logs), "disarm")
            answers.append(next(lg for lg in logs if f"disarm request {rid} " in lg.msg))
            if "acked" in answers[-1].msg:
                break
            time.sleep(1.0)
        last = answers[-1]
        assert last.level == Log.INFO and "acked" in last.msg and last.name == "plant_sim"
        assert all(a.level == Log.WARN and "denied: airborne" in a.msg for a in answers[:-1])
        assert logged("guidance", Log.INFO, "setpoint accepted: target (0.00, 0.00, 1.40) m")
    finally:
        if runner.poll() is None:
            runner.send_signal(signal.SIGINT)  # Ctrl-C: the runner closes the bag
        stop(runner)
    assert "Traceback" not in runner.stderr.read()
    # the bag holds what guidance accepted, not the raw operator topic
    from rosbags.highlevel import AnyReader

    with AnyReader([out / "bag"]) as reader:
        names = {c.topic for c in reader.connections}
        ours = [c for c in reader.connections if c.topic == "/borea/guidance/setpoint"]
        zs = [reader.deserialize(raw, c.msgtype).point.z for c, _, raw in reader.messages(connections=ours)]
    assert "/borea/setpoint" not in names
    want = iter([t[2] for t in targets] + [0.0])  # in order (holds may come between)
    nxt = next(want)
    for z in zs:
        if nxt is not None and abs(z - nxt) < 1e-9:
            nxt = next(want, None)
    assert nxt is None, zs


def test_node_event_levels():
    import logging

    from borea_ros.node import event_level

    i, w, e = logging.INFO, logging.WARNING, logging.ERROR
    assert [event_level(x) for x in ("info", "warn", "error", 0, 1, 2, i)] == [i, w, e, i, w, e, i]
    with pytest.raises(ValueError, match="unknown event level"):
        event_level("loud")


def test_ground_link_is_launched_only_when_asked_for():
    """``gcs_link:=tls/ADDR:PORT`` adds the registry's optional gcs_bridge, listening there (and
    ``gcs_certs:=`` its certificate folder); without it no link node starts, in either graph."""
    for graph in ("sim", "hw"):
        assert "gcs_bridge" not in [n.name for n in launched_nodes(graph, {})]
        nodes = {n.name: n for n in launched_nodes(graph, {"gcs_link": "tls/192.0.2.1:7447",
                                                           "gcs_certs": "/tmp/certs"})}
        link = nodes["gcs_bridge"]
        assert link.parameters["listen"] == "tls/192.0.2.1:7447"
        assert link.parameters["certs_dir"] == "/tmp/certs"
        assert all("listen" not in n.parameters for name, n in nodes.items() if name != "gcs_bridge")
    plain = {n.name: n for n in launched_nodes("sim", {"gcs_link": "tls/192.0.2.1:7447"})}["gcs_bridge"]
    assert "certs_dir" not in plain.parameters   # '' = its params-file's folder
