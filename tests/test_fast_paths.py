"""The per-step scalar fast paths equal the array formulations they replace, bit for bit.

Each fast path (controller rotor inversion, dispatcher on floats, Euler angles of a quaternion,
polynomial manoeuvre evaluation, AHRS Euler angles, IMU ADC kernel) is checked against the general
array function on seeded random inputs, including saturated cases.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from borea_sim.control.dispatch import Dispatcher
from borea_sim.control.emc import EmcController
from borea_sim.guidance.horizontal import PolynomialManoeuvre, chain_state
from borea_sim.maths.frames import matrix_to_euler123, quat_to_euler123, quat_to_matrix
from borea_sim.navigation.ahrs import Ahrs, _rot
from borea_sim.plant.rotor import propagate_speed, speed_for_thrust, voltage_for_speed
from borea_sim.sensors.imu import _adc


def _random_quats(rng: np.random.Generator, n: int) -> np.ndarray:
    q = rng.standard_normal((n, 4))
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def test_quat_to_euler123_equals_matrix_path():
    rng = np.random.default_rng(11)
    for q in _random_quats(rng, 2000):
        ref = matrix_to_euler123(quat_to_matrix(q))
        assert quat_to_euler123(q) == ref
        assert quat_to_euler123(tuple(q.tolist())) == ref
    assert all(isinstance(v, float) for v in quat_to_euler123((1, 0, 0, 0)))
    with pytest.raises(ValueError):
        quat_to_euler123((1.0, 0.0, 0.0))


def test_ahrs_euler_equals_rotation_matrix_formula(cfg):
    rng = np.random.default_rng(12)
    ahrs = Ahrs(cfg.gnc.navigation.ahrs, cfg.environment.gravity_m_s2, 0.1)
    for q in _random_quats(rng, 1000):
        ahrs.quat = tuple(q.tolist())
        R = _rot(ahrs.quat)
        theta = math.asin(max(-1.0, min(1.0, R[0][2])))
        assert ahrs.euler123() == (math.atan2(-R[1][2], R[2][2]), theta, math.atan2(-R[0][1], R[0][0]))


def test_dispatcher_float_path_equals_matrix_product(cfg):
    d = Dispatcher(cfg.vehicle)
    rng = np.random.default_rng(13)
    hover = cfg.vehicle.mass_kg * cfg.environment.gravity_m_s2
    n_sat = 0
    for _ in range(3000):
        thrust = hover * rng.uniform(0.0, 2.5)
        tau = rng.standard_normal(3) * np.array([0.5, 0.5, 0.05]) * rng.uniform(0.0, 4.0)
        f, sat = d.thrusts(thrust, tau)
        n_sat += sat
        if not sat:  # unsaturated: exactly numpy's B^-1 w
            assert np.array_equal(f, np.clip(d.B_inv @ np.array([thrust, *tau]), d.f_min_N, d.f_max_N))
        assert np.all(f >= d.f_min_N) and np.all(f <= d.f_max_N)
        fl, sat2 = d.thrust_list(thrust, *tau.tolist())
        assert sat2 == sat and np.array_equal(np.array(fl), f)
    assert 300 < n_sat < 2700  # both branches exercised
    with pytest.raises(ValueError):
        d.thrust_list(math.nan, 0.0, 0.0, 0.0)


@pytest.fixture()
def emc(cfg) -> EmcController:
    return EmcController.from_config(cfg)


def test_controller_rotor_command_equals_rotor_functions(emc):
    ctrl, T, rotor = emc, emc.T, emc.vehicle.rotor
    rng = np.random.default_rng(14)
    for _ in range(2000):
        omega = rng.uniform(0.0, 1.2 * rotor.omega_max_rad_s, 4)
        f = rng.uniform(-0.2, 1.3, 4) * rotor.thrust_max_N
        ctrl.omega_model = omega.copy()
        cmd = ctrl._rotor_command(0, f.tolist(), True)
        target = speed_for_thrust(f, rotor)
        volts = voltage_for_speed(omega, target, T, rotor)
        assert np.array_equal(cmd.speed_rad_s, target)
        assert np.array_equal(cmd.normalized, volts / rotor.v_max_V)
        assert np.array_equal(ctrl.omega_model, propagate_speed(omega, volts, T, rotor))
        assert np.all((cmd.normalized >= 0.0) & (cmd.normalized <= 1.0))


def test_controller_reaction_correction_equals_array_form(emc):
    ctrl, T, rotor = emc, emc.T, emc.vehicle.rotor
    rng = np.random.default_rng(15)
    for _ in range(1000):
        omega = rng.uniform(0.0, rotor.omega_max_rad_s, 4)
        torque = tuple(rng.standard_normal(3).tolist())
        w_bar = np.maximum(omega, 0.25 * ctrl.w_hover)
        c = rotor.J_r / (2.0 * rotor.c_f * w_bar * T)
        kappa_eff = rotor.kappa_m + float(np.mean(c))
        f_now = rotor.c_f * omega ** 2
        m_z = (torque[2] + float(np.sum(-ctrl.sigma * c * f_now))) * rotor.kappa_m / kappa_eff
        assert ctrl._with_reaction(torque, omega.tolist()) == (torque[0], torque[1], m_z)


def test_manoeuvre_evaluate_equals_chain_state():
    rng = np.random.default_rng(16)
    for _ in range(200):
        x0 = [tuple(rng.standard_normal(4).tolist()) for _ in range(2)]
        target = tuple(rng.uniform(-40.0, 40.0, 2).tolist())
        t_m = float(rng.uniform(2.0, 20.0))
        m = PolynomialManoeuvre.plan(3.0, x0, target, t_m)
        for t in rng.uniform(2.0, 3.0 + 1.2 * t_m, 20):
            out = m.evaluate(float(t))
            tau = min(max(float(t) - 3.0, 0.0), t_m)
            ref = np.array([chain_state(m.x0[k], np.asarray(m.coeffs[k]), tau) for k in range(2)])
            if float(t) - 3.0 >= t_m:
                ref[:, :4] = 0.0
                ref[:, 4] = target
            # to round-off: numpy 2.4's power differs from the kernel's in the last bit (cancels to 1e-11)
            assert out.shape == (2, 5) and np.allclose(out, ref, rtol=1e-12, atol=1e-9)
        end = m.evaluate(3.0 + t_m)   # at rest on the target at the end (polynomial: to round-off)
        assert np.allclose(end[:, 4], target, rtol=0.0, atol=1e-9)
        assert np.allclose(end[:, 1:4], 0.0, rtol=0.0, atol=1e-9)   # jerk, acceleration, velocity


def test_imu_adc_kernel_equals_numpy_ufuncs():
    rng = np.random.default_rng(17)
    hi = np.array([32767.0] * 3 + [2047.0] * 3)
    lo = -hi - 1.0
    lsb = rng.uniform(1e-4, 1e-2, 6)
    block = rng.standard_normal((8, 6)) * 3.0
    for _ in range(2000):
        y0 = rng.standard_normal(6) * rng.choice([1.0, 1e3, 1e5])
        k = int(rng.integers(8))
        y0[rng.integers(6)] = rng.integers(-50, 50) + 0.5 - block[k, 0]   # near a tie (half to even)
        ref = y0 + block[k]
        np.rint(ref, out=ref)
        np.minimum(ref, hi, out=ref)
        np.maximum(ref, lo, out=ref)
        ref *= lsb
        y = y0.copy()
        _adc(y, block, k, hi, lo, lsb)
        assert np.array_equal(y, ref)


def _fma_rational(a: float, b: float, c: float) -> float:
    from fractions import Fraction

    return float(Fraction(a) * Fraction(b) + Fraction(c))


def test_fma_rounds_once():
    from borea_sim._compiled.jit import fma

    rng = np.random.default_rng(21)
    for a, b, c in (rng.standard_normal((3000, 3)) * 10.0 ** rng.uniform(-6, 6, (3000, 3))).tolist():
        assert fma(a, b, c) == _fma_rational(a, b, c)
    assert fma(0.1, 10.0, -1.0) == 2.0 ** -54  # 0.1·10 − 1 exactly (the double 0.1 is 0.1 + 2⁻⁵⁴/10), not 0.0


def test_imu_product_kernel_is_numpy_matrix_product():
    """The IMU's 6×6 product, summed as OpenBLAS's dgemv (the order numpy's ``@`` used before)."""
    from borea_sim.sensors.imu import _product6

    rng = np.random.default_rng(22)
    for _ in range(3000):
        M = rng.standard_normal((6, 6)) * 10.0 ** rng.uniform(-3, 3, (6, 6))
        v = rng.standard_normal(6) * 10.0 ** rng.uniform(-3, 3, 6)
        x = v.tolist()
        exact = [((r[0] * x[0] + r[2] * x[2]) + (r[1] * x[1] + r[3] * x[3]))
                 + _fma_rational(r[4], x[4], r[5] * x[5]) for r in M.tolist()]
        y = np.empty(6)
        _product6(M, *x, y)
        assert y.tolist() == exact
        assert np.allclose(y, M @ v, rtol=1e-13, atol=0.0)  # numpy's product (bit for bit on this BLAS)


def test_plant_advance_equals_step_then_truth(cfg):
    """Plant.advance (n steps in one kernel) gives the Truth of step-by-step stepping, bit for bit,
    across a wind-block boundary and through take-off from the ground."""
    from dataclasses import fields

    from borea_sim.plant.dynamics import Plant

    a = Plant(cfg.vehicle, cfg.environment, 0.005, seed=3)
    b = Plant(cfg.vehicle, cfg.environment, 0.005, seed=3)
    rng = np.random.default_rng(23)
    n_done = 0
    while n_done < Plant.WIND_BLOCK + 40:
        volts = rng.uniform(0.6, 1.0, 4) * cfg.vehicle.rotor.v_max_V
        n = int(rng.integers(1, 7))
        rows = a.advance(volts, n)
        for j in range(n):
            b.step(volts)
            tb, ta = b.truth(), Plant.truth_of_row(b.stamp_ns, rows[j])
            for f in fields(tb):
                va, vb = getattr(ta, f.name), getattr(tb, f.name)
                assert np.array_equal(va, vb) and type(va) is type(vb), f.name
        assert a.stamp_ns == b.stamp_ns and np.array_equal(a.state, b.state)
        assert np.array_equal(a.truth().position_L, b.truth().position_L)
        n_done += n
    assert not b.on_ground


def test_sensor_suite_packed_equals_step_by_step(cfg):
    from dataclasses import replace

    from borea_sim.plant.dynamics import Plant
    from borea_sim.sensors.suite import IMU_TRUTH, SensorSuite

    imu_100 = replace(cfg.sensors, imu=replace(cfg.sensors.imu, rate_hz=100.0))  # every 2nd plant step
    for ideal, sensors in ((False, cfg.sensors), (True, cfg.sensors), (False, imu_100)):
        plant = Plant(cfg.vehicle, cfg.environment, 0.005, seed=4)
        twin = Plant(cfg.vehicle, cfg.environment, 0.005, seed=4)
        s1 = SensorSuite(sensors, cfg.site, 5_000_000, seed=5, ideal=ideal)
        s2 = SensorSuite(sensors, cfg.site, 5_000_000, seed=5, ideal=ideal)
        volts = np.full(4, cfg.vehicle.hover_voltage_V * 1.05)
        for i in range(1100):   # past the IMU's first error block (4096 samples)
            n = 4 if i % 7 else 3   # blocks that do not start on an IMU step, too
            first = plant.stamp_ns + plant.dt_ns
            got = s1.sample_packed(first, plant.advance(volts, n), *IMU_TRUTH, Plant.truth_of_row)
            want = []
            for _ in range(n):
                twin.step(volts)
                want.extend(s2.sample(twin.truth()))
            assert [type(s) for s in got] == [type(s) for s in want]
            for g, w in zip(got, want, strict=True):
                assert repr(g) == repr(w)


def test_yaml_fast_parser_gives_the_same_config():
    import yaml

    from borea_sim.config import _parse_yaml, config_dir

    files = sorted(config_dir().rglob("*.yaml"))
    assert len(files) > 10
    for f in files:
        text = f.read_text(encoding="utf-8")
        assert repr(_parse_yaml(text)) == repr(yaml.safe_load(text)), f


def test_magnetometer_kernel_equals_matrix_products(cfg):
    """The magnetometer reading, summed as numpy's two 3×3 products summed it (OpenBLAS dgemv)."""
    from borea_sim.maths.frames import quat_to_matrix
    from borea_sim.sensors.magnetometer import _field_B, _reading

    rng = np.random.default_rng(24)
    f = cfg.site.magnetic_field_L()
    S = np.eye(3) + rng.standard_normal((3, 3)) * 0.05
    h = rng.standard_normal(3) * 1e-6
    noise = rng.standard_normal((4, 3)) * 1e-7
    hi = np.array([1e-4, 1e-4, 2e-5])
    for q in _random_quats(rng, 2000):
        b = np.empty(3)
        _field_B(q, f, b)
        R = quat_to_matrix(q)
        assert b.tolist() == [(R[0, i] * f[0] + R[1, i] * f[1]) + R[2, i] * f[2] for i in range(3)]
        assert np.allclose(b, R.T @ f, rtol=1e-13, atol=1e-20)
        k = int(rng.integers(4))
        for res in (0.0, 1.5e-7):
            y = np.empty(3)
            _reading(S, b, h, noise, k, hi, res, y)
            ref = [min(max((_fma_rational(S[i, 2], b[2], _fma_rational(S[i, 0], b[0], S[i, 1] * b[1])) + h[i])
                           + noise[k, i], -hi[i]), hi[i]) for i in range(3)]
            if res > 0.0:
                ref = [float(np.rint(v / res)) * res for v in ref]
            assert y.tolist() == ref
            old = np.clip(S @ b + h + noise[k], -hi, hi)
            assert np.allclose(y, np.rint(old / res) * res if res else old, rtol=1e-12, atol=res)
