"""GNSS Doppler velocity (issue 17): the receiver model, its message and MAVLink inputs, and what navigation
makes of it — the velocity-aided attitude that survives sustained acceleration, and the pre-flight alignment
at rest (``NavEstimate.aligned``)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from rosbags.typesys import Stores, get_typestore

from borea_ros import convert
from borea_ros.mavlink import convert as mconvert
from borea_ros.mavlink.dialect import mavlink2 as m
from borea_sim.maths.frames import euler123_to_quat
from borea_sim.mission.flight_log import COLUMNS
from borea_sim.mission.scenario import load_scenario
from borea_sim.sensors.gps import CEP_PER_SIGMA, Gps
from borea_sim.sensors.suite import SensorSuite
from borea_sim.signals import EmcCommand, GpsSample, GpsVelocitySample, ImuSample, MagSample, Truth
from borea_sim.sim_config import load_sim_config
from borea_sim.simulation import run_batch
from borea_sim.stack import build_navigation

G = 9.80665


def _truth(stamp_ns: int, v=(1.0, -2.0, 0.5)) -> Truth:
    z3 = np.zeros(3)
    return Truth(stamp_ns, np.array([3.0, 4.0, 5.0]), np.array(v, dtype=float), np.array([1.0, 0, 0, 0]), z3,
                 np.zeros(4), np.zeros(4), np.array([0.0, 0.0, G]), z3, False)


# ------------------------------------------------------------------------------------------ receiver model
def test_doppler_velocity_has_the_datasheet_accuracy_and_leaves_the_position_errors_alone():
    cfg = load_sim_config()
    p = cfg.sensors.gps
    home = cfg.site.home
    h, v = p.velocity_std_m_s
    assert h == pytest.approx(0.05 / CEP_PER_SIGMA) and v == pytest.approx(p.vertical_to_horizontal * h)
    a = Gps(p, np.random.default_rng(7), home)
    b = Gps(p, np.random.default_rng(7), home)
    n = 4000
    vel = np.array([a.measure_velocity(_truth(k)).velocity_L_m_s for k in range(n)])
    err = vel - np.array([1.0, -2.0, 0.5])
    assert np.abs(err.mean(axis=0)).max() < 4 * v / math.sqrt(n)
    assert err.std(axis=0) == pytest.approx([h, h, v], rel=0.06)
    # the velocity has its own stream: the fixes of a seed are those of a receiver never asked for one
    fixes_a = [a.measure(_truth(k)) for k in range(50)]
    fixes_b = [b.measure(_truth(k)) for k in range(50)]
    assert fixes_a == fixes_b
    ideal = Gps(p, np.random.default_rng(7), home, ideal=True).measure_velocity(_truth(5))
    assert ideal == GpsVelocitySample(5, (1.0, -2.0, 0.5), h, v)


def test_every_fix_is_delivered_with_the_velocity_of_its_epoch():
    cfg = load_sim_config()
    suite = SensorSuite(cfg.sensors, cfg.site, cfg.gnc.timing.plant_dt_ns, 3)
    out = []
    for k in range(200):  # 1 s of plant steps
        out += suite.sample(_truth(k * cfg.gnc.timing.plant_dt_ns))
    fixes = [i for i, s in enumerate(out) if isinstance(s, GpsSample)]
    assert len(fixes) == 10
    for i in fixes:
        nxt = out[i + 1]
        assert isinstance(nxt, GpsVelocitySample) and nxt.stamp_ns == out[i].stamp_ns


# ------------------------------------------------------------------------------------------ messages
def test_velocity_message_is_exact_and_reads_as_the_standard_type():
    s = GpsVelocitySample(1_234_567_890_123, (1.5, -2.25, 0.125), 0.0425, 0.085)
    data = convert.gps_velocity_to_cdr(s)
    assert convert.gps_velocity_from_cdr(data) == s
    assert convert.gps_velocity_from_msg(convert.gps_velocity_to_msg(s)) == s
    ros = get_typestore(Stores.ROS2_JAZZY).deserialize_cdr(data,
                                                           "geometry_msgs/msg/TwistWithCovarianceStamped")
    assert ros.header.frame_id == "map"
    assert (ros.header.stamp.sec, ros.header.stamp.nanosec) == (1234, 567_890_123)
    lin = ros.twist.twist.linear
    assert (lin.x, lin.y, lin.z) == (1.5, -2.25, 0.125)
    assert ros.twist.covariance[[0, 7, 14]].tolist() == [0.0425 ** 2, 0.0425 ** 2, 0.085 ** 2]
    no_up = GpsVelocitySample(5, (1.0, 2.0, 0.0), 0.1, math.inf)  # GPS_RAW_INT: no vertical velocity
    assert convert.gps_velocity_from_cdr(convert.gps_velocity_to_cdr(no_up)) == no_up


def _raw(fix_type, vel, cog, vel_acc=0):
    """A GPS_RAW_INT with the given fix type, vel (cm/s), cog (cdeg) and vel_acc (mm/s), over the wire."""
    return _wire(m.MAVLink_gps_raw_int_message(0, fix_type, 1, 2, 5000, 150, 90, vel, cog, 10, 0, 800, 1200,
                                               vel_acc, 0, 0))


def _wire(msg):
    tx, rx = m.MAVLink(None, 1, 1), m.MAVLink(None)
    return rx.decode(bytearray(msg.pack(tx)))


def test_mavlink_ground_speed_and_course_become_enu_velocity():
    # 5 m/s on a course of 90 deg (east), vel_acc 120 mm/s
    raw = _raw(3, 500, 9000, 120)
    s = mconvert.gps_velocity_from_gps_raw_int(raw, 7)
    assert s.stamp_ns == 7 and s.velocity_L_m_s == pytest.approx((5.0, 0.0, 0.0), abs=1e-12)
    assert s.h_std_m_s == pytest.approx(0.12) and s.v_std_m_s == math.inf
    # course 225 deg (south-west), no vel_acc: the documented default
    raw = _raw(3, 200, 22500)
    s = mconvert.gps_velocity_from_gps_raw_int(raw, 0)
    assert s.velocity_L_m_s[:2] == pytest.approx((-math.sqrt(2), -math.sqrt(2)))
    assert s.h_std_m_s == mconvert.DEFAULT_VELOCITY_STD_M_S
    unknown = _raw(3, 65535, 9000)
    assert mconvert.gps_velocity_from_gps_raw_int(unknown, 0) is None
    no_fix = _raw(1, 500, 9000)
    assert mconvert.gps_velocity_from_gps_raw_int(no_fix, 0) is None
    hil = _wire(m.MAVLink_hil_gps_message(0, 3, 1, 2, 5000, 150, 90, 300, 120, -340, 56, 9000, 10))
    s = mconvert.gps_velocity_from_hil_gps(hil, 0)
    assert s.velocity_L_m_s == pytest.approx((-3.4, 1.2, -0.56))  # NED (vn, ve, vd) -> ENU


# ------------------------------------------------------------------------------------------ alignment
def _rest_samples(stamp_ns: int, gyro_bias, spin: float = 0.0):
    """What a vehicle resting level on the ground, heading east, reads (the magnetometer along the field)."""
    return ImuSample(stamp_ns, np.array([0.0, 0.0, G]), np.array(gyro_bias) + np.array([0.0, 0.0, spin]))


def _fly_rest(nav, cfg, seconds: float, *, spin_at: float | None = None, thrust: float = 0.0,
              start_s: float = 0.0):
    """Feed ``seconds`` of rest from ``start_s``; returns the estimates per control step."""
    t = cfg.gnc.timing
    site = cfg.site
    field = site.magnetic_field_L()  # level, body = L at yaw 0 (x east)
    out = []
    nav.set_command(EmcCommand(0, thrust, 0.0, (0.0, 0.0), 0.0))
    i0 = round(start_s / t.control_dt_s)
    for i in range(i0, i0 + round(seconds / t.control_dt_s) + 1):
        stamp = i * t.control_dt_ns
        for k in range(t.steps_per_control):
            s = stamp - (t.steps_per_control - 1 - k) * t.plant_dt_ns
            spin = 1.0 if spin_at is not None and abs(s * 1e-9 - spin_at) < 0.01 else 0.0
            nav.ingest(_rest_samples(s, (0.02, -0.03, 0.01), spin))
        if i % 2 == 0:
            nav.ingest(MagSample(stamp, field.copy()))
        if i % 5 == 0:
            nav.ingest(GpsSample(stamp, *site.home, 2, 0.01, 0.02))
            nav.ingest(GpsVelocitySample(stamp, (0.0, 0.0, 0.0), 0.04, 0.08))
        out.append(nav.update(stamp))
    return out


def test_alignment_waits_for_a_still_rest_and_learns_the_gyro_offset():
    cfg = load_sim_config()
    nav = build_navigation(cfg)
    est = _fly_rest(nav, cfg, 5.0)
    dt = cfg.gnc.timing.control_dt_s
    first = next(i for i, e in enumerate(est) if e.aligned)
    # the first fix at t = 0 starts the window; alignment_s of still steps later it is complete
    assert first * dt == pytest.approx(cfg.gnc.navigation.alignment_s, abs=2 * dt)
    assert all(not e.valid for e in est[:first]) and all(e.valid and e.aligned for e in est[first:])
    # the 1.1-1.7 deg/s turn-on offset is learned: the body rate is ~0 and the attitude stays level
    assert max(abs(w) for w in est[-1].angular_velocity_rad_s) < 1e-4
    _, x, y, _ = est[-1].orientation_wxyz
    assert math.degrees(2 * math.asin(math.hypot(x, y))) < 0.05


def test_motion_restarts_the_alignment_and_a_start_in_flight_needs_none():
    cfg = load_sim_config()
    nav = build_navigation(cfg)
    est = _fly_rest(nav, cfg, 6.0, spin_at=2.0)  # the vehicle is turned (0.5 s of 1 rad/s... one sample)
    dt = cfg.gnc.timing.control_dt_s
    first = next(i for i, e in enumerate(est) if e.aligned)
    assert first * dt == pytest.approx(2.0 + cfg.gnc.navigation.alignment_s, abs=3 * dt)
    flying = build_navigation(cfg)
    est = _fly_rest(flying, cfg, 1.0, thrust=G)  # navigation (re)started with the rotors running
    assert est[-1].valid and not est[-1].aligned
    # ... aligns at its next rest (landed, rotors idle), staying valid meanwhile
    est = _fly_rest(flying, cfg, cfg.gnc.navigation.alignment_s + 0.5, start_s=1.1)
    assert all(e.valid for e in est) and est[-1].aligned and not est[0].aligned


# ------------------------------------------------------------------------------------------ the attitude
def _tilt_error_deg(log) -> np.ndarray:
    d = log.data[:log.n]
    i = COLUMNS.index

    def up(r, p):
        return np.column_stack([np.sin(p), -np.sin(r) * np.cos(p), np.cos(r) * np.cos(p)])

    u, ue = up(d[:, i("roll")], d[:, i("pitch")]), up(d[:, i("roll_est")], d[:, i("pitch_est")])
    e = np.degrees(np.arccos(np.clip(np.sum(u * ue, axis=1), -1.0, 1.0)))
    return e[d[:, i("on_ground")] == 0]


def _accelerating_flight(cfg, *, velocity: bool, seconds: float = 20.0, a: float = 2.0, bias: float = 0.02):
    """Navigation started in flight (no rest alignment: the gyro offset ``bias`` rad/s is not learned at rest)
    in a sustained acceleration ``a`` along east: thrust tilted by atan(a/g), the accelerometer reading
    only thrust. Returns the tilt-estimate error (deg) per step."""
    t = cfg.gnc.timing
    site = cfg.site
    nav = build_navigation(cfg)
    gps = Gps(cfg.sensors.gps, np.random.default_rng(1), site.home, ideal=True)
    theta = math.atan2(a, G)
    f = math.hypot(a, G)
    up_true = np.array([math.sin(theta), 0.0, math.cos(theta)])
    c, s = math.cos(theta), math.sin(theta)
    R = np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])
    field_B = R.T @ site.magnetic_field_L()
    err = []
    for i in range(round(seconds / t.control_dt_s) + 1):
        stamp = i * t.control_dt_ns
        nav.set_command(EmcCommand(stamp, f, 0.0, (0.0, 0.0), 0.0))
        for k in range(t.steps_per_control):
            stamp_k = stamp - (t.steps_per_control - 1 - k) * t.plant_dt_ns
            nav.ingest(ImuSample(stamp_k, np.array([0.0, 0.0, f]), np.array([bias, -bias, 0.0])))
        if i % 2 == 0:
            nav.ingest(MagSample(stamp, field_B.copy()))
        if i % 5 == 0:
            ts = stamp * 1e-9
            tr = dataclasses.replace(_truth(stamp, (a * ts, 0.0, 0.0)),
                                     position_L=np.array([0.5 * a * ts * ts, 0.0, 20.0]))
            nav.ingest(gps.measure(tr))
            if velocity:
                nav.ingest(gps.measure_velocity(tr))
        est = nav.update(stamp)
        w, x, y, z = est.orientation_wxyz
        up = np.array([2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y)])
        err.append(math.degrees(math.acos(min(1.0, float(up @ up_true)))))
    return np.array(err), est


def test_sustained_acceleration_does_not_starve_the_attitude_filter():
    """30 s at 2 m/s² (above the 0.6 m/s² hover gate) with a 1.1 deg/s gyro offset nobody calibrated, from a
    start that took the thrust for gravity (11.5 deg wrong): the velocity-aided correction removes the error
    and learns the offset; the hover-gated one it replaces (GNSS velocity withheld) is starved and drifts
    (to 45 deg here, as the issue's downwind flight drifted to 35 deg)."""
    cfg = load_sim_config()
    aided, est = _accelerating_flight(cfg, velocity=True, seconds=30.0)
    assert est.valid and not est.aligned  # started in flight: valid without a rest alignment
    assert aided[-125:].max() < 0.5, aided[-125:].max()
    gated, _ = _accelerating_flight(cfg, velocity=False, seconds=30.0)
    assert gated[-125:].min() > 20.0, gated[-125:].min()


@pytest.fixture(scope="module")
def downwind():
    """The issue's case: rtk, seed 3 (BMI088 offset 2.5 deg/s), 7 m/s of mean wind along -y, turbulence and
    gust on, the tilt demand raised to 30 deg (safety 35) so authority does not land the vehicle."""
    cfg = load_sim_config()
    ctl = dataclasses.replace(cfg.gnc.control, max_tilt_deg=30.0, safety_tilt_deg=35.0)
    cfg = dataclasses.replace(cfg, gnc=dataclasses.replace(cfg.gnc, control=ctl))
    sc = load_scenario("config/scenarios/paper.yaml")
    sc = dataclasses.replace(sc, wind_mean_L_m_s=(0.0, -7.0, 0.0), duration_s=60.0)
    return cfg, sc


def test_tilt_estimate_in_a_strong_wind_is_limited_by_accelerometer_bias_and_heading(downwind):
    """Holding 25 deg against the wind, the remaining tilt-estimate error is what no accelerometer can see:
    the accelerometer bias (read as tilt, b/g) and the heading error of the magnetometer's hard-iron residual
    turned by the tilt (the specific force is vertical in a hover: heading is unobservable by it)."""
    cfg, sc = downwind
    res = run_batch(cfg, sc, seed=3)
    e = _tilt_error_deg(res.log)
    d = res.log.data[:res.log.n]
    i = COLUMNS.index
    heading = abs(math.remainder(d[200, i("yaw")] - d[200, i("yaw_est")], 2 * math.pi))  # at rest, aligned
    tilt = np.arccos(np.cos(d[:, i("roll")]) * np.cos(d[:, i("pitch")]))[d[:, i("on_ground")] == 0]
    # + 2 deg: 1.7 sigma of the BMI088 20 mg offset (1.15 deg per sigma)
    floor = math.degrees(heading) * np.sin(tilt) + 2.0
    assert e.size > 2000 and np.all(e < floor), (e - floor).max()
    assert np.percentile(e, 99) < 3.5


def test_euler_helper_is_the_flight_log_convention():
    """(the up vector of the tilt metric above, against the quaternion)"""
    q = euler123_to_quat(0.3, -0.2, 1.0)
    w, x, y, z = q
    up = (2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y))
    c = math.cos(-0.2)
    assert up == pytest.approx((math.sin(-0.2), -math.sin(0.3) * c, math.cos(0.3) * c))
