"""A scripted flight board for benchmarks and tests, optionally flooding its own link with junk.

``python -m borea_tools.harness.fakeboard --url URL --seconds S --out FILE.json [--flood-bps B]
[--spoof-from HOST]`` runs in its own process (so its pacing does not share the measuring process'
interpreter). It sends an armed HEARTBEAT at 1 Hz and HIGHRES_IMU at the stream rate (200 Hz) with
the sequence number in ``xacc`` (``IMU_SEQ_SCALE``), answers every COMMAND_LONG with ACCEPTED, and
records the receive time of every #139 by the sequence number in ``controls[0]`` (``CMD_SEQ_SCALE``).

``--flood-bps B`` adds B bytes/s of hostile input *on the same socket* (so it passes the address pin):
random bytes, ``0xFE`` runs, ``0xFD`` runs, valid-CRC frames under the vehicle's ids with absurd
values (acceleration 1e30 m/s², latitude 91°) and, every tenth IMU frame, 200 random bytes glued in
front of the genuine frame in one datagram (the framer must resynchronise). ``--spoof-from HOST``
sends a second share of the flood from another address (e.g. 127.0.0.2): disarming heartbeats, an
ARM command, armed ACKs and absurd IMU under the vehicle's ids — none may have any effect.

Flood and spoofer start ``HOSTILE_AFTER_S`` after the bridge first answered the board (a ``udpin``
bridge answers only the address it pinned), so every hostile frame arrives after the board was pinned
and the bridge's counters can be checked exactly. The JSON written
at the end: ``imu_sent`` {seq: ns}, ``cmd_rx`` {seq: ns}, ``absurd_sent`` (valid frames with absurd
values from the vehicle's address), ``junk_sent`` (bytes belonging to no frame), ``flood_bytes``,
``flood_s``, ``spoof_frames``.
"""

from __future__ import annotations

import argparse
import json
import socket
import sys
import time
from typing import Any

import numpy as np

from borea_ros.mavlink import commands, convert
from borea_ros.mavlink.config import load_mavlink_config
from borea_ros.mavlink.dialect import mavlink2 as m
from borea_ros.mavlink.link import MavLink
from borea_ros.mavlink.transport import wait_readable
from borea_sim.signals import ImuSample

__all__ = ["CMD_SEQ_SCALE", "HOSTILE_AFTER_S", "IMU_SEQ_SCALE", "main", "run"]

IMU_SEQ_SCALE = 1e-3   # xacc = seq * scale (m/s^2): exact through float32 for seq < 10^4
CMD_SEQ_SCALE = 1e-4   # normalized[0] = seq * scale, in [0, 1) for seq < 10^4
_JUNK_DATAGRAM = 1400  # bytes per junk datagram (an Ethernet-sized datagram)
_GLUE_EVERY = 10       # every 10th IMU frame has junk glued in front of it
HOSTILE_AFTER_S = 1.0  # flood and spoofer start this long after the bridge first answered (it pinned us)


def _absurd_frames(link: MavLink, n: int) -> list[bytes]:
    """Valid-CRC frames under the vehicle's ids carrying values no sensor reports."""
    out = []
    for k in range(n):
        if k % 2 == 0:
            msg = m.MAVLink_highres_imu_message(k, 1e30, 0.0, -9.8, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 63, 0)
        else:
            msg = m.MAVLink_gps_raw_int_message(k, 3, 910_000_000, 76_623_000, 240_000, 100, 100, 0, 0, 12,
                                                240_000, 10, 20, 0, 0, 0)
        out.append(link.pack(msg))
    return out


def _junk_pool(rng: np.random.Generator, absurd: list[bytes]) -> list[tuple[bytes, int]]:
    """(datagram, number of absurd frames in it) cycled through by the flood."""
    pool: list[tuple[bytes, int]] = []
    for k in range(32):
        kind = k % 4
        if kind == 0:
            pool.append((rng.integers(0, 256, _JUNK_DATAGRAM, dtype=np.uint8).tobytes(), 0))
        elif kind == 1:
            pool.append((b"\xfe" * _JUNK_DATAGRAM, 0))
        elif kind == 2:
            pool.append((b"\xfd" * _JUNK_DATAGRAM, 0))
        else:
            frames = absurd[(k * 19) % len(absurd):][:19]
            pool.append((b"".join(frames), len(frames)))
    return pool


def _spoof_pool(cfg: Any) -> list[bytes]:
    """Frames a second peer sends under the vehicle's ids, unsigned."""
    spoof = MavLink("udpout:127.0.0.1:9", own=cfg.vehicle, peer=cfg.gnc, params=cfg.link, signing=cfg.signing,
                    link_id=9)
    msgs = [commands.vehicle_heartbeat(False), commands.arm_disarm_command(True, cfg.gnc, 0),
            commands.command_ack(m.MAV_CMD_COMPONENT_ARM_DISARM, m.MAV_RESULT_ACCEPTED, cfg.gnc),
            m.MAVLink_highres_imu_message(1, 1e30, 0.0, -9.8, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 63, 0),
            convert.highres_imu_from_samples(ImuSample(5_000_000, np.array([50.0, 0.0, 0.0]), np.zeros(3)),
                                             None)]
    return [spoof.pack(x) for x in msgs]


def run(url: str, seconds: float, flood_bps: float = 0.0, spoof_from: str | None = None,
        signing_key: bytes | None = None, seed: int = 0) -> dict[str, Any]:
    """Play the board for ``seconds``; returns the record described in the module docstring."""
    cfg = load_mavlink_config()
    link = MavLink.for_vehicle(url, cfg, signing_key).open()
    rng = np.random.default_rng(seed)
    pool = _junk_pool(rng, _absurd_frames(link, 64)) if flood_bps > 0 else []
    spoof_sock = spoof_frames = None
    if spoof_from:
        spoof_sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        spoof_sock.bind((spoof_from, 0))
        spoof_frames = _spoof_pool(cfg)
    dest = (link.endpoint.host, link.endpoint.port)
    period = cfg.streams.imu_s
    hb_every = round(cfg.emulator.heartbeat_period_s / period)
    imu_sent: dict[int, int] = {}
    cmd_rx: dict[int, int] = {}
    absurd_sent = flood_bytes = junk_sent = n_spoof = 0
    heard, t_heard = False, 0.0
    t_budget = time.perf_counter()
    budget = 0.0
    j = 0
    t0 = time.perf_counter()
    k = 0
    while time.perf_counter() - t0 < seconds:
        if k % hb_every == 0:
            link.send(commands.vehicle_heartbeat(True))
        # the bridge answers only the address it pinned: once it answered us, we are the pinned board
        hostile = heard and time.perf_counter() - t_heard >= HOSTILE_AFTER_S
        imu = ImuSample(k * round(period * 1e9), np.array([k * IMU_SEQ_SCALE, 0.0, 9.81]), np.zeros(3))
        frame = link.pack(convert.highres_imu_from_samples(imu, None))
        glue = b""
        if pool and hostile and k % _GLUE_EVERY == _GLUE_EVERY - 1:
            glue = rng.integers(0, 256, 200, dtype=np.uint8).tobytes()
        imu_sent[k] = time.time_ns()
        if link.send_raw(glue + frame) and glue:
            flood_bytes += len(glue)
            junk_sent += len(glue)
        now = time.perf_counter()
        budget += flood_bps * (now - t_budget) if hostile else 0.0   # wall time: the rate holds when late
        t_budget = now
        while pool and budget >= _JUNK_DATAGRAM:
            data, n_absurd = pool[j % len(pool)]
            j += 1
            if link.send_raw(data):
                absurd_sent += n_absurd
                junk_sent += 0 if n_absurd else len(data)
                flood_bytes += len(data)
            budget -= len(data)
        if spoof_sock is not None and spoof_frames and hostile:
            for f in spoof_frames:
                spoof_sock.sendto(f, dest)
            n_spoof += len(spoof_frames)
        k += 1
        while (left := t0 + k * period - time.perf_counter()) > 0.0:
            wait_readable(link.filenos(), left)
            for msg in link.recv(0.0):
                if not heard:
                    heard, t_heard = True, time.perf_counter()
                kind = msg.get_type()
                if kind == "SET_ACTUATOR_CONTROL_TARGET":
                    seq = round(float(msg.controls[0]) / CMD_SEQ_SCALE)
                    cmd_rx.setdefault(seq, time.time_ns())
                elif kind == "COMMAND_LONG":
                    link.send(commands.command_ack(int(msg.command), m.MAV_RESULT_ACCEPTED, cfg.gnc))
    link.close()
    if spoof_sock is not None:
        spoof_sock.close()
    return {"imu_sent": imu_sent, "cmd_rx": cmd_rx, "absurd_sent": absurd_sent, "flood_bytes": flood_bytes,
            "junk_sent": junk_sent, "spoof_frames": n_spoof,
            "flood_s": max(0.0, time.perf_counter() - t_heard - HOSTILE_AFTER_S) if heard else 0.0,
            "seconds": time.perf_counter() - t0, "link": link.counters}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m borea_tools.harness.fakeboard")
    p.add_argument("--url", required=True)
    p.add_argument("--seconds", type=float, required=True)
    p.add_argument("--out", required=True)
    p.add_argument("--flood-bps", type=float, default=0.0)
    p.add_argument("--spoof-from", default=None)
    p.add_argument("--signing-key", default=None)
    a = p.parse_args(argv)
    key = None
    if a.signing_key:
        from borea_ros.mavlink.signing import load_signing_key

        key = load_signing_key(a.signing_key)
    rec = run(a.url, a.seconds, a.flood_bps, a.spoof_from, key)
    with open(a.out, "w") as f:
        json.dump(rec, f)
    return 0


if __name__ == "__main__":
    sys.exit(main())
