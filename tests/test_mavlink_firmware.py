"""The bridge copes with real firmware (issue 19 item 3): quirks seen on stock ArduPilot and MAVSDK.

* GPS_RAW_INT ``time_usec = 0`` before a fix (ArduPilot), then UNIX-epoch time after it: no time-sync
  resyncs, stamps at the receive time / on the epoch clock's own offset;
* a stream whose every sample is implausible (a HIGHRES_IMU magnetometer 10⁶ too large): WARN within
  1 s, ERROR within 3 s on the status and in the node log, naming the sensor and the reason;
* SERVO_OUTPUT_RAW as the applied-outputs report, PWM range from config/mavlink.yaml, fallback from an
  ArduPilot heartbeat in LAND;
* a stream that flows but whose SET_MESSAGE_INTERVAL is never acknowledged: OK with one note.

Frames are built with pymavlink's message classes and parsed by our link, on a fake clock.
"""

from __future__ import annotations

import dataclasses
import logging

import numpy as np
import pytest

from borea_ros.mavlink import convert
from borea_ros.mavlink.config import load_mavlink_config
from borea_ros.mavlink.dialect import mavlink2 as m
from borea_ros.mavlink.sensor_health import SensorHealth
from borea_ros.mavlink.supervisor import (
    ERROR,
    OK,
    WARN,
    AckSeen,
    HeartbeatSeen,
    ImuSeen,
    MessagesSeen,
    SendMessageInterval,
    Supervisor,
)
from borea_sim.signals import GpsSample, MagSample
from tests.test_mavlink_inputs import Pair

CFG = load_mavlink_config()
S = 1_000_000_000
LAT, LON = 47.3977, 8.5456
EPOCH_2026_US = 1_798_000_000 * 1_000_000          # a UNIX time in 2026, µs


def gps_raw(time_usec: int, fix: int = m.GPS_FIX_TYPE_3D_FIX):
    return m.MAVLink_gps_raw_int_message(time_usec, fix, round(LAT * 1e7), round(LON * 1e7), 500_000, 80, 120,
                                         0, 0, 12, 520_000, 1500, 2500, 0, 0, 0)


def test_gps_time_zero_before_the_fix_then_epoch_time_never_resyncs():
    """ArduPilot: GPS_RAW_INT time_usec 0 until its GNSS has a time, then GNSS epoch time (µs since
    1970), while HIGHRES_IMU is on the boot clock. 25 s at 5 Hz GNSS: the boot clock never re-syncs."""
    p = Pair()
    try:
        fixes: list[tuple[int, GpsSample]] = []
        for k in range(1000):                                        # 25 s of 25 ms steps (IMU 40 Hz)
            msgs = []
            if k % 8 == 0:                                           # GNSS at 5 Hz
                t_s = k * 0.025
                msgs = [gps_raw(0, m.GPS_FIX_TYPE_NO_FIX) if t_s < 12.0
                        else gps_raw(EPOCH_2026_US + round(t_s * 1e6) - 30_000)]   # epoch, 30 ms old
            res = p.step(msgs, dt_ns=25_000_000)
            fixes += [(p.t_ns, s) for s in res.samples if isinstance(s, GpsSample)]
        st = dict(p.gnc.status().values)
        assert p.gnc.timesync.resyncs == 0 and st["bridge.timesync_resyncs"] == "0"
        assert p.gnc.epoch_sync.resyncs == 0
        assert len(fixes) >= 110                                      # the fixes were not thrown away
        before = [(t, s) for t, s in fixes if s.status < 0]
        after = [(t, s) for t, s in fixes if s.status >= 0]
        assert before and after
        for t, s in fixes:                                            # never in the future, never stale
            assert t - 100_000_000 <= s.stamp_ns <= t
        gaps = np.diff([s.stamp_ns for _, s in after])                # the GNSS spacing, kept exactly
        assert np.allclose(gaps, 0.2 * S, atol=2_000_000)
    finally:
        p.close()


def test_time_zero_is_not_set_for_every_timed_message():
    imu0 = m.MAVLink_highres_imu_message(0, *[0.0] * 13, 0, 0)
    rng0 = m.MAVLink_distance_sensor_message(0, 20, 700, 100, 0, 0, 25, 0, 0.1, 0.1, (0, 0, 0, 0), 0)
    assert convert.vehicle_time_ns(imu0) is None and convert.vehicle_time_ns(rng0) is None
    assert convert.vehicle_time_ns(gps_raw(7)) == 7_000


def _mag_x1e6(t_ns: int):
    """HIGHRES_IMU of a board whose magnetometer reads 10⁶ too large (accel/gyro fine)."""
    return m.MAVLink_highres_imu_message(t_ns // 1000, 0.0, 0.0, -9.81, 0.0, 0.0, 0.0, 0.21e6, 0.02e6, 0.43e6,
                                         0.0, 0.0, 0.0, 0.0, 0x1FF, 0)


def test_a_dead_magnetometer_is_a_warn_within_1s_then_an_error_within_3s_naming_it(caplog):
    p = Pair()
    logger = logging.getLogger("test.bridge")
    p.gnc.log = logger
    try:
        levels: list[tuple[float, int, str]] = []
        t0 = p.t_ns
        with caplog.at_level(logging.INFO, logger="test.bridge"):
            for _ in range(800):                                      # 4 s
                res = p.step([_mag_x1e6(p.t_ns)])
                assert not any(isinstance(s, MagSample) for s in res.samples)
                st = p.gnc.status()
                levels.append(((p.t_ns - t0) / S, st.level, st.message))
        first_warn = next(t for t, lv, _ in levels if lv >= WARN)
        first_error = next(t for t, lv, _ in levels if lv == ERROR)
        assert first_warn <= 1.0 and first_error <= 3.0, (first_warn, first_error)
        msg = levels[-1][2]
        assert "magnetometer" in msg and "beyond" in msg and "gauss" in msg      # sensor and reason
        assert dict(p.gnc.status().values)["sensor.magnetometer (HIGHRES_IMU mag)"] == "error"
        warns = [r for r in caplog.records if r.levelno == logging.WARNING and "magnetometer" in r.message]
        errors = [r for r in caplog.records if r.levelno == logging.ERROR and "magnetometer" in r.message]
        assert len(warns) == 1 and len(errors) == 1                  # once at each change, not per sample
        assert p.gnc.output.link_healthy                             # the IMU part still flies
        # the magnetometer recovers: one good sample clears it
        good = m.MAVLink_highres_imu_message(p.t_ns // 1000, 0.0, 0.0, -9.81, 0, 0, 0, 0.21, 0.02, 0.43,
                                             0, 0, 0, 0, 0x1FF, 0)
        p.step([good])
        p.step()
        assert p.gnc.status().level == OK, p.gnc.status().message
    finally:
        p.close()


def test_occasional_rejections_are_not_a_dead_stream():
    h = SensorHealth(0.5, 2.0)
    for k in range(1000):
        t = k * 0.005
        if k % 10 == 0:
            h.rejected("IMU", "spike", t)
        else:
            h.accepted("IMU")
        h.update(t)
    assert h.problems() == []
    h.rejected("GNSS", "off the globe", 10.0)                       # one bad frame, then the stream stops
    assert h.update(10.4) == [] and h.update(11.0) == [] and h.problems() == []
    with pytest.raises(ValueError):
        SensorHealth(2.0, 1.0)


def servo_raw(pwm, port: int = 0):
    return m.MAVLink_servo_output_raw_message(123_456, port, *pwm, *[0] * 8)


def ardupilot_heartbeat(armed: bool, mode: int):
    base = m.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | (m.MAV_MODE_FLAG_SAFETY_ARMED if armed else 0)
    return m.MAVLink_heartbeat_message(m.MAV_TYPE_QUADROTOR, m.MAV_AUTOPILOT_ARDUPILOTMEGA, base, mode,
                                       m.MAV_STATE_ACTIVE, 3)


def test_servo_output_raw_is_the_applied_outputs_report_with_the_configured_pwm_range():
    p = Pair()
    try:
        res = p.step([ardupilot_heartbeat(True, 4), servo_raw([1110, 1120, 1130, 1140, 1000, 0, 0, 0])])
        outs = [s for s in res.samples if type(s).__name__ == "BoardOutputSample"]
        assert len(outs) == 1 and not outs[0].fallback
        assert np.allclose(outs[0].normalized, [0.11, 0.12, 0.13, 0.14])
        assert outs[0].stamp_ns <= p.t_ns                               # 32-bit µs: receive time
        # ArduPilot in LAND (its own fallback): the report is the board's fallback, and says so
        res = p.step([ardupilot_heartbeat(True, CFG.servo_outputs.ardupilot_fallback_mode),
                      servo_raw([1400, 1400, 1400, 1400, 0, 0, 0, 0])])
        outs = [s for s in res.samples if type(s).__name__ == "BoardOutputSample"]
        assert outs[-1].fallback and p.gnc.board_fallback and np.allclose(outs[-1].normalized, 0.4)
        assert dict(p.gnc.status().values)["board_mode"] == "fallback"
        # another PWM range from config: u = (pwm - min) / (max - min)
        cfg = dataclasses.replace(CFG.servo_outputs, pwm_min_us=1100, pwm_max_us=1900)
        s = convert.board_outputs_from_servo_output_raw(servo_raw([1100, 1500, 1900, 2000, 0, 0, 0, 0]), 0,
                                                        cfg, False)
        assert np.allclose(s.normalized, [0.0, 0.5, 1.0, 1.0])
        # junk: a disabled channel is one line, never a traceback; another port is not ours
        with pytest.raises(ValueError, match="not motor outputs"):
            convert.board_outputs_from_servo_output_raw(servo_raw([1500, 0, 1500, 1500, 0, 0, 0, 0]), 0,
                                                        CFG.servo_outputs, False)
        assert convert.board_outputs_from_servo_output_raw(servo_raw([1500] * 8, port=1), 0,
                                                           CFG.servo_outputs, False) is None
        res = p.step([servo_raw([1500, 0, 1500, 1500, 0, 0, 0, 0])])
        assert "SERVO_OUTPUT_RAW" in p.gnc.last_rejection
    finally:
        p.close()


def test_a_generic_board_heartbeat_keeps_custom_mode_bit_0_as_the_fallback_flag():
    p = Pair()
    try:
        p.step([ardupilot_heartbeat(True, 5)])                 # LOITER = 5: bit 0 set, but not a fallback
        assert not p.gnc.board_fallback
    finally:
        p.close()


def _answer(sup: Supervisor, seen: frozenset[str], ack: bool, seconds: float = 60.0):
    """Drive the supervisor for ``seconds``; the vehicle streams ``seen`` and ACKs 511 only if ``ack``."""
    t, acks, requests, levels = 0.0, [], [], []
    while t < seconds:
        t += 0.01
        out = sup.update(t, [HeartbeatSeen(False), ImuSeen(), MessagesSeen(seen), *acks])
        asked = [a.message_name for a in out.actions if isinstance(a, SendMessageInterval)]
        requests += asked
        acks = [AckSeen(m.MAV_CMD_SET_MESSAGE_INTERVAL, m.MAV_RESULT_ACCEPTED)] * len(asked) if ack else []
        levels.append(sup.status().level)
    return requests, levels


def test_a_stream_that_flows_but_is_never_acknowledged_is_ok_with_one_note():
    sup = Supervisor(CFG.link, CFG.streams)
    names = list(CFG.streams.by_message_name())
    requests, levels = _answer(sup, frozenset(names), ack=False)
    assert max(levels) == OK                                    # never an ERROR while the data flows
    values = dict(sup.status().values)
    assert all(values[f"stream.{n}"] == "unacked" for n in names), values
    assert [requests.count(n) for n in names] == [1 + CFG.link.stream_retries] * len(names)  # then quiet
    assert len(sup.notes) == len(names) and all("never acknowledged" in n for n in sup.notes)
    # a stream that is neither acknowledged nor seen is still missing: an ERROR naming it
    sup = Supervisor(CFG.link, CFG.streams)
    _, levels = _answer(sup, frozenset(n for n in names if n != "DISTANCE_SENSOR"), ack=False)
    st = sup.status()
    assert st.level == ERROR and "DISTANCE_SENSOR missing" in st.message


def test_unacknowledged_streams_note_reaches_the_node_log_once(caplog):
    p = Pair(dataclasses.replace(CFG, link=dataclasses.replace(CFG.link, stream_retries=0,
                                                                stream_retry_s=0.05)))
    p.gnc.log = logging.getLogger("test.bridge.notes")
    try:
        with caplog.at_level(logging.INFO, logger="test.bridge.notes"):
            for _ in range(400):                                 # only HIGHRES_IMU flows, never an ACK
                p.step()
        notes = [r.message for r in caplog.records if "never acknowledged" in r.message]
        assert notes == [notes[0]] and "HIGHRES_IMU" in notes[0]
        assert dict(p.gnc.status().values)["stream.HIGHRES_IMU"] == "unacked"
    finally:
        p.close()


def _probe_bridge(domain: int, ready_file: str, seconds: float):
    """mavlink_bridge's /borea/status and /rosout; ``ready_file`` is written once an OK status came."""
    import time
    from pathlib import Path

    from borea_msgs_schema.topics import topic
    from borea_ros.middleware.base import make_backend

    status, logs = [], []
    be = make_backend("test_firmware_probe", domain)
    try:
        be.create_subscription(topic("/borea/status"), lambda a: status.extend(
            (int(s.level), s.message) for s in a.status if s.name == "mavlink_bridge"))
        be.create_subscription(topic("/rosout"), lambda r: logs.append((int(r.level), r.msg))
                               if r.name.endswith("mavlink_bridge") else None)
        deadline, end = time.monotonic() + 120.0, None
        while time.monotonic() < (end or deadline):
            be.spin_once(0.02)
            if end is None and any(lv == 0 for lv, _ in status):
                Path(ready_file).write_text("ok")
                end = time.monotonic() + seconds
    finally:
        be.shutdown()
    return status, logs


@pytest.mark.slow
def test_the_bridge_node_reports_a_dead_magnetometer_on_status_and_rosout():
    """The real bridge process against an emulator whose board reports the magnetometer 10⁶ too large
    (the ArduPilot release of issue 19): /borea/status WARN then ERROR naming it, and /rosout says so."""
    import multiprocessing

    from tests.test_bridge import Vehicle, start_bridge, stop

    domain, port = 173, 25173
    bridge = start_bridge(domain, f"udpin:127.0.0.1:{port}")
    veh = Vehicle(f"udpout:127.0.0.1:{port}")
    emit = veh.emu._emit

    def broken_mag(msg):
        if msg.get_type() == "HIGHRES_IMU" and msg.fields_updated & 0x1C0:
            msg.xmag, msg.ymag, msg.zmag = msg.xmag * 1e6, msg.ymag * 1e6, msg.zmag * 1e6
        emit(msg)

    try:
        import tempfile
        import time
        from pathlib import Path

        ready = Path(tempfile.mkdtemp()) / "ready"
        with multiprocessing.get_context("spawn").Pool(1) as pool:
            probe = pool.apply_async(_probe_bridge, (domain, str(ready), 8.0))
            deadline = time.monotonic() + 120.0
            while not ready.exists() and time.monotonic() < deadline:
                time.sleep(0.1)
            veh.emu._emit = broken_mag                         # the probe saw OK: now the sensor dies
            status, logs = probe.get(timeout=200)
    finally:
        veh.close()
        err = stop(bridge)
    assert "Traceback" not in err
    levels = [lv for lv, _ in status]
    assert 0 in levels and WARN in levels and ERROR in levels, status[-3:]
    assert levels.index(WARN) < levels.index(ERROR)
    worst = [msg for lv, msg in status if lv == ERROR][-1]
    assert "magnetometer" in worst and "gauss" in worst
    assert any(lv == 30 and "magnetometer" in msg for lv, msg in logs)      # rcl WARN on /rosout
    assert any(lv == 40 and "magnetometer" in msg for lv, msg in logs)      # rcl ERROR on /rosout


def test_scaled_imu_units_and_frames_as_pymavlink_defines_them():
    """SCALED_IMU (what a 2024 ArduPilot streams instead of HIGHRES_IMU): pymavlink's field units are mG,
    mrad/s and mgauss, body FRD; ArduPilot writes accel·1000/GRAVITY_MSS, gyro·1000 and the compass field
    (GCS_MAVLINK::send_scaled_imu). Packed and parsed by pymavlink, then converted: FLU SI units."""
    from pymavlink.dialects.v20 import ardupilotmega as ref

    assert ref.MAVLink_scaled_imu_message.fieldunits_by_name["xacc"] == "mG"
    assert ref.MAVLink_scaled_imu_message.fieldunits_by_name["xgyro"] == "mrad/s"
    assert ref.MAVLink_scaled_imu_message.fieldunits_by_name["xmag"] == "mgauss"
    mav = ref.MAVLink(None, srcSystem=1, srcComponent=1)
    wire = ref.MAVLink_scaled_imu_message(1234, 100, -200, -1000, 50, -60, 70, 210, -20, 430).pack(mav)
    msg = ref.MAVLink(None).parse_char(wire)                         # pymavlink's own decoder
    imu, mag = convert.imu_mag_from_scaled_imu(msg, 7)
    g0 = 9.80665
    np.testing.assert_allclose(imu.accel_B, [0.1 * g0, 0.2 * g0, 1.0 * g0], rtol=1e-12)    # at rest: +g up
    np.testing.assert_allclose(imu.gyro_B, [0.05, 0.06, -0.07], rtol=1e-12)               # FRD -> FLU
    np.testing.assert_allclose(mag.field_B, [210e-7, 20e-7, -430e-7], rtol=1e-12)        # mgauss -> T
    assert imu.stamp_ns == mag.stamp_ns == 7
    no_compass = ref.MAVLink_scaled_imu_message(1, 0, 0, -1000, 0, 0, 0, 0, 0, 0)
    assert convert.imu_mag_from_scaled_imu(no_compass, 0)[1] is None   # zeros = no compass, not a field
    back = convert.scaled_imu_from_samples(imu, mag, 1234)
    assert (back.xacc, back.yacc, back.zacc, back.xgyro, back.zgyro, back.xmag, back.zmag) == \
        (100, -200, -1000, 50, 70, 210, 430)


def test_scaled_imu_flies_the_gnc_only_for_the_configured_instance():
    """SCALED_IMU = instance 0 (imu_id 0): an ImuSample and a stream the supervisor sees;
    SCALED_IMU2/3 (instances 1, 2) are counted, not used."""
    p = Pair()
    try:
        ap = m.MAVLink_scaled_imu_message(1, 0, 0, -1000, 0, 0, 0, 200, 0, 400)
        imu = convert.imu_mag_from_scaled_imu(ap, 0)
        got = []
        for k in range(20):
            t_ms = 100 + 5 * k
            msgs = [convert.scaled_imu_from_samples(*imu, t_ms),
                    m.MAVLink_scaled_imu2_message(t_ms, 0, 0, -500, 0, 0, 0, 0, 0, 0)]
            got += list(p.step(msgs).samples)
        scaled = [s for s in got
                  if getattr(s, "accel_B", None) is not None and abs(s.accel_B[2] - 9.80665) < 1e-9]
        assert len(scaled) >= 15                                       # SCALED_IMU delivered (HIGHRES too)
        assert not any(getattr(s, "accel_B", None) is not None and abs(s.accel_B[2] - 4.9) < 0.1 for s in got)
        assert p.gnc.counters["other_instance"] >= 15                   # SCALED_IMU2: another IMU
        assert any(isinstance(s, MagSample) and abs(s.field_B[2] + 4e-5) < 1e-12 for s in got)
    finally:
        p.close()
