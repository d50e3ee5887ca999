"""The multi-rate sensor suite: IMU, GNSS, ultrasound and magnetometer on the plant clock.

:class:`SensorSuite` is called once per plant step with the plant :class:`~borea_sim.signals.Truth`
and returns the samples *delivered* at that instant, in the order IMU, GNSS, range, magnetometer.
Every sensor runs at an integer divisor of the plant rate and samples on the steps
``k ≡ 0 (mod plant_rate / rate)``; a GNSS fix valid at ``t_v`` is delivered on the first step at or
after ``t_v + latency``.

Reproducibility: ``SeedSequence(seed).spawn(4)`` gives one independent stream per sensor (IMU,
GNSS, ultrasound, magnetometer, in that order), so changing one sensor's configuration never
changes another sensor's noise. ``ideal=True`` gives exact truth at the same rates and stamps.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from borea_sim.config import ConfigError, load_config, spec
from borea_sim.maths.arrays import Vec
from borea_sim.sensors.gps import Gps, GpsParams
from borea_sim.sensors.imu import Imu, ImuParams
from borea_sim.sensors.magnetometer import Magnetometer, MagnetometerParams
from borea_sim.sensors.ultrasound import Ultrasound, UltrasoundParams
from borea_sim.signals import (
    NS_PER_S,
    TRUTH_ROW,
    GpsSample,
    GpsVelocitySample,
    ImuSample,
    SensorSample,
    Truth,
)

__all__ = [
    "IMU_TRUTH",
    "SensorCovariances",
    "SensorParams",
    "SensorSuite",
    "SiteParams",
    "benchmark_sample",
    "load_sensors",
    "load_site",
]


#: where the IMU reads the packed truth (:meth:`SensorSuite.sample_block`): specific force and body rate
IMU_TRUTH = (TRUTH_ROW.specific_force_B, TRUTH_ROW.omega_B)


@dataclass(frozen=True)
class SensorCovariances:
    """Per-sample 1-σ² noise of each sensor as navigation needs it (SI units squared).

    ``accel_B``, ``gyro_B`` are white + quantisation at the IMU rate (biases excluded; see
    ``*_bias_std`` for their turn-on σ); ``gps_enu`` is the total per-fix position error (correlated +
    white); ``range_m2`` the valid-reading variance; ``mag_B`` white + quantisation.
    """

    accel_B: Vec
    gyro_B: Vec
    accel_bias_std_m_s2: float
    gyro_bias_std_rad_s: float
    gps_enu: Vec
    gps_correlation_time_s: float
    range_m2: float
    mag_B: Vec


@dataclass(frozen=True)
class SensorParams:
    """All sensor parameters (``config/sensors.yaml``)."""

    imu: ImuParams
    gps: GpsParams
    ultrasound: UltrasoundParams
    magnetometer: MagnetometerParams

    def rates_hz(self) -> dict[str, float]:
        """Configured rate of each sensor, keyed ``imu``, ``gps``, ``ultrasound``, ``magnetometer``."""
        return {"imu": self.imu.rate_hz, "gps": self.gps.rate_hz,
                "ultrasound": self.ultrasound.rate_hz, "magnetometer": self.magnetometer.rate_hz}

    def covariances(self) -> SensorCovariances:
        """Noise covariances of one sample of each sensor, see :class:`SensorCovariances`."""
        return SensorCovariances(
            accel_B=self.imu.accel.covariance(self.imu.rate_hz),
            gyro_B=self.imu.gyro.covariance(self.imu.rate_hz),
            accel_bias_std_m_s2=self.imu.accel.bias_std(),
            gyro_bias_std_rad_s=self.imu.gyro.bias_std(),
            gps_enu=self.gps.covariance_enu(), gps_correlation_time_s=self.gps.correlation_time_s,
            range_m2=self.ultrasound.variance_m2, mag_B=self.magnetometer.covariance_B())


@dataclass(frozen=True)
class SiteParams:
    """Home point (origin O of L) and the Earth's magnetic field there (``config/site.yaml``).

    Altitude is the WGS-84 ellipsoidal height; the field elements are WMM values: total intensity
    F (tesla), inclination I (positive down), declination D (positive east of true north).
    """

    home_latitude_deg: float = spec(ge=-90.0, le=90.0)
    home_longitude_deg: float = spec(ge=-180.0, le=180.0)
    home_altitude_m: float = spec(ge=-1000.0, le=10000.0)
    magnetic_intensity_T: float = spec(gt=0.0, lt=1e-4)
    magnetic_inclination_deg: float = spec(ge=-90.0, le=90.0)
    magnetic_declination_deg: float = spec(ge=-180.0, le=180.0)

    @property
    def home(self) -> tuple[float, float, float]:
        """``(lat_deg, lon_deg, alt_m)`` of the home point."""
        return (self.home_latitude_deg, self.home_longitude_deg, self.home_altitude_m)

    def magnetic_field_L(self) -> Vec:
        """Earth field in ENU (tesla): ``F·[cos I sin D, cos I cos D, −sin I]``."""
        f = self.magnetic_intensity_T
        inc = math.radians(self.magnetic_inclination_deg)
        dec = math.radians(self.magnetic_declination_deg)
        return np.array([f * math.cos(inc) * math.sin(dec), f * math.cos(inc) * math.cos(dec),
                         -f * math.sin(inc)])


def load_sensors(path: str | Path | None = None) -> SensorParams:
    """Load :class:`SensorParams` from ``path`` (default ``config/sensors.yaml``).

    Raises
    ------
    ConfigError
        Unreadable file, unknown/missing key, NaN or out-of-range value (one line).
    """
    return load_config(SensorParams, "sensors.yaml", path)


def load_site(path: str | Path | None = None) -> SiteParams:
    """Load :class:`SiteParams` from ``path`` (default ``config/site.yaml``).

    Raises
    ------
    ConfigError
        As :func:`load_sensors`.
    """
    return load_config(SiteParams, "site.yaml", path)


def _divisor(name: str, rate_hz: float, plant_rate_hz: float) -> int:
    ratio = plant_rate_hz / rate_hz
    d = round(ratio)
    if d < 1 or abs(ratio - d) > 1e-9 * ratio:
        raise ConfigError(f"sensors.{name}.rate_hz: {rate_hz:g} Hz is not an integer divisor of the "
                          f"plant rate {plant_rate_hz:g} Hz")
    return d


class SensorSuite:
    """All sensors on the plant clock; :meth:`sample` once per plant step.

    Parameters
    ----------
    params : SensorParams
    site : SiteParams
    plant_dt_ns : int
        Plant step (ns); every sensor rate must divide ``1e9 / plant_dt_ns``.
    seed : int
        Non-negative master seed; one spawned stream per sensor.
    ideal : bool
        Exact truth at the same rates/stamps, no latency, no dropouts.

    Raises
    ------
    ConfigError
        A sensor rate that is not an integer divisor of the plant rate.
    ValueError
        Non-positive ``plant_dt_ns`` or negative ``seed``.

    Attributes
    ----------
    rates_hz : dict[str, float]
        Actual rate of each sensor (``imu``, ``gps``, ``ultrasound``, ``magnetometer``).
    """

    def __init__(self, params: SensorParams, site: SiteParams, plant_dt_ns: int, seed: int,
                 ideal: bool = False) -> None:
        if isinstance(plant_dt_ns, bool) or not isinstance(plant_dt_ns, int | np.integer) or plant_dt_ns <= 0:
            raise ValueError(f"plant_dt_ns must be a positive integer, got {plant_dt_ns!r}")
        if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
            raise ValueError(f"seed must be a non-negative integer, got {seed!r}")
        self.params = params
        self.site = site
        self.plant_dt_ns = int(plant_dt_ns)
        self.ideal = ideal
        plant_rate = NS_PER_S / self.plant_dt_ns
        rates = params.rates_hz()
        div = {name: _divisor(name, r, plant_rate) for name, r in rates.items()}
        self.rates_hz: dict[str, float] = {name: plant_rate / d for name, d in div.items()}
        streams = [np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(4)]
        self.imu = Imu(params.imu, streams[0], ideal)
        self.gps = Gps(params.gps, streams[1], site.home, ideal)
        self.ultrasound = Ultrasound(params.ultrasound, streams[2], ideal)
        self.magnetometer = Magnetometer(params.magnetometer, streams[3], site.magnetic_field_L(), ideal)
        self._div_imu = div["imu"]
        self._div_gps = div["gps"]
        self._div_range = div["ultrasound"]
        self._div_mag = div["magnetometer"]
        self._gps_latency_ns = self.gps.latency_ns
        self._gps_queue: deque[tuple[int, GpsSample | GpsVelocitySample]] = deque()

    def sample(self, truth: Truth) -> list[SensorSample]:
        """The samples delivered at ``truth.stamp_ns``: IMU, then GNSS, range, magnetometer.

        Raises
        ------
        ValueError
            ``truth.stamp_ns`` not a multiple of the plant step.
        """
        stamp = truth.stamp_ns
        step, rem = divmod(stamp, self.plant_dt_ns)
        if rem:
            raise ValueError(f"truth.stamp_ns {stamp} is not a multiple of plant_dt_ns {self.plant_dt_ns}")
        out: list[SensorSample] = [self.imu.measure(truth)] if step % self._div_imu == 0 else []
        out += self._after_imu(step, stamp, _given, truth)
        return out

    def _after_imu(self, step: int, stamp: int, truth_of: Callable[..., Truth], *args: Any
                   ) -> list[SensorSample]:
        """The samples of plant step ``step`` that follow its IMU sample: the GNSS fixes whose latency
        has passed (queued when measured), then range, then magnetometer. ``truth_of(*args)`` gives the
        step's truth, called only when one of them samples (:meth:`sample_packed` builds it lazily)."""
        queue = self._gps_queue
        gps, rng, mag = step % self._div_gps == 0, step % self._div_range == 0, step % self._div_mag == 0
        if not (gps or rng or mag or (queue and queue[0][0] <= stamp)):
            return []
        truth = truth_of(*args)
        out: list[SensorSample] = []
        if gps:  # the fix, then the velocity of the same epoch (delivered together)
            due = stamp + self._gps_latency_ns
            queue.append((due, self.gps.measure(truth)))
            queue.append((due, self.gps.measure_velocity(truth)))
        while queue and queue[0][0] <= stamp:
            out.append(queue.popleft()[1])
        if rng:
            out.append(self.ultrasound.measure(truth))
        if mag:
            out.append(self.magnetometer.measure(truth))
        return out

    def sample_packed(self, stamp_ns: int, rows: Vec, i_sf: int, i_om: int,
                      truth_of: Callable[[int, Vec], Truth]) -> list[SensorSample]:
        """:meth:`sample` for ``len(rows)`` consecutive plant steps from ``stamp_ns``, all samples in order.

        ``rows[j]`` packs the truth at ``stamp_ns + j·plant_dt_ns`` (specific force at ``i_sf``, body
        rate at ``i_om``); the IMU reads it directly and ``truth_of(stamp, row)`` builds the full
        :class:`~borea_sim.signals.Truth` only for the steps another sensor samples. Same samples,
        same order, same noise streams as calling :meth:`sample` step by step.
        """
        imu_steps, stamps, y, extra = self._packed(stamp_ns, rows, i_sf, i_om, truth_of)
        v = list(y.reshape(2 * len(stamps), 3))  # accel, gyro, accel, ... as (3,) views
        out: list[SensorSample] = []
        m = e = 0
        for j in range(len(rows)):  # step j: its IMU sample, then the others
            if m < len(stamps) and imu_steps[m] == j:
                out.append(ImuSample(stamps[m], v[2 * m], v[2 * m + 1]))
                m += 1
            while e < len(extra) and extra[e][0] == j:
                out.append(extra[e][1])
                e += 1
        return out

    def sample_block(self, stamp_ns: int, rows: Vec, i_sf: int, i_om: int,
                     truth_of: Callable[[int, Vec], Truth]) -> tuple[list[int], Vec, list[SensorSample]]:
        """:meth:`sample_packed` with the IMU samples as their stamps and one ``(n, 6)`` array (row: specific
        force, body rate; :meth:`~borea_sim.sensors.imu.Imu.measure_rows`), for a consumer that takes them
        packed (:meth:`borea_sim.navigation.fusion.Navigation.ingest_imu_block`); the other samples in
        order. Same values and noise streams as :meth:`sample_packed`."""
        _, stamps, y, extra = self._packed(stamp_ns, rows, i_sf, i_om, truth_of)
        return stamps, y, [s for _, s in extra]

    def _packed(self, stamp_ns: int, rows: Vec, i_sf: int, i_om: int, truth_of: Callable[[int, Vec], Truth]
                ) -> tuple[range, list[int], Vec, list[tuple[int, SensorSample]]]:
        """The IMU steps of the block, their stamps and samples ``(n, 6)``, and the other samples with
        their step (in order): the IMU's noise first, then the other sensors' step by step."""
        dt = self.plant_dt_ns
        step0, rem = divmod(stamp_ns, dt)
        if rem:
            raise ValueError(f"stamp_ns {stamp_ns} is not a multiple of plant_dt_ns {dt}")
        n = len(rows)
        d_imu = self._div_imu
        j0 = -step0 % d_imu   # the first IMU step of the block; then every d_imu-th
        imu_steps = range(j0, n, d_imu)
        stamps = [stamp_ns + j * dt for j in imu_steps]
        y = self.imu.measure_rows(len(stamps), rows, j0, d_imu, i_sf, i_om)
        extra: list[tuple[int, SensorSample]] = []
        for j in range(n):
            stamp = stamp_ns + j * dt
            later = self._after_imu(step0 + j, stamp, truth_of, stamp, rows[j])
            if later:
                extra.extend((j, s) for s in later)
        return imu_steps, stamps, y, extra


def _given(truth: Truth) -> Truth:
    return truth


def benchmark_sample(params: SensorParams, site: SiteParams, dt_ns: int = 5_000_000, n_steps: int = 20000,
                     repeats: int = 5) -> float:
    """Best-of-``repeats`` CPU cost of :meth:`SensorSuite.sample` in µs, hovering at 1 m (``borea bench``)."""
    truth = Truth(stamp_ns=0, position_L=np.array([0.0, 0.0, 1.0]), velocity_L=np.zeros(3),
                  quat_LB=np.array([1.0, 0.0, 0.0, 0.0]), omega_B=np.zeros(3), rotor_speed=np.full(4, 400.0),
                  rotor_thrust=np.full(4, 3.7), specific_force_B=np.array([0.0, 0.0, 9.81]),
                  wind_L=np.zeros(3), on_ground=False)
    truths = [dataclasses.replace(truth, stamp_ns=k * dt_ns) for k in range(n_steps)]
    best = math.inf
    for attempt in range(repeats):
        suite = SensorSuite(params, site, dt_ns, seed=attempt)
        t0 = time.process_time()
        for tr in truths:
            suite.sample(tr)
        best = min(best, (time.process_time() - t0) / n_steps)
    return best * 1e6
