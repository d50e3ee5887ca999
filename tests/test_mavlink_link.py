"""MavLink on real loopback UDP/TCP and a pty pair: exchange, signing, replay, garbage, filtering, fuzz."""

from __future__ import annotations

import math
import os
import time

import numpy as np
import pytest

from borea_ros.mavlink import commands, convert
from borea_ros.mavlink.config import NodeId, load_mavlink_config
from borea_ros.mavlink.dialect import mavlink2 as m
from borea_ros.mavlink.framer import Framer
from borea_ros.mavlink.link import COUNTER_KEYS, MavLink
from borea_ros.mavlink.transport import LinkOpenError
from borea_sim.signals import ImuSample
from borea_tools.bench.mavlink import run_bench

CFG = load_mavlink_config()
KEY = bytes(range(32))
OTHER_KEY = bytes(range(1, 33))
WAIT_S = 1.0


def udp_pair(gnc_key=None, vehicle_key=None):
    gnc = MavLink.for_gnc("udpin:127.0.0.1:0", CFG, gnc_key).open()
    port = gnc.local_address[1]
    vehicle = MavLink.for_vehicle(f"udpout:127.0.0.1:{port}", CFG, vehicle_key).open()
    return gnc, vehicle


def recv_until(link, n, timeout_s=WAIT_S):
    out, deadline = [], time.monotonic() + timeout_s
    while len(out) < n and time.monotonic() < deadline:
        out += link.recv(0.05)
    return out


def decode(frame):
    """pymavlink's decode of one framed RawFrame (the independent check of our framing)."""
    return m.MAVLink(None).decode(bytearray(frame.data))


def imu_msg(t_ns=5_000_000, z=9.81):
    return convert.highres_imu_from_samples(ImuSample(t_ns, np.array([0.0, 0.0, z]), np.zeros(3)), None)


@pytest.fixture
def pair():
    gnc, vehicle = udp_pair()
    yield gnc, vehicle
    gnc.close()
    vehicle.close()


def test_constructor_does_not_open_and_bad_url_is_value_error():
    link = MavLink.for_gnc("udpin:127.0.0.1:0", CFG)
    assert not link.is_open and link.local_address is None
    with pytest.raises(RuntimeError, match="not open"):
        link.recv()
    with pytest.raises(ValueError, match="unsupported MAVLink URL"):
        MavLink.for_gnc("bogus://x", CFG)
    with pytest.raises(LinkOpenError, match="cannot open serial device"):
        MavLink.for_gnc("/dev/does-not-exist,57600", CFG).open()
    with pytest.raises(ValueError, match="unsupported baud"):
        MavLink.for_gnc("/dev/ttyS0,12345", CFG)
    assert set(link.counters) == set(COUNTER_KEYS)


def test_udp_heartbeat_exchange(pair):
    gnc, vehicle = pair
    assert not gnc.send(commands.gnc_heartbeat())           # udpin: no peer known yet → not sent, counted
    assert gnc.counters["tx_failed"] == 1
    vehicle.send(commands.vehicle_heartbeat(armed=True))
    got = recv_until(gnc, 1)
    assert [x.get_type() for x in got] == ["HEARTBEAT"]
    assert commands.heartbeat_armed(got[0])
    hdr = got[0].get_header()
    assert (hdr.srcSystem, hdr.srcComponent) == (1, 1)
    assert gnc.send(commands.gnc_heartbeat())                 # now replies go to the learned peer
    back = recv_until(vehicle, 1)
    assert back[0].get_header().srcComponent == 191 and back[0].type == m.MAV_TYPE_ONBOARD_CONTROLLER
    assert gnc.counters["accepted"] == 1 and vehicle.counters["accepted"] == 1
    assert gnc.recv(0.0) == []                                # nothing left, poll returns at once


def test_tcp_stream_byte_by_byte():
    server = MavLink.for_vehicle("tcpin:127.0.0.1:0", CFG).open()
    port = server.local_address[1]
    client = MavLink.for_gnc(f"tcp:127.0.0.1:{port}", CFG).open()
    try:
        client.send(commands.gnc_heartbeat())
        assert [x.get_type() for x in recv_until(server, 1)] == ["HEARTBEAT"]
        data = server.pack(imu_msg()) + server.pack(commands.vehicle_heartbeat(False))
        for b in data:                                        # a stream may split frames anywhere
            server.send_raw(bytes([b]))
        got = recv_until(client, 2)
        assert [x.get_type() for x in got] == ["HIGHRES_IMU", "HEARTBEAT"]
        assert client.counters["bad_data"] == 0
    finally:
        client.close()
        server.close()


def test_tcp_client_reconnects_after_the_server_restarts():
    import dataclasses

    cfg = dataclasses.replace(CFG, link=dataclasses.replace(CFG.link, reconnect_period_s=0.05))
    server = MavLink.for_vehicle("tcpin:127.0.0.1:0", cfg).open()
    port = server.local_address[1]
    client = MavLink.for_gnc(f"tcp:127.0.0.1:{port}", cfg).open()
    try:
        server.close()                                         # the vehicle reboots
        deadline = time.monotonic() + WAIT_S
        while client._transport.disconnects == 0 and time.monotonic() < deadline:
            client.recv(0.02)
        server = MavLink.for_vehicle(f"tcpin:127.0.0.1:{port}", cfg).open()
        got, deadline = [], time.monotonic() + 2 * WAIT_S
        while not got and time.monotonic() < deadline:
            client.send(commands.gnc_heartbeat())              # lazily reconnects, never blocks
            got = server.recv(0.05)
        assert [x.get_type() for x in got][:1] == ["HEARTBEAT"] and client._transport.disconnects == 1
    finally:
        client.close()
        server.close()


def test_serial_through_pty_with_independent_parser():
    master, slave = os.openpty()
    link = MavLink.for_gnc(f"{os.ttyname(slave)},115200", CFG).open()
    peer = m.MAVLink(None, 1, 1)                             # pymavlink's own encoder/parser on the master
    peer.robust_parsing = True
    try:
        os.write(master, m.MAVLink_heartbeat_message(2, 0, 128, 0, 4, 3).pack(peer))
        got = recv_until(link, 1)
        assert got and commands.heartbeat_armed(got[0])
        link.send(commands.arm_disarm_command(True, CFG.vehicle, 0))
        time.sleep(0.05)
        msgs = peer.parse_buffer(os.read(master, 4096)) or []
        assert [x.get_type() for x in msgs] == ["COMMAND_LONG"]
        assert (msgs[0].command, msgs[0].param1, msgs[0].target_component) == (400, 1.0, 1)
    finally:
        link.close()
        os.close(master)
        os.close(slave)


# -- signing ------------------------------------------------------------------------------------------
def test_signed_link_works_and_pymavlink_verifies_our_signature():
    gnc, vehicle = udp_pair(KEY, KEY)
    try:
        data = vehicle.pack(commands.vehicle_heartbeat(False))
        assert data[2] & m.MAVLINK_IFLAG_SIGNED and len(data) == 12 + 9 + 13
        checker = m.MAVLink(None)
        checker.signing.secret_key = KEY                      # pymavlink's own verifier
        assert checker.decode(bytearray(data)).get_type() == "HEARTBEAT"
        assert checker.signing.goodsig_count == 1
        vehicle.send_raw(data)
        assert len(recv_until(gnc, 1)) == 1
        assert gnc.send(commands.gnc_heartbeat())
        assert len(recv_until(vehicle, 1)) == 1
        assert gnc.counters["accepted"] == 1 and gnc.counters["bad_signature"] == 0
    finally:
        gnc.close()
        vehicle.close()


def test_wrong_key_and_unsigned_are_dropped_and_counted():
    gnc, wrong = udp_pair(KEY, OTHER_KEY)
    unsigned = MavLink.for_vehicle(f"udpout:127.0.0.1:{gnc.local_address[1]}", CFG).open()
    try:
        for _ in range(5):
            wrong.send(commands.vehicle_heartbeat(True))
            unsigned.send(commands.vehicle_heartbeat(True))
        time.sleep(0.05)
        assert gnc.recv(0.2) == []
        assert gnc.counters["bad_signature"] == 5 and gnc.counters["unsigned"] == 5
        assert gnc.counters["accepted"] == 0
    finally:
        for link in (gnc, wrong, unsigned):
            link.close()


def test_replay_and_forged_future_timestamp():
    gnc, vehicle = udp_pair(KEY, KEY)
    try:
        first = vehicle.pack(commands.vehicle_heartbeat(False))
        vehicle.send_raw(first)
        assert len(recv_until(gnc, 1)) == 1
        vehicle.send_raw(first)                               # exact replay
        time.sleep(0.02)
        assert gnc.recv(0.1) == [] and gnc.counters["replayed"] == 1
        # forge: same frame, timestamp pushed far into the future, signature cannot be made without KEY
        forged = bytearray(vehicle.pack(commands.vehicle_heartbeat(True)))
        forged[-12:-6] = (2**47).to_bytes(6, "little")
        vehicle.send_raw(bytes(forged))
        vehicle.send(commands.vehicle_heartbeat(False))       # a genuine frame right after
        got = recv_until(gnc, 1)
        assert len(got) == 1 and not commands.heartbeat_armed(got[0])
        assert gnc.counters["bad_signature"] == 1              # the forgery did not poison the stream
    finally:
        gnc.close()
        vehicle.close()


# -- garbage, truncation, fuzz ------------------------------------------------------------------------
def test_garbage_and_truncated_datagrams_do_not_swallow_good_frames(pair):
    gnc, vehicle = pair
    vehicle.send(commands.vehicle_heartbeat(False))           # pins the vehicle's address
    assert [x.get_type() for x in recv_until(gnc, 1)] == ["HEARTBEAT"]
    rng = np.random.default_rng(7)
    n_good = 50
    for i in range(n_good):
        vehicle.send_raw(rng.integers(0, 256, int(rng.integers(1, 300))).astype(np.uint8).tobytes())
        frame = vehicle.pack(imu_msg(5_000_000 * (i + 1)))
        vehicle.send_raw(frame[: int(rng.integers(1, len(frame)))])   # truncated datagram
        vehicle.send_raw(b"\xfd" + bytes([250]) + b"\x00" * 3)         # a header claiming 250 bytes
        vehicle.send(imu_msg(5_000_000 * (i + 1)))
    got = recv_until(gnc, n_good, 2.0)
    assert len(got) == n_good and all(x.get_type() == "HIGHRES_IMU" for x in got)
    c = gnc.counters
    assert c["truncated"] >= n_good and c["bad_data"] >= n_good and c["accepted"] == n_good + 1


def test_one_datagram_junk_then_good_frames_resynchronises():
    counters = dict.fromkeys(COUNTER_KEYS, 0)
    tx = m.MAVLink(None, 1, 1)
    good = imu_msg().pack(tx)
    hb = commands.vehicle_heartbeat(False).pack(tx)
    datagram = b"\xfd\xf0\x00" + b"\x01" * 7 + good + good[:20] + hb     # fake header, good, truncated, good
    frames = Framer(counters).feed_datagram(datagram)
    assert [decode(f).get_type() for f in frames] == ["HIGHRES_IMU", "HEARTBEAT"]
    ref = m.MAVLink(None)
    ref.robust_parsing = True
    ref_types = [x.get_type() for x in ref.parse_buffer(datagram) or []]
    assert "HEARTBEAT" not in ref_types and "HIGHRES_IMU" not in ref_types  # pymavlink's parser loses both


def test_fuzz_random_bytes_datagram_and_stream():
    rng = np.random.default_rng(12345)
    tx = m.MAVLink(None, 1, 1)
    counters = dict.fromkeys(COUNTER_KEYS, 0)
    framer = Framer(counters)
    for _ in range(3000):
        framer.feed_datagram(rng.integers(0, 256, int(rng.integers(0, 400))).astype(np.uint8).tobytes())
    # a byte stream: good frames with random junk (rich in start markers) between them, random chunking
    frames = [imu_msg(5_000_000 * k).pack(tx) for k in range(1, 301)]
    stream = bytearray()
    for f in frames:
        junk = rng.integers(0, 256, int(rng.integers(0, 40))).astype(np.uint8)
        junk[rng.random(junk.size) < 0.2] = 0xFD
        stream += junk.tobytes() + f
    stream_framer = Framer(counters)
    got, pos = [], 0
    while pos < len(stream):
        n = int(rng.integers(1, 120))
        got += stream_framer.feed_stream(bytes(stream[pos:pos + n]))
        pos += n
    assert [decode(g).time_usec for g in got] == [5_000 * k for k in range(1, 301)]
    assert counters["bad_data"] > 0


# -- filtering -------------------------------------------------------------------------------------------
def test_other_system_and_other_target_are_ignored(pair):
    gnc, vehicle = pair
    port = gnc.local_address[1]
    stranger = MavLink(f"udpout:127.0.0.1:{port}", own=NodeId(7, 1), peer=CFG.gnc,
                       params=CFG.link, signing=CFG.signing, link_id=0).open()
    try:
        stranger.send(commands.vehicle_heartbeat(True))
        vehicle.send(commands.vehicle_heartbeat(False))
        vehicle.send(m.MAVLink_command_ack_message(400, 0, 0, 0, 42, 191))   # addressed to system 42
        got = recv_until(gnc, 1)
        time.sleep(0.02)
        got += gnc.recv(0.05)
        assert [x.get_type() for x in got] == ["HEARTBEAT"] and not commands.heartbeat_armed(got[0])
        assert gnc.counters["foreign_source"] == 1 and gnc.counters["not_for_us"] == 1
    finally:
        stranger.close()


def test_measured_costs_are_sane():
    figures = run_bench(n_frames=600, n_pings=100)
    assert figures["frames_received"] == 600
    # figures, not limits (they go to `borea bench`): measured, positive and finite
    for key in ("recv_decode_us", "encode_send_us", "latency_median_us"):
        assert 0 < figures[key] < math.inf, key
