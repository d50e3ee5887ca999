"""The authenticated ground-station link across three hosts: vehicle, ground station and a stranger.

Three network namespaces on one LAN (a Linux bridge in a fourth), TEST-NET-1 addresses (RFC 5737: never
routed, they exist only inside these namespaces): the vehicle 192.0.2.1 runs the realtime simulation graph
with ``--gcs-link tls/192.0.2.1:7447``, its DDS graph on loopback as shipped; the ground station 192.0.2.2
holds the link's ground certificate; the stranger 192.0.2.3 is on the same LAN. One vehicle graph serves
every case (module fixture), in file order:

1. the ground station flies a setpoint over the link (``borea setpoint --via``) and sees the vehicle climb;
2. strangers with no certificate, another CA's, an expired one, a valid *observer* certificate and a
   certificate of the CA that carries no role here publish setpoints and arm/disarm commands: 0 of them
   reach guidance or the board, the vehicle stays where the ground station put it, and each refusal is
   counted on /borea/status; a DDS stranger with the LAN file cannot see the loopback graph at all;
3. the ground station's supervision is cut (its cable unplugged): the vehicle holds, then lands (the test's
   failsafe), the link state says so on both sides; plugged back in, the link is up again, no restart;
4. the old multi-host DDS path, for contrast: a stranger in no peer list reaches a guidance node bound to
   the LAN and its setpoint is accepted — why those files are for trusted wired benches only.

Needs root and ``ip netns``: skipped in one line otherwise. Waits are generous (a busy 2-core machine) and
nothing asserts wall-clock speed: the latency and bandwidth figures are ``borea bench --only gcs``.
"""

from __future__ import annotations

import datetime as dt
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from borea_ros.gcs import certs as link_certs
from borea_ros.middleware.hosts import cyclonedds_hosts_xml

REPO = Path(__file__).resolve().parent.parent
HOSTS = {"vehicle": "192.0.2.1", "ground": "192.0.2.2", "stranger": "192.0.2.3"}
PORT = 7447
ENDPOINT = f"tls/{HOSTS['vehicle']}:{PORT}"
PY = sys.executable
pytestmark = [pytest.mark.slow, pytest.mark.timeout(900)]


def _ip(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(["ip", *args], capture_output=True, text=True, timeout=30)


def _in(ns: str, *cmd: str) -> list[str]:
    return ["ip", "netns", "exec", ns, *cmd]


def _env() -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if not k.startswith(("CYCLONEDDS", "FASTRTPS", "FASTDDS"))}
    return {**env, "PYTHONPATH": str(REPO), "PYTHONUNBUFFERED": "1"}


@pytest.fixture(scope="module")
def lan():
    """{host: netns} of three namespaces on one bridged LAN (the bridge in a fourth namespace)."""
    if shutil.which("ip") is None:
        pytest.skip("ground-link test: iproute2 `ip` not installed")
    if os.geteuid() != 0:
        pytest.skip("ground-link test: network namespaces need root")
    tag = f"{os.getpid() % 100000}"
    ns = {h: f"bg{tag}{h[0]}" for h in HOSTS}
    hub = f"bg{tag}lan"
    made = []
    try:
        for name in (*ns.values(), hub):
            r = _ip("netns", "add", name)
            if r.returncode != 0:
                pytest.skip(f"ground-link test: cannot create a network namespace: {r.stderr.strip()}")
            made.append(name)
        steps = [("-n", hub, "link", "add", "br0", "type", "bridge"), ("-n", hub, "link", "set", "br0", "up")]
        for h in HOSTS:
            a, b = f"bg{tag}{h[0]}a", f"bg{tag}{h[0]}b"
            steps += [("link", "add", a, "type", "veth", "peer", "name", b),
                      ("link", "set", a, "netns", ns[h]), ("link", "set", b, "netns", hub),
                      ("-n", hub, "link", "set", b, "master", "br0"), ("-n", hub, "link", "set", b, "up"),
                      ("-n", ns[h], "addr", "add", f"{HOSTS[h]}/24", "dev", a),
                      ("-n", ns[h], "link", "set", a, "up"), ("-n", ns[h], "link", "set", "lo", "up")]
        for step in steps:
            r = _ip(*step)
            assert r.returncode == 0, f"ip {' '.join(step)}: {r.stderr}"
        yield {**ns, "lan": hub, "tag": tag}
    finally:
        for name in made:
            _ip("netns", "del", name)


@pytest.fixture(scope="module")
def pki(tmp_path_factory):
    """The vehicle's CA with vehicle / ground / observer certificates, an expired ground certificate, and
    another CA's ground certificate (the same common name: only the signature differs)."""
    root = tmp_path_factory.mktemp("pki")
    good, other, expired = root / "good", root / "other", root / "expired"
    link_certs.ensure_ca(good, 30)
    link_certs.issue(good, "vehicle", [HOSTS["vehicle"]], 10)
    for role in ("ground", "observer"):
        link_certs.issue(good, role, [], 10)
    link_certs.ensure_ca(other, 30)
    link_certs.issue(other, "ground", [], 10)
    expired.mkdir(mode=0o700)
    shutil.copy(good / "ca.pem", expired / "ca.pem")
    link_certs.issue(good, "ground", [], 1, file_stem="expired",
                     not_before=dt.datetime.now(dt.UTC) - dt.timedelta(days=3))
    for ext in ("pem", "key"):
        os.replace(good / f"expired.{ext}", expired / f"ground.{ext}")
    return {"good": good, "other": other, "expired": expired}


@pytest.fixture(scope="module")
def vehicle(lan, pki, tmp_path_factory):
    """The realtime simulation graph with the ground link, in the vehicle namespace (a shared fixture)."""
    cfg = tmp_path_factory.mktemp("config")
    shutil.copytree(REPO / "config", cfg, dirs_exist_ok=True)
    gcs = yaml.safe_load((cfg / "gcs.yaml").read_text())
    gcs["vehicle"]["failsafe"].update(action="land", hold_s=1.0)  # hold 1 s, then land where lost
    (cfg / "gcs.yaml").write_text(yaml.safe_dump(gcs))
    out = tmp_path_factory.mktemp("run") / "out"
    log = open(out.parent / "vehicle.log", "w")  # noqa: SIM115 - closed in the finally below
    proc = subprocess.Popen(
        _in(lan["vehicle"], PY, "-m", "borea_ros.cli", "run", "sim", "--realtime", "--quiet",
            "--config", str(cfg), "--out", str(out), "--gcs-link", ENDPOINT, "--gcs-certs", str(pki["good"])),
        cwd=REPO, env=_env(), stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
    try:
        status = _wait_status(lan, lambda s: s.get("gcs_bridge", {}).get("ready") == "true"
                              and s.get("plant_sim", {}).get("ready") == "true", 240.0, proc)
        yield {"proc": proc, "cfg": cfg, "log": out.parent / "vehicle.log", "first": status}
    finally:
        os.killpg(proc.pid, signal.SIGINT)
        try:
            proc.wait(60)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(30)
        log.close()


# A watcher on the vehicle's own (loopback) DDS graph: the newest status values of every node, every
# guidance acknowledgement seen, and the estimated altitude, for ``seconds``.
_WATCH = r"""
import json, signal, sys, time
from borea_msgs_schema.topics import topic
from borea_ros.middleware.base import make_backend
seconds = float(sys.argv[1])
stop = [False]
signal.signal(signal.SIGINT, lambda *_: stop.__setitem__(0, True))
be = make_backend("test_watch", None)
latest, acks, z = {}, [], [None]
def on_status(msg):
    for st in msg.status:
        v = {kv.key: kv.value for kv in st.values}
        latest[st.name] = {**v, "_message": st.message, "_level": int(st.level)}
        if st.name == "guidance" and "setpoint_stamp_ns" in v:
            acks.append(v["setpoint_stamp_ns"])
def on_odom(msg):
    z[0] = msg.pose.pose.position.z
be.create_subscription(topic("/borea/status"), on_status)
be.create_subscription(topic("/borea/nav/odometry"), on_odom)
be.spin_until(lambda: bool(latest), time.monotonic() + 60.0)
print("ready", flush=True)
be.spin_until(lambda: stop[0], time.monotonic() + seconds)
be.shutdown()
print(json.dumps({"latest": latest, "acks": sorted(set(acks)), "z": z[0]}))
"""


def _watch(lan, seconds: float) -> dict:
    r = subprocess.run(_in(lan["vehicle"], PY, "-c", _WATCH, str(seconds)), cwd=REPO, env=_env(),
                       capture_output=True, text=True, timeout=seconds + 120)
    assert r.returncode == 0, r.stderr[-2000:]
    return json.loads(r.stdout.strip().splitlines()[-1])


def _wait_status(lan, done, timeout_s: float, proc=None) -> dict:
    deadline = time.monotonic() + timeout_s
    while True:
        w = _watch(lan, 2.0)
        seen = {**w["latest"], "_z": w["z"]}
        if done(seen) or time.monotonic() > deadline:
            assert done(seen), f"status never reached the expected state: {seen}"
            return seen
        if proc is not None:
            assert proc.poll() is None, "the vehicle graph died"


def _borea(lan, host: str, *args: str, timeout: float = 120.0) -> subprocess.CompletedProcess:
    return subprocess.run(_in(lan[host], PY, "-m", "borea_ros.cli", *args), cwd=REPO, env=_env(),
                          capture_output=True, text=True, timeout=timeout)


def _bridge(status: dict) -> dict:
    return status["gcs_bridge"]


# --- 1. the ground station flies -------------------------------------------------------------------------
def test_ground_station_flies_a_setpoint(lan, pki, vehicle):
    r = _borea(lan, "ground", "setpoint", "0", "0", "2", "--via", ENDPOINT, "--certs", str(pki["good"]))
    assert r.returncode == 0, r.stderr
    assert "accepted by guidance" in r.stdout
    st = _wait_status(lan, lambda s: True, 1.0)
    assert _bridge(st)["commands_forwarded"] != "0"
    # the ground station watches the climb over the link (echo of the estimate)
    deadline = time.monotonic() + 120.0
    z = 0.0
    while time.monotonic() < deadline and z < 1.8:
        e = _borea(lan, "ground", "echo", "/borea/nav/odometry", "--count", "1", "--timeout", "20",
                   "--via", ENDPOINT, "--certs", str(pki["good"]))
        assert e.returncode == 0, e.stderr
        z = yaml.safe_load(e.stdout.split("---")[0])["pose"]["pose"]["position"]["z"]
    assert z > 1.8, f"the vehicle did not climb to the ground station's setpoint (z = {z:.2f} m)"
    t = _borea(lan, "ground", "topics", "--via", ENDPOINT, "--certs", str(pki["good"]))
    assert "/borea/status" in t.stdout and "/borea/cmd/rotors" not in t.stdout  # telemetry only


# --- 2. strangers change nothing -------------------------------------------------------------------------
_STRANGER = r"""
import json, sys, time
import zenoh
from borea_msgs_schema import cdr
from borea_msgs_schema.cdr import header
from borea_msgs_schema.idl.borea_msgs import ArmCommand
from borea_ros import convert
a = json.loads(sys.argv[1])
tls = {"root_ca_certificate": a["ca"]}
if a["cert"]:
    tls.update(enable_mtls=True, connect_certificate=a["cert"], connect_private_key=a["key"])
cfg = {"mode": "client",
       "connect": {"endpoints": [a["endpoint"]], "timeout_ms": 2500, "exit_on_failure": True},
       "scouting": {"multicast": {"enabled": False}, "gossip": {"enabled": False}},
       "transport": {"link": {"tls": tls}}}
sent = sessions = 0
for attempt in range(a["attempts"]):
    try:
        s = zenoh.open(zenoh.Config.from_json5(json.dumps(cfg)))
    except zenoh.ZError:
        continue
    sessions += 1
    for i, stamp in enumerate(a["stamps"]):
        s.put(a["prefix"] + "/borea/setpoint", cdr.serialize(convert.setpoint_msg(stamp, (5.0, 5.0, 7.0))))
        s.put(a["prefix"] + "/borea/cmd/arm", cdr.serialize(ArmCommand(header=header(stamp, ""), arm=False,
                                                                        request_id=1000 + i, force=True)))
        sent += 2
        time.sleep(0.05)
    time.sleep(0.5)
    s.close()
print(json.dumps({"sessions": sessions, "sent": sent}))
"""

#: the stranger's DDS writer of the issue (shipped LAN file naming the vehicle): it must reach nothing
_DDS_STRANGER = r"""
import sys, time
from borea_msgs_schema.topics import topic
from borea_ros import convert
from borea_ros.middleware.base import make_backend
be = make_backend("stranger", None)
pub = be.create_publisher(topic("/borea/setpoint"))
be.spin_until(lambda: pub.matched_count > 0, time.monotonic() + 6.0)
print("matched", pub.matched_count)
for i in range(20):
    pub.publish(convert.setpoint_msg(int(sys.argv[1]) + i, (5.0, 5.0, 7.0)))
    be.spin_once(0.05)
be.shutdown()
"""

STRANGERS = {"no_certificate": ("good", None), "other_ca": ("other", "ground"),
             "expired": ("expired", "ground"), "observer": ("good", "observer"),
             # a certificate of the vehicle's CA whose name carries no role here (the vehicle's own, stolen)
             "no_role": ("good", "vehicle")}


@pytest.mark.parametrize("who", list(STRANGERS))
def test_strangers_change_nothing(lan, pki, vehicle, who, tmp_path):
    folder, stem = STRANGERS[who]
    before = _wait_status(lan, lambda s: "target_m" in s.get("guidance", {}), 30.0)
    stamps = [1_700_000_000_000_000_000 + 1000 * i for i in range(10)]
    # every stranger trusts the vehicle's CA (ca.pem is no secret); what it presents differs
    args = {"endpoint": ENDPOINT, "ca": str(pki["good"] / "ca.pem"),
            "cert": str(pki[folder] / f"{stem}.pem") if stem else "",
            "key": str(pki[folder] / f"{stem}.key") if stem else "",
            "prefix": "borea/vehicle", "stamps": stamps, "attempts": 2}
    watcher = subprocess.Popen(_in(lan["vehicle"], PY, "-c", _WATCH, "300"), cwd=REPO, env=_env(),
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert watcher.stdout.readline().strip() == "ready"
        r = subprocess.run(_in(lan["stranger"], PY, "-c", _STRANGER, json.dumps(args)), cwd=REPO, env=_env(),
                           capture_output=True, text=True, timeout=120)
        assert r.returncode == 0, r.stderr[-2000:]
        stranger = json.loads(r.stdout.strip().splitlines()[-1])
        if who == "no_role":
            assert stranger["sessions"] >= 1  # TLS passes: the access control gives it nothing
        elif who == "observer":
            # a valid observer certificate opens a session (it may watch) and its commands go out ...
            assert stranger["sessions"] >= 1 and stranger["sent"] >= 2 * len(stamps)
            # ... (the CLI itself says an observer certificate may watch, not command)
            o = _borea(lan, "stranger", "setpoint", "1", "1", "6", "--via", ENDPOINT, "--certs",
                       str(pki["good"]), "--identity", "observer")
            assert o.returncode == 2 and "may watch, not command" in o.stderr, o.stderr
        else:
            assert stranger["sessions"] == 0  # the TLS handshake was refused every time
            e = _borea(lan, "stranger", "setpoint", "1", "1", "6", "--via", ENDPOINT, "--certs",
                       str(pki[folder]), *(["--identity", stem] if stem else ["--identity", "none"]))
            assert e.returncode == 2 and len(e.stderr.strip().splitlines()) == 1, e.stderr  # one line
        if who == "no_certificate":  # the issue's DDS stranger: the graph is on the vehicle's loopback
            lanfile = tmp_path / "lan.xml"
            lanfile.write_text(cyclonedds_hosts_xml(HOSTS["stranger"], [HOSTS["vehicle"], HOSTS["stranger"]]))
            d = subprocess.run(_in(lan["stranger"], PY, "-c", _DDS_STRANGER, str(stamps[0] + 7)), cwd=REPO,
                               env={**_env(), "CYCLONEDDS_URI": lanfile.as_uri()}, capture_output=True,
                               text=True, timeout=120)
            assert d.returncode == 0 and "matched 0" in d.stdout, d.stdout + d.stderr[-1000:]
        time.sleep(3.0)  # the last refusals and denials reach the bridge's status
        watcher.send_signal(signal.SIGINT)
        out, err = watcher.communicate(timeout=120)
    finally:
        if watcher.poll() is None:
            watcher.kill()
            watcher.wait()
    assert watcher.returncode == 0, err[-2000:]
    w = json.loads(out.strip().splitlines()[-1])
    stranger_acks = {str(s) for s in stamps} | {str(s + 7 + i) for s in stamps[:1] for i in range(20)}
    assert not stranger_acks & set(w["acks"]), "a stranger's setpoint reached guidance"
    after = w["latest"]
    assert after["guidance"]["target_m"] == before["guidance"]["target_m"] == "0,0,2"
    assert after["plant_sim"]["armed"] == "true"  # no stranger disarmed it
    assert abs(w["z"] - 2.0) < 0.5, f"the vehicle moved: z = {w['z']:.2f} m"
    b0, b1 = _bridge(before), _bridge(after)
    assert b1["commands_forwarded"] == b0["commands_forwarded"]  # nothing of the stranger's went on
    if who == "no_role":
        assert int(b1["rejected_peers"]) > int(b0["rejected_peers"])
        assert "no role here" in b1["last_stranger"] or "denied" in b1["last_stranger"]
    elif who == "observer":
        n = int(b1["commands_denied"]) - int(b0["commands_denied"])
        assert n >= stranger["sent"], f"{n} of {stranger['sent']} denied commands counted"
        assert "denied to" in b1["last_stranger"]
        assert "denied Put on borea/vehicle/borea/setpoint to borea-observer" in vehicle["log"].read_text()
    else:
        reason = {"no_certificate": "no_certificate", "other_ca": "unknown_ca", "expired": "expired"}[who]
        assert int(b1.get(f"refused_{reason}", "0")) > int(b0.get(f"refused_{reason}", "0"))
        assert int(b1["strangers_refused"]) > int(b0["strangers_refused"])


_JUNK = r"""
import json, math, sys, time
import zenoh
from borea_msgs_schema import cdr
from borea_msgs_schema.cdr import header
from borea_msgs_schema.idl.geometry_msgs import Point, PointStamped
from borea_ros import convert
from borea_ros.gcs.zenoh_link import ground_config
from pathlib import Path
a = json.loads(sys.argv[1])
d = Path(a["certs"])
s = zenoh.open(ground_config(a["endpoint"], d / "ca.pem", d / "ground.pem", d / "ground.key", 10.0))
k = a["prefix"]
junk = [(k + "/borea/setpoint", b"\x00\x01\x00\x00garbage"),
        (k + "/borea/setpoint", cdr.serialize(convert.setpoint_msg(1, (math.nan, 0.0, 2.0)))),
        (k + "/borea/setpoint", cdr.serialize(convert.setpoint_msg(2, (1000.0, 0.0, 5.0)))),
        (k + "/borea/setpoint", cdr.serialize(PointStamped(header=header(3, "odom"),
                                                            point=Point(1.0, 1.0, 3.0)))),
        (k + "/borea/cmd/arm", b"\xff" * 7),
        (k + "/link/heartbeat", b"{not json")]
time.sleep(1.0)  # the vehicle's subscribers are known here
for key, payload in junk:
    s.put(key, payload)
    time.sleep(0.1)
time.sleep(1.0)
s.close()
print(len(junk))
"""


def test_ground_junk_is_refused_and_counted(lan, pki, vehicle):
    """A valid ground certificate does not make junk a command: malformed bytes, a NaN setpoint, one
    outside the geofence, one in another frame, a malformed arm request and a malformed heartbeat are each
    refused on the vehicle (counted, WARN) and never reach the graph; the bridge keeps running."""
    before = _wait_status(lan, lambda s: "target_m" in s.get("guidance", {}), 30.0)
    args = {"endpoint": ENDPOINT, "certs": str(pki["good"]), "prefix": "borea/vehicle"}
    r = subprocess.run(_in(lan["ground"], PY, "-c", _JUNK, json.dumps(args)), cwd=REPO, env=_env(),
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr[-2000:]
    n = int(r.stdout.strip().splitlines()[-1])
    b0 = _bridge(before)
    done = lambda s: int(_bridge(s)["commands_rejected"]) - int(b0["commands_rejected"]) >= n  # noqa: E731
    after = _wait_status(lan, done, 60.0)
    b1 = _bridge(after)
    assert int(b1["commands_rejected"]) - int(b0["commands_rejected"]) == n
    assert b1["commands_forwarded"] == b0["commands_forwarded"]
    assert after["guidance"]["target_m"] == before["guidance"]["target_m"] == "0,0,2"
    assert after["guidance"]["rejections"] == before["guidance"]["rejections"]  # none even reached guidance
    assert vehicle["proc"].poll() is None
    log = vehicle["log"].read_text()
    assert "Traceback" not in log and "/borea/setpoint refused (setpoint (1000, 0, 5) is 1000.0 m" in log


# --- 3. link loss: hold, then the failsafe; reconnect -----------------------------------------------------
def test_link_loss_holds_then_lands_and_reconnects(lan, pki, vehicle):
    gcs = subprocess.Popen(_in(lan["ground"], PY, "-m", "borea_ros.cli", "gcs", "--via", ENDPOINT,
                               "--certs", str(pki["good"]), "--duration", "400"),
                           cwd=REPO, env=_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    veth = f"bg{lan['tag']}ga"
    try:
        up = _wait_status(lan, lambda s: _bridge(s)["link"] == "up", 120.0)
        assert _bridge(up)["failsafe"] == "none"
        r = _ip("-n", lan["ground"], "link", "set", veth, "down")  # the ground station's cable
        assert r.returncode == 0, r.stderr
        # the land phase, once guidance has acknowledged its setpoint (the bridge's status can come first)
        lost = _wait_status(lan, lambda s: _bridge(s)["link"] == "lost" and _bridge(s)["failsafe"] == "land"
                            and "failsafe_delay_s" in _bridge(s), 120.0)
        assert int(_bridge(lost)["link_losses"]) >= 1
        assert float(_bridge(lost)["failsafe_delay_s"]) > 0.0  # guidance acknowledged the failsafe
        landed = _wait_status(lan, lambda s: s["_z"] is not None and s["_z"] < 0.3, 180.0)
        assert landed["guidance"]["target_m"].endswith(",0")  # a landing target where the link was lost
        r = _ip("-n", lan["ground"], "link", "set", veth, "up")
        assert r.returncode == 0, r.stderr
        back = _wait_status(lan, lambda s: _bridge(s)["link"] == "up", 180.0)
        assert int(_bridge(back)["reconnects"]) >= 1
        assert vehicle["proc"].poll() is None  # no restart
    finally:
        _ip("-n", lan["ground"], "link", "set", veth, "up")
        gcs.send_signal(signal.SIGINT)
        try:
            out, err = gcs.communicate(timeout=60)
        except subprocess.TimeoutExpired:
            gcs.kill()
            out, err = gcs.communicate()
    lines = out.splitlines()
    assert any("link up" in ln for ln in lines), out[-2000:] + err[-2000:]
    assert any("link lost" in ln for ln in lines), out[-2000:]  # the ground side saw it too
    assert lines[-1] == "link released"


# --- 4. the old multi-host DDS path is exposed ------------------------------------------------------------
_GUIDANCE_ACK = r"""
import sys, time
from borea_msgs_schema.topics import topic
from borea_ros import convert
from borea_ros.middleware.base import make_backend
be = make_backend("stranger", None)
acks = []
def on_status(msg):
    for st in msg.status:
        v = {kv.key: kv.value for kv in st.values}
        if st.name == "guidance" and v.get("setpoint_stamp_ns") == sys.argv[1]:
            acks.append(v["setpoint_result"])
be.create_subscription(topic("/borea/status"), on_status)
pub = be.create_publisher(topic("/borea/setpoint"))
deadline = time.monotonic() + 90.0
while not acks and time.monotonic() < deadline:
    if pub.matched_count:
        pub.publish(convert.setpoint_msg(int(sys.argv[1]), (0.0, 0.0, 7.0)))
    be.spin_until(lambda: bool(acks), min(deadline, time.monotonic() + 0.5))
be.shutdown()
print("stranger's setpoint:", acks[0] if acks else "no answer")
"""


def test_old_dds_multihost_path_is_exposed(lan, vehicle, tmp_path):
    """Why ``borea_ros.middleware.hosts`` files are for trusted wired benches only: DDS has no
    authentication (no DDS Security in either wheel). A guidance node bound to the LAN with a peer list of
    the vehicle and the ground station only accepts the setpoint of a stranger at an address in no peer
    list, who merely named the vehicle in its own file."""
    own = tmp_path / "vehicle-lan.xml"
    own.write_text(cyclonedds_hosts_xml(HOSTS["vehicle"], [HOSTS["vehicle"], HOSTS["ground"]]))
    theirs = tmp_path / "stranger-lan.xml"
    theirs.write_text(cyclonedds_hosts_xml(HOSTS["stranger"], [HOSTS["vehicle"], HOSTS["stranger"]]))
    domain = "77"
    node = subprocess.Popen(_in(lan["vehicle"], PY, "-m", "borea_ros.nodes.guidance", "--domain-id", domain,
                                "-p", "realtime:=true"), cwd=REPO,
                            env={**_env(), "CYCLONEDDS_URI": own.as_uri()}, stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True, start_new_session=True)
    try:
        r = subprocess.run(_in(lan["stranger"], PY, "-c", _GUIDANCE_ACK, "4242"), cwd=REPO,
                           env={**_env(), "CYCLONEDDS_URI": theirs.as_uri(), "ROS_DOMAIN_ID": domain},
                           capture_output=True, text=True, timeout=180)
    finally:
        os.killpg(node.pid, signal.SIGINT)
        node.communicate(timeout=60)
    assert r.returncode == 0, r.stderr[-2000:]
    assert "stranger's setpoint: accepted" in r.stdout, r.stdout
