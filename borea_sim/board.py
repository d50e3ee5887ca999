"""The Borea flight board's rules, in one place: arming, command scaling, command loss and its fallback.

Two boards use this module and must behave the same (``tests/test_board.py`` drives one table of cases
through both): the simulated board (``borea_ros.nodes.plant_sim``) and the MAVLink vehicle emulator
(``borea_ros.mavlink.emulator``), the reference of the board's side of the contract (docs/mavlink.md).
The batch simulator uses :func:`rotor_voltages` too. Middleware-free; parameters in config/board.yaml.

* **Arming** (:func:`decide_arm`): arm only on the ground and only while a commander (the GNC) is
  present; an arm request while already armed is accepted (idempotent, also in flight: it is how the
  operator confirms after a failsafe); disarm on the ground always, in flight only when forced
  (``borea disarm --force``, MAVLink MAV_CMD 400 param2 = 21196).
* **Scaling** (:func:`rotor_voltages`): ``V_k = u_k · V_max`` (eq. 6's input, ``u_k`` in [0, 1]), zero
  when not enabled.
* **Commands** (:meth:`FlightBoard.command`): applied while armed; a command stamped not newer than the
  newest applied (reordered, duplicated) is stale and dropped, unless it is older by more than
  ``stale_window_s`` (a restarted GNC: a new stream). Once the fallback has latched (below) commands are
  ignored (``ignored_latched``).
* **Late command** (:meth:`FlightBoard.voltages`): a command not replaced after ``neutral_hold_after_s``
  is held *neutral*, its mean voltage on every rotor: the collective thrust stays, the torque goes. A
  command is one control period of the GNC's rotor inverse, which overdrives the voltages to reach its
  target speeds within that period; held as sent it keeps driving the differential thrust, and at
  take-off it spun the vehicle 12 degrees in 0.1 s (docs/mavlink.md section 1b, "Flapping uplink").
* **Command loss** (:meth:`FlightBoard.voltages`): no fresh command for ``command_timeout_s`` while
  armed and commanded → the board's own last-resort fallback (:class:`FallbackPilot`): level attitude
  hold from its IMU (the GNC's complementary filter, :class:`borea_sim.ahrs.Ahrs`), vertical speed held
  at ``-descent_m_s`` from an IMU-propagated observer corrected by its own GNSS altitude, thrust
  dispatched by eq. (9) (:class:`borea_sim.control.dispatch.Dispatcher`). A fresh command hands control back,
  unless this is the ``max_command_losses``-th loss within ``loss_window_s``: on a link that keeps
  dropping the commands (a flapping uplink) every loss and hand-back is a transient, and their sequence
  flipped the vehicle; the fallback then *latches* and lands. Once landed
  (``|vz| < landed_speed_m_s`` for ``landed_time_s``) it stops the motors and disarms.
"""

from __future__ import annotations

import enum
import math
from collections import deque
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from borea_sim.config import ConfigError, load_config, spec
from borea_sim.control.dispatch import Dispatcher
from borea_sim.maths.arrays import Vec
from borea_sim.navigation.ahrs import Ahrs, AhrsParams
from borea_sim.plant.rotor import speed_for_thrust
from borea_sim.plant.vehicle import VehicleParams
from borea_sim.signals import NS_PER_S

__all__ = ["ArmResult", "ArmVerdict", "BoardParams", "FallbackParams", "FallbackPilot", "FlightBoard",
           "decide_arm", "load_board", "rotor_voltages"]

_ZERO4 = np.zeros(4)


# -- parameters --------------------------------------------------------------------------------------
@dataclass(frozen=True)
class FallbackParams:
    """The last-resort fallback (config/board.yaml ``fallback``)."""

    descent_m_s: float = spec(gt=0.0, le=3.0)
    velocity_gain_per_s: float = spec(gt=0.0, le=20.0)
    max_vertical_accel_m_s2: float = spec(gt=0.0, le=10.0)
    attitude_bandwidth_rad_s: float = spec(gt=0.0, le=50.0)
    attitude_damping: float = spec(gt=0.0, le=3.0)
    yaw_rate_gain_per_s: float = spec(ge=0.0, le=50.0)
    max_tilt_compensation_deg: float = spec(ge=0.0, lt=80.0)
    altitude_observer_rad_s: float = spec(gt=0.0, le=10.0)
    landed_speed_m_s: float = spec(gt=0.0, le=2.0)
    landed_time_s: float = spec(gt=0.0, le=10.0)


@dataclass(frozen=True)
class BoardParams:
    """config/board.yaml."""

    command_timeout_s: float = spec(gt=0.0, le=10.0)
    neutral_hold_after_s: float = spec(gt=0.0, le=10.0)
    stale_window_s: float = spec(gt=0.0, le=3600.0)
    max_command_losses: int = spec(ge=1, le=1000)
    loss_window_s: float = spec(gt=0.0, le=3600.0)
    fallback: FallbackParams

    def __post_init__(self) -> None:
        if not self.neutral_hold_after_s < self.command_timeout_s:
            raise ConfigError(f"neutral_hold_after_s ({self.neutral_hold_after_s:g} s) must be shorter than "
                              f"command_timeout_s ({self.command_timeout_s:g} s)")


def load_board(path: str | Path | None = None) -> BoardParams:
    """Load config/board.yaml (or ``path``); one-line :class:`ConfigError` on bad input."""
    return load_config(BoardParams, "board.yaml", path)


# -- arming ------------------------------------------------------------------------------------------
class ArmResult(enum.IntEnum):
    """Outcome of an arm/disarm request; the values are MAVLink's ``MAV_RESULT`` codes."""

    ACCEPTED = 0
    TEMPORARILY_REJECTED = 1
    DENIED = 2


@dataclass(frozen=True)
class ArmVerdict:
    """What the board answers, and whether it is armed afterwards."""

    result: ArmResult
    armed: bool
    reason: str

    @property
    def accepted(self) -> bool:
        return self.result == ArmResult.ACCEPTED


def decide_arm(arm: bool, *, armed: bool, on_ground: bool, force: bool = False,
               commander_present: bool = True, prearm: str | None = None) -> ArmVerdict:
    """The arming rule of every Borea board (see the module docstring); pure.

    Parameters
    ----------
    arm : bool
        True = arm request, False = disarm request.
    armed, on_ground : bool
        The board's state (on the ground = its landed detector / the plant's ground contact).
    force : bool
        Forced request (MAV_CMD 400 param2 = 21196): lets a disarm through in flight.
    commander_present : bool
        Somebody will command the rotors (the emulator: a GNC heartbeat fresher than its timeout).
    prearm : str, optional
        The GNC supervisor's pre-arm verdict (``"ok"`` or the failing checks, its status value
        ``prearm``; :func:`borea_sim.supervisor.prearm_failures`). An arm request is refused with it
        until it is ``"ok"`` (PX4's commander refuses arming on failed pre-flight checks); ``None``:
        not known (no GNC status seen), not checked.
    """
    if not arm:
        if not armed:
            return ArmVerdict(ArmResult.ACCEPTED, False, "already disarmed")
        if on_ground:
            return ArmVerdict(ArmResult.ACCEPTED, False, "disarmed")
        if force:
            return ArmVerdict(ArmResult.ACCEPTED, False, "forced disarm in flight")
        return ArmVerdict(ArmResult.DENIED, True, "airborne: disarm refused unless forced (--force)")
    if not commander_present:
        return ArmVerdict(ArmResult.TEMPORARILY_REJECTED, armed, "no commander (GNC heartbeat) present")
    if armed:
        return ArmVerdict(ArmResult.ACCEPTED, True, "already armed")
    if not on_ground:
        return ArmVerdict(ArmResult.DENIED, False, "airborne: the board arms only on the ground")
    if prearm is not None and prearm != "ok":
        return ArmVerdict(ArmResult.TEMPORARILY_REJECTED, False, f"GNC pre-arm checks failing: {prearm}")
    return ArmVerdict(ArmResult.ACCEPTED, True, "armed")


# -- command scaling ---------------------------------------------------------------------------------
def rotor_voltages(normalized: ArrayLike, v_max_V: float, enabled: bool = True) -> Vec:
    """``V_k = u_k · V_max`` (the input of eq. 6), zeros when not ``enabled`` (disarmed / idle command)."""
    return np.asarray(normalized) * v_max_V if enabled else np.zeros(4)


# -- the fallback ------------------------------------------------------------------------------------
class FallbackPilot:
    """Level attitude hold + constant descent from the board's IMU and GNSS altitude (module docstring).

    The estimators run all the time (``imu``, ``altitude``), so the fallback starts from a converged
    attitude, gyro bias (learned at rest before take-off) and vertical speed.
    """

    def __init__(self, params: FallbackParams, vehicle: VehicleParams, ahrs: AhrsParams,
                 gravity_m_s2: float) -> None:
        self.p = params
        self.vehicle = vehicle
        self.g = gravity_m_s2
        self.ahrs = Ahrs(ahrs, gravity_m_s2, 0.0)  # heading is not needed: no magnetometer correction
        self.dispatch = Dispatcher(vehicle)
        self.z = self.vz = self.bias = 0.0
        self._z0: float | None = None
        self._t_imu: int | None = None
        self._t_alt: int | None = None
        self.rate_B = (0.0, 0.0, 0.0)

    def imu(self, accel_B: ArrayLike, gyro_B: ArrayLike, stamp_ns: int, at_rest: bool) -> None:
        """One IMU sample: attitude filter, then the vertical prediction with the measured specific force."""
        a = np.asarray(accel_B, dtype=float)
        if not self.ahrs.initialised:
            self.ahrs.initialise(a, None)
            self._t_imu = stamp_ns
            return
        dt = (stamp_ns - (self._t_imu or stamp_ns)) / NS_PER_S
        self._t_imu = stamp_ns
        if not 0.0 < dt < 0.1:
            return
        self.ahrs.correct(a, (0.0, 0.0, 0.0), None)
        self.rate_B = self.ahrs.propagate(gyro_B, dt, at_rest)
        w, x, y, z = self.ahrs.quat
        up = (2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y))  # third row of R_LB
        az = up[0] * a[0] + up[1] * a[1] + up[2] * a[2] - self.g - self.bias
        self.z += self.vz * dt + 0.5 * az * dt * dt
        self.vz += az * dt

    def altitude(self, altitude_m: float, stamp_ns: int) -> None:
        """A GNSS altitude (any datum: the first one is the board's zero) corrects (z, vz, bias)."""
        if not math.isfinite(altitude_m):
            return
        if self._z0 is None:
            self._z0 = altitude_m
            self._t_alt = stamp_ns
            return
        period = (stamp_ns - (self._t_alt or stamp_ns)) / NS_PER_S
        self._t_alt = stamp_ns
        if not 0.0 < period < 1.0:
            return
        w = self.p.altitude_observer_rad_s
        e = (altitude_m - self._z0) - self.z
        self.z += 3.0 * w * period * e           # triple pole at -w: gains 3w, 3w^2, w^3 (x period)
        self.vz += 3.0 * w * w * period * e
        self.bias -= w ** 3 * period * e

    def command(self) -> Vec:
        """Normalised rotor commands in [0, 1] for this step (level hold, descent at ``descent_m_s``)."""
        p, veh = self.p, self.vehicle
        w, x, y, z = self.ahrs.quat
        ux, uy, uz = 2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)  # up in B
        wn, zeta = p.attitude_bandwidth_rad_s, p.attitude_damping
        kp, kd = wn * wn, 2.0 * zeta * wn
        jx, jy, jz = veh.inertia_kg_m2
        rx, ry, rz = self.rate_B
        # rotate body z toward up: error axis b3 x up = (-uy, ux, 0)
        tau = (jx * (kp * -uy - kd * rx), jy * (kp * ux - kd * ry), -jz * p.yaw_rate_gain_per_s * rz)
        a_cmd = p.velocity_gain_per_s * (-p.descent_m_s - self.vz)
        a_cmd = max(-p.max_vertical_accel_m_s2, min(p.max_vertical_accel_m_s2, a_cmd))
        cos_tilt = max(uz, math.cos(math.radians(p.max_tilt_compensation_deg)))
        thrust = veh.mass_kg * (self.g + a_cmd) / cos_tilt
        f, _ = self.dispatch.thrust_list(thrust, *tau)
        omega = speed_for_thrust(np.asarray(f), veh.rotor)
        return np.clip(omega / veh.rotor.b_rad_per_s_per_V / veh.rotor.v_max_V, 0.0, 1.0)


# -- the board ---------------------------------------------------------------------------------------
class FlightBoard:
    """Armed state, command freshness and the fallback of a Borea board (module docstring).

    Parameters
    ----------
    params : BoardParams
        config/board.yaml.
    vehicle : VehicleParams
        Mass, inertia, rotor model (fallback dispatch) and ``rotor.v_max_V`` (scaling).
    ahrs : AhrsParams
        The attitude filter gains (config/gnc.yaml ``navigation.ahrs``: the GNC's own filter).
    gravity_m_s2 : float
    armed : bool
        Initial state (the simulated board arms itself so that a bare setpoint flies it).
    """

    def __init__(self, params: BoardParams, vehicle: VehicleParams, ahrs: AhrsParams, gravity_m_s2: float,
                 armed: bool = False) -> None:
        self.params = params
        self.v_max_V = float(vehicle.rotor.v_max_V)
        self.pilot = FallbackPilot(params.fallback, vehicle, ahrs, gravity_m_s2)
        self.armed = armed
        self.command_u = np.zeros(4)
        self.command_enabled = False
        self.in_fallback = False
        self._last_cmd_ns: int | None = None   # board time of the last applied command
        self._newest_stamp: int | None = None  # newest command stamp applied (sender's clock)
        self._timeout_ns = round(params.command_timeout_s * NS_PER_S)
        self._neutral_ns = round(params.neutral_hold_after_s * NS_PER_S)
        self._stale_ns = round(params.stale_window_s * NS_PER_S)
        self._fallback_ns = 0
        self._still_ns = 0
        self._loss_window_ns = round(params.loss_window_s * NS_PER_S)
        self._losses: deque[int] = deque()  # board times of the command losses in the window
        #: the link lost commands ``max_command_losses`` times within ``loss_window_s``: the fallback
        #: keeps the vehicle until it has landed (no more hand-backs this flight)
        self.latched = False
        self.counters: dict[str, int] = dict.fromkeys(
            ("arms", "disarms", "forced_disarms", "arm_denied", "commands_applied",
             "commands_ignored_disarmed", "commands_stale", "command_losses", "handbacks",
             "fallback_landings", "commands_ignored_latched"), 0)

    # -- requests ------------------------------------------------------------------------------------
    def request_arm(self, arm: bool, *, on_ground: bool, force: bool = False,
                    commander_present: bool = True, prearm: str | None = None) -> ArmVerdict:
        """Apply :func:`decide_arm`; arming or disarming clears the command state."""
        v = decide_arm(arm, armed=self.armed, on_ground=on_ground, force=force,
                       commander_present=commander_present, prearm=prearm)
        c = self.counters
        if not v.accepted:
            c["arm_denied"] += 1
        elif v.armed != self.armed:
            c["arms" if v.armed else "disarms"] += 1
            c["forced_disarms"] += int(not v.armed and not on_ground)
            self._reset_commands()
        self.armed = v.armed
        return v

    def _reset_commands(self) -> None:
        self.latched = False
        self._losses.clear()
        self.command_u = np.zeros(4)
        self.command_enabled = False
        self._last_cmd_ns = self._newest_stamp = None
        self.in_fallback = False

    def command(self, normalized: ArrayLike, now_ns: int, stamp_ns: int | None = None,
                enabled: bool = True) -> str:
        """A rotor command arrives at board time ``now_ns``; returns ``applied``, ``ignored_disarmed``
        or ``stale``. ``stamp_ns`` is the sender's stamp (None: no ordering check); ``enabled`` False
        is an idle command (zero voltages)."""
        c = self.counters
        if not self.armed:
            c["commands_ignored_disarmed"] += 1
            return "ignored_disarmed"
        newest = self._newest_stamp
        if stamp_ns is not None and newest is not None and newest - self._stale_ns < stamp_ns <= newest:
            c["commands_stale"] += 1
            return "stale"
        if self.latched:
            c["commands_ignored_latched"] += 1
            return "ignored_latched"
        if stamp_ns is not None:
            self._newest_stamp = stamp_ns
        self.command_u = np.asarray(normalized)
        self.command_enabled = bool(enabled)
        self._last_cmd_ns = now_ns
        c["commands_applied"] += 1
        if self.in_fallback:
            self.in_fallback = False
            c["handbacks"] += 1
        return "applied"

    # -- sensors (the fallback's estimators run all the time) ----------------------------------------
    def imu(self, accel_B: ArrayLike, gyro_B: ArrayLike, stamp_ns: int, on_ground: bool) -> None:
        """One sample of the board's IMU; at rest (on the ground, rotors idle) the gyro bias is learned."""
        idle = not self.armed or not self.command_enabled or not np.any(self.command_u)
        self.pilot.imu(accel_B, gyro_B, stamp_ns, at_rest=on_ground and idle)

    def altitude(self, altitude_m: float, stamp_ns: int) -> None:
        self.pilot.altitude(altitude_m, stamp_ns)

    # -- output --------------------------------------------------------------------------------------
    def commanded(self, now_ns: int) -> bool:
        """A fresh command is in force."""
        return self._last_cmd_ns is not None and now_ns - self._last_cmd_ns <= self._timeout_ns

    def voltages(self, now_ns: int, dt_ns: int = 0) -> Vec:
        """The rotor voltages for the step starting at ``now_ns`` (``dt_ns``: its length, for the
        fallback's landed timer)."""
        if not self.armed:
            return _ZERO4.copy()
        if self.commanded(now_ns) or self._last_cmd_ns is None:  # armed, never commanded: idle
            if self._last_cmd_ns is not None and now_ns - self._last_cmd_ns > self._neutral_ns:
                # late: the collective of the last command on every rotor (no torque), see module docstring
                return rotor_voltages(np.full(4, float(np.mean(self.command_u))), self.v_max_V,
                                      self.command_enabled)
            return rotor_voltages(self.command_u, self.v_max_V, self.command_enabled)
        if not self.in_fallback:
            self.in_fallback = True
            self.counters["command_losses"] += 1
            self._fallback_ns = self._still_ns = 0
            self._losses.append(now_ns)
            while self._losses and now_ns - self._losses[0] > self._loss_window_ns:
                self._losses.popleft()
            self.latched = len(self._losses) >= self.params.max_command_losses
        fp = self.params.fallback
        self._fallback_ns += dt_ns
        landed_ns = round(fp.landed_time_s * NS_PER_S)
        still = abs(self.pilot.vz) < fp.landed_speed_m_s and self._fallback_ns > 2 * landed_ns
        self._still_ns = self._still_ns + dt_ns if still else 0
        if self._still_ns >= landed_ns:
            self.counters["fallback_landings"] += 1
            self.armed = False
            self._reset_commands()
            return _ZERO4.copy()
        return rotor_voltages(self.pilot.command(), self.v_max_V)

    @property
    def mode(self) -> str:
        """``disarmed``, ``fallback`` or ``commanded`` (armed and flying the GNC's commands / idle)."""
        return "disarmed" if not self.armed else ("fallback" if self.in_fallback else "commanded")
