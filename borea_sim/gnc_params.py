"""Parameters of navigation, guidance and control, loaded from ``config/gnc.yaml``."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from borea_sim.config import ConfigError, load_config, spec
from borea_sim.guidance.failsafe import FailsafeMode
from borea_sim.guidance.params import GuidanceParams, HorizontalGuidanceParams, VerticalGuidanceParams
from borea_sim.navigation.ahrs import AhrsParams
from borea_sim.supervisor.supervisor import SupervisorParams

__all__ = [
    "ControlParams",
    "GncParams",
    "GuidanceParams",
    "HorizontalGuidanceParams",
    "NavigationParams",
    "PidParams",
    "TimingParams",
    "VerticalGuidanceParams",
    "load_gnc",
]

Eigs2 = tuple[float, float]
Eigs3 = tuple[float, float, float]
Eigs4 = tuple[float, float, float, float]


@dataclass(frozen=True)
class TimingParams:
    """Table 2: plant and control time units."""

    plant_dt_s: float = spec(gt=0.0)
    control_dt_s: float = spec(gt=0.0)

    def __post_init__(self) -> None:
        ratio = self.control_dt_s / self.plant_dt_s
        if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
            raise ConfigError(f"control_dt_s ({self.control_dt_s}) must be a multiple of plant_dt_s "
                              f"({self.plant_dt_s})")

    @property
    def plant_dt_ns(self) -> int:
        return round(self.plant_dt_s * 1e9)

    @property
    def control_dt_ns(self) -> int:
        return round(self.control_dt_s * 1e9)

    @property
    def steps_per_control(self) -> int:
        return round(self.control_dt_s / self.plant_dt_s)

    def control_steps(self, duration_s: float) -> int:
        """The control steps of a flight of ``duration_s`` (its log holds one row more: ``t = 0``)."""
        return int(round(duration_s / self.control_dt_s))


@dataclass(frozen=True)
class NavigationParams:
    """Predictor eigenvalues (discrete, see docs/gnc.md) and fusion settings."""

    vertical_eigenvalues: Eigs4 = spec(gt=-1.0, lt=1.0)
    horizontal_eigenvalues: Eigs4 = spec(gt=-1.0, lt=1.0)
    attitude_eigenvalues: Eigs3 = spec(gt=-1.0, lt=1.0)
    spin_eigenvalues: Eigs3 = spec(gt=-1.0, lt=1.0)
    position_measurement_period_s: float = spec(gt=0.0)
    max_latency_s: float = spec(ge=0.0)
    ultrasound_max_altitude_m: float = spec(gt=0.0)
    ultrasound_max_tilt_deg: float = spec(ge=0.0, le=60.0)
    accel_disturbance_crossover_s: float = spec(gt=0.0)
    ahrs: AhrsParams
    #: GNSS height offset (GNSS minus ultrasound height): averaged over this time while both are
    #: valid, then decayed with the GNSS error's correlation time (docs/gnc.md, height reference)
    gnss_height_offset_average_s: float = spec(gt=0.0)
    gnss_height_offset_correlation_s: float = spec(gt=0.0)
    #: bandwidth rule (B2): the predictors' steady-state velocity-error σ from the reported fix σ (taken
    #: as white) stays at or below this; an RTK fix keeps the configured eigenvalues (docs/gnc.md §3.5)
    max_velocity_error_std_m_s: float = spec(gt=0.0)
    #: pre-flight alignment (docs/gnc.md "Pre-flight alignment"): the vehicle must rest this long, still,
    #: after the first fix (gyro bias learned at rest, level and heading averaged, predictors settled);
    #: the estimate is neither aligned nor valid until then
    alignment_s: float = spec(ge=0.0)
    #: still = rotors idle, every gyro sample below ``ahrs.rest_gyro_max_rad_s`` and the step's mean
    #: specific force within this of g
    alignment_accel_tolerance_m_s2: float = spec(gt=0.0)
    #: velocity-aided attitude: a GNSS velocity change over at most this interval is compared with the
    #: integrated specific force (a longer gap only restarts the comparison)
    velocity_aiding_max_interval_s: float = spec(gt=0.0)
    #: the tilt error of one comparison serves the attitude filter this long; without a newer one the
    #: filter falls back to the hover-gated accelerometer correction
    velocity_aiding_timeout_s: float = spec(gt=0.0)
    #: velocity-aided position predictors (docs/gnc.md §3.9): lifted eigenvalues of the [v, d] chain
    #: corrected by the GNSS Doppler velocity ...
    velocity_aided_eigenvalues: tuple[float, float] = spec(gt=-1.0, lt=1.0)
    #: ... and the slowest the position may follow the fix (rule D6, rad/s)
    velocity_aided_min_position_rad_s: float = spec(gt=0.0)
    #: ... and whether the vertical channel takes it also where its position-only design runs at full
    #: bandwidth (B2 s = 1: an RTK fix); false: only where (B2) slowed it
    velocity_aided_vertical_at_full_bandwidth: bool = spec()
    #: ground-contact constraint (docs/gnc.md §3.9): below this fraction of g of commanded thrust with the
    #: specific force at g, the vehicle rests on the ground: its velocity is 0 with this σ (m/s)
    ground_contact_thrust_ratio: float = spec(gt=0.0, lt=1.0)
    ground_contact_velocity_std_m_s: float = spec(gt=0.0)
    #: GNSS-aided heading (docs/gnc.md): the magnetometer's heading bias is the least-squares fit of its
    #: heading error to the GNSS one, from horizontal velocity changes over this interval ...
    heading_aiding_interval_s: float = spec(gt=0.0)
    #: ... remembered with this time constant (exponential forgetting) ...
    heading_aiding_memory_s: float = spec(gt=0.0)
    #: ... against a prior of zero bias worth this much information (Σ |Δv_h|², m²/s²)
    heading_aiding_prior_m2_s2: float = spec(gt=0.0)
    #: ... learning only from windows whose GNSS-vs-IMU tilt error is below this (deg)
    heading_aiding_max_tilt_error_deg: float = spec(gt=0.0)


@dataclass(frozen=True)
class PidParams:
    """The cascaded-PID baseline (``borea_sim.control.pid``; rule and numbers in docs/gnc.md §7).

    Its proportional gains are not configured: they follow from EMC's control eigenvalues (the same
    loop bandwidths). Configured here: the integrator eigenvalues (z-plane, at the control period),
    the rate-loop D, the roll/pitch rate-gain scale (robustness to the actuator's delay, docs/gnc.md
    §5.1) and the limits.
    """

    velocity_integrator_eigenvalue: float = spec(gt=0.0, lt=1.0)
    rate_integrator_eigenvalue: float = spec(gt=0.0, lt=1.0)
    yaw_rate_integrator_eigenvalue: float = spec(gt=0.0, lt=1.0)
    rate_d: float = spec(ge=0.0)
    rate_d_cutoff_hz: float = spec(gt=0.0)
    rate_gain_scale: float = spec(gt=0.0, le=1.0)
    max_rate_rad_s: tuple[float, float, float] = spec(gt=0.0)
    velocity_integrator_limit_m_s2: float = spec(gt=0.0)
    rate_integrator_limit_rad_s2: float = spec(gt=0.0)
    #: EMC's jerk/snap feed-forward on the rate loop (docs/gnc.md §7, P1-P2)
    jerk_snap_feedforward: bool = True


@dataclass(frozen=True)
class ControlParams:
    """State-feedback eigenvalues (27) and the horizontal law, thrust/tilt envelope, failsafe.

    ``law`` names the control law (``borea_sim.control.base.CONTROL_LAWS``: ``emc`` | ``pid``);
    ``pid`` configures the cascaded-PID baseline, whose loop bandwidths are these eigenvalues too.
    """

    vertical_eigenvalues: Eigs2 = spec(gt=-1.0, lt=1.0)
    horizontal_eigenvalues: Eigs4 = spec(gt=-1.0, lt=1.0)
    spin_eigenvalues: Eigs2 = spec(gt=-1.0, lt=1.0)
    #: demand limit: the tilt the horizontal laws may ask for (PX4 ``MPC_TILTMAX_AIR`` role)
    max_tilt_deg: float = spec(gt=0.0, lt=60.0)
    #: safety limit: the true tilt the vehicle must never exceed (campaign success criterion; PX4's failure
    #: detector ``FD_FAIL_R/P`` role); strictly above ``max_tilt_deg`` by the margin of config/gnc.yaml
    safety_tilt_deg: float = spec(gt=0.0, lt=90.0)
    min_thrust_ratio: float = spec(ge=0.0, lt=1.0)
    max_thrust_ratio: float = spec(gt=0.0, le=1.0)
    failsafe: FailsafeMode = FailsafeMode.DESCEND  # the one key of the link failsafe (failsafe.py)
    law: str = "emc"
    pid: PidParams | None = None
    #: bound the position loop's tilt demand (not only the reference tilt) to ``max_tilt_deg``
    limit_total_tilt: bool = False
    #: bound on the tilt error |q_d - q| the horizontal law acts on (None: unbounded)
    max_tilt_error_deg: float | None = spec(gt=0.0, lt=60.0, default=None)

    def __post_init__(self) -> None:
        if not self.max_tilt_deg < self.safety_tilt_deg:
            raise ConfigError(f"control.max_tilt_deg ({self.max_tilt_deg}) must be below "
                              f"control.safety_tilt_deg ({self.safety_tilt_deg}): the demand limit needs a "
                              "margin under the safety limit")
        if self.failsafe == FailsafeMode.NONE:
            raise ConfigError("control.failsafe must be cut or descend (none is a state, not a mode)")


@dataclass(frozen=True)
class GncParams:
    timing: TimingParams
    navigation: NavigationParams
    guidance: GuidanceParams
    control: ControlParams
    supervisor: SupervisorParams | None = None   # None: config/gnc.yaml's defaults are required (load_gnc)


def load_gnc(path: str | Path | None = None) -> GncParams:
    """Load ``config/gnc.yaml`` (or ``path``)."""
    return load_config(GncParams, "gnc.yaml", path)
