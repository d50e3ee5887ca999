"""The navigation kernels equal the scalar Python they replaced, bit for bit.

``nav_reference`` is the navigation code as it was before the kernels (main 8fe2d08). Each kernel (the
attitude filter's correction / propagation / Euler angles, the attitude and position predictors, the
whole :class:`~borea_sim.navigation.fusion.Navigation` step, and the scalar helpers: IEEE remainder,
Python's float ``%``, the hover gate's hypot) is checked against it on seeded random inputs, including the
edge cases (at rest, saturated bias gain, rejected and gated accelerometer corrections, late, duplicate
and too-old position measurements, ties of the remainder, a hover gate hit exactly). The file also
passes with ``BOREA_NO_JIT=1`` (the kernels then run as Python).
"""

from __future__ import annotations

import copy
import dataclasses
import math
import struct

import nav_reference as ref
import numpy as np
import pytest

from borea_sim._compiled.pymath import hypot, remainder_port
from borea_sim.maths.pole_placement import AttitudePredictorGains, PredictorGains
from borea_sim.mission.scenario import load_scenario
from borea_sim.navigation import fusion
from borea_sim.navigation.ahrs import Ahrs, _wrap
from borea_sim.navigation.attitude_predictor import AttitudePredictor
from borea_sim.navigation.position_predictor import PositionPredictor
from borea_sim.plant.dynamics import Plant
from borea_sim.sensors.suite import IMU_TRUTH, SensorSuite
from borea_sim.signals import EmcCommand, GpsSample, GpsVelocitySample, ImuSample, MagSample
from borea_sim.sim_config import load_sim_config
from borea_sim.stack import build_plant, build_stack


def _bits(v: float) -> bytes:
    return struct.pack("<d", v)


def _same(a, b) -> bool:
    """Equal bit for bit (floats, or nested tuples/lists of them; signed zeros and NaNs distinguished)."""
    if isinstance(a, (tuple, list)):
        return type(a) is type(b) and len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    if isinstance(a, float) or isinstance(b, float):
        return isinstance(a, float) and isinstance(b, float) and _bits(a) == _bits(b)
    return a == b


def _random_quat(rng: np.random.Generator) -> tuple[float, float, float, float]:
    q = rng.standard_normal(4)
    w, x, y, z = (q / np.linalg.norm(q)).tolist()
    return w, x, y, z


# ------------------------------------------------------------------------------------------ scalar helpers
def test_yaw_remainder_equals_math_remainder():
    """The yaw unwrapping's remainder by 2π (``pymath.remainder_port``), ties included."""
    rng = np.random.default_rng(21)
    two_pi = 2.0 * math.pi
    xs = list(rng.uniform(-20.0, 20.0, 20000)) + list(rng.standard_normal(2000) * 1e-9)
    xs += [k * 0.5 * two_pi for k in range(-9, 10)]  # ties: halfway between two multiples of 2π
    xs += [k * math.pi + s for k in range(-6, 7) for s in (0.0, 1e-16, -1e-16, 5e-16)]
    xs += [0.0, -0.0, 1e300, -1e300, 5e-324, -5e-324, math.pi, -math.pi, two_pi, -two_pi]
    for x in xs:
        x = float(x)
        assert _bits(remainder_port(x, two_pi)) == _bits(math.remainder(x, two_pi)), x
    assert math.isnan(remainder_port(math.inf, two_pi)) and math.isnan(remainder_port(math.nan, two_pi))


def test_wrap_equals_python_modulo():
    rng = np.random.default_rng(22)
    xs = list(rng.uniform(-30.0, 30.0, 20000)) + [k * math.pi for k in range(-8, 9)]
    xs += [0.0, -0.0, 1e-300, -1e-300, math.nan]
    for x in xs:
        x = float(x)
        r = (x + math.pi) % (2.0 * math.pi) - math.pi
        assert _same(_wrap(x), r) or (math.isnan(r) and math.isnan(_wrap(x))), x


def test_hover_gate_decides_as_python_hypot():
    """The kernel's hover gate ``hypot(lx, ly) < gate`` is Python's, also on the gate and one ulp off it
    (numba's own math.hypot is libm's, which differs from CPython's in the last bit for ~0.5 % of inputs)."""
    rng = np.random.default_rng(23)
    for _ in range(20000):
        lx, ly = (rng.standard_normal(2) * rng.uniform(0.1, 2.0)).tolist()
        assert _bits(hypot(lx, ly)) == _bits(math.hypot(lx, ly)), (lx, ly)
    for lx, ly in ((0.3, 0.4), (0.6, 0.8), (0.123, -0.456), (-1e-3, 0.7)):
        g = math.hypot(lx, ly)
        for gg in (g, math.nextafter(g, 0.0), math.nextafter(g, 1.0)):
            assert (hypot(lx, ly) < gg) == (math.hypot(lx, ly) < gg)


# ------------------------------------------------------------------------------------------ attitude filter
def _ahrs_pair(cfg, params=None):
    p = params or cfg.gnc.navigation.ahrs
    return Ahrs(p, cfg.environment.gravity_m_s2, 0.1), ref.Ahrs(p, cfg.environment.gravity_m_s2, 0.1)


def test_ahrs_correct_propagate_euler_equal_reference(cfg):
    rng = np.random.default_rng(24)
    g = cfg.environment.gravity_m_s2
    p = cfg.gnc.navigation.ahrs
    n_rest = n_corr = n_mag = 0
    for trial in range(400):
        new, old = _ahrs_pair(cfg)
        q = _random_quat(rng) if trial % 4 else (1.0, 0.0, 0.0, 0.0)
        new.quat = old.quat = q
        b = (rng.standard_normal(3) * 0.01).tolist()
        new.bias_B = b
        old.bias_B = list(b)
        for _ in range(6):
            # a specific force near g (corrected) or far from it (rejected), accelerations in/out of the gate
            acc = rng.standard_normal(3) * (0.3 if rng.uniform() < 0.7 else 5.0) + np.array([0.0, 0.0, g])
            acc_L = (rng.standard_normal(3) * rng.choice([0.1, p.accel_gate_m_s2, 3.0])).tolist()
            mag = rng.standard_normal(3) * 2e-5 if rng.uniform() < 0.5 else None
            n_mag += mag is not None
            new.correct(acc, tuple(acc_L), mag)
            old.correct(acc, tuple(acc_L), mag)
            n_corr += old._err_B != (0.0, 0.0, 0.0)
            assert _same(new._x[7:13].tolist(), [*old._corr_B, *old._err_B])
            n = int(rng.integers(1, 7))
            at_rest = bool(rng.uniform() < 0.4)
            scale = p.rest_gyro_max_rad_s * (0.5 if rng.uniform() < 0.5 else 3.0)
            gyros = [rng.standard_normal(3) * scale for _ in range(n)]
            dts = rng.uniform(0.0, 0.02, n).tolist()
            if rng.uniform() < 0.1:
                dts[0] = 10.0 / p.rest_bias_gain_rad_s  # saturated rest gain: min(1, k dt) = 1
            if rng.uniform() < 0.05:
                gyros[0] = np.array(old.bias_B) - 0.0  # zero rotation: no quaternion update
                dts[0] = 0.0
            n_rest += at_rest
            r_new = new.propagate_samples(gyros, dts, at_rest)
            r_old = old.propagate_samples(gyros, dts, at_rest)
            assert _same(r_new, r_old)
            assert _same(new.quat, old.quat) and _same(new.bias_B, old.bias_B)
            assert _same(new.euler123(), old.euler123())
            one = rng.standard_normal(3) * 0.1
            assert _same(new.propagate(one, 0.005, at_rest), old.propagate(one, 0.005, at_rest))
    assert n_rest > 100 and n_corr > 500 and n_mag > 500


def test_ahrs_initialise_and_euler_of_random_attitudes(cfg):
    rng = np.random.default_rng(25)
    new, old = _ahrs_pair(cfg)
    for _ in range(500):
        acc = rng.standard_normal(3)
        mag = rng.standard_normal(3) if rng.uniform() < 0.8 else None
        new.initialise(acc, mag)
        old.initialise(acc, mag)
        assert _same(new.quat, old.quat) and new.initialised
        assert _same(new.euler123(), old.euler123())
    for q in ((0.5, 0.5, 0.5, 0.5), (math.sqrt(0.5), 0.0, math.sqrt(0.5), 0.0), (0.0, 0.0, 0.0, 1.0)):
        new.quat = old.quat = q  # gimbal lock: asin argument clamped at ±1
        assert _same(new.euler123(), old.euler123())


def test_ahrs_params_replaced_take_effect(cfg):
    new, old = _ahrs_pair(cfg)
    p2 = dataclasses.replace(cfg.gnc.navigation.ahrs, bias_gain_rad_s2=0.5, accel_gain_rad_s=2.0)
    new.params = old.params = p2
    acc = np.array([0.3, -0.2, cfg.environment.gravity_m_s2])
    for k in range(50):
        new.correct(acc, (0.0, 0.0, 0.0), None)
        old.correct(acc, (0.0, 0.0, 0.0), None)
        w = np.array([0.01, -0.02, 0.005 * k])
        assert _same(new.propagate(w, 0.005), old.propagate(w, 0.005))
    assert _same(new.quat, old.quat) and _same(new.bias_B, old.bias_B)


# ------------------------------------------------------------------------------------------ predictors
def test_attitude_predictor_equals_reference():
    rng = np.random.default_rng(26)
    for _ in range(50):
        g = AttitudePredictorGains(*rng.uniform(0.0, 0.5, 3).tolist())
        new, old = AttitudePredictor(g), ref.AttitudePredictor(g)
        for k in range(200):
            if k % 37 == 0:
                q, w, d = rng.standard_normal(3).tolist()
                new.reset(q, w, d)
                old.reset(q, w, d)
            yq, yw = rng.standard_normal(2).tolist()
            assert _same(new.measure(yq, yw), old.measure(yq, yw))
            u = float(rng.standard_normal())
            new.propagate(u)
            old.propagate(u)
            assert _same((new.q, new.w, new.d), (old.q, old.w, old.d))


@pytest.mark.parametrize("history", [1, 3, 8, 16])
def test_position_predictor_equals_reference(history):
    rng = np.random.default_rng(27 + history)
    kinds = {"on_time": 0, "late": 0, "dropped": 0}
    for _ in range(20):
        g = PredictorGains(*rng.uniform(0.0, 0.6, 4).tolist())
        new, old = PositionPredictor(g, history), ref.PositionPredictor(g, history)
        for k in range(300):
            if k % 97 == 5:
                z, v, d = rng.standard_normal(3).tolist()
                t = int(rng.integers(-5, 50))
                new.reset(z, v, d, tick=t)
                old.reset(z, v, d, tick=t)
            if k % 113 == 7:
                g = PredictorGains(*rng.uniform(0.0, 0.6, 4).tolist())
                new.gains = old.gains = g
            for _ in range(int(rng.integers(0, 3))):
                lag = int(rng.integers(0, history + 3))
                tick = old.tick - lag
                y = float(rng.standard_normal())
                e_new, e_old = new.measure(tick, y), old.measure(tick, y)
                assert _same(e_new, e_old)
                kinds["dropped" if e_old is None else "on_time" if lag == 0 else "late"] += 1
            u = float(rng.standard_normal() * 0.01)
            new.propagate(u)
            old.propagate(u)
            s, r = new.state, old.state
            assert _same((s.z, s.v, s.d, s.p), (r.z, r.v, r.d, r.p))
            assert new.tick == old.tick and _same(new.last_error, old.last_error)
        with pytest.raises(ValueError, match="future"):
            new.measure(new.tick + 1, 0.0)
    assert min(kinds.values()) > 50


# ------------------------------------------------------------------------------------------ navigation step
def _nav_pair(c):
    site = c.site
    args = (c.gnc.navigation, c.gnc.timing, c.environment.gravity_m_s2,
            (site.home_latitude_deg, site.home_longitude_deg, site.home_altitude_m),
            math.radians(site.magnetic_declination_deg))
    return fusion.Navigation(*args), ref.Navigation(*args)


def _accel_L_at(nav: ref.Navigation, stamp_ns: int) -> tuple[float, float]:
    """The horizontal acceleration estimate the attitude filter will be given at ``stamp_ns`` (the first
    part of the reference ``update``, on a copy)."""
    c = copy.deepcopy(nav)
    tick = stamp_ns // c.dt_ns
    while c._started and c.tick < tick:
        c._propagate(c._cmd)
    if not c.position_initialised:
        for p in (c.vertical, *c.horiz):
            p.reset(0.0, tick=tick)
    lx, ly, _ = c._accel_L()
    return lx, ly


@pytest.mark.parametrize(("grade", "law", "ideal"), [("rtk", "emc", False), ("gnss", "pid", False),
                                                     ("paper", "emc", False), ("rtk", "emc", True)])
def test_navigation_equals_reference_in_flight(grade, law, ideal):
    """The new Navigation and the replaced one, fed the same samples of a flight (closed by the new one),
    give the same estimates at every step; samples dropped, a restart, a magnetometer gap and a hover
    gate hit exactly included."""
    c = load_sim_config(sensor_grade=grade)
    scenario = load_scenario("config/scenarios/paper.yaml")
    timing = c.gnc.timing
    plant = build_plant(c, scenario, 1)
    sensors = SensorSuite(c.sensors, c.site, timing.plant_dt_ns, 1, ideal=ideal)
    stack = build_stack(c, law)
    new, old = _nav_pair(c)
    guidance, control = stack.guidance, stack.control
    rng = np.random.default_rng(28)
    v_max = c.vehicle.rotor.v_max_V
    from borea_sim.board import rotor_voltages

    setpoints = list(scenario.setpoints)
    row = plant.truth_row()
    samples = sensors.sample_packed(plant.stamp_ns, row.reshape(1, -1), *IMU_TRUTH, Plant.truth_of_row)
    n_steps = int(round(12.0 / timing.control_dt_s))
    gate_hits = 0
    for i in range(n_steps):
        stamp = i * timing.control_dt_ns
        if i == 300:
            new.restart()
            old.restart()
        for s in samples:
            lossy = (GpsSample, GpsVelocitySample, ImuSample, MagSample)
            if i > 50 and isinstance(s, lossy) and rng.uniform() < 0.03:
                continue  # lost on the way
            new.ingest(s)
            old.ingest(s)
        if i % 97 == 60 and old.ahrs.initialised and old._imu:
            # put the hover gate exactly on this step's estimated horizontal acceleration
            gate = math.hypot(*_accel_L_at(old, stamp))
            gate = gate if gate > 0.0 else 1e-3
            p = dataclasses.replace(new.ahrs.params, accel_gate_m_s2=gate)
            new.ahrs.params = old.ahrs.params = p
            gate_hits += 1
        est, est_old = new.update(stamp), old.update(stamp)
        assert _same(dataclasses.astuple(est), dataclasses.astuple(est_old)), (i, est, est_old)
        assert new.counters == old.counters and new.tick == old.tick
        guidance.observe(est)
        while setpoints and round(setpoints[0].t_s * 1e9) <= stamp:
            guidance.set_target(setpoints.pop(0).position_m)
        ref_ = guidance.update(stamp, est)
        cmd, emc = control.update(est, ref_)
        new.set_command(emc)
        old.set_command(emc)
        volts = rotor_voltages(cmd.normalized, v_max, cmd.armed)
        first = plant.stamp_ns + plant.dt_ns
        rows = plant.advance(volts, timing.steps_per_control)
        samples = sensors.sample_packed(first, rows, *IMU_TRUTH, Plant.truth_of_row)
    # (a later step may sit on the gate too)
    assert est.valid and gate_hits >= 3
    assert new.designs == old.designs


def test_navigation_late_and_irregular_imu_equal_reference(cfg):
    """IMU samples out of the regular 5 ms grid, repeated stamps, empty steps and GNSS from before the
    history: the same estimates."""
    new, old = _nav_pair(cfg)
    rng = np.random.default_rng(29)
    g = cfg.environment.gravity_m_s2
    dt = cfg.gnc.timing.control_dt_ns
    from borea_sim.maths.geodesy import enu_to_geodetic

    home = new.home
    t_imu = 0
    for i in range(400):
        stamp = i * dt
        for _ in range(int(rng.integers(0, 7))):
            t_imu += int(rng.choice([0, 1_000_000, 5_000_000, 7_300_000]))
            s = ImuSample(t_imu, np.array([0.0, 0.0, g]) + rng.standard_normal(3) * 0.2,
                          rng.standard_normal(3) * 0.02)
            new.ingest(s)
            old.ingest(s)
        if i % 7 == 0:
            m = MagSample(stamp, rng.standard_normal(3) * 2e-5 + np.array([0.0, 2e-5, -4e-5]))
            new.ingest(m)
            old.ingest(m)
        if i % 5 == 2:
            lag = int(rng.choice([1, 3, 30]))  # 30 steps: older than the history, dropped
            lat, lon, alt = enu_to_geodetic(rng.standard_normal(3) * 0.1, home)
            gp = GpsSample(max(0, stamp - lag * dt), lat, lon, alt, 2, 0.02, 0.03)
            new.ingest(gp)
            old.ingest(gp)
        est, est_old = new.update(stamp), old.update(stamp)
        assert _same(dataclasses.astuple(est), dataclasses.astuple(est_old)), i
        thrust = 0.0 if i < 100 else float(g + rng.standard_normal())
        cmd = EmcCommand(stamp, thrust, float(rng.standard_normal()), tuple(rng.standard_normal(2).tolist()),
                         float(rng.standard_normal() * 0.1))
        new.set_command(cmd)
        old.set_command(cmd)
        assert new.counters == old.counters
    assert old.counters["gnss_dropped"] > 0 and old.counters["gnss_applied"] > 20


@pytest.mark.skipif(not hasattr(fusion.nav_update, "signatures"), reason="kernels are not numba dispatchers")
def test_no_navigation_kernel_is_compiled_for_constant_arguments(cfg):
    """A kernel called by another with a constant int or bool is typed by numba with a literal type; an
    ahead-of-time export made from that signature would keep the constant for every caller. The entry
    kernels are typed afresh (their callees then record the signatures they are compiled for)."""
    import numba
    from numba.core import types

    from borea_sim.navigation import ahrs as ahrs_mod
    from borea_sim.navigation import attitude_predictor, position_predictor

    test_navigation_late_and_irregular_imu_equal_reference(cfg)  # every entry kernel called from Python
    for entry in (fusion.nav_update, fusion.nav_attitude, fusion.nav_output):
        fresh = numba.njit(cache=False)(entry.py_func)
        for sig in entry.signatures:
            fresh.compile(sig)
    modules = (fusion, ahrs_mod, attitude_predictor, position_predictor)
    kernels = {f"{m.__name__}.{k}": v for m in modules for k, v in vars(m).items()
               if hasattr(v, "nopython_signatures")}
    assert len(kernels) > 15
    literal = {name: [str(s) for s in d.nopython_signatures
                      if any(isinstance(t, types.Literal) for t in s.args)] for name, d in kernels.items()}
    assert not {k: v for k, v in literal.items() if v}


def test_malformed_imu_or_magnetometer_vectors_are_rejected(cfg):
    new, _ = _nav_pair(cfg)
    new.ingest(ImuSample(0, np.zeros(2), np.zeros(3)))
    with pytest.raises(ValueError, match="3-vectors"):
        new.update(0)
    new.ingest(ImuSample(0, np.array([0.0, 0.0, 9.8]), np.zeros(3)))
    new.ingest(MagSample(0, np.zeros(4)))
    with pytest.raises(ValueError, match="3-vector"):
        new.update(0)


def _sample_eq(a, b) -> bool:
    """Two sensor samples of the same type with equal fields (arrays element by element)."""
    return type(a) is type(b) and all(
        np.array_equal(getattr(a, f.name), getattr(b, f.name)) for f in dataclasses.fields(a))


@pytest.mark.parametrize("ideal", [False, True])
def test_packed_imu_path_equals_sample_objects(ideal):
    """``SensorSuite.sample_block`` + ``Navigation.ingest_imu_block`` (the batch loop) against
    ``sample_packed`` + ``ingest`` of every sample into the replaced navigation: same samples (values,
    stamps, order of the others, noise streams), same estimates."""
    from borea_sim.board import rotor_voltages

    c = load_sim_config(sensor_grade="gnss")
    scenario = load_scenario("config/scenarios/paper.yaml")
    timing = c.gnc.timing
    plant = build_plant(c, scenario, 3)
    suite_a = SensorSuite(c.sensors, c.site, timing.plant_dt_ns, 3, ideal=ideal)
    suite_b = SensorSuite(c.sensors, c.site, timing.plant_dt_ns, 3, ideal=ideal)
    stack = build_stack(c, "emc")
    new, old = _nav_pair(c)
    setpoints = list(scenario.setpoints)
    rows = plant.truth_row().reshape(1, -1)
    first = plant.stamp_ns
    n_imu = 0
    for i in range(int(round(8.0 / timing.control_dt_s))):
        samples = suite_a.sample_packed(first, rows, *IMU_TRUTH, Plant.truth_of_row)
        imu_t, imu_y, others = suite_b.sample_block(first, rows, *IMU_TRUTH, Plant.truth_of_row)
        imu = [s for s in samples if isinstance(s, ImuSample)]
        assert [s.stamp_ns for s in imu] == imu_t and len(imu_y) == len(imu_t)
        assert all(np.array_equal(np.concatenate([s.accel_B, s.gyro_B]), r) for s, r in zip(imu, imu_y))
        rest = [s for s in samples if not isinstance(s, ImuSample)]
        assert len(rest) == len(others) and all(_sample_eq(a, b) for a, b in zip(rest, others))
        n_imu += len(imu)
        for s in samples:
            old.ingest(s)
        new.ingest_imu_block(imu_t, imu_y)
        for s in others:
            new.ingest(s)
        stamp = i * timing.control_dt_ns
        est, est_old = new.update(stamp), old.update(stamp)
        assert _same(dataclasses.astuple(est), dataclasses.astuple(est_old)), i
        while setpoints and round(setpoints[0].t_s * 1e9) <= stamp:
            stack.guidance.set_target(setpoints.pop(0).position_m)
        cmd, emc = stack.control.update(est, stack.guidance.update(stamp, est))
        new.set_command(emc)
        old.set_command(emc)
        first = plant.stamp_ns + plant.dt_ns
        rows = plant.advance(rotor_voltages(cmd.normalized, c.vehicle.rotor.v_max_V, cmd.armed),
                             timing.steps_per_control)
    assert est.valid and n_imu == 4 * (i + 1) - 3
    with pytest.raises(ValueError, match="needs"):
        new.ingest_imu_block([0, 1], np.zeros((3, 6)))
