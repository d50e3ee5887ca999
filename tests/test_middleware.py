"""Middleware: backend selection, Cyclone DDS wire format and QoS, spin semantics, discovery, node main.

Fast tests run DDS participants in this process (Cyclone delivers between them through its normal
writer/reader path); ``slow`` tests start real peer processes over loopback with the shipped config.
Each test run uses its own domain ids and ``/mwtest/...`` topic names so that concurrent runs on the
same host cannot cross-talk.
"""

from __future__ import annotations

import io
import logging
import os
import signal
import subprocess
import sys
import textwrap
import threading
import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from rosbags.typesys import Stores, get_typestore

from borea_msgs_schema.cdr import serialize
from borea_msgs_schema.idl.diagnostic_msgs import DiagnosticArray, DiagnosticStatus, KeyValue
from borea_msgs_schema.idl.sensor_msgs import Imu
from borea_msgs_schema.introspect import to_plain
from borea_msgs_schema.samples import random_message
from borea_msgs_schema.topics import QosSpec, TopicSpec, topic
from borea_ros.middleware import base
from borea_ros.middleware.base import make_backend, resolve_domain_id, resolve_middleware
from borea_ros.middleware.dds import CONFIG_PATH, DISCOVERY_READER, DdsBackend, dds_qos, ensure_cyclonedds_uri
from borea_ros.middleware.rclpy_backend import (
    idl_to_ros,
    qos_policy_names,
    ros_field_element_type,
    ros_to_idl,
)
from borea_ros.middleware.topic_tools import discover_topics, echo, format_message, list_topics
from borea_ros.node import BoreaNode, main
from borea_ros.params import load_node_params, load_params_file
from borea_sim.config import ConfigError

REPO = Path(__file__).resolve().parent.parent
PYTHON = sys.executable
BASE_DOMAIN = 120 + (os.getpid() % 50) * 2  # 120..218, two per run
RELIABLE = QosSpec("reliable", "volatile", 100)


def _spec(name: str, qos: QosSpec = RELIABLE, ros_type: str = "sensor_msgs/msg/Imu", idl=Imu) -> TopicSpec:
    return TopicSpec(f"/mwtest/{name}", ros_type, idl, qos, None, "user", "middleware test topic")


def _imu(i: int, t_ns: int = 0) -> Imu:
    m = Imu()
    m.header.stamp.sec, m.header.stamp.nanosec = divmod(t_ns, 1_000_000_000)
    m.header.frame_id = f"base_link_{i}"
    m.linear_acceleration.x, m.linear_acceleration.z = 0.001 * i, 9.80665 + 1e-6 * i
    m.angular_velocity.y = -0.5 * i
    m.orientation_covariance = [-1.0] + [0.0] * 8
    return m


def _wait_for(cond, timeout_s: float = 5.0) -> bool:
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        if cond():
            return True
        time.sleep(0.01)
    return cond()


@pytest.fixture
def pair():
    """Two in-process nodes on this run's domain."""
    a = DdsBackend("mw_a", BASE_DOMAIN)
    b = DdsBackend("mw_b", BASE_DOMAIN)
    yield a, b
    a.shutdown()
    b.shutdown()


# --- backend selection -------------------------------------------------------------------------------
def test_make_backend_rejects_bad_input(monkeypatch):
    monkeypatch.setenv("BOREA_MIDDLEWARE", "zenoh")
    with pytest.raises(ValueError, match="BOREA_MIDDLEWARE='zenoh' is unknown") as exc:
        make_backend("x")
    assert "\n" not in str(exc.value)
    monkeypatch.setenv("BOREA_MIDDLEWARE", "dds")
    monkeypatch.setenv("ROS_DOMAIN_ID", "seven")
    with pytest.raises(ValueError, match="ROS_DOMAIN_ID='seven' is not an integer"):
        make_backend("x")
    with pytest.raises(ValueError, match=r"domain id must be in \[0, 232\], got 233"):
        make_backend("x", domain_id=233)
    with pytest.raises(ValueError, match="invalid node name"):
        make_backend("9lives", domain_id=3)
    with pytest.raises(ValueError, match="invalid node name"):
        make_backend("a/b", domain_id=3)
    with pytest.raises(ValueError, match="middleware='mqtt' is unknown"):
        make_backend("x", domain_id=3, middleware="mqtt")


def test_domain_and_middleware_resolution(monkeypatch, caplog):
    monkeypatch.delenv("ROS_DOMAIN_ID", raising=False)
    assert resolve_domain_id() == 0
    monkeypatch.setenv("ROS_DOMAIN_ID", " 42 ")
    assert resolve_domain_id() == 42
    assert resolve_domain_id(7) == 7  # the argument (--domain-id) overrides the environment
    with pytest.raises(ValueError):
        resolve_domain_id(True)
    # a sourced ROS 2 without borea_msgs: auto falls back to the embedded backend and says why
    monkeypatch.setattr(base, "rclpy_status", lambda: (False, "rclpy importable but borea_msgs not"))
    monkeypatch.delenv("BOREA_MIDDLEWARE", raising=False)
    assert resolve_middleware() == "dds"  # default: the embedded backend, whatever is installed
    with caplog.at_level(logging.INFO, logger="borea.middleware"):
        assert resolve_middleware("AUTO") == "dds"
    assert [r.getMessage() for r in caplog.records] == [
        "middleware dds (embedded Cyclone DDS) (middleware=auto: rclpy importable but borea_msgs not)"]
    with pytest.raises(ValueError, match="rclpy but rclpy importable but borea_msgs not"):
        resolve_middleware("rclpy")
    monkeypatch.setattr(base, "rclpy_status", lambda: (True, "rclpy and borea_msgs importable"))
    monkeypatch.setenv("BOREA_MIDDLEWARE", "auto")
    assert resolve_middleware() == "rclpy"
    assert resolve_middleware("dds") == "dds"


def test_make_backend_honours_ros_domain_id(monkeypatch):
    monkeypatch.setenv("ROS_DOMAIN_ID", str(BASE_DOMAIN + 1))
    monkeypatch.setenv("BOREA_MIDDLEWARE", "dds")
    b = make_backend("mw_env")
    try:
        assert isinstance(b, DdsBackend)
        assert b.domain_id == BASE_DOMAIN + 1 == b.participant.domain_id
    finally:
        b.shutdown()
    b = make_backend("mw_arg", domain_id=BASE_DOMAIN)
    try:
        assert b.participant.domain_id == BASE_DOMAIN
    finally:
        b.shutdown()


def test_cyclonedds_uri(monkeypatch):
    monkeypatch.setenv("CYCLONEDDS_URI", "file:///etc/my-cyclone.xml")
    assert ensure_cyclonedds_uri() == "file:///etc/my-cyclone.xml"  # the user's choice is kept
    monkeypatch.delenv("CYCLONEDDS_URI")
    uri = ensure_cyclonedds_uri()
    assert uri.startswith("file:///") and Path(uri[7:]) == CONFIG_PATH.resolve()
    assert os.environ["CYCLONEDDS_URI"] == uri
    text = CONFIG_PATH.read_text()
    for needle in ("<AllowMulticast>false</AllowMulticast>", '<Peer address="localhost"/>',
                   "<ParticipantIndex>auto</ParticipantIndex>", "<SPDPInterval>1s</SPDPInterval>"):
        assert needle in text
    assert "--" not in text.split("<CycloneDDS")[0].replace("<!--", "").replace("-->", "")


def test_dds_qos_is_explicit():
    text = str(dds_qos(QosSpec("reliable", "transient_local", 7)))
    assert "Reliable" in text and "TransientLocal" in text and "depth=7" in text
    assert "use_cdrv0_representation=True" in text and "use_xcdrv2_representation=False" in text
    assert "BestEffort" in str(dds_qos(QosSpec("best_effort", "volatile", 1)))


# --- wire format, order, spin semantics ---------------------------------------------------------------
def test_pubsub_values_order_and_ros2_bytes(pair):
    a, b = pair
    spec = _spec("imu_inproc")
    got: list[Imu] = []
    raw: list[bytes] = []
    threads: set[int] = set()
    b.create_subscription(spec, lambda m: (got.append(m), threads.add(threading.get_ident())))
    b.create_raw_subscription(spec, lambda data, t: raw.append(data))
    pub = a.create_publisher(spec)
    assert _wait_for(lambda: pub.matched_count == 2)
    rng = np.random.default_rng(7)
    sent = [random_message(Imu, rng) for _ in range(50)]
    for m in sent:
        pub.publish(m)
        time.sleep(0.0005)
    b.spin(until=lambda: len(got) >= 50 and len(raw) >= 50)
    assert [to_plain(m) for m in got] == [to_plain(m) for m in sent]  # values and order
    assert threads == {threading.get_ident()}  # callbacks ran in the spinning thread only
    jazzy = get_typestore(Stores.ROS2_JAZZY)
    for data, m in zip(raw, sent, strict=True):
        ref = serialize(m)
        assert data[:4] == b"\x00\x01\x00\x00"  # XCDR1 little endian, as ROS 2
        assert data[: len(ref)] == ref and set(data[len(ref):]) <= {0} and len(data) - len(ref) < 4
        assert jazzy.serialize_cdr(jazzy.deserialize_cdr(data, "sensor_msgs/msg/Imu"),
                                   "sensor_msgs/msg/Imu") == ref


def test_matched_count_while_endpoints_join(pair):
    """``matched_count`` is one atomic status read: polling it while readers and writers keep
    matching never raises (the handle-list API raced: IndexError in CI) and it ends exact."""
    a, b = pair
    spec = _spec("joining")
    pub = a.create_publisher(spec)
    first = b.create_subscription(spec, lambda m: None)
    errors: list[BaseException] = []
    seen: list[int] = []
    stop = threading.Event()

    def poll() -> None:
        while not stop.is_set():
            try:
                seen.append(pub.matched_count + first.matched_count)
            except BaseException as exc:  # any raise is the failure under test
                errors.append(exc)
                return

    poller = threading.Thread(target=poll)
    poller.start()
    try:
        for _ in range(20):
            b.create_subscription(spec, lambda m: None)
            a.create_publisher(spec)
        settled = _wait_for(lambda: pub.matched_count == 21 and first.matched_count == 21)
    finally:
        stop.set()
        poller.join()
    assert errors == [] and seen, errors
    assert settled, (pub.matched_count, first.matched_count)  # exact once discovery settles
    assert set(seen) <= set(range(43))


def test_spin_until_answers_or_gives_up_at_the_deadline(pair):
    a, b = pair
    spec = _spec("spin_until")
    got: list[Imu] = []
    b.create_subscription(spec, got.append)
    pub = a.create_publisher(spec)
    assert b.spin_until(lambda: pub.matched_count == 1, time.monotonic() + 5.0)
    pub.publish(_imu(3))
    assert b.spin_until(lambda: bool(got), time.monotonic() + 5.0) and got[0].header.frame_id == "base_link_3"
    deadline = time.monotonic() + 0.1
    assert not b.spin_until(lambda: len(got) > 1, deadline)  # nothing more comes: False, at the deadline
    assert time.monotonic() >= deadline and len(got) == 1


def test_publish_rejects_wrong_type(pair):
    a, _ = pair
    pub = a.create_publisher(_spec("typed"))
    with pytest.raises(TypeError, match="expected Imu, got KeyValue"):
        pub.publish(KeyValue("k", "v"))


def test_qos_mismatch_best_effort_writer_reliable_reader(pair):
    """DDS RxO: a reliable reader never matches a best-effort writer (and gets nothing)."""
    a, b = pair
    got: list = []
    b.create_subscription(_spec("qos", RELIABLE), got.append)
    be = a.create_publisher(_spec("qos", QosSpec("best_effort", "volatile", 100)))
    time.sleep(0.5)
    for i in range(5):
        be.publish(_imu(i))
    end = time.monotonic() + 0.5
    while time.monotonic() < end:
        b.spin_once(0.05)
    assert be.matched_count == 0 and got == []
    # the other way round is compatible: best-effort reader, reliable writer
    got2: list = []
    b.create_subscription(_spec("qos2", QosSpec("best_effort", "volatile", 100)), got2.append)
    rel = a.create_publisher(_spec("qos2", RELIABLE))
    assert _wait_for(lambda: rel.matched_count == 1)
    rel.publish(_imu(1))
    b.spin(until=lambda: len(got2) == 1)
    assert got2[0].header.frame_id == "base_link_1"


def test_transient_local_late_joiner(pair):
    a, b = pair
    spec = _spec("latched", QosSpec("reliable", "transient_local", 1))
    pub = a.create_publisher(spec)
    for i in range(3):
        pub.publish(_imu(i))
    got: list = []
    b.create_subscription(spec, got.append)
    b.spin(until=lambda: len(got) >= 1)
    b.spin_once(0.2)
    assert [m.header.frame_id for m in got] == ["base_link_2"]  # only the last (depth 1)


def test_domain_isolation(monkeypatch):
    """A node on domain 7 does not see a node on domain 8 (ROS_DOMAIN_ID vs --domain-id)."""
    monkeypatch.setenv("ROS_DOMAIN_ID", "7")
    monkeypatch.setenv("BOREA_MIDDLEWARE", "dds")
    spec = _spec(f"iso_{os.getpid()}")
    on7 = make_backend("mw_on7")  # from the environment
    on8 = make_backend("mw_on8", domain_id=8)  # the argument wins
    listener7 = make_backend("mw_listen7")
    try:
        pub8 = on8.create_publisher(spec)
        sub7: list = []
        on7.create_subscription(spec, sub7.append)
        pub7 = listener7.create_publisher(spec)
        assert _wait_for(lambda: pub7.matched_count == 1)
        time.sleep(0.3)
        assert pub8.matched_count == 0
        pub8.publish(_imu(8))
        pub7.publish(_imu(7))
        on7.spin(until=lambda: len(sub7) >= 1)
        on7.spin_once(0.3)
        assert [m.header.frame_id for m in sub7] == ["base_link_7"]
    finally:
        for b in (on7, on8, listener7):
            b.shutdown()


def test_timers_rate_order_and_spin_once(pair):
    a, _ = pair
    ticks: list[int] = []
    slow: list[int] = []
    a.create_timer(0.01, lambda: ticks.append(time.monotonic_ns()))
    t = a.create_timer(0.05, lambda: slow.append(len(ticks)))
    t0 = time.monotonic()
    a.spin(until=lambda: time.monotonic() - t0 >= 0.5)
    assert 40 <= len(ticks) <= 51  # 10 ms timer over 0.5 s
    periods = np.diff(ticks) / 1e6
    assert abs(np.median(periods) - 10.0) < 1.0
    assert 8 <= len(slow) <= 10
    t.cancel()
    n = len(slow)
    a.spin(until=lambda: time.monotonic() - t0 >= 0.65)
    assert len(slow) == n  # cancelled
    with pytest.raises(ValueError, match="positive"):
        a.create_timer(0.0, lambda: None)
    with pytest.raises(ValueError, match="positive"):
        a.create_timer(float("nan"), lambda: None)


def test_spin_once_and_shutdown(pair):
    a, b = pair
    spec = _spec("once")
    got: list = []
    b.create_subscription(spec, got.append)
    t0 = time.monotonic()
    assert b.spin_once(0.1) is False  # nothing to do: returns after the timeout, not before
    assert time.monotonic() - t0 >= 0.09
    pub = a.create_publisher(spec)
    assert _wait_for(lambda: pub.matched_count == 1)
    pub.publish(_imu(3))
    assert b.spin_once(2.0) is True and got[0].header.frame_id == "base_link_3"
    # shutdown from another thread (like a signal handler) ends spin() promptly
    spinner = threading.Thread(target=b.spin, daemon=True)
    spinner.start()
    b.shutdown()
    spinner.join(30.0)  # a liveness bound, not a speed figure: spin() must return at all
    assert not spinner.is_alive() and b.is_shutdown
    with pytest.raises(RuntimeError, match="shut down"):
        b.create_publisher(spec)


def test_discovery_info_lists_node_and_gids(pair):
    a, b = pair
    spec = _spec("disc")
    pub = a.create_publisher(spec)
    sub = a.create_subscription(spec, lambda m: None)
    infos: list = []
    b.create_subscription(DISCOVERY_READER, infos.append)

    def seen():
        return any(n.node_name == "mw_a" and len(n.writer_gid_seq) == 2
                   for i in infos for n in i.node_entities_info_seq)

    deadline = time.monotonic() + 20.0  # bounded: a loaded machine may need a few SPDP rounds
    b.spin(until=lambda: seen() or time.monotonic() > deadline)
    assert seen(), "mw_a never appeared on ros_discovery_info within 20 s"
    info = [i for i in infos if i.node_entities_info_seq[0].node_name == "mw_a"][-1]
    node = info.node_entities_info_seq[0]
    assert bytes(info.gid.data) == a.participant.guid.bytes
    # the node's /rosout writer is listed too, as rcl's rosout publisher is
    assert [bytes(g.data) for g in node.writer_gid_seq] == [a.rosout_writer.guid.bytes,
                                                            pub._writer.guid.bytes]
    assert [bytes(g.data) for g in node.reader_gid_seq] == [sub.reader.guid.bytes]
    assert node.node_namespace == "/"


# --- topic tools ------------------------------------------------------------------------------------
def test_format_message_is_yaml():
    m = _imu(2, 1_500_000_000)
    text = format_message(m)
    assert text.endswith("---\n")
    doc = yaml.safe_load(text.removesuffix("---\n"))
    assert doc == to_plain(m)
    assert "header:\n  stamp:\n    sec: 1\n    nanosec: 500000000\n  frame_id: base_link_2\n" in text


def test_discover_and_list_topics(pair):
    a, _ = pair
    a.create_publisher(_spec("listed"))
    a.create_subscription(_spec("listed_sub", ros_type="diagnostic_msgs/msg/DiagnosticArray",
                                idl=DiagnosticArray), lambda m: None)
    found = discover_topics(BASE_DOMAIN, wait_s=2.0, settle_s=0.3)
    assert found["/mwtest/listed"] == {"sensor_msgs/msg/Imu"}
    assert found["/mwtest/listed_sub"] == {"diagnostic_msgs/msg/DiagnosticArray"}
    assert "ros_discovery_info" not in found
    hidden = discover_topics(BASE_DOMAIN, wait_s=2.0, settle_s=0.3, include_hidden=True)
    assert hidden["ros_discovery_info"] == {"rmw_dds_common::msg::dds_::ParticipantEntitiesInfo_"}
    out = io.StringIO()
    assert list_topics(BASE_DOMAIN, wait_s=2.0, out=out) == 0
    assert "/mwtest/listed [sensor_msgs/msg/Imu]\n" in out.getvalue()


def test_echo(capsys):
    spec = topic("/borea/imu")
    domain = BASE_DOMAIN + 1
    pubnode = DdsBackend("mw_echo_pub", domain)
    pub = pubnode.create_publisher(spec)
    stop = threading.Event()

    def publish():
        i = 0
        while not stop.is_set():
            if pub.matched_count:
                pub.publish(_imu(i))
                i += 1
            time.sleep(0.01)

    th = threading.Thread(target=publish, daemon=True)
    th.start()
    out = io.StringIO()
    try:
        assert echo("/borea/imu", count=3, domain_id=domain, timeout_s=10.0, out=out) == 0
    finally:
        stop.set()
        th.join()
        pubnode.shutdown()
    docs = [d for d in out.getvalue().split("---\n") if d.strip()]
    assert len(docs) == 3
    frames = [yaml.safe_load(d)["header"]["frame_id"] for d in docs]
    idx = [int(f.rsplit("_", 1)[1]) for f in frames]
    assert idx == sorted(idx) and len(set(idx)) == 3
    assert yaml.safe_load(docs[0])["linear_acceleration"]["z"] == pytest.approx(9.80665, abs=1e-3)
    # unknown topic / bad count / nobody publishing
    assert echo("/borea/nope", count=1, domain_id=domain) == 2
    assert echo("/borea/imu", count=0, domain_id=domain) == 2
    assert echo("/borea/imu", count=1, domain_id=domain, timeout_s=0.3, out=io.StringIO()) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert err[0].startswith("borea echo: unknown topic '/borea/nope'")
    assert len(err) == 3


# --- node base and main -------------------------------------------------------------------------------
def test_params_file(tmp_path):
    p = tmp_path / "p.yaml"
    p.write_text(textwrap.dedent("""\
        /**:
          ros__parameters: {use_sim_time: true, rate_hz: 50.0}
        /borea/navigation:
          ros__parameters:
            rate_hz: 100.0
            gains: {k1: 1.0, k2: [1, 2]}
        guidance:
          ros__parameters: {}
        """))
    assert load_params_file(p, "navigation", "/borea") == {"use_sim_time": True, "rate_hz": 100.0,
                                                          "gains.k1": 1.0, "gains.k2": [1, 2]}
    assert load_params_file(p, "navigation") == {"use_sim_time": True, "rate_hz": 50.0}  # not /borea
    assert load_params_file(p, "guidance") == {"use_sim_time": True, "rate_hz": 50.0}
    only_other = tmp_path / "o.yaml"
    only_other.write_text("control:\n  ros__parameters: {a: 1}\n")
    assert load_params_file(only_other, "sensors") == {}
    with pytest.raises(ConfigError, match="no parameters for node 'sensors'"):
        load_node_params("sensors", [only_other])
    bad = {
        "navigation: [1, 2\n": "malformed YAML",
        "navigation:\n  params: {a: 1}\n": "must contain 'ros__parameters:'",
        "navigation:\n  ros__parameters: [1]\n": "must be a mapping",
        "- a\n": "expected a mapping at top level",
        "ros__parameters: {a: 1}\n": "needs a node name above it",
        "nav-x:\n  ros__parameters: {a: 1}\n": "is not a node name",
        "navigation:\n  ros__parameters: {a: [1, x]}\n": "values of one type",
        "navigation:\n  ros__parameters: {a: [[1]]}\n": "a list parameter holds only",
        "navigation:\n  ros__parameters: {a: !!python/object:os.system x}\n": "malformed YAML",
    }
    for text, msg in bad.items():
        p.write_text(text)
        with pytest.raises(ConfigError, match=msg) as exc:
            load_params_file(p, "navigation")
        assert "\n" not in str(exc.value)
    with pytest.raises(ConfigError, match="file not found"):
        load_params_file(tmp_path / "missing.yaml", "x")


def test_main_bad_input_exits_2(tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("BOREA_MIDDLEWARE", "dds")
    p = tmp_path / "p.yaml"
    p.write_text("idle:\n  ros__parameters: [oops]\n")
    assert main(BoreaNode, ["--node-name", "idle", "--params", str(p)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("idle: error:") and "ros__parameters" in err[0]
    assert main(BoreaNode, ["--node-name", "idle", "--domain-id", "999"]) == 2
    assert "must be in [0, 232]" in capsys.readouterr().err
    assert main(BoreaNode, ["--node-name", "bad-name"]) == 2
    assert main(BoreaNode, ["--no-such-flag"]) == 2


def test_main_runs_node_with_params_and_stops(tmp_path, monkeypatch):
    monkeypatch.setenv("BOREA_MIDDLEWARE", "dds")
    p = tmp_path / "p.yaml"
    p.write_text("worker:\n  ros__parameters: {stop_after: 3}\n")
    seen: dict = {}

    class Worker(BoreaNode):
        def __init__(self, name, backend, params):
            super().__init__(name, backend, params)
            seen["params"] = dict(self.params)
            self.n = 0
            backend.create_timer(0.01, self.tick)

        def tick(self):
            self.n += 1
            if self.n >= self.params["stop_after"]:
                seen["n"] = self.n
                self.backend.shutdown()

        def close(self):
            seen["closed"] = True

    assert main(Worker, ["--node-name", "worker", "--params", str(p), "--domain-id", str(BASE_DOMAIN)]) == 0
    assert seen == {"params": {"stop_after": 3}, "n": 3, "closed": True}


def test_publish_status(pair):
    a, b = pair
    node = BoreaNode("mw_a", a)
    got: list[DiagnosticArray] = []
    b.create_subscription(topic("/borea/status"), got.append)
    node.publish_status("ok", "probe")  # creates the publisher
    assert _wait_for(lambda: node._status_pub.matched_count == 1)
    node.publish_status("warn", "gps lost", {"fix": False, "sats": 3}, hardware_id="ublox")
    b.spin(until=lambda: any(s.level == DiagnosticStatus.WARN for g in got for s in g.status))
    st = next(s for g in got for s in g.status if s.level == DiagnosticStatus.WARN)
    assert (st.name, st.message, st.hardware_id) == ("mw_a", "gps lost", "ublox")
    assert [(kv.key, kv.value) for kv in st.values] == [("ready", "true"), ("fix", "False"), ("sats", "3")]
    assert abs(got[-1].header.stamp.sec - time.time()) < 5
    with pytest.raises(ValueError, match="unknown diagnostic level"):
        node.publish_status("fatal", "x")
    with pytest.raises(ValueError, match=r"0\.\.3"):
        node.publish_status(7, "x")


# --- multi-process -----------------------------------------------------------------------------------
PEER_PUBLISHER = """
import sys, time
from borea_msgs_schema.idl.sensor_msgs import Imu
from borea_msgs_schema.topics import QosSpec, TopicSpec
from borea_ros.middleware.dds import DdsBackend
n, domain, name = int(sys.argv[1]), int(sys.argv[2]), sys.argv[3]
spec = TopicSpec(name, "sensor_msgs/msg/Imu", Imu, QosSpec("reliable", "volatile", 100), None, "user", "t")
node = DdsBackend("mw_peer_pub", domain)
pub = node.create_publisher(spec)
end = time.monotonic() + 10
while pub.matched_count < 1 and time.monotonic() < end:
    time.sleep(0.01)
sent = 0
def tick():
    global sent
    m = Imu()
    t = time.time_ns()
    m.header.stamp.sec, m.header.stamp.nanosec = divmod(t, 1_000_000_000)
    m.header.frame_id = str(sent)
    m.linear_acceleration.z = 9.80665 + sent * 1e-3
    m.angular_velocity.x = -sent * 0.25
    m.orientation_covariance = [float(sent)] * 9
    pub.publish(m)
    sent += 1
node.create_timer(0.005, tick)  # 200 Hz
node.spin(until=lambda: sent >= n)
time.sleep(0.5)  # let reliable retransmits finish before the writer goes
node.shutdown()
"""


@pytest.mark.slow
def test_two_processes_1000_imu_at_200hz(capsys):
    import resource

    n = 1000
    domain = BASE_DOMAIN
    name = f"/mwtest/xproc_{os.getpid()}"
    spec = _spec(name.rsplit("/", 1)[1])
    node = DdsBackend("mw_peer_sub", domain)
    got: list[tuple[int, Imu]] = []
    node.create_subscription(spec, lambda m: got.append((time.time_ns(), m)))
    proc = subprocess.Popen([PYTHON, "-c", PEER_PUBLISHER, str(n), str(domain), name], cwd=REPO)
    try:
        t0 = time.monotonic()
        node.spin(until=lambda: len(got) >= 1 or time.monotonic() - t0 > 15)
        r0 = resource.getrusage(resource.RUSAGE_SELF)
        node.spin(until=lambda: len(got) >= n or time.monotonic() - t0 > 25)
        r1 = resource.getrusage(resource.RUSAGE_SELF)
        assert proc.wait(timeout=15) == 0
    finally:
        if proc.poll() is None:
            proc.kill()
        node.shutdown()
    assert len(got) == n  # no loss
    assert [int(m.header.frame_id) for _, m in got] == list(range(n))  # order
    for _, m in got:
        i = int(m.header.frame_id)
        assert m.linear_acceleration.z == 9.80665 + i * 1e-3 and m.angular_velocity.x == -i * 0.25
        assert list(m.orientation_covariance) == [float(i)] * 9
    lat_us = np.array([t - (m.header.stamp.sec * 10**9 + m.header.stamp.nanosec) for t, m in got]) / 1e3
    cpu_us = (r1.ru_utime + r1.ru_stime - r0.ru_utime - r0.ru_stime) / (n - 1) * 1e6
    with capsys.disabled():
        print(f"\n[middleware] 1000 Imu @200 Hz cross-process: latency median {np.median(lat_us):.0f} us, "
              f"p99 {np.percentile(lat_us, 99):.0f} us, max {lat_us.max():.0f} us; "
              f"subscriber CPU {cpu_us:.0f} us/msg")
    # stamps are the writer's wall clock on this host: every sample arrives after it was stamped. The
    # latency figure itself is a benchmark (`borea bench --only realtime`), not a timed assertion.
    assert np.all(np.isfinite(lat_us)) and lat_us.min() > 0.0


def _wait_node_visible(node_name: str, domain: int, timeout_s: float) -> bool:
    watcher = DdsBackend("mw_watch", domain, publish_discovery_info=False)
    names: set[str] = set()
    watcher.create_subscription(DISCOVERY_READER, lambda i: names.update(
        n.node_name for n in i.node_entities_info_seq))
    t0 = time.monotonic()
    watcher.spin(until=lambda: node_name in names or time.monotonic() - t0 > timeout_s)
    watcher.shutdown()
    return node_name in names


@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_node_process_clean_exit_on_signal(sig):
    name = f"idle_{sig.name.lower()}_{os.getpid()}"
    domain = BASE_DOMAIN + 1
    env = {**os.environ, "BOREA_MIDDLEWARE": "dds"}
    proc = subprocess.Popen([PYTHON, "-m", "borea_ros.node", "--node-name", name, "--domain-id", str(domain)],
                            cwd=REPO, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert _wait_node_visible(name, domain, 10.0), "node never appeared on ros_discovery_info"
        assert f"--node-name\0{name}" in Path(f"/proc/{proc.pid}/cmdline").read_text()
        if sig == signal.SIGTERM:  # isolation: a node on another domain does not see it
            assert not _wait_node_visible(name, domain + 1, 1.5)
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=10)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, err
    assert "Traceback" not in err and "KeyboardInterrupt" not in err


# --- rclpy adapter: field-copy conversion against fake rclpy message classes -------------------------
def _fake_ros_class(ros_type: str, fields: dict[str, str]):
    """A stand-in for a generated rclpy message class: slots, typed setters, get_fields_and_field_types."""
    import array

    def default(type_str):
        elem, container = ros_field_element_type(type_str)
        if type_str.endswith("]"):
            n = int(type_str[type_str.rindex("[") + 1:-1])
            return np.zeros(n)
        if container:
            return [] if "/" in elem else array.array("d")
        if "/" in elem:
            return FAKES[elem]()
        return {"string": "", "octet": b"\x00", "boolean": False}.get(elem, 0)

    def make_prop(name, type_str):
        def get(self):
            return getattr(self, "_" + name)

        def set_(self, value):
            elem, container = ros_field_element_type(type_str)
            if type_str.endswith("]"):
                value = np.asarray(value, dtype=np.float64)
                assert value.shape == default(type_str).shape, f"{name}: wrong size"
            elif container and "/" not in elem:
                value = array.array("d", value)
            elif container:
                assert all(type(v) is FAKES[elem] for v in value), f"{name}: wrong element type"
            elif "/" in elem:
                assert type(value) is FAKES[elem], f"{name}: expected {elem}"
            elif elem == "octet":
                assert isinstance(value, bytes) and len(value) == 1, f"{name}: octet must be 1 byte"
            setattr(self, "_" + name, value)

        return property(get, set_)

    def init(self):
        for n, ts in fields.items():
            setattr(self, "_" + n, default(ts))

    ns = {"__slots__": [f"_{n}" for n in fields], "__init__": init,
          "get_fields_and_field_types": classmethod(lambda cls: dict(fields))}
    ns.update({n: make_prop(n, ts) for n, ts in fields.items()})
    cls = type(ros_type.rsplit("/", 1)[1], (), ns)
    FAKES[ros_type] = cls
    return cls


FAKES: dict[str, type] = {}
_fake_ros_class("builtin_interfaces/msg/Time", {"sec": "int32", "nanosec": "uint32"})
_fake_ros_class("std_msgs/msg/Header", {"stamp": "builtin_interfaces/Time", "frame_id": "string"})
_fake_ros_class("geometry_msgs/msg/Vector3", dict.fromkeys("xyz", "double"))
_fake_ros_class("geometry_msgs/msg/Quaternion", dict.fromkeys("xyzw", "double"))
_fake_ros_class("sensor_msgs/msg/Imu", {
    "header": "std_msgs/Header", "orientation": "geometry_msgs/Quaternion",
    "orientation_covariance": "double[9]", "angular_velocity": "geometry_msgs/Vector3",
    "angular_velocity_covariance": "double[9]", "linear_acceleration": "geometry_msgs/Vector3",
    "linear_acceleration_covariance": "double[9]"})
_fake_ros_class("diagnostic_msgs/msg/KeyValue", {"key": "string", "value": "string"})
_fake_ros_class("diagnostic_msgs/msg/DiagnosticStatus", {
    "level": "octet", "name": "string", "message": "string", "hardware_id": "string",
    "values": "sequence<diagnostic_msgs/KeyValue>"})
_fake_ros_class("diagnostic_msgs/msg/DiagnosticArray", {
    "header": "std_msgs/Header", "status": "sequence<diagnostic_msgs/DiagnosticStatus>"})


def test_rclpy_field_copy_roundtrip():
    rng = np.random.default_rng(11)
    cases = (("sensor_msgs/msg/Imu", Imu), ("diagnostic_msgs/msg/DiagnosticArray", DiagnosticArray))
    for ros_type, idl in cases:
        for _ in range(5):
            msg = random_message(idl, rng)
            ros = idl_to_ros(msg, FAKES[ros_type], FAKES.__getitem__)
            assert type(ros) is FAKES[ros_type]
            back = ros_to_idl(ros, idl)
            assert type(back) is idl and serialize(back) == serialize(msg)  # byte-identical round trip
    # the ROS side really holds the values, in rclpy's representations
    imu = _imu(4, 2_000_000_123)
    ros = idl_to_ros(imu, FAKES["sensor_msgs/msg/Imu"], FAKES.__getitem__)
    assert (ros.header.stamp.sec, ros.header.stamp.nanosec, ros.header.frame_id) == (2, 123, "base_link_4")
    assert isinstance(ros.orientation_covariance, np.ndarray) and ros.orientation_covariance[0] == -1.0
    assert ros.linear_acceleration.z == imu.linear_acceleration.z
    diag = DiagnosticArray(status=[DiagnosticStatus(level=2, name="nav", values=[KeyValue("a", "1")])])
    rdiag = idl_to_ros(diag, FAKES["diagnostic_msgs/msg/DiagnosticArray"], FAKES.__getitem__)
    assert rdiag.status[0].level == b"\x02" and rdiag.status[0].values[0].key == "a"
    assert ros_to_idl(rdiag, DiagnosticArray).status[0].level == 2


def test_rclpy_helpers():
    assert ros_field_element_type("sequence<geometry_msgs/Point>") == ("geometry_msgs/msg/Point", True)
    assert ros_field_element_type("sequence<double, 16>") == ("double", True)
    assert ros_field_element_type("double[9]") == ("double", True)
    assert ros_field_element_type("string<=256") == ("string", False)
    assert ros_field_element_type("std_msgs/Header") == ("std_msgs/msg/Header", False)
    assert qos_policy_names(QosSpec("best_effort", "transient_local", 5)) == {
        "history": "KEEP_LAST", "depth": 5, "reliability": "BEST_EFFORT", "durability": "TRANSIENT_LOCAL"}
    with pytest.raises(ValueError, match="no field 'header'"):
        idl_to_ros(_imu(0), FAKES["diagnostic_msgs/msg/KeyValue"], FAKES.__getitem__)
    if not base.rclpy_available():
        with pytest.raises(ValueError, match="rclpy"):
            make_backend("x", domain_id=1, middleware="rclpy")


def test_ros_args_and_typed_params(tmp_path):
    """`ros2 run`/launch argument form; later params files win; typed NodeParams; -p overrides."""
    from borea_ros.node import load_node_parameters, parse_args
    from borea_ros.nodes.guidance import GuidanceNode
    from borea_ros.params import params_files

    launch = tmp_path / "launch_params.yaml"
    launch.write_text("/**:\n  ros__parameters: {seed: 7, scenario: ''}\n")
    shipped = [x for f in params_files("guidance") for x in ("--params-file", str(f))]
    argv = ["--ros-args", "-r", "__node:=guidance2", *shipped,
            "--params-file", str(launch), "-p", "duration_s:=3.5", "--log-level", "WARN"]
    args = parse_args(argv, "guidance")
    assert args.node_name == "guidance2" and args.log_level == "warning" and len(args.params) == 3
    # a remapped name gets the wildcard sections (common.yaml's, then the launch file's) and -p
    p = load_node_parameters(GuidanceNode, args, "guidance")
    assert (p.seed, p.duration_s, p.realtime, p.wait_for) == (7, 3.5, False, ())
    own_file = str(params_files("guidance")[1])
    only_own = parse_args(["--node-name", "guidance2", "--params", own_file], "guidance")
    with pytest.raises(ConfigError, match="guidance2"):  # its own file has no section for that name
        load_node_parameters(GuidanceNode, only_own, "guidance")
    args = parse_args(["--ros-args", *shipped, "--params-file", str(launch), "-p", "duration_s:=3.5"],
                      "guidance")
    p = load_node_parameters(GuidanceNode, args, "guidance")
    assert (p.seed, p.duration_s, p.realtime, p.wait_for) == (7, 3.5, False, ())
    with pytest.raises(ConfigError, match="no_such_key"):
        load_node_parameters(GuidanceNode, parse_args(["-p", "no_such_key:=1"], "guidance"), "guidance")
