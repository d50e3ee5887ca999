"""NED/FRD ↔ ENU/FLU, MAVLink ↔ sample conversions (through real packed bytes), time sync, config, URLs."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from borea_ros.mavlink import commands, convert, frames_ned
from borea_ros.mavlink.config import NodeId, default_config_path, load_mavlink_config
from borea_ros.mavlink.dialect import mavlink2 as m
from borea_ros.mavlink.samples import BatteryStateSample, EscSample
from borea_ros.mavlink.signing import load_signing_key
from borea_ros.mavlink.timesync import TimeSync
from borea_ros.mavlink.url import parse_url
from borea_sim.config import ConfigError
from borea_sim.maths.frames import euler123_to_quat, quat_to_matrix
from borea_sim.signals import GpsSample, ImuSample, MagSample, RangeSample, RotorCommand

G = 9.80665
VEHICLE = NodeId(1, 1)


def wire(msg):
    """Pack with a real MAVLink 2 encoder and decode the bytes back (what a peer would see)."""
    tx = m.MAVLink(None, 1, 1)
    rx = m.MAVLink(None)
    out = rx.decode(bytearray(msg.pack(tx)))
    assert out.get_type() == msg.get_type()
    return out


def f32(x):
    return np.asarray(x, dtype=np.float32).astype(float)


# -- frames ---------------------------------------------------------------------------------------
def test_known_vectors():
    # north 1, east 2, down 3
    assert np.array_equal(frames_ned.ned_to_enu([1.0, 2.0, 3.0]), [2.0, 1.0, -3.0])
    assert np.array_equal(frames_ned.enu_to_ned([2.0, 1.0, -3.0]), [1.0, 2.0, 3.0])
    assert np.array_equal(frames_ned.frd_to_flu([1.0, 2.0, 3.0]), [1.0, -2.0, -3.0])
    # IMU at rest, level: accelerometer FRD (0, 0, -g) → FLU (0, 0, +g)
    assert np.array_equal(frames_ned.frd_to_flu([0.0, 0.0, -G]), [0.0, 0.0, G])


def test_vector_round_trips_and_matrices():
    rng = np.random.default_rng(1)
    for v in rng.normal(size=(200, 3)):
        assert np.array_equal(frames_ned.enu_to_ned(frames_ned.ned_to_enu(v)), v)
        assert np.array_equal(frames_ned.flu_to_frd(frames_ned.frd_to_flu(v)), v)
        assert np.allclose(frames_ned.P_ENU_NED @ v, frames_ned.ned_to_enu(v), atol=0)
    assert np.isclose(np.linalg.det(frames_ned.P_ENU_NED), 1.0)  # a rotation, not a reflection
    with pytest.raises(ValueError, match="shape"):
        frames_ned.ned_to_enu([1.0, 2.0])


def test_quaternion_conversion_matches_matrices():
    rng = np.random.default_rng(2)
    for angles in rng.uniform(-1.2, 1.2, size=(100, 3)):
        q_lb = euler123_to_quat(*angles)
        q_ned = frames_ned.quat_enu_flu_to_ned_frd(q_lb)
        R_ned_frd = frames_ned.P_ENU_NED @ quat_to_matrix(q_lb) @ frames_ned.F_FLU_FRD
        assert np.allclose(quat_to_matrix(q_ned), R_ned_frd, atol=1e-12)
        assert np.allclose(frames_ned.quat_ned_frd_to_enu_flu(q_ned), q_lb, atol=1e-12)
        # a body vector maps the same way through either chain
        v_flu = rng.normal(size=3)
        v_enu = quat_to_matrix(q_lb) @ v_flu
        v_ned = quat_to_matrix(q_ned) @ frames_ned.flu_to_frd(v_flu)
        assert np.allclose(frames_ned.ned_to_enu(v_ned), v_enu, atol=1e-12)


def test_level_north_facing_attitude():
    # body x north, level: in NED that is identity; in ENU/FLU it is yaw +90° (x axis to north = ENU y)
    q = frames_ned.quat_ned_frd_to_enu_flu([1.0, 0.0, 0.0, 0.0])
    assert np.allclose(quat_to_matrix(q) @ [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], atol=1e-15)
    assert np.allclose(quat_to_matrix(q) @ [0.0, 0.0, 1.0], [0.0, 0.0, 1.0], atol=1e-15)


# -- IMU / magnetometer --------------------------------------------------------------------------------
def test_highres_imu_round_trip_and_rest_reading():
    imu = ImuSample(1_005_000_000, np.array([0.1, -0.2, G]), np.array([0.01, 0.02, -0.03]))
    mag = MagSample(imu.stamp_ns, np.array([2.1e-5, -0.3e-5, -4.2e-5]))
    msg = wire(convert.highres_imu_from_samples(imu, mag))
    assert msg.time_usec == 1_005_000
    assert msg.zacc == pytest.approx(-G, rel=1e-7)          # FRD: "up" specific force reads negative z
    assert msg.yacc == pytest.approx(0.2, rel=1e-7)
    assert msg.xmag == pytest.approx(0.21, rel=1e-6)          # 2.1e-5 T = 0.21 G
    imu2, mag2 = convert.imu_mag_from_highres(msg, imu.stamp_ns)
    assert np.array_equal(imu2.accel_B, f32(imu.accel_B))     # exact up to the float32 of the wire
    assert np.array_equal(imu2.gyro_B, f32(imu.gyro_B))
    assert np.allclose(mag2.field_B, mag.field_B, rtol=1e-6, atol=0)
    assert imu2.stamp_ns == imu.stamp_ns


def test_highres_imu_field_flags():
    imu = ImuSample(5_000_000, np.zeros(3), np.zeros(3))
    only_imu = wire(convert.highres_imu_from_samples(imu, None))
    assert convert.imu_mag_from_highres(only_imu, 0)[1] is None
    only_mag = wire(convert.highres_imu_from_samples(None, MagSample(5_000_000, np.array([1e-5, 0, 0]))))
    i, g = convert.imu_mag_from_highres(only_mag, 0)
    assert i is None and g.field_B[0] == pytest.approx(1e-5)
    with pytest.raises(ValueError, match="stamps differ"):
        convert.highres_imu_from_samples(imu, MagSample(6_000_000, np.zeros(3)))


def test_hil_sensor_accepted():
    msg = wire(m.MAVLink_hil_sensor_message(2_000, 0.0, 0.0, -G, 0.1, 0.0, 0.0, 0.2, 0.0, 0.4, 1013.0,
                                            0.0, 0.0, 20.0, convert.IMU_FIELDS | convert.MAG_FIELDS, 0))
    imu, mag = convert.imu_mag_from_highres(msg, 7)
    assert np.allclose(imu.accel_B, [0.0, 0.0, G]) and np.allclose(imu.gyro_B, [0.1, 0.0, 0.0])
    assert np.allclose(mag.field_B, [0.2e-4, 0.0, -0.4e-4])


def test_non_finite_imu_rejected():
    msg = m.MAVLink_highres_imu_message(0, math.nan, *[0.0] * 12, convert.IMU_FIELDS, 0)
    with pytest.raises(ValueError, match="non-finite"):
        convert.imu_mag_from_highres(msg, 0)


# -- GNSS ----------------------------------------------------------------------------------------------
def test_gps_round_trip():
    s = GpsSample(3_050_000_000, 45.0625012, 7.6622987, 239.4567, 2, 0.012, 0.023)
    msg = wire(convert.gps_raw_int_from_sample(s))
    assert msg.fix_type == m.GPS_FIX_TYPE_RTK_FIXED and msg.lat == 450625012
    back = convert.gps_from_gps_raw_int(msg, s.stamp_ns)
    assert abs(back.latitude_deg - s.latitude_deg) <= 0.5e-7                  # degE7 quantisation
    assert abs(back.longitude_deg - s.longitude_deg) <= 0.5e-7
    assert back.altitude_m == pytest.approx(239.457, abs=1e-9)      # mm resolution
    assert (back.h_std_m, back.v_std_m, back.status) == (0.012, 0.023, 2)
    for status in (-1, 0, 1, 2):
        fix = wire(convert.gps_raw_int_from_sample(GpsSample(0, 1.0, 2.0, 3.0, status, 1.0, 2.0)))
        assert convert.gps_from_gps_raw_int(fix, 0).status == status


def test_gps_accuracy_fallbacks_and_hil_gps():
    # h_acc/v_acc (mm) win over eph/epv; without them eph/epv are HDOP/VDOP x 100: σ = DOP x UERE
    both = m.MAVLink_gps_raw_int_message(0, 3, 1, 2, 5000, 150, 90, 0, 0, 10, 0, 800, 1200, 0, 0, 0)
    s = convert.gps_from_gps_raw_int(wire(both), 0)
    assert (s.h_std_m, s.v_std_m) == (0.8, 1.2)
    msg = m.MAVLink_gps_raw_int_message(0, 3, 1, 2, 5000, 150, 65535, 0, 0, 10, 0, 0, 0, 0, 0, 0)
    s = convert.gps_from_gps_raw_int(wire(msg), 0, uere_m=4.0)
    assert s.h_std_m == pytest.approx(1.5 * 4.0) and math.isnan(s.v_std_m) and s.altitude_m == 5.0
    assert s.status == 0
    hil = wire(m.MAVLink_hil_gps_message(10, 6, 450000000, 76000000, 240000, 2, 4, 0, 0, 0, 0, 0, 12, 0, 0))
    h = convert.gps_from_hil_gps(hil, 1, uere_m=5.0)
    assert (h.latitude_deg, h.longitude_deg, h.altitude_m, h.h_std_m, h.v_std_m, h.status) == (
        45.0, 7.6, 240.0, 0.1, 0.2, 2)


def test_2d_fix_is_no_fix_for_navigation_and_home():
    for fix, status in ((m.GPS_FIX_TYPE_2D_FIX, -1), (m.GPS_FIX_TYPE_3D_FIX, 0), (m.GPS_FIX_TYPE_NO_FIX, -1)):
        msg = m.MAVLink_gps_raw_int_message(0, fix, 1, 2, 5000, 150, 90, 0, 0, 10, 0, 800, 1200, 0, 0, 0)
        assert convert.gps_from_gps_raw_int(wire(msg), 0).status == status


def test_one_altitude_reference_for_the_whole_flight():
    def fix(alt_mm, ell_mm, fix_type=3):
        return wire(m.MAVLink_gps_raw_int_message(0, fix_type, 1, 2, alt_mm, 100, 100, 0, 0, 10, ell_mm,
                                                  500, 800, 0, 0, 0))

    ref = convert.AltitudeReference()
    assert ref.altitude_m(fix(240_000, 0, fix_type=1)) == 240.0 and ref.reference is None  # no fix: no latch
    assert ref.altitude_m(fix(240_000, 287_500)) == 287.5 and ref.reference == "ellipsoid"
    assert ref.altitude_m(fix(241_000, 0)) == pytest.approx(288.5)   # MSL only: + the geoid separation
    msl = convert.AltitudeReference()
    assert msl.altitude_m(fix(240_000, 0)) == 240.0 and msl.reference == "msl"
    assert msl.altitude_m(fix(240_500, 288_000)) == 240.5            # stays on MSL
    fresh = convert.AltitudeReference()
    fresh.reference = "ellipsoid"
    with pytest.raises(ValueError, match="geoid separation unknown"):
        fresh.altitude_m(fix(240_000, 0))


# -- range ---------------------------------------------------------------------------------------------
def test_distance_sensor_round_trip():
    s = RangeSample(300_000_000, float(np.float32(1.23)), 0.2, 7.65, 0.35, 4e-4)
    msg = wire(convert.distance_sensor_from_sample(s))
    assert (msg.current_distance, msg.min_distance, msg.max_distance, msg.covariance) == (123, 20, 765, 4)
    assert msg.orientation == m.MAV_SENSOR_ROTATION_PITCH_270 and msg.type == m.MAV_DISTANCE_SENSOR_ULTRASOUND
    back = convert.range_from_distance_sensor(msg, s.stamp_ns)
    assert back.range_m == s.range_m and back.min_range_m == 0.2 and back.max_range_m == 7.65
    assert back.variance_m2 == pytest.approx(4e-4) and back.field_of_view_rad == pytest.approx(0.35)
    assert msg.time_boot_ms == 300


@pytest.mark.parametrize("r", [math.inf, -math.inf])
def test_distance_out_of_range_keeps_rep117(r):
    s = RangeSample(0, r, 0.2, 7.65, 0.35, math.nan)
    back = convert.range_from_distance_sensor(wire(convert.distance_sensor_from_sample(s)), 0)
    assert back.range_m == r and not back.valid and math.isnan(back.variance_m2)


def test_distance_sensor_not_down_is_ignored():
    msg = m.MAVLink_distance_sensor_message(0, 20, 765, 100, 1, 0, m.MAV_SENSOR_ROTATION_NONE, 0, 0, 0,
                                            (0, 0, 0, 0), 0)
    assert convert.range_from_distance_sensor(msg, 0) is None


# -- battery / ESC ---------------------------------------------------------------------------------------
def test_battery_round_trip_and_unknowns():
    s = BatteryStateSample(0, 11.1, 12.34, 0.456, 0.87, 31.5, (3.7, 3.7, 3.7))
    b = convert.battery_from_battery_status(wire(convert.battery_status_from_sample(s)), 9)
    assert b.voltage_V == pytest.approx(11.1) and b.cell_voltage_V == (3.7, 3.7, 3.7)
    assert (b.current_A, b.charge_consumed_Ah, b.percentage, b.temperature_C) == (12.34, 0.456, 0.87, 31.5)
    u = BatteryStateSample(0, 16.8, math.nan, math.nan, math.nan, math.nan, ())
    b = convert.battery_from_battery_status(wire(convert.battery_status_from_sample(u)), 0)
    assert b.voltage_V == 16.8 and b.cell_voltage_V == ()
    assert all(math.isnan(x) for x in (b.current_A, b.charge_consumed_Ah, b.percentage, b.temperature_C))


def test_esc_round_trip():
    s = EscSample(0, np.array([4800.0, 4810.0, 4790.0, 4805.0]), np.full(4, 11.1),
                  np.array([3.2, 3.3, 3.1, 3.25]), np.full(4, 25.0), 77)
    e = convert.esc_from_esc_telemetry(wire(convert.esc_telemetry_from_sample(s)), 5)
    assert np.array_equal(e.rpm, s.rpm) and np.allclose(e.voltage_V, 11.1)
    assert np.allclose(e.current_A, s.current_A)
    assert np.array_equal(e.temperature_C, s.temperature_C) and e.count == 77 and e.stamp_ns == 5


# -- rotor commands / commands ----------------------------------------------------------------------
def test_rotor_command_round_trip_order_and_limits():
    cmd = RotorCommand(20_000_000, np.zeros(4), np.array([0.1, 0.2, 0.3, 1.2]), True)
    msg = wire(convert.actuator_target_from_rotor(cmd, VEHICLE))
    assert msg.group_mlx == 0 and (msg.target_system, msg.target_component) == (1, 1)
    assert msg.controls[4:] == [0.0] * 4
    u = convert.rotor_normalized_from_actuator_target(msg)
    assert np.allclose(u, [0.1, 0.2, 0.3, 1.0], atol=1e-7)          # rotor k ↔ controls[k-1], clipped
    bad = m.MAVLink_set_actuator_control_target_message(0, 1, 1, 1, [0.5] * 8)
    with pytest.raises(ValueError, match="group_mlx"):
        convert.rotor_normalized_from_actuator_target(bad)
    nan = m.MAVLink_set_actuator_control_target_message(0, 0, 1, 1, [math.nan] + [0.0] * 7)
    with pytest.raises(ValueError, match="non-finite"):
        convert.rotor_normalized_from_actuator_target(nan)
    with pytest.raises(ValueError):
        convert.actuator_target_from_rotor(RotorCommand(0, np.zeros(4), np.zeros(3), True), VEHICLE)


def test_command_builders():
    c = wire(commands.arm_disarm_command(True, VEHICLE, 3))
    assert (c.command, c.param1, c.confirmation, c.target_component) == (400, 1.0, 3, 1)
    c = wire(commands.message_interval_command(105, 0.005, VEHICLE))
    assert (c.command, c.param1, c.param2) == (511, 105.0, 5000.0)
    assert commands.heartbeat_armed(wire(commands.vehicle_heartbeat(True)))
    assert not commands.heartbeat_armed(wire(commands.vehicle_heartbeat(False)))
    hb = wire(commands.gnc_heartbeat())
    assert hb.type == m.MAV_TYPE_ONBOARD_CONTROLLER and hb.autopilot == m.MAV_AUTOPILOT_INVALID


# -- time ------------------------------------------------------------------------------------------------
def test_vehicle_time_fields():
    assert convert.vehicle_time_ns(m.MAVLink_highres_imu_message(123, *[0.0] * 13, 0, 0)) == 123_000
    assert convert.vehicle_time_ns(m.MAVLink_distance_sensor_message(7, 0, 0, 0, 0, 0, 25, 0, 0, 0,
                                                                     (0, 0, 0, 0), 0)) == 7_000_000
    assert convert.vehicle_time_ns(commands.vehicle_heartbeat(False)) is None


def test_timesync_first_sample_offset():
    ts = TimeSync("first_sample_offset", 500_000_000)
    assert ts.stamp(1_000_000, 50_000_000_000) == 50_000_000_000              # offset fixed by 1st sample
    assert ts.stamp(6_000_000, 50_007_000_000) == 50_005_000_000              # vehicle spacing kept (5 ms)
    assert ts.stamp(11_000_000, 50_010_000_000) == 50_010_000_000             # faster sample tightens
    assert ts.stamp(16_000_000, 50_015_000_000) == 50_015_000_000
    assert ts.stamp_untimed(50_020_000_000) == 50_020_000_000
    assert ts.stamp(2_000_000, 60_000_000_000) == 60_000_000_000 and ts.resyncs == 1   # vehicle rebooted


def test_timesync_passthrough():
    ts = TimeSync("passthrough", 500_000_000)
    assert ts.stamp_untimed(42) == 42                                          # no offset known yet
    assert ts.stamp(5_000_000, 1_000_000_000) == 5_000_000
    assert ts.stamp_untimed(1_010_000_000) == 15_000_000                       # local → vehicle time
    with pytest.raises(ValueError):
        TimeSync("sometimes", 1)


# -- config, URL, key --------------------------------------------------------------------------------
def test_config_loads_and_rejects_bad_values(tmp_path: Path):
    cfg = load_mavlink_config()
    assert cfg.link.heartbeat_timeout_s == 3.5 and cfg.link.imu_stale_timeout_s == 0.1
    assert cfg.emulator.gnc_heartbeat_timeout_s == 2.5 and not hasattr(cfg.link, "failsafe")  # gnc.yaml's key
    text = default_config_path().read_text()
    cases = {
        "unknown key": (text.replace("  ack_retries: 3", "  ack_retries: 3\n  ack_retrys: 3"), "unknown key"),
        "range": (text.replace("ack_timeout_s: 0.5", "ack_timeout_s: -0.5"), "must be >"),
        "literal": (text.replace("policy: first_sample_offset", "policy: hover"), "must be one of"),
        "cross-check": (text.replace("  heartbeat_timeout_s: 3.5", "  heartbeat_timeout_s: 0.5"),
                        "must exceed"),
        "nan": (text.replace("blind_descent_max_s: 1.0", "blind_descent_max_s: .nan"), "finite"),
    }
    for name, (body, match) in cases.items():
        p = tmp_path / f"{name.replace(' ', '_')}.yaml"
        p.write_text(body)
        with pytest.raises(ConfigError, match=match) as info:
            load_mavlink_config(p)
        assert "\n" not in str(info.value), name


@pytest.mark.parametrize("url, kind", [
    ("udpin:127.0.0.1:14550", "udpin"), ("udp:0.0.0.0:14550", "udpin"), ("udpout:localhost:14550", "udpout"),
    ("tcp:127.0.0.1:5760", "tcp"), ("tcpin:127.0.0.1:0", "tcpin"), ("/dev/ttyUSB0,57600", "serial"),
    ("/dev/pts/3", "serial"),
])
def test_url_valid(url, kind):
    ep = parse_url(url, 115200)
    assert ep.kind == kind
    assert ep.baud == (57600 if "57600" in url else (115200 if kind == "serial" else 0))


@pytest.mark.parametrize("url", [
    "", "udpin:127.0.0.1", "udpin:127.0.0.1:99999", "udpout:127.0.0.1:0", "tcp::5760", "tcp:host:port",
    "serial:/dev/ttyUSB0", "COM3", "/dev/ttyUSB0,fast", "udpin:1.2.3.4:5:6", "http://x:1",
])
def test_url_invalid_is_one_line_value_error(url):
    with pytest.raises(ValueError) as info:
        parse_url(url, 115200)
    assert "\n" not in str(info.value)


def test_signing_key_file(tmp_path: Path):
    good = tmp_path / "k"
    good.write_bytes(bytes(range(32)))
    assert load_signing_key(good) == bytes(range(32))
    short = tmp_path / "short"
    short.write_bytes(b"x" * 31)
    with pytest.raises(ValueError, match="exactly 32 bytes, got 31"):
        load_signing_key(short)
    with pytest.raises(ValueError, match="not found"):
        load_signing_key(tmp_path / "missing")
