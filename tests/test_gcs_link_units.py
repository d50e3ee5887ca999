"""The ground link's parts without a network: shipped DDS files loopback-only, the allow-list and its
access control, certificates (modes, overwrite, rotation, expiry), Zenoh's verdict lines, the link-loss
failsafe, heartbeats, and the one-line errors of the CLI (bad certificate path, expired certificate,
unreachable vehicle, bad endpoint). The three-host behaviour is tests/test_gcs_link.py."""

from __future__ import annotations

import datetime as dt
import os
import stat
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from borea_msgs_schema.gcs_link import DOWNLINK, HEARTBEAT, LINK_ROUTES, UPLINK, access_rules, link_key
from borea_msgs_schema.topics import TOPICS
from borea_ros.cli import main as borea
from borea_ros.gcs import certs as link_certs
from borea_ros.gcs.config import LinkLossPolicy, load_gcs_config, parse_endpoint
from borea_ros.gcs.heartbeat import decode_heartbeat, encode_heartbeat
from borea_ros.gcs.zenoh_link import ZenohVerdicts
from borea_sim.supervisor.link_loss import link_loss_target

MW = Path(__file__).resolve().parent.parent / "borea_ros" / "middleware"


# --- 1. the shipped DDS configurations never leave the host ---------------------------------------------
def test_shipped_dds_files_are_loopback_only():
    ns = {"c": "https://cdds.io/config"}
    cyc = ET.parse(MW / "cyclonedds.xml").getroot()
    assert [e.get("address") for e in cyc.iterfind(".//c:NetworkInterface", ns)] == ["127.0.0.1"]
    assert cyc.find(".//c:AllowMulticast", ns).text == "false"
    assert [p.get("address") for p in cyc.iterfind(".//c:Peer", ns)] == ["localhost"]
    fns = {"f": "http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles"}
    fast = ET.parse(MW / "fastdds.xml").getroot()
    assert [a.text for a in fast.iterfind(".//f:interfaceWhiteList/f:address", fns)] == ["127.0.0.1"]
    assert fast.find(".//f:useBuiltinTransports", fns).text == "false"
    assert [a.text for a in fast.iterfind(".//f:initialPeersList//f:address", fns)] == ["127.0.0.1"]


def test_multi_host_files_say_trusted_benches_only(capsys):
    from borea_ros.middleware.hosts import main

    assert main(["cyclonedds", "192.0.2.1", "192.0.2.2"]) == 0
    out, err = capsys.readouterr()
    assert "TRUSTED WIRED BENCHES ONLY" in out and "no authentication" in err


# --- 2. the allow-list and the access control it makes ---------------------------------------------------
def test_allow_list_directions_and_roles():
    assert {r.topic for r in UPLINK} == {"/borea/setpoint", "/borea/cmd/arm", HEARTBEAT}
    assert all(r.roles == ("ground",) and r.check for r in UPLINK)
    assert {r.topic for r in DOWNLINK} == {"/borea/status", "/borea/nav/odometry", "/borea/guidance/state",
                                          "/tf", "/rosout", "/diagnostics"}
    for r in LINK_ROUTES:
        if r.graph_topic:
            assert r.topic in TOPICS
    # every uplinked graph topic is an operator's (publisher "user"): nothing internal is commandable
    assert all(TOPICS[r.topic].publisher == "user" for r in UPLINK if r.graph_topic)


def test_access_control_per_role():
    acl = access_rules("borea/v1", {"ground": ("borea-ground",), "observer": ("borea-observer",)})
    assert acl["enabled"] and acl["default_permission"] == "deny"
    rules = {r["id"]: r for r in acl["rules"]}
    by_role = {p["subjects"][0]: p["rules"] for p in acl["policies"]}
    assert set(by_role) == {"ground", "observer"}
    up = {link_key("borea/v1", r.topic) for r in UPLINK}
    ingress_puts = {role: {k for rid in ids for k in rules[rid]["key_exprs"]
                           if rules[rid]["flows"] == ["ingress"] and rules[rid]["messages"] == ["put"]}
                    for role, ids in by_role.items()}
    assert ingress_puts == {"ground": up, "observer": set()}  # an observer may put nothing on the vehicle
    assert all(r["permission"] == "allow" for r in acl["rules"])
    subjects = {s["id"]: s["cert_common_names"] for s in acl["subjects"]}
    assert subjects == {"ground": ["borea-ground"], "observer": ["borea-observer"]}
    with pytest.raises(ValueError, match="plain key expression"):
        link_key("borea/**", "/tf")


# --- 3. certificates ----------------------------------------------------------------------------------------
def test_certs_modes_overwrite_rotation_and_expiry(tmp_path):
    d = tmp_path / "certs"
    assert borea(["certs", str(d), "--vehicle-address", "192.0.2.1", "--vehicle-address", "uav.local"]) == 0
    assert stat.S_IMODE(d.stat().st_mode) == 0o700
    for stem in ("ca", "vehicle", "ground", "observer"):
        assert stat.S_IMODE((d / f"{stem}.key").stat().st_mode) == 0o600
        link_certs.check_certificate(d / f"{stem}.pem", d / "ca.pem",
                                     d / f"{stem}.key" if stem != "ca" else None)
    from borea_ros.gcs.ground_cli import _sans

    assert {"192.0.2.1", "uav.local"} <= set(_sans(link_certs.load_certificate(d / "vehicle.pem")))
    before = (d / "ground.pem").read_bytes()
    with pytest.raises(link_certs.CertError, match="exists: not overwritten"):
        link_certs.issue(d, "ground", [], 10)
    assert (d / "ground.pem").read_bytes() == before
    assert borea(["certs", str(d), "--rotate", "ground"]) == 0
    assert (d / "ground.pem.old").read_bytes() == before != (d / "ground.pem").read_bytes()
    link_certs.check_certificate(d / "ground.pem", d / "ca.pem", d / "ground.key")
    past = dt.datetime.now(dt.UTC) - dt.timedelta(days=2)
    link_certs.issue(d, "ground", [], 1, file_stem="old", not_before=past)
    with pytest.raises(link_certs.CertError, match="expired"):
        link_certs.check_certificate(d / "old.pem")
    other = tmp_path / "other"
    link_certs.ensure_ca(other, 10)
    link_certs.issue(other, "ground", [], 10)
    with pytest.raises(link_certs.CertError, match="not signed by the CA"):
        link_certs.check_certificate(other / "ground.pem", d / "ca.pem")
    with pytest.raises(link_certs.CertError, match="does not belong"):
        link_certs.check_certificate(d / "ground.pem", d / "ca.pem", d / "observer.key")
    os.chmod(d / "ground.key", 0o644)
    with pytest.raises(link_certs.CertError, match="readable by others"):
        link_certs.check_certificate(d / "ground.pem", d / "ca.pem", d / "ground.key")
    assert link_certs.role_of_common_name("borea-ground-2") == "ground"
    assert link_certs.role_of_common_name("evil") is None


def test_certs_cli_errors_are_one_line(tmp_path, capsys):
    d = tmp_path / "c"
    assert borea(["certs", str(d)]) == 2  # no vehicle address
    assert borea(["certs", str(d), "--vehicle-address", "192.0.2.1"]) == 0
    capsys.readouterr()
    assert borea(["certs", str(d), "--vehicle-address", "192.0.2.1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "not overwritten" in err[0]
    assert borea(["certs", str(d), "--vehicle-address", "192.0.2.1", "--force"]) == 0


# --- 4. the ground side's bad input: one line, exit 2, nothing sent ----------------------------------------
@pytest.fixture(scope="module")
def certs_dir(tmp_path_factory):
    d = tmp_path_factory.mktemp("gcs") / "certs"
    link_certs.ensure_ca(d, 10)
    for role in ("vehicle", "ground", "observer"):
        link_certs.issue(d, role, ["127.0.0.1"], 10)
    link_certs.issue(d, "ground", [], 1, file_stem="expired",
                     not_before=dt.datetime.now(dt.UTC) - dt.timedelta(days=3))
    return d


@pytest.mark.parametrize("args, needle", [
    (["--via", "udp/127.0.0.1:7447"], "expected tls/HOST:PORT"),
    (["--via", "tls/127.0.0.1:99999"], "outside 1..65535"),
    (["--via", "tls/127.0.0.1:7447", "--certs", "/nonexistent"], "no such certificate file"),
    (["--via", "tls/127.0.0.1:7447", "--identity", "expired"], "certificate expired"),
    (["--via", "tls/127.0.0.1:9", "--identity", "ground"], "unreachable"),
    (["--via", "/nonexistent.yaml"], "neither tls/HOST:PORT nor a ground-link YAML file"),
])
def test_ground_side_bad_input_is_one_line(certs_dir, capsys, args, needle):
    full = [*args] if "--certs" in args else [*args, "--certs", str(certs_dir)]
    for cmd in (["setpoint", "0", "0", "2"], ["arm"], ["echo", "/borea/status", "--count", "1"]):
        assert borea([*cmd, *full]) in (1, 2)
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and needle in err[0], err


def test_ground_link_file_via(certs_dir, tmp_path, capsys):
    f = tmp_path / "ground.yaml"
    f.write_text(f"endpoint: tls/127.0.0.1:9\ncerts_dir: {certs_dir}\nidentity: observer\n")
    assert borea(["setpoint", "0", "0", "2", "--via", str(f)]) == 2
    assert "unreachable" in capsys.readouterr().err
    assert parse_endpoint("tls/[::1]:7000", 7447) == ("::1", 7000)
    assert parse_endpoint("tls/uav.local", 7447) == ("uav.local", 7447)


# --- 5. Zenoh's verdicts (Zenoh 1.10 line formats) --------------------------------------------------------
_CN = "Interface(lo)+CertCommonName(borea-observer)+Transport(Tls)+abc"
_PRE = ("2026-12-25T11:38:50.518838Z TRACE  rx-1 ThreadId(11) "
        "zenoh::net::routing::interceptor::access_control: ")
LINES = [
    *(f"{_PRE}abc on {_CN} is unauthorized to {k} on borea/vehicle/borea/status"
      for k in ("Query (ingress)", "Reply (ingress)", "Put (ingress)", "Delete (ingress)",
                "Declare/Undeclare Queryable (ingress)", "Put (egress)")),  # a declaration's evaluation burst
    *(f"{_PRE}abc on {_CN} is unauthorized to Put (ingress) on borea/vehicle/borea/setpoint",) * 3,
    # a ground role's burst on a key it may put on: Put is allowed (not logged as denied), Delete is not
    *(f"{_PRE}abc on {_CN} is unauthorized to {k} on borea/vehicle/borea/cmd/arm"
      for k in ("Query (ingress)", "Reply (ingress)", "Delete (ingress)")),
    f"{_PRE}Using cached result: abc is authorized to Put (egress) on borea/vehicle/borea/status",
    "\x1b[2m2026-12-25T11:23:18Z\x1b[0m \x1b[33m WARN\x1b[0m acc-0 ThreadId(05) "
    "\x1b[2mzenoh_link_tls::unicast\x1b[0m\x1b[2m:\x1b[0m invalid peer certificate: certificate expired: "
    "verification time 1 (UNIX). Hint: x",
    "2026-12-25T11:23:21Z  WARN acc-0 ThreadId(05) zenoh_link_tls::unicast: peer sent no certificates. "
    "Hint: x",
    "2026-12-25T11:23:21Z  WARN acc-0 ThreadId(05) zenoh_link_tls::unicast: invalid peer certificate: "
    "BadSignature. Hint: increase the system open file limit.",
]


def test_zenoh_verdict_lines_become_counts():
    v = object.__new__(ZenohVerdicts)
    v._prev, denied, refused = (None, ""), [], []
    v.on_denied, v.on_refused = (lambda *a: denied.append(a)), (lambda *a: refused.append(a))
    r, w = os.pipe()
    v._out = w
    for line in LINES:
        v._line(line.encode())
    os.close(w)
    passed = os.read(r, 65536)
    os.close(r)
    assert denied == [("borea-observer", "borea/vehicle/borea/setpoint", "Put")] * 3
    assert [k for k, _ in refused] == ["expired", "no_certificate", "unknown_ca"]
    assert refused[1][1] == "peer sent no certificates"
    assert passed == b""  # verdicts are counted, not printed


# --- 6. the link-loss failsafe and the heartbeat ------------------------------------------------------------
def test_link_loss_target_hold_then_action():
    pol = LinkLossPolicy(action="land", hold_s=2.0, return_radius_m=1.0, return_min_altitude_m=3.0)
    onset = (10.0, -4.0, 6.0)
    assert link_loss_target(pol, 0.0, onset, onset) == ("hold", onset)
    assert link_loss_target(pol, 2.5, onset, onset) == ("land", (10.0, -4.0, 0.0))
    ret = LinkLossPolicy(action="return", hold_s=0.0, return_radius_m=1.0, return_min_altitude_m=8.0)
    assert link_loss_target(ret, 0.1, onset, onset) == ("return", (0.0, 0.0, 8.0))
    assert link_loss_target(ret, 9.0, onset, (0.5, 0.2, 8.0)) == ("land", (0.0, 0.0, 0.0))
    hold = LinkLossPolicy(action="hold", hold_s=0.0, return_radius_m=1.0, return_min_altitude_m=0.0)
    assert link_loss_target(hold, 99.0, onset, (1.0, 1.0, 1.0)) == ("hold", onset)
    assert load_gcs_config().vehicle.failsafe.action in ("hold", "land", "return")


def test_heartbeat_round_trip_and_junk():
    hb = decode_heartbeat(encode_heartbeat(7, 123))
    assert (hb.seq, hb.sent_ns, hb.mode) == (7, 123, "supervise")
    assert decode_heartbeat(encode_heartbeat(8, 1, release=True)).mode == "release"
    for junk in (b"\xff\x00", b"[]", b'{"seq": -1, "sent_ns": 0, "mode": "supervise"}',
                 b'{"seq": 1, "sent_ns": 0, "mode": "takeover"}', b"x" * 300):
        with pytest.raises(ValueError):
            decode_heartbeat(junk)
