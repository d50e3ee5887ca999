"""Sensor suite: configuration errors, multi-rate schedule, ideal switch, seeding, speed."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from borea_sim.config import ConfigError, config_dir
from borea_sim.maths.frames import euler123_to_quat, quat_to_matrix
from borea_sim.maths.geodesy import geodetic_to_enu
from borea_sim.sensors.suite import SensorParams, SensorSuite, SiteParams, load_sensors, load_site
from borea_sim.signals import GpsSample, GpsVelocitySample, ImuSample, MagSample, RangeSample, Truth

DT_NS = 5_000_000          # paper Table 2: 5 ms time unit
ORDER = {ImuSample: 0, GpsSample: 1, GpsVelocitySample: 1, RangeSample: 2, MagSample: 3}


def make_truth(k: int) -> Truth:
    """A smooth synthetic flight: climbing, turning, slightly tilted."""
    t = k * DT_NS * 1e-9
    return Truth(stamp_ns=k * DT_NS,
                 position_L=np.array([2.0 * math.sin(0.3 * t), 1.5 * t, 1.0 + 0.2 * t]),
                 velocity_L=np.array([0.6 * math.cos(0.3 * t), 1.5, 0.2]),
                 quat_LB=euler123_to_quat(0.05 * math.sin(t), -0.04, 0.1 * t),
                 omega_B=np.array([0.05 * math.cos(t), 0.0, 0.1]),
                 rotor_speed=np.full(4, 400.0), rotor_thrust=np.full(4, 3.7),
                 specific_force_B=np.array([0.2 * math.sin(t), -0.3, 9.81 + 0.1 * math.cos(t)]),
                 wind_L=np.zeros(3), on_ground=False)


@pytest.fixture(scope="module")
def params() -> SensorParams:
    return load_sensors()


@pytest.fixture(scope="module")
def site() -> SiteParams:
    return load_site()


@pytest.fixture(scope="module")
def truths() -> list[Truth]:
    return [make_truth(k) for k in range(400)]          # 2 s


def run(suite: SensorSuite, truths: list[Truth]) -> list[tuple[int, object]]:
    out = []
    for tr in truths:
        out.extend((tr.stamp_ns, s) for s in suite.sample(tr))
    return out


def of_type(samples, cls):
    return [s for _, s in samples if isinstance(s, cls)]


def write_modified(tmp_path: Path, section: str, key: str, value) -> Path:
    data = yaml.safe_load((config_dir() / "sensors.yaml").read_text())
    where = data
    for name in section.split("."):     # "imu.accel": a nested section
        where = where[name]
    if value is dataclasses.MISSING:
        del where[key]
    else:
        where[key] = value
    path = tmp_path / "sensors.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


# ------------------------------------------------------------------ configuration

def test_shipped_configs_load(params, site):
    assert params.imu.part.startswith("Bosch") and params.gps.part.startswith("u-blox")
    assert params.rates_hz() == {"imu": 200.0, "gps": 10.0, "ultrasound": 10.0, "magnetometer": 20.0}
    assert site.home == (45.0625, 7.6621, 287.0)


@pytest.mark.parametrize(("section", "key", "value", "match"), [
    ("imu", "accel_noise_densty_m_s2_rthz", 1e-3, "unknown key 'accel_noise_densty_m_s2_rthz'"),
    ("gps", "correlation_time_s", float("nan"), "gps.correlation_time_s: must be a finite number"),
    ("ultrasound", "dropout_probability", 1.5, "must be <= 1.0"),
    ("magnetometer", "noise_std_T", -1e-7, "must be >= 0.0"),
    ("imu.accel", "bits", 16.5, "imu.accel.bits: expected an integer"),
    ("imu.gyro", "noise_density", -1.0, "imu.gyro.noise_density: must be >= 0.0"),
    ("gps", "rate_hz", dataclasses.MISSING, "gps.rate_hz: missing required key"),
    ("ultrasound", "min_range_m", 9.0, "min_range_m"),
])
def test_bad_sensor_config_raises_one_line_config_error(tmp_path, section, key, value, match):
    path = write_modified(tmp_path, section, key, value)
    with pytest.raises(ConfigError, match=match) as err:
        load_sensors(path)
    assert "\n" not in str(err.value)


def test_bad_site_config(tmp_path):
    data = yaml.safe_load((config_dir() / "site.yaml").read_text())
    data["magnetic_intensity_T"] = 47584.0          # nT by mistake
    (tmp_path / "site.yaml").write_text(yaml.safe_dump(data))
    with pytest.raises(ConfigError, match="magnetic_intensity_T"):
        load_site(tmp_path / "site.yaml")
    with pytest.raises(ConfigError, match="file not found"):
        load_site(tmp_path / "missing.yaml")


def test_rate_not_dividing_plant_rate_is_config_error(params, site):
    bad = dataclasses.replace(params, gps=dataclasses.replace(params.gps, rate_hz=7.0))
    msg = r"sensors\.gps\.rate_hz: 7 Hz is not an integer divisor of the plant rate 200 Hz"
    with pytest.raises(ConfigError, match=msg):
        SensorSuite(bad, site, DT_NS, seed=0)
    fast = dataclasses.replace(params, magnetometer=dataclasses.replace(params.magnetometer, rate_hz=400.0))
    with pytest.raises(ConfigError, match="magnetometer"):
        SensorSuite(fast, site, DT_NS, seed=0)
    # 40 Hz divides 200 Hz.
    assert SensorSuite(dataclasses.replace(params, magnetometer=dataclasses.replace(
        params.magnetometer, rate_hz=40.0)), site, DT_NS, seed=0).rates_hz["magnetometer"] == 40.0


def test_bad_arguments(params, site, truths):
    with pytest.raises(ValueError, match="plant_dt_ns"):
        SensorSuite(params, site, 0, seed=0)
    with pytest.raises(ValueError, match="seed"):
        SensorSuite(params, site, DT_NS, seed=-1)
    suite = SensorSuite(params, site, DT_NS, seed=0)
    with pytest.raises(ValueError, match="multiple"):
        suite.sample(dataclasses.replace(truths[1], stamp_ns=DT_NS + 1))


def test_covariances_match_sensor_parameters(params):
    c = params.covariances()
    np.testing.assert_allclose(np.diag(c.accel_B), params.imu.accel.noise_std(200.0) ** 2)
    np.testing.assert_allclose(np.diag(c.gyro_B), params.imu.gyro.noise_std(200.0) ** 2)
    h, v = params.gps.horizontal_std_m, params.gps.vertical_std_m
    np.testing.assert_allclose(np.diag(c.gps_enu), [h**2, h**2, v**2])
    assert c.range_m2 == params.ultrasound.variance_m2
    np.testing.assert_allclose(np.diag(c.mag_B), params.magnetometer.noise_std_total_T**2)
    # Gyro: 0.014 °/s/√Hz at 200 Hz → 3.46e-3 rad/s per sample (quantisation adds little).
    assert math.sqrt(c.gyro_B[0, 0]) == pytest.approx(math.radians(0.014) * math.sqrt(200.0), rel=0.02)


# ------------------------------------------------------------------ schedule

def test_rates_stamps_and_order(params, site, truths):
    suite = SensorSuite(params, site, DT_NS, seed=1)
    assert suite.rates_hz == params.rates_hz()
    per_step: dict[int, list] = {}
    for stamp, s in run(suite, truths):
        per_step.setdefault(stamp, []).append(s)
    assert len(per_step) == 400                              # an IMU sample every step
    for stamp, samples in per_step.items():
        ranks = [ORDER[type(s)] for s in samples]
        assert ranks == sorted(ranks) and ranks[0] == 0
        assert samples[0].stamp_ns == stamp
        for s in samples:
            if isinstance(s, RangeSample | MagSample):
                assert s.stamp_ns == stamp                      # measured and delivered at once
    counts = {cls: sum(isinstance(s, cls) for v in per_step.values() for s in v) for cls in ORDER}
    assert counts == {ImuSample: 400, GpsSample: 20, GpsVelocitySample: 20, RangeSample: 20, MagSample: 40}
    mag_stamps = [s.stamp_ns for v in per_step.values() for s in v if isinstance(s, MagSample)]
    assert np.all(np.diff(mag_stamps) == 50_000_000)        # 20 Hz


# ------------------------------------------------------------------ ideal switch

def test_ideal_suite_gives_truth_exactly(params, site, truths):
    ideal = run(SensorSuite(params, site, DT_NS, seed=2, ideal=True), truths)
    noisy = run(SensorSuite(params, site, DT_NS, seed=2), truths)
    by_stamp = {t.stamp_ns: t for t in truths}
    # Same rates and validity stamps as the noisy suite (GNSS delivered 0 s after validity).
    gnss = (GpsSample, GpsVelocitySample)
    assert [(type(s), s.stamp_ns) for _, s in ideal if not isinstance(s, gnss)] == \
        [(type(s), s.stamp_ns) for _, s in noisy if not isinstance(s, gnss)]
    gps_ideal = [s.stamp_ns for s in of_type(ideal, GpsSample)]
    assert gps_ideal == [s.stamp_ns for s in of_type(noisy, GpsSample)]
    field_L = site.magnetic_field_L()
    for delivered, s in ideal:
        tr = by_stamp[s.stamp_ns]
        if isinstance(s, ImuSample):
            np.testing.assert_array_equal(s.accel_B, tr.specific_force_B)
            np.testing.assert_array_equal(s.gyro_B, tr.omega_B)
        elif isinstance(s, GpsSample):
            assert delivered == s.stamp_ns
            enu = geodetic_to_enu(s.latitude_deg, s.longitude_deg, s.altitude_m, site.home)
            np.testing.assert_allclose(enu, tr.position_L, atol=1e-6)
        elif isinstance(s, GpsVelocitySample):
            assert delivered == s.stamp_ns and s.velocity_L_m_s == tuple(tr.velocity_L.tolist())
        elif isinstance(s, RangeSample):
            R = quat_to_matrix(tr.quat_LB)
            tilt = math.acos(R[2, 2])
            z = tr.position_L[2]
            r = z if tilt <= params.ultrasound.beam_half_angle_rad else \
                z / math.cos(tilt - params.ultrasound.beam_half_angle_rad)
            assert s.range_m == float(np.float32(r))
        else:
            np.testing.assert_allclose(s.field_B, quat_to_matrix(tr.quat_LB).T @ field_L, rtol=0, atol=1e-18)
    # And the noisy suite is not the truth.
    imu_noisy = of_type(noisy, ImuSample)
    assert np.abs(imu_noisy[0].gyro_B - truths[0].omega_B).max() > 1e-4


# ------------------------------------------------------------------ seeding

def flatten(samples) -> np.ndarray:
    vals = []
    for _, s in samples:
        if isinstance(s, ImuSample):
            vals.extend([*s.accel_B, *s.gyro_B])
        elif isinstance(s, GpsSample):
            vals.extend([s.latitude_deg, s.longitude_deg, s.altitude_m])
        elif isinstance(s, GpsVelocitySample):
            vals.extend(s.velocity_L_m_s)
        elif isinstance(s, RangeSample):
            vals.append(s.range_m)
        else:
            vals.extend(s.field_B)
    return np.array(vals)


def per_sensor(samples) -> dict[type, np.ndarray]:
    return {cls: flatten([(0, s) for _, s in samples if isinstance(s, cls)]) for cls in ORDER}


def test_same_seed_same_samples_different_seed_differs(params, site, truths):
    a = flatten(run(SensorSuite(params, site, DT_NS, seed=7), truths))
    b = flatten(run(SensorSuite(params, site, DT_NS, seed=7), truths))
    c = flatten(run(SensorSuite(params, site, DT_NS, seed=8), truths))
    np.testing.assert_array_equal(a, b)
    assert a.shape == c.shape and not np.array_equal(a, c)


def test_changing_one_sensor_leaves_the_others_unchanged(params, site, truths):
    base = per_sensor(run(SensorSuite(params, site, DT_NS, seed=9), truths))
    noisier_mag = dataclasses.replace(
        params, magnetometer=dataclasses.replace(params.magnetometer, noise_std_T=3e-6))
    other = per_sensor(run(SensorSuite(noisier_mag, site, DT_NS, seed=9), truths))
    for cls in (ImuSample, GpsSample, RangeSample):
        np.testing.assert_array_equal(base[cls], other[cls])
    assert not np.array_equal(base[MagSample], other[MagSample])
    coarser_accel = dataclasses.replace(params.imu.accel, bits=12)
    faster_imu_noise = dataclasses.replace(params, imu=dataclasses.replace(params.imu, accel=coarser_accel))
    other = per_sensor(run(SensorSuite(faster_imu_noise, site, DT_NS, seed=9), truths))
    for cls in (GpsSample, RangeSample, MagSample):
        np.testing.assert_array_equal(base[cls], other[cls])


def test_sensor_streams_are_independent(params, site):
    suite = SensorSuite(params, site, DT_NS, seed=10)
    imu = suite.imu.errors.draw(20000)
    gps = suite.gps.errors.draw(20000)
    x = (imu[:, 3] - imu[:, 3].mean()) / imu[:, 3].std()
    y = (gps[:, 0] - gps[:, 0].mean()) / gps[:, 0].std()
    z = np.diff(gps[:, 0])                                  # whiten the correlated GNSS error
    assert abs(np.mean(x * y)) < 0.1                         # GM-correlated: loose bound
    assert abs(np.corrcoef(np.diff(imu[:, 3]), z)[0, 1]) < 4.0 / math.sqrt(len(z))
