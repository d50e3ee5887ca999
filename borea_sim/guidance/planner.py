"""Guidance: setpoint validation, the two-phase state machines and the reference (section 4).

Vertical: minimum-time profile (:mod:`vertical_guidance`). Horizontal: polynomial manoeuvre of both
axes with a common, automatically chosen duration (:mod:`horizontal_guidance`). Each channel has two
phases — MANOEUVRE, then HOLD at the target — plus IDLE on the ground before the first setpoint and
after a landing. A manoeuvre starts from the *navigation estimate* of position and velocity (the
guidance "adapts to the measurements"), so it never starts with a position or speed tracking error,
and from the current reference acceleration and jerk, so the commanded tilt never jumps; the target
may be replaced at any time, which starts a new manoeuvre the same way. The manoeuvre time is chosen
for the whole horizontal thrust acceleration the path needs — its own acceleration, the wind's share
(W5) read from the disturbance estimate at the start, and the drag of its own motion — within control's
tilt demand limit less a feedback margin (docs/gnc.md §8, B1–B2): in wind a manoeuvre is stretched, not
clipped (the paper's Fig. 3 rule applied to the wind).

Per control step the reference of the planned manoeuvres (both channels and their phases) is one numba
kernel call, :func:`reference_at`; planning, the state machine and the envelope logic stay in Python.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from borea_sim._compiled.jit import njit
from borea_sim.guidance.horizontal import CHAIN, M, PolynomialManoeuvre, choose_manoeuvre_time, manoeuvre_at
from borea_sim.guidance.params import GuidanceParams
from borea_sim.guidance.vertical import MinimumTimeProfile, V, plan_minimum_time, profile_at
from borea_sim.guidance.wind_monitor import WindEnvelopeMonitor, wind_acceleration_of
from borea_sim.layout import Layout
from borea_sim.maths.arrays import Vec
from borea_sim.signals import (
    ENVELOPE_EXCEEDED,
    ENVELOPE_OK,
    PHASE_HOLD,
    PHASE_IDLE,
    PHASE_MANOEUVRE,
    GuidanceState,
    NavEstimate,
)

__all__ = ["Guidance", "SetpointRejected", "clamp_to_envelope", "reference_at", "validate_setpoint"]

_NO_MANOEUVRE = np.zeros(0)  # the packed manoeuvre of "none planned"
#: :func:`reference_at`'s output: height, its rate and acceleration; the horizontal position, velocity,
#: acceleration, jerk and snap (x, y each); the vertical and horizontal phases
REFERENCE = Layout("GuidanceReference", z=1, vz=1, az=1, xy=2, v_xy=2, a_xy=2, jerk_xy=2, snap_xy=2,
                   phase_v=1, phase_h=1)

#: Ticks of guidance context kept for estimates not yet observed (normally 1–2 are pending; 1 s at 50 Hz
#: bounds the memory when no estimate arrives at all, e.g. navigation stopped).
_OBSERVE_CTX_TICKS = 50


class SetpointRejected(ValueError):
    """A setpoint is not finite or lies outside the geofence / altitude envelope."""


def validate_setpoint(target: Sequence[float], params: GuidanceParams) -> tuple[float, float, float]:
    """Return the target as floats or raise :class:`SetpointRejected` with a one-line reason."""
    if len(target) != 3:
        raise SetpointRejected(f"setpoint needs 3 coordinates, got {len(target)}")
    x, y, z = (float(v) for v in target)
    if not all(math.isfinite(v) for v in (x, y, z)):
        raise SetpointRejected(f"setpoint ({x}, {y}, {z}) is not finite")
    r = math.hypot(x, y)
    if r > params.geofence_radius_m:
        raise SetpointRejected(
            f"setpoint ({x:g}, {y:g}, {z:g}) is {r:.1f} m from home, outside the "
            f"{params.geofence_radius_m:g} m geofence")
    if not params.min_altitude_m <= z <= params.max_altitude_m:
        raise SetpointRejected(
            f"setpoint altitude {z:g} m outside [{params.min_altitude_m:g}, {params.max_altitude_m:g}] m")
    return x, y, z


def clamp_to_envelope(position: Sequence[float], params: GuidanceParams) -> tuple[float, float, float]:
    """The point of the flight envelope (geofence cylinder, altitude band) nearest to ``position``.

    A hold at the vehicle's own position (navigation re-acquired after a link loss) must be a valid
    target even when the estimate lies just outside the envelope, e.g. a few cm below ground on landing.
    """
    x, y, z = (float(v) for v in position)
    r = math.hypot(x, y)
    if r > params.geofence_radius_m:
        k = params.geofence_radius_m / r
        x, y = x * k, y * k
        while math.hypot(x, y) > params.geofence_radius_m:  # rounding: land on the boundary, never past it
            x, y = math.nextafter(x, 0.0), math.nextafter(y, 0.0)
    return x, y, min(max(z, params.min_altitude_m), params.max_altitude_m)


@njit
def reference_at(t: float, vertical: Vec, manoeuvre: Vec, hold_x: float, hold_y: float, out: Vec) -> None:
    """The reference of the planned channels at ``t`` into ``out`` (layout :data:`REFERENCE`).

    ``vertical`` is :attr:`MinimumTimeProfile.packed`, ``manoeuvre`` :attr:`PolynomialManoeuvre.packed`
    (empty: none planned). A channel is in MANOEUVRE before its end time, else in HOLD; the horizontal
    HOLD reference is ``(hold_x, hold_y)`` at rest.
    """
    R = REFERENCE
    z, vz, az = profile_at(vertical, t)
    out[R.z] = z
    out[R.vz] = vz
    out[R.az] = az
    out[R.phase_v] = PHASE_MANOEUVRE if t < vertical[V.end] else PHASE_HOLD
    if manoeuvre.shape[0] > 0 and t < manoeuvre[M.end]:
        st = np.empty(2 * CHAIN.size)  # per axis (x then y): the chain state (layout CHAIN)
        manoeuvre_at(manoeuvre, t, st)
        for k in range(2):
            o = CHAIN.size * k
            out[R.xy + k] = st[o + CHAIN.position]
            out[R.v_xy + k] = st[o + CHAIN.velocity]
            out[R.a_xy + k] = st[o + CHAIN.acceleration]
            out[R.jerk_xy + k] = st[o + CHAIN.jerk]
            out[R.snap_xy + k] = st[o + CHAIN.snap]
        out[R.phase_h] = PHASE_MANOEUVRE
    else:
        out[R.xy] = hold_x
        out[R.xy + 1] = hold_y
        for j in range(R.v_xy, R.phase_v):
            out[j] = 0.0
        out[R.phase_h] = PHASE_HOLD


@dataclass
class _Horizontal:
    manoeuvre: PolynomialManoeuvre | None = None
    hold: tuple[float, float] = (0.0, 0.0)


class Guidance:
    """Reference generator for one vehicle; call :meth:`update` once per control step."""

    def __init__(self, params: GuidanceParams, gravity_m_s2: float, control_dt_s: float,
                 max_thrust_accel_m_s2: float, max_tilt_deg: float) -> None:
        """``max_thrust_accel_m_s2`` and ``max_tilt_deg`` are control's thrust envelope and tilt demand
        limit (``control.max_tilt_deg``; the wind-envelope monitor measures the wind against it)."""
        self.params = params
        self.g = gravity_m_s2
        self.dt = control_dt_s
        hp = params.horizontal
        tilt = math.radians(hp.max_tilt_deg)
        # horizontal acceleration allowed by the tilt limit and by the thrust left once the vertical
        # manoeuvre takes its share: a_h <= sqrt(a_max^2 - (g + a_z,max)^2)
        a_z = gravity_m_s2 + params.vertical.max_accel_m_s2
        thrust_room = math.sqrt(max(max_thrust_accel_m_s2 ** 2 - a_z ** 2, 0.0))
        self.accel_max_h = min(gravity_m_s2 * math.tan(tilt), thrust_room)
        self.jerk_max_h = gravity_m_s2 * math.radians(hp.max_tilt_rate_deg_s)
        # the whole horizontal thrust acceleration a manoeuvre may plan (B2): control's demand limit less
        # the feedback margin; the wind's share of it is read from the estimate when a manoeuvre starts
        budget = max(max_tilt_deg - hp.feedback_margin_deg, 0.0)
        self.total_accel_max_h = min(gravity_m_s2 * math.tan(math.radians(budget)), thrust_room)
        env = params.wind_envelope
        self._drag_rate = 0.0 if env is None else env.drag_rate_per_s
        #: the wind acceleration (W5) the last manoeuvre was planned for (L x, y; m/s², diagnostics)
        self.planned_wind_accel = (0.0, 0.0)
        self.target: tuple[float, float, float] | None = None
        self._new_target = False
        self._vertical: MinimumTimeProfile | None = None
        self._h = _Horizontal()
        self.yaw_ref = 0.0
        self.idle = True
        self.rejections = 0
        self.last_rejection = ""
        self._last_acc = (0.0, 0.0)
        self._last_jerk = (0.0, 0.0)
        self.envelope = None if env is None else WindEnvelopeMonitor(env, gravity_m_s2, control_dt_s,
                                                                           max_tilt_deg)
        self._dt_ns = round(control_dt_s * 1e9)
        self._observe_ctx: dict[int, tuple[tuple[float, float], bool]] = {}
        self.envelope_status = ENVELOPE_OK
        self._drift = False   # landing where the wind takes the vehicle (envelope exceeded)
        self.envelope_landed = False   # latched: an envelope landing ends the flight (no re-launch)
        self._last_pos = (0.0, 0.0)    # horizontal reference of the last update (for the monitor)
        self._ref_out = np.zeros(REFERENCE.size)   # reference_at's output

    # ------------------------------------------------------------------ wind envelope
    def observe(self, nav: NavEstimate) -> int:
        """Feed the wind-envelope monitor with the estimate of this step (before :meth:`update`).

        When the monitor reports :data:`ENVELOPE_EXCEEDED` in flight, guidance lands where it is: the
        vertical channel plans a descent to the ground, the horizontal reference follows the estimate
        with zero velocity, so control holds the tilt limit against the wind and the vehicle drifts
        (docs/gnc.md §8, W7). Returns the status (also in :attr:`envelope_status` and the reference).
        """
        if self.envelope is None:
            return ENVELOPE_OK
        ctx = self._observe_ctx.pop(nav.stamp_ns, None)
        if self._observe_ctx:  # (run_batch: empty, each tick observed before the next is served)
            for stale in [k for k in self._observe_ctx if k < nav.stamp_ns]:  # estimates that never came
                del self._observe_ctx[stale]
        if ctx is None:  # no update before it (first tick), or run_batch: the state is that of the last one
            ctx = (self._last_pos, not self.idle and self.target is not None)
        last_pos, flying = ctx
        err = math.hypot(last_pos[0] - nav.position_m[0], last_pos[1] - nav.position_m[1])
        status = self.envelope.update(nav, flying, err)
        self.envelope_status = status
        if self.envelope_landed:
            self.envelope_status = ENVELOPE_EXCEEDED
            return ENVELOPE_EXCEEDED
        if status == ENVELOPE_EXCEEDED and not self._drift and not self.idle:
            self._drift = True
            px, py, pz = nav.position_m
            t = nav.stamp_ns * 1e-9
            vp = self.params.vertical
            self.target = (px, py, 0.0)
            self._new_target = False
            self._vertical = plan_minimum_time(t, pz, nav.velocity_m_s[2], 0.0, vp.max_accel_m_s2,
                                               vp.max_speed_m_s)
            self._h = _Horizontal(None, (px, py))
        return status

    # ------------------------------------------------------------------ setpoints
    def hold_here(self, position: Sequence[float]) -> tuple[float, float, float]:
        """Hold at ``position`` (the estimate), brought into the envelope: after navigation re-acquires
        from a link loss the vehicle is held where it is, not sent on to a pre-gap target (a latched
        failsafe's descent overrides the hold). Same rules as :meth:`set_target` otherwise."""
        return self.set_target(clamp_to_envelope(position, self.params))

    def set_target(self, target: Sequence[float]) -> tuple[float, float, float]:
        """Validate and accept a new target; invalid ones keep the last valid target.

        Raises
        ------
        SetpointRejected
            With the reason (also kept in :attr:`last_rejection`).
        """
        try:
            if self._drift or self.envelope_landed:
                raise SetpointRejected("wind beyond the envelope: landed (or landing) where the wind took "
                                       "the vehicle; no new targets this flight")
            t = validate_setpoint(target, self.params)
        except SetpointRejected as exc:
            self.rejections += 1
            self.last_rejection = str(exc)
            raise
        self.target = t
        self._new_target = True
        return t

    # ------------------------------------------------------------------ update
    def needs_estimate(self, stamp_ns: int) -> bool:
        """Whether :meth:`update` at ``stamp_ns`` reads the navigation estimate.

        It does when a manoeuvre starts (a new target), on the ground (IDLE follows the estimate) and,
        on a landing target with both channels in HOLD, for the touchdown test. Otherwise the reference
        is a function of time alone, and ``update(stamp_ns, None)`` returns exactly what
        ``update(stamp_ns, nav)`` would: a node graph can then publish it without waiting for the
        estimate of the same tick (``borea_ros.nodes.guidance``).
        """
        if self._new_target or self.target is None or self.idle or self._drift:
            return True
        if self.envelope is not None and self.envelope.counting:
            return True  # the monitor may trigger a drift-landing: observe this tick's estimate first
        if self.target[2] > self.params.landing_altitude_m:
            return False
        v_phase, h_phase = self._phases(stamp_ns * 1e-9)
        return v_phase == PHASE_HOLD and h_phase == PHASE_HOLD

    def _phases(self, t: float) -> tuple[int, int]:
        """(vertical, horizontal) phase at ``t`` of the manoeuvres under way (not IDLE)."""
        assert self._vertical is not None
        v_phase = PHASE_MANOEUVRE if t < self._vertical.t0 + self._vertical.duration else PHASE_HOLD
        m = self._h.manoeuvre
        h_phase = PHASE_MANOEUVRE if m is not None and t < m.t0 + m.t_m else PHASE_HOLD
        return v_phase, h_phase

    def update(self, stamp_ns: int, nav: NavEstimate | None) -> GuidanceState:
        """The reference at ``stamp_ns``; starts manoeuvres when a new target was accepted.

        ``nav`` may be ``None`` only when :meth:`needs_estimate` says so.
        """
        ref = self._update(stamp_ns, nav)
        if self.envelope is not None:
            # What the monitor reads of guidance when it observes the *next* tick's estimate: a node
            # graph may observe that estimate only after it served the next tick on its clock.
            flying = not self.idle and self.target is not None
            self._observe_ctx[stamp_ns + self._dt_ns] = (self._last_pos, flying)
            # bounded: while no estimate is observed (navigation silent), keep the latest ticks only
            while len(self._observe_ctx) > _OBSERVE_CTX_TICKS:
                del self._observe_ctx[next(iter(self._observe_ctx))]
        return ref

    def _update(self, stamp_ns: int, nav: NavEstimate | None) -> GuidanceState:
        t = stamp_ns * 1e-9
        if nav is None and self.needs_estimate(stamp_ns):
            raise ValueError(f"the reference at {stamp_ns} ns needs the navigation estimate")
        if self._new_target and self.target is not None:
            assert nav is not None
            if not nav.valid:  # navigation not initialised yet: stay on the ground, rotors idle
                return self._idle_reference(stamp_ns, nav)
            self._start(t, nav)
            self._new_target = False
        if self.target is None or self.idle:
            assert nav is not None
            return self._idle_reference(stamp_ns, nav)
        assert self._vertical is not None
        m = self._h.manoeuvre
        hold_x, hold_y = self._h.hold
        reference_at(t, self._vertical.packed, _NO_MANOEUVRE if m is None else m.packed, hold_x, hold_y,
                     self._ref_out)
        o, R = self._ref_out.tolist(), REFERENCE
        z, vz, az, px, py = o[R.z], o[R.vz], o[R.az], o[R.xy], o[R.xy + 1]
        vx, vy, ax, ay = o[R.v_xy], o[R.v_xy + 1], o[R.a_xy], o[R.a_xy + 1]
        jx, jy, sx, sy = o[R.jerk_xy], o[R.jerk_xy + 1], o[R.snap_xy], o[R.snap_xy + 1]
        v_phase, h_phase = int(o[R.phase_v]), int(o[R.phase_h])
        t_m = 0.0 if m is None else m.t_m
        if self._drift:
            assert nav is not None  # needs_estimate() is True while drifting
            px, py = float(nav.position_m[0]), float(nav.position_m[1])
            h_phase = PHASE_HOLD
        self._last_acc = (ax, ay)
        self._last_jerk = (jx, jy)
        self._last_pos = (px, py)
        # a landing target is flown down by the supervisor (borea_sim.supervisor): touchdown is detected
        # there, never read off the estimated altitude, and reported back by landed()
        return GuidanceState(stamp_ns, (px, py, z), (vx, vy, vz), (ax, ay, az), (jx, jy, 0.0), (sx, sy, 0.0),
                             self.yaw_ref, self.target, h_phase, v_phase, t_m, self.envelope_status)

    # ------------------------------------------------------------------ supervisor interface
    @property
    def takeoff_pending(self) -> bool:
        """On the ground with a new target accepted: the next :meth:`update` would take off."""
        return self.idle and self._new_target and self.target is not None

    @property
    def drifting(self) -> bool:
        """Wind beyond the envelope: landing where the wind takes the vehicle (W7)."""
        return self._drift

    def landed(self) -> None:
        """Touchdown detected (the supervisor's land detector): IDLE until the next target; after an
        envelope landing the flight is over (no new targets)."""
        self.idle = True
        if self._drift:
            self._drift = False
            self.envelope_landed = True

    def idle_reference(self, stamp_ns: int, nav: NavEstimate) -> GuidanceState:
        """The IDLE reference (motors idle) at ``stamp_ns``, without advancing guidance."""
        return self._idle_reference(stamp_ns, nav)

    def _idle_reference(self, stamp_ns: int, nav: NavEstimate) -> GuidanceState:
        """On the ground (IDLE): the reference follows the estimate; control keeps the rotors idle."""
        px, py, pz = nav.position_m
        return GuidanceState(stamp_ns, (px, py, min(pz, 0.0) if self.target is None else pz),
                             (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0),
                             nav.yaw_rad, self.target or (px, py, pz), PHASE_IDLE, PHASE_IDLE, 0.0,
                             self.envelope_status)

    def _start(self, t: float, nav: NavEstimate) -> None:
        assert self.target is not None
        vp = self.params.vertical
        hp = self.params.horizontal
        if self.idle:
            self.yaw_ref = nav.yaw_rad
        self.idle = False
        px, py, pz = nav.position_m
        vx, vy, vz = nav.velocity_m_s
        self._vertical = plan_minimum_time(t, pz, vz, self.target[2], vp.max_accel_m_s2, vp.max_speed_m_s)
        tx, ty = self.target[0], self.target[1]
        m = self._h.manoeuvre
        in_hold = m is None or t >= m.t0 + m.t_m
        if in_hold and math.hypot(tx - px, ty - py) < hp.retarget_threshold_m:
            self._h = _Horizontal(None, (tx, ty))  # a small retarget in HOLD: no manoeuvre needed
            return
        # initial chain state [jerk, acceleration, velocity, position] per L axis: position and velocity
        # from the estimate; acceleration and jerk from the current reference, so the commanded tilt stays
        # continuous (the tilt that balances the estimated disturbance is added by control, not here).
        acc, jerk = self._last_acc, self._last_jerk
        x0 = ((jerk[0], acc[0], vx, px), (jerk[1], acc[1], vy, py))
        # the wind's share of the tilt (W5) from the disturbance estimate: the manoeuvre is planned in
        # what the wind leaves of the demand limit, stretched rather than clipped (B1-B2)
        d = nav.accel_disturbance_m_s2
        wind = wind_acceleration_of(self._drag_rate, d[0], d[1], vx, vy)
        self.planned_wind_accel = (float(wind[0]), float(wind[1]))
        t_m = choose_manoeuvre_time(
            x0, (tx, ty), accel_max=self.accel_max_h, jerk_max=self.jerk_max_h,
            speed_max=hp.max_speed_m_s, t_min=hp.min_manoeuvre_s, t_max=hp.max_manoeuvre_s,
            quantum=self.dt, wind_accel=self.planned_wind_accel, drag_rate=self._drag_rate,
            total_accel_max=self.total_accel_max_h)
        self._h.manoeuvre = PolynomialManoeuvre.plan(t, x0, (tx, ty), t_m)
        self._h.hold = (tx, ty)

