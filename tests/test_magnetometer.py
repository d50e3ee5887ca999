"""Magnetometer: site field in B, heading recovery, hard/soft iron, noise and ADC."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from borea_sim.config import ConfigError, load_dataclass
from borea_sim.maths.frames import euler123_to_quat, quat_to_matrix, rot_x, rot_y
from borea_sim.sensors.magnetometer import Magnetometer, MagnetometerParams
from borea_sim.sensors.suite import SiteParams, load_sensors, load_site
from borea_sim.signals import MagSample, Truth


def make_truth(quat_LB: np.ndarray, stamp_ns: int = 0) -> Truth:
    return Truth(stamp_ns=stamp_ns, position_L=np.zeros(3), velocity_L=np.zeros(3), quat_LB=quat_LB,
                 omega_B=np.zeros(3), rotor_speed=np.zeros(4), rotor_thrust=np.zeros(4),
                 specific_force_B=np.array([0.0, 0.0, 9.80665]), wind_L=np.zeros(3), on_ground=False)


@pytest.fixture(scope="module")
def params() -> MagnetometerParams:
    return load_sensors().magnetometer


@pytest.fixture(scope="module")
def site() -> SiteParams:
    return load_site()


def quiet(p: MagnetometerParams) -> MagnetometerParams:
    return dataclasses.replace(p, noise_std_T=0.0, hard_iron_std_T=0.0, soft_iron_scale_std=0.0,
                               soft_iron_cross_std=0.0, resolution_T=0.0)


def heading_from_field(m_B: np.ndarray, roll: float, pitch: float, m_L: np.ndarray) -> float:
    """Yaw ψ of ``R_LB = X(φ)Y(θ)Z(ψ)`` from a body field reading, given roll, pitch and the site field.

    ``m_L = R_LB m_B`` ⇒ ``Z(ψ) m_B = Y(θ)ᵀ X(φ)ᵀ m_L =: v``; ``Z(ψ)`` turns the xy-plane by ψ, so
    ``ψ = atan2(v_y, v_x) − atan2(m_y, m_x)``.
    """
    v = rot_y(pitch).T @ rot_x(roll).T @ m_L
    return math.atan2(v[1], v[0]) - math.atan2(m_B[1], m_B[0])


def wrap(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def test_site_field_vector(site):
    m = site.magnetic_field_L()
    assert np.linalg.norm(m) == pytest.approx(site.magnetic_intensity_T, rel=1e-12)
    inclination = math.degrees(math.atan2(-m[2], math.hypot(m[0], m[1])))
    assert inclination == pytest.approx(site.magnetic_inclination_deg)
    assert math.degrees(math.atan2(m[0], m[1])) == pytest.approx(site.magnetic_declination_deg)
    assert m[2] < 0.0 and m[1] > 0.0                         # northern hemisphere: down and north


def test_ideal_norm_equals_site_intensity(params, site):
    mag = Magnetometer(params, np.random.default_rng(0), site.magnetic_field_L(), ideal=True)
    rng = np.random.default_rng(1)
    for _ in range(200):
        q = rng.standard_normal(4)
        q /= np.linalg.norm(q)
        s = mag.measure(make_truth(q))
        assert isinstance(s, MagSample)
        assert np.linalg.norm(s.field_B) == pytest.approx(site.magnetic_intensity_T, rel=1e-12)
        np.testing.assert_allclose(quat_to_matrix(q) @ s.field_B, site.magnetic_field_L(), atol=1e-18)


def test_heading_recovered_from_field_with_yaw(params, site):
    ideal = Magnetometer(params, np.random.default_rng(2), site.magnetic_field_L(), ideal=True)
    noisy = Magnetometer(params, np.random.default_rng(2), site.magnetic_field_L())
    m_L = site.magnetic_field_L()
    # Level: the compass heading is magnetic north's azimuth (90° − D from East) minus the field angle.
    for yaw in (-2.0, 0.0, 0.7, 3.0):
        m = ideal.measure(make_truth(euler123_to_quat(0.0, 0.0, yaw))).field_B
        psi = math.radians(90.0 - site.magnetic_declination_deg) - math.atan2(m[1], m[0])
        assert wrap(psi - yaw) == pytest.approx(0.0, abs=1e-9)
    rng = np.random.default_rng(3)
    worst_noisy = 0.0
    for _ in range(200):
        roll, pitch, yaw = rng.uniform(-0.35, 0.35), rng.uniform(-0.35, 0.35), rng.uniform(-math.pi, math.pi)
        q = euler123_to_quat(roll, pitch, yaw)
        psi = heading_from_field(ideal.measure(make_truth(q)).field_B, roll, pitch, m_L)
        assert wrap(psi - yaw) == pytest.approx(0.0, abs=1e-9)
        psi_n = heading_from_field(noisy.measure(make_truth(q)).field_B, roll, pitch, m_L)
        worst_noisy = max(worst_noisy, abs(wrap(psi_n - yaw)))
    # Residual calibration errors (1 µT hard iron, 1 % soft iron) over a 22.9 µT horizontal field.
    assert 1e-4 < worst_noisy < math.radians(8.0)


def test_configured_hard_and_soft_iron_applied(params, site):
    h = (10e-6, -5e-6, 2e-6)
    S = (1.02, 0.01, -0.005, 0.01, 0.97, 0.003, -0.005, 0.003, 1.01)
    p = dataclasses.replace(quiet(params), hard_iron_T=h, soft_iron_matrix=S)
    mag = Magnetometer(p, np.random.default_rng(4), site.magnetic_field_L())
    q = euler123_to_quat(0.1, -0.2, 1.0)
    b = quat_to_matrix(q).T @ site.magnetic_field_L()
    np.testing.assert_allclose(mag.measure(make_truth(q)).field_B, np.reshape(S, (3, 3)) @ b + np.array(h),
                               rtol=0, atol=1e-15)


def test_drawn_hard_and_soft_iron(params, site):
    p = dataclasses.replace(params, noise_std_T=0.0, resolution_T=0.0)
    q = euler123_to_quat(0.0, 0.0, 0.4)
    b = quat_to_matrix(q).T @ site.magnetic_field_L()
    mag = Magnetometer(p, np.random.default_rng(5), site.magnetic_field_L())
    expected = mag.soft_iron @ b + mag.hard_iron_T
    np.testing.assert_allclose(mag.measure(make_truth(q)).field_B, expected, atol=1e-15)
    assert np.allclose(mag.soft_iron, mag.soft_iron.T)
    draws = [Magnetometer(p, np.random.default_rng(s), site.magnetic_field_L()) for s in range(300)]
    hard = np.array([d.hard_iron_T for d in draws])
    diag = np.array([np.diag(d.soft_iron) - 1.0 for d in draws])
    assert hard.std() == pytest.approx(p.hard_iron_std_T, rel=0.1)
    assert diag.std() == pytest.approx(p.soft_iron_scale_std, rel=0.1)


def test_noise_quantisation_and_saturation(params, site):
    mag = Magnetometer(params, np.random.default_rng(6), site.magnetic_field_L())
    q = euler123_to_quat(0.0, 0.0, 0.0)
    y = np.array([mag.measure(make_truth(q)).field_B for _ in range(5000)])
    steps = y / params.resolution_T
    np.testing.assert_allclose(steps, np.rint(steps), atol=1e-6)
    np.testing.assert_allclose(y.std(axis=0), params.noise_std_total_T, rtol=0.1)
    strong = Magnetometer(quiet(params), np.random.default_rng(7), np.array([2e-3, 0.0, -3e-3]))
    out = strong.measure(make_truth(q)).field_B
    np.testing.assert_allclose(out, [params.range_xy_T, 0.0, -params.range_z_T], atol=1e-12)


def test_bad_soft_iron_matrix_rejected(params):
    data = {f.name: getattr(params, f.name) for f in dataclasses.fields(params)}
    data["soft_iron_matrix"] = [1.0] * 8
    with pytest.raises(ConfigError, match="9 values"):
        load_dataclass(MagnetometerParams, data, "sensors.yaml: magnetometer")
    data["soft_iron_matrix"] = [0.0] * 9
    with pytest.raises(ConfigError, match="singular"):
        load_dataclass(MagnetometerParams, data, "sensors.yaml: magnetometer")
