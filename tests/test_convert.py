"""signals dataclasses <-> ROS message mirrors: exact round trips, also through CDR bytes."""

import math

import numpy as np
import pytest

from borea_msgs_schema.cdr import deserialize, serialize
from borea_msgs_schema.idl.nav_msgs import Odometry
from borea_ros import convert
from borea_sim.design.odometry import predictor_covariance
from borea_sim.sensors.ultrasound import Ultrasound
from borea_sim.signals import (
    EmcCommand,
    GpsSample,
    GuidanceState,
    ImuSample,
    MagSample,
    NavEstimate,
    RangeSample,
    RotorCommand,
    Truth,
)
from borea_sim.sim_config import load_sim_config

_COV = predictor_covariance(load_sim_config())


def _eq(a, b) -> bool:
    """Field-by-field exact equality (arrays elementwise, NaN-free inputs)."""
    for name in a.__slots__:
        x, y = getattr(a, name), getattr(b, name)
        if not np.array_equal(np.asarray(x), np.asarray(y)) or (type(x) is not type(y) and not (
                isinstance(x, np.ndarray | tuple) and isinstance(y, np.ndarray | tuple))):
            return False
    return True


def _cdr(msg):
    return deserialize(serialize(msg), type(msg))


@pytest.fixture
def rng():
    return np.random.default_rng(7)


def test_truth_roundtrip_is_exact(rng):
    v = lambda n: rng.standard_normal(n) * 10 ** rng.uniform(-8, 3)  # noqa: E731
    t = Truth(123_456_789_005, v(3), v(3), v(4), v(3), v(4), v(4), v(3), v(3), True)
    back = convert.truth_from_msg(_cdr(convert.truth_to_msg(t)))
    assert _eq(t, back) and back.stamp_ns == t.stamp_ns and back.on_ground is True


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_sensor_samples_roundtrip_exactly(seed):
    rng = np.random.default_rng(seed)
    stamp = int(rng.integers(0, 10**9)) * 5_000_000
    imu = ImuSample(stamp, rng.standard_normal(3) * 9.8, rng.standard_normal(3))
    gps = GpsSample(stamp, 45.0 + rng.random(), 7.6 + rng.random(), 287.0 + rng.random(), 0,
                    float(rng.random()) * 3, float(rng.random()) * 5)
    mag = MagSample(stamp, rng.standard_normal(3) * 4e-5)
    for s, to, fro in ((imu, convert.imu_to_msg, convert.imu_from_msg),
                       (gps, convert.gps_to_msg, convert.gps_from_msg),
                       (mag, convert.mag_to_msg, convert.mag_from_msg)):
        assert _eq(s, fro(_cdr(to(s)))), type(s).__name__


def test_range_sample_from_the_model_survives_float32():
    cfg = load_sim_config()
    us = Ultrasound(cfg.sensors.ultrasound, np.random.default_rng(1))
    from borea_sim.plant.dynamics import Plant

    plant = Plant(cfg.vehicle, cfg.environment, cfg.gnc.timing.plant_dt_s, 1)
    plant.reset((0.0, 0.0, 0.0), 0.0)
    plant.set_state((0.0, 0.0, 2.345), np.zeros(3), np.array([1.0, 0.0, 0.0, 0.0]), np.zeros(3),
                    np.zeros(4))
    s = us.measure(plant.truth())
    for value in (s.range_m, s.min_range_m, s.max_range_m, s.field_of_view_rad, s.variance_m2):
        assert float(np.float32(value)) == value  # already float32-exact in the batch sample
    assert convert.range_from_msg(_cdr(convert.range_to_msg(s))) == s
    far = RangeSample(0, math.inf, s.min_range_m, s.max_range_m, s.field_of_view_rad, s.variance_m2)
    assert convert.range_from_msg(_cdr(convert.range_to_msg(far))).range_m == math.inf


def test_gnc_signals_roundtrip_exactly(rng):
    f = lambda: float(rng.standard_normal() * 10 ** rng.uniform(-6, 2))  # noqa: E731
    t3 = lambda: (f(), f(), f())  # noqa: E731
    nav = NavEstimate(40_000_000, t3(), t3(), t3(), (f(), f()), (f(), f()), (f(), f()), f(), f(), f(),
                      (f(), f(), f(), f()), t3(), t3(), True)
    ref = GuidanceState(40_000_000, t3(), t3(), t3(), t3(), t3(), f(), t3(), 1, 2, f())
    cmd = RotorCommand(40_000_000, rng.random(4) * 900, rng.random(4), True)
    emc = EmcCommand(40_000_000, f(), f(), (f(), f()), f())
    assert convert.nav_from_msg(_cdr(convert.nav_to_msg(nav))) == nav
    assert convert.guidance_from_msg(_cdr(convert.guidance_to_msg(ref))) == ref
    assert convert.emc_from_msg(_cdr(convert.emc_to_msg(emc))) == emc
    assert _eq(cmd, convert.rotor_from_msg(_cdr(convert.rotor_to_msg(cmd))))


def test_truth_odometry_twist_is_body_velocity():
    # yawed 90 deg (body x = L y): flying along L +y is body +x
    h = math.sqrt(0.5)
    t = Truth(0, np.zeros(3), np.array([0.0, 2.0, 0.0]), np.array([h, 0.0, 0.0, h]),
              np.array([0.1, 0.2, 0.3]),
              np.zeros(4), np.zeros(4), np.zeros(3), np.zeros(3), False)
    o = convert.truth_odometry(t)
    assert o.header.frame_id == "map" and o.child_frame_id == "base_link"
    assert o.twist.twist.linear.x == pytest.approx(2.0) and abs(o.twist.twist.linear.y) < 1e-12
    q = o.pose.pose.orientation
    assert (q.w, q.x, q.y, q.z) == (h, 0.0, 0.0, h)  # geometry_msgs order x, y, z, w


def test_imu_message_says_no_orientation():
    m = convert.imu_to_msg(ImuSample(0, np.zeros(3), np.zeros(3)), np.eye(3) * 2.0, np.eye(3) * 3.0)
    assert m.orientation_covariance[0] == -1.0
    assert m.linear_acceleration_covariance[0] == 2.0 and m.angular_velocity_covariance[8] == 3.0


def test_not_a_sample_is_a_value_error():
    with pytest.raises(ValueError, match="not a sensor sample"):
        convert.sample_to_msg(object())


@pytest.mark.parametrize("seed", [11, 12])
def test_cdr_fast_paths_are_byte_identical_and_exact(seed):
    """Every ``*_cdr`` hot path writes the mirror path's bytes and reads back exactly the same values."""
    rng = np.random.default_rng(seed)
    f = lambda: float(rng.standard_normal() * 10 ** rng.uniform(-6, 3))  # noqa: E731
    t3 = lambda: (f(), f(), f())  # noqa: E731
    v = lambda n: rng.standard_normal(n) * 10 ** rng.uniform(-8, 3)  # noqa: E731
    stamp = int(rng.integers(0, 10**6)) * 5_000_000 + 1
    truth = Truth(stamp, v(3), v(3), v(4), v(3), v(4), v(4), v(3), v(3), bool(rng.integers(2)))
    imu = ImuSample(stamp, v(3), v(3))
    gps = GpsSample(stamp, 45.0 + f(), 7.6 + f(), 287.0 + f(), 0, abs(f()), abs(f()))
    f32 = lambda x: float(np.float32(x))  # noqa: E731  (the ultrasound model's values are float32-exact)
    rng_s = RangeSample(stamp, f32(f()), f32(0.2), 4.0, f32(0.26), f32(1e-4))
    mag = MagSample(stamp, v(3))
    nav = NavEstimate(stamp, t3(), t3(), t3(), (f(), f()), (f(), f()), (f(), f()), f(), f(), f(),
                      (f(), f(), f(), f()), t3(), t3(), True)
    ref = GuidanceState(stamp, t3(), t3(), t3(), t3(), t3(), f(), t3(), 1, 2, f())
    cmd = RotorCommand(stamp, rng.random(4) * 900, rng.random(4), True)
    emc = EmcCommand(stamp, f(), f(), (f(), f()), f())
    cov_a, cov_g = np.diag(v(3)) ** 2, np.diag(v(3)) ** 2
    pairs = [
        (convert.truth_to_cdr(truth), convert.truth_to_msg(truth)),
        (convert.clock_cdr(stamp), convert.clock_msg(stamp)),
        (convert.truth_odometry_cdr(truth), convert.truth_odometry(truth)),
        (convert.imu_to_cdr(imu, cov_a, cov_g), convert.imu_to_msg(imu, cov_a, cov_g)),
        (convert.sample_to_cdr(imu), convert.imu_to_msg(imu)),
        (convert.sample_to_cdr(gps), convert.gps_to_msg(gps)),
        (convert.sample_to_cdr(rng_s), convert.range_to_msg(rng_s)),
        (convert.sample_to_cdr(mag), convert.mag_to_msg(mag)),
        (convert.nav_to_cdr(nav), convert.nav_to_msg(nav)),
        (convert.nav_odometry_cdr(nav), convert.nav_odometry(nav)),
        (convert.model_error_cdr(nav), convert.model_error_msg(nav)),
        (convert.guidance_to_cdr(ref), convert.guidance_to_msg(ref)),
        (convert.reference_odometry_cdr(ref), convert.reference_odometry(ref)),
        (convert.rotor_to_cdr(cmd), convert.rotor_to_msg(cmd)),
        (convert.emc_to_cdr(emc), convert.emc_to_msg(emc)),
        (convert.nav_odometry_cdr(nav, _COV), convert.nav_odometry(nav, _COV)),  # covariances filled
    ]
    for fast, msg in pairs:
        assert fast == serialize(msg), type(msg).__name__
    assert _eq(convert.truth_from_cdr(pairs[0][0]), truth)
    assert _eq(convert.imu_from_cdr(pairs[3][0]), imu)
    assert convert.gps_from_cdr(pairs[5][0]) == gps
    assert convert.range_from_cdr(pairs[6][0]) == rng_s
    assert _eq(convert.mag_from_cdr(pairs[7][0]), mag)
    assert convert.nav_from_cdr(pairs[8][0]) == nav
    assert convert.guidance_from_cdr(pairs[11][0]) == ref
    assert _eq(convert.rotor_from_cdr(pairs[13][0]), cmd)
    assert convert.emc_from_cdr(pairs[14][0]) == emc
    assert convert.stamp_from_cdr(pairs[8][0]) == stamp
    odom = deserialize(pairs[-1][0], Odometry)
    assert np.allclose(odom.pose.covariance, _COV.pose.ravel())
    assert odom.twist.covariance[35] == _COV.twist_L[5, 5]
    sync = convert.sync_to_cdr(stamp, 7, 8, 1, 2, 3)
    assert convert.sync_from_cdr(sync) == (stamp, (8, 1, 2, 3))


def test_flat_codec_matches_cyclonedds_for_every_fixed_layout_type():
    from borea_msgs_schema.flatcdr import FlatCodec, flatten
    from borea_msgs_schema.idl import IDL_TYPES
    from borea_msgs_schema.samples import random_message

    rng = np.random.default_rng(3)
    n = 0
    for T in IDL_TYPES.values():
        try:
            codec = FlatCodec(T)
        except ValueError:
            continue  # sequences (DiagnosticArray, BatteryState, ...) keep the generic path
        for _ in range(5):
            m = random_message(T, rng)
            data = serialize(m)
            assert codec.encode(flatten(m)) == data, T.__name__
            assert codec.decode(data) == [x.item() if isinstance(x, np.generic) else x for x in flatten(m)]
        n += 1
    assert n >= 25
    codec = FlatCodec(IDL_TYPES["sensor_msgs/msg/Imu"])
    with pytest.raises(ValueError, match="do not decode"):
        codec.decode(serialize(convert.imu_to_msg(ImuSample(0, np.zeros(3), np.zeros(3))))[:100])
    with pytest.raises(ValueError, match="expected 40 values"):
        codec.encode([0, 0])


@pytest.mark.parametrize("n", [1, 2, 4, 5])
def test_truth_batch_fast_path_is_byte_identical_and_exact(n):
    """PlantTruthBatch (a sequence of PlantTruth, each with a string frame): the fast codec writes the
    mirror path's bytes for any length (the element alignment shifts with n) and reads back every truth."""
    rng = np.random.default_rng(20 + n)
    v = lambda k: rng.standard_normal(k) * 10 ** rng.uniform(-8, 3)  # noqa: E731
    truths = [Truth(5_000_000 * (i + 1) + 3, v(3), v(3), v(4), v(3), v(4), v(4), v(3), v(3), bool(i % 2))
              for i in range(n)]
    fast = convert.truth_batch_to_cdr(truths)
    msg = convert.truth_batch_to_msg(truths)
    assert fast == serialize(msg)
    assert convert.stamp_from_cdr(fast) == truths[-1].stamp_ns  # header: the tick the batch completes
    for back in (convert.truth_batch_from_cdr(fast), convert.truth_batch_from_msg(_cdr(msg))):
        assert len(back) == n and all(_eq(a, b) for a, b in zip(truths, back, strict=True))
    with pytest.raises(ValueError, match="at least one truth"):
        convert.truth_batch_to_cdr([])
    with pytest.raises(ValueError, match="do not decode"):
        convert.truth_batch_from_cdr(fast[:-40])  # truncated element
    bad = bytearray(fast)
    bad[20:24] = (10**6).to_bytes(4, "little")  # the count: after encapsulation 4, stamp 8, "map" 4 + 4
    with pytest.raises(ValueError, match="element count"):
        convert.truth_batch_from_cdr(bytes(bad))


def test_flat_seq_codec_rejects_a_type_without_trailing_sequence():
    from borea_msgs_schema.flatcdr import FlatSeqCodec
    from borea_msgs_schema.idl.borea_msgs import PlantTruth

    with pytest.raises(ValueError, match="not a sequence"):
        FlatSeqCodec(PlantTruth)


def test_fast_paths_take_tuples_where_signals_hold_arrays():
    """Callers may build a signal with tuples (e.g. a zero command): same bytes as with arrays."""
    arr = convert.rotor_to_cdr(RotorCommand(5, np.array([1.0, 2.0, 3.0, 4.0]), np.full(4, 0.25), True))
    assert convert.rotor_to_cdr(RotorCommand(5, (1.0, 2.0, 3.0, 4.0), (0.25,) * 4, True)) == arr
    assert convert.rotor_to_cdr(RotorCommand(5, [1, 2, 3, 4], [0.25] * 4, True)) == arr
    imu = convert.imu_to_cdr(ImuSample(5, np.array([0.5, 0.0, 9.75]), np.array([0.125, 0.0, 0.0])))
    assert convert.imu_to_cdr(ImuSample(5, (0.5, 0.0, 9.75), (0.125, 0.0, 0.0))) == imu
    assert convert.mag_to_cdr(MagSample(5, (1e-5, 0.0, 4e-5))) == convert.mag_to_cdr(
        MagSample(5, np.array([1e-5, 0.0, 4e-5])))


def test_guidance_envelope_goes_on_the_wire():
    """``GuidanceState.envelope`` (the wind-envelope monitor's status) is a field of GuidanceState.msg."""
    from dataclasses import replace

    from borea_sim.signals import ENVELOPE_EXCEEDED

    z = (0.0, 0.0, 0.0)
    ref = replace(GuidanceState(5, (1.0, 2.0, 3.0), z, z, z, z, 0.5, (1.0, 2.0, 3.0), 1, 0, 2.0),
                  envelope=ENVELOPE_EXCEEDED)
    assert convert.guidance_from_cdr(convert.guidance_to_cdr(ref)) == ref
    assert convert.guidance_from_msg(convert.guidance_to_msg(ref)) == ref
