"""Correct inputs (issue 10 item 4): TIMESYNC with drift both ways and #139 in the vehicle's time base,
the receive-time offset following a slower vehicle clock, STATUSTEXT to the log, SYS_STATUS and
EXTENDED_SYS_STATE on the status, instance ids, the battery failsafe. Frames are built by pymavlink's
own message classes and parsed by our link."""

from __future__ import annotations

import dataclasses
import logging
import time

import numpy as np
import pytest

from borea_ros.mavlink import commands, convert
from borea_ros.mavlink.config import load_mavlink_config
from borea_ros.mavlink.dialect import mavlink2 as m
from borea_ros.mavlink.gnc_link import GncLink
from borea_ros.mavlink.link import MavLink
from borea_ros.mavlink.timesync import TimeSync, TimesyncEstimator
from borea_sim.guidance.failsafe import FailsafeMode
from borea_sim.signals import ImuSample, RotorCommand

CFG = load_mavlink_config()
S = 1_000_000_000


@pytest.mark.parametrize("drift_ppm", [+80.0, -80.0])
def test_timesync_tracks_offset_and_drift_both_ways(drift_ppm):
    rng = np.random.default_rng(3)
    est = TimesyncEstimator(max_rtt_ns=10_000_000, window=16)
    offset0 = 123_456_789_000            # vehicle booted long before us
    local = 0
    for k in range(600):                 # 10 min at 1 Hz
        local = k * S
        rtt = int(rng.uniform(0.2e6, 2e6)) if k % 7 else 50_000_000   # some round trips queue: rejected
        mid = local + rtt // 2
        vehicle_mid = mid + offset0 + int(drift_ppm * 1e-6 * mid)
        est.observe(local, vehicle_mid + int(rng.normal(0, 50e3)), local + rtt)
    truth = offset0 + int(drift_ppm * 1e-6 * local)
    assert abs(est.offset_ns(local) - truth) < 100_000                       # < 0.1 ms after 10 min
    assert est.drift_ppm == pytest.approx(drift_ppm, abs=5.0) and est.rejected > 50


def test_receive_offset_follows_a_slower_vehicle_clock_without_resync():
    latency = 1_000_000
    for ppm, leak in ((-100.0, 200.0), (+100.0, 200.0)):
        ts = TimeSync("first_sample_offset", S // 2, max_drift_ppm=leak)
        errors = []
        for k in range(72_000):          # 2 h at 10 Hz
            local = k * S // 10
            vehicle = int((local - latency) * (1 + ppm * 1e-6))
            stamp = ts.stamp(vehicle, local)
            errors.append(abs(stamp - (local - latency)))
        assert ts.resyncs == 0 and max(errors[1000:]) < 5_000_000      # within 5 ms for 2 h, no step


class Pair:
    """Our GncLink on udpin and a pymavlink-built 'vehicle' on udpout, on a shared fake clock."""

    def __init__(self, cfg=CFG, offset_ns: int = 0) -> None:
        self.t_ns = 10 * S
        self.gl = MavLink.for_gnc("udpin:127.0.0.1:0", cfg).open()
        self.vl = MavLink.for_vehicle(f"udpout:127.0.0.1:{self.gl.local_address[1]}", cfg).open()
        self.gnc = GncLink(self.gl, cfg, monotonic_ns=lambda: self.t_ns,
                           stamp_clock_ns=lambda: self.t_ns + offset_ns)
        self.vehicle_rx: list = []

    def step(self, msgs=(), dt_ns: int = 5_000_000, armed: bool = True):
        self.t_ns += dt_ns
        self.vl.send(commands.vehicle_heartbeat(armed))
        imu = ImuSample(self.t_ns, np.array([0.0, 0.0, 9.81]), np.zeros(3))
        self.vl.send(convert.highres_imu_from_samples(imu, None))
        for msg in msgs:
            self.vl.send(msg)
        time.sleep(0.002)
        res = self.gnc.poll(0.05)
        for msg in self.vl.recv(0.0):
            self.vehicle_rx.append(msg)
            if msg.get_type() == "TIMESYNC" and msg.tc1 == 0:     # the vehicle answers in its own time
                self.vl.send(m.MAVLink_timesync_message(self.t_ns, msg.ts1))
        return res

    def close(self):
        self.gl.close()
        self.vl.close()


def test_rotor_commands_are_stamped_in_the_vehicle_time_base_after_timesync():
    offset = 7 * S                        # our clock is 7 s ahead of the vehicle's
    fast = dataclasses.replace(CFG, time_sync=dataclasses.replace(CFG.time_sync, timesync_period_s=0.02))
    p = Pair(fast, offset_ns=offset)
    try:
        for _ in range(60):
            p.step()                      # TIMESYNC every 20 ms (fake clock: 5 ms a step)
        assert p.gnc.clock.ready
        assert p.gnc.clock.offset_ns(p.t_ns + offset) == pytest.approx(-offset, abs=5_000_000)
        ours = p.t_ns + offset
        assert p.gnc.send_rotors(RotorCommand(ours, np.zeros(4), np.full(4, 0.3), True))
        p.step()
        cmds = [x for x in p.vehicle_rx if x.get_type() == "SET_ACTUATOR_CONTROL_TARGET"]
        assert cmds and abs(cmds[-1].time_usec * 1000 - (ours - offset)) < 5_000_000   # vehicle time
        values = dict(p.gnc.status().values)
        assert float(values["timesync_offset_ms"]) == pytest.approx(-offset / 1e6, abs=5.0)
    finally:
        p.close()


def test_statustext_sys_status_landed_state_and_instance_ids(caplog):
    p = Pair()
    try:
        long_text = "x" * 50
        msgs = [m.MAVLink_statustext_message(m.MAV_SEVERITY_CRITICAL, b"motor 3 hot", 0, 0),
                m.MAVLink_statustext_message(m.MAV_SEVERITY_INFO, long_text.encode(), 7, 0),
                m.MAVLink_statustext_message(m.MAV_SEVERITY_INFO, b" end", 7, 1),
                m.MAVLink_sys_status_message(0b111, 0b111, 0b101, 250, 12000, 100, 80, 120, 0, 0, 0, 0, 0),
                m.MAVLink_extended_sys_state_message(0, m.MAV_LANDED_STATE_IN_AIR),
                m.MAVLink_highres_imu_message(1, 50.0, 0, -9.8, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 63, 1)]  # id 1
        with caplog.at_level(logging.INFO, logger="borea_ros.mavlink.gnc_link"):
            res = p.step(msgs)
        texts = [(r.levelno, r.getMessage()) for r in caplog.records]
        assert (logging.CRITICAL, "vehicle: motor 3 hot") in texts
        assert (logging.INFO, f"vehicle: {long_text} end") in texts            # chunks joined
        values = dict(p.gnc.status().values)
        assert values["vehicle_sensors_unhealthy"] == "0x00000002" and values["vehicle_load_pct"] == "25.0"
        assert values["landed_state"] == "in_air"
        imu = [s for s in res.samples if isinstance(s, ImuSample)]
        assert all(s.accel_B[0] == 0.0 for s in imu)                          # instance 1 never used
        assert p.gnc.counters["other_instance"] == 1
    finally:
        p.close()


def _battery(cell_v: float, remaining: int = -1):
    return m.MAVLink_battery_status_message(0, 0, 1, 2500, [round(cell_v * 1000)] * 3 + [65535] * 7, -1, -1,
                                            -1, remaining, 0, 0, (0, 0, 0, 0), 0, 0)


def test_battery_low_lands_after_the_debounce_and_stays_latched():
    cfg = dataclasses.replace(CFG, battery=dataclasses.replace(CFG.battery, debounce_s=0.5))
    p = Pair(cfg)
    try:
        for _ in range(5):
            out = p.step([_battery(3.9)]).output
        assert out.failsafe == FailsafeMode.NONE and out.vehicle_armed
        for _ in range(2):
            out = p.step([_battery(3.4)], dt_ns=300_000_000).output        # a sag: not yet (0.3 s)
            assert out.failsafe == FailsafeMode.NONE
        out = p.step([_battery(3.4)], dt_ns=300_000_000).output            # 0.6 s below: land
        assert out.failsafe == FailsafeMode.DESCEND and out.rotors_allowed
        assert "battery low" in p.gnc.status().message
        out = p.step([_battery(4.0)]).output                               # recovered voltage: still latched
        assert out.failsafe == FailsafeMode.DESCEND
        out = p.step([_battery(3.9, remaining=10)], dt_ns=600_000_000).output
        assert out.failsafe == FailsafeMode.DESCEND and "battery" in p.gnc.status().message
    finally:
        p.close()


def test_gps_raw_int_doppler_velocity_reaches_navigation_and_junk_does_not():
    """GPS_RAW_INT's ``vel``/``cog`` become a GpsVelocitySample beside the fix (ENU, its ``vel_acc``), as
    pymavlink encodes them; a fix without velocity gives none, an impossible speed is rejected and
    counted, never published."""
    from borea_sim.signals import GpsSample, GpsVelocitySample

    def fix(vel_cm_s: int, cog_cdeg: int, vel_acc_mm_s: int = 80):
        return m.MAVLink_gps_raw_int_message(1_000_000, 3, 453_000_000, 75_000_000, 120_000, 90, 130,
                                             vel_cm_s, cog_cdeg, 12, 0, 400, 600, vel_acc_mm_s, 0, 0)

    p = Pair()
    try:
        res = p.step([fix(500, 9000)])                       # 5 m/s course 090: due east
        vel = [s for s in res.samples if isinstance(s, GpsVelocitySample)]
        assert len(vel) == 1 and len([s for s in res.samples if isinstance(s, GpsSample)]) == 1
        assert vel[0].velocity_L_m_s == pytest.approx((5.0, 0.0, 0.0), abs=1e-9)
        assert vel[0].h_std_m_s == pytest.approx(0.08) and vel[0].v_std_m_s == float("inf")
        res = p.step([fix(65535, 65535)])                    # speed and course unknown: fix only
        assert not [s for s in res.samples if isinstance(s, GpsVelocitySample)]
        before = p.gnc.counters["implausible"]
        res = p.step([fix(60_000, 0)])                       # 600 m/s: beyond what a receiver reports
        assert not [s for s in res.samples if isinstance(s, GpsVelocitySample)]
        assert p.gnc.counters["implausible"] == before + 1
    finally:
        p.close()
