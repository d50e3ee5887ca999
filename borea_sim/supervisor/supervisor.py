"""The flight supervisor: flight phases, pre-arm checks, arming, take-off, failsafes, landing, touchdown.

One implementation, called by the batch loop (:func:`borea_sim.simulation.run_batch`), the guidance node
(``borea_ros.nodes.guidance``) and the MAVLink closed loop (``borea_ros.mavlink.closed_loop``). Modelled on
PX4's commander and mode executor: each phase (a *mode*) has an activation and a per-tick reference
update; the supervisor sequences them; the pre-arm checks (:mod:`.prearm`) and the land detector
(:mod:`.land_detector`) are its components. It wraps guidance (section 4, eqs. 18–22): guidance plans the
mission's manoeuvres, the supervisor decides when guidance may fly them and overrides the reference where
a phase requires it (landing descent, failsafe hold, motors idle)::

    STANDBY ──(take-off target and pre-arm checks pass: arm)──► TAKEOFF ──(climb in HOLD)──► MISSION
       ▲                                                           │                          │
       │                                   landing target, wind envelope EXCEEDED, failsafe land
       │                                                           ▼                          ▼
       └────────────(touchdown detected: disarm)─────────────────  LAND  ◄──(hold_s)── FAILSAFE_HOLD

* **STANDBY** — on the ground, disarmed: the reference is guidance's IDLE one (control keeps the rotors
  idle, navigation calibrates at rest). A take-off target waits until every pre-arm check passes; each
  refusal is an event with its reason (once per change of reason).
* **TAKEOFF / MISSION** — armed: guidance's reference as it plans it.
* **LAND** — the vertical channel is the landing descent (:mod:`.landing`), the horizontal one guidance's
  (the landing point, or — wind beyond the envelope — the estimate: the vehicle lands where the wind takes
  it, holding the tilt limit, docs/gnc.md §8 W7). Entered on a landing target (altitude ≤
  ``guidance.landing_altitude_m``), on the envelope monitor's EXCEEDED, or on a failsafe.
* **FAILSAFE_HOLD** — an external failsafe (:meth:`Supervisor.request_failsafe`, e.g. ground link lost)
  holds the estimated position for ``failsafe_hold_s``, then lands (or resumes when cleared in time).
* Touchdown only when the land detector sees it; then disarm (STANDBY).

Events (:mod:`.events`) are collected; :meth:`Supervisor.drain_events` hands them to the caller, which logs
them (nodes) or keeps them (batch).
"""

from __future__ import annotations

import enum
import math
from collections import deque
from dataclasses import dataclass
from typing import TYPE_CHECKING

from borea_sim.config import spec
from borea_sim.signals import (
    ENVELOPE_EXCEEDED,
    ENVELOPE_OK,
    ENVELOPE_TILT_LIMITED,
    NS_PER_S,
    PHASE_HOLD,
    PHASE_MANOEUVRE,
    EmcCommand,
    GuidanceState,
    NavEstimate,
    RangeSample,
)
from borea_sim.supervisor.events import ERROR, INFO, WARN, Event
from borea_sim.supervisor.land_detector import LandDetector, LandDetectorParams
from borea_sim.supervisor.landing import LandingDescent
from borea_sim.supervisor.prearm import prearm_failures

if TYPE_CHECKING:
    from borea_sim.guidance.planner import Guidance

__all__ = ["FailsafeAction", "Phase", "Supervisor", "SupervisorParams"]

_ZERO3 = (0.0, 0.0, 0.0)
#: events kept in :attr:`Supervisor.history` (PX4's commander keeps no history at all; the nodes log every
#: event as it comes, the batch keeps its own list): enough for a whole mission's phases and failsafes
HISTORY_LEN = 256


class Phase(enum.IntEnum):
    """Flight phase of the supervisor (status text: the lower-case name)."""

    STANDBY = 0
    TAKEOFF = 1
    MISSION = 2
    FAILSAFE_HOLD = 3
    LAND = 4

    @property
    def label(self) -> str:
        return self.name.lower()


class FailsafeAction(enum.IntEnum):
    """What an external failsafe request asks for (:meth:`Supervisor.request_failsafe`)."""

    HOLD_THEN_LAND = 0   # hold the estimated position for failsafe_hold_s, then land (link lost)
    LAND = 1             # land now, where the vehicle is (link-loss ``descend``)
    CUT = 2              # motors off at once (link-loss ``cut``: the vehicle falls)


@dataclass(frozen=True)
class SupervisorParams:
    """``config/gnc.yaml`` ``supervisor`` (sources there)."""

    descent_speed_m_s: float = spec(gt=0.0)
    land_speed_m_s: float = spec(gt=0.0)
    slow_altitude_m: float = spec(ge=0.0)
    overrun_m: float = spec(gt=0.0)
    failsafe_hold_s: float = spec(ge=0.0)
    envelope_calm_s: float = spec(ge=0.0)
    prearm_max_height_model_error_m: float = spec(gt=0.0)
    max_descent_lead_m: float = spec(gt=0.0)
    land_detector: LandDetectorParams


class Supervisor:
    """One vehicle's supervisor around its guidance unit (module docstring).

    Per control tick: :meth:`update` (after ``guidance.observe`` and the setpoints of the tick) gives the
    reference control flies; :meth:`observe_command` hands it the tick's embedded-model command (the land
    detector reads its thrust on the next tick). :meth:`needs_estimate` / :meth:`needs_command` tell a node
    graph what a tick waits for.
    """

    def __init__(self, params: SupervisorParams, guidance: Guidance, gravity_m_s2: float, control_dt_s: float,
                 vertical_accel_m_s2: float) -> None:
        self.params = params
        self.guidance = guidance
        self.g = gravity_m_s2
        self.dt = control_dt_s
        self._dt_ns = round(control_dt_s * NS_PER_S)
        self.a_max = vertical_accel_m_s2
        self.detector = LandDetector(params.land_detector, gravity_m_s2, control_dt_s)
        self.phase = Phase.STANDBY
        self.events: list[Event] = []
        #: the last ``HISTORY_LEN`` events (bounded: a flapping link or a long flight emits without end)
        self.history: deque[Event] = deque(maxlen=HISTORY_LEN)
        self.prearm: tuple[str, ...] = ("no navigation estimate received",)
        self._refused: tuple[str, ...] | None = None
        self._descent: LandingDescent | None = None
        self._thrust: tuple[int, float] | None = None   # (stamp, a) of the last EmcCommand observed
        self._failsafe: tuple[str, FailsafeAction, str] | None = None   # (source, action, reason)
        self._failsafe_new = False
        self._hold: tuple[int, tuple[float, float, float], float] | None = None   # (onset, position, yaw)
        self._envelope = ENVELOPE_OK   # the status last reported
        self._calm_since: int | None = None   # stamp since which the monitor reads below it
        self._flown = False          # a valid estimate was seen in flight: an invalid one is a gap
        self._gap = False
        self._stamp = 0
        self._echoes: deque[tuple[int, float]] = deque(maxlen=64)   # (stamp, range) of recent echoes
        self._fresh_ns = round(params.land_detector.range_fresh_s * NS_PER_S)
        self._landing_horizontal: tuple[float, float, float] | None = None
        self._overrun_told = False
        self.touchdowns = 0
        self.last_touchdown_s: float | None = None
        self._arming_z: float | None = None   # estimated altitude at arming
        self._aloft = False        # the last estimate was stranded_height_m above the arming point
        self._stranded_s = 0.0     # how long the ultrasound has read the ground since (outside LAND)
        self._grounded: str | None = None   # latched after a failed lift-off: no new take-off this flight

    # ------------------------------------------------------------------ outside requests
    def request_failsafe(self, source: str, action: FailsafeAction, reason: str) -> None:
        """An external failsafe (the one entry for the link monitors: MAVLink link loss, the ground
        link). Takes effect on the next :meth:`update`; a repeat of the active request is ignored."""
        req = (source, FailsafeAction(action), reason)
        if self._failsafe is not None and self._failsafe[:2] == req[:2]:
            return
        self._failsafe = req
        self._failsafe_new = True

    def clear_failsafe(self, source: str) -> None:
        """The condition behind ``source``'s request is gone. A hold not yet turned into a landing resumes
        the mission from where the vehicle is; a landing, once begun, is completed (PX4 does the same)."""
        if self._failsafe is None or self._failsafe[0] != source:
            return
        self._failsafe = None
        self._failsafe_new = False
        if self.phase == Phase.FAILSAFE_HOLD:
            self._hold = None
            self._set_phase(self._stamp, Phase.MISSION, INFO, f"failsafe cleared ({source}): mission resumes")
            g = self.guidance
            if g.target is not None:
                g.set_target(g.target)   # re-plan from the estimate, not from the reference before the hold

    @property
    def failsafe(self) -> str:
        """The active failsafe request as text ('' when none)."""
        f = self._failsafe
        return "" if f is None else f"{f[1].name.lower()} ({f[0]}: {f[2]})"

    @property
    def armed(self) -> bool:
        return self.phase != Phase.STANDBY

    # ------------------------------------------------------------------ node-graph scheduling
    def needs_estimate(self, stamp_ns: int) -> bool:
        """Whether :meth:`update` at ``stamp_ns`` reads the estimate (see ``Guidance.needs_estimate``)."""
        if self.phase not in (Phase.TAKEOFF, Phase.MISSION) or self._failsafe_new:
            return True
        return self._landing_wanted() or self.guidance.needs_estimate(stamp_ns)

    def needs_landing_inputs(self, stamp_ns: int) -> bool:
        """Whether :meth:`update` at ``stamp_ns`` reads the land detector's inputs: the previous tick's
        command (:meth:`observe_command`) and the ultrasound samples up to ``stamp_ns``
        (:meth:`observe_range`)."""
        return (self.phase in (Phase.LAND, Phase.FAILSAFE_HOLD) or self._failsafe_new
                or (self.phase in (Phase.TAKEOFF, Phase.MISSION) and self._aloft)
                or (self._landing_wanted() and self.phase != Phase.STANDBY))

    def command_ready(self, stamp_ns: int) -> bool:
        """The command of the tick before ``stamp_ns`` was observed (or none is needed)."""
        if not self.needs_landing_inputs(stamp_ns) or stamp_ns == 0:
            return True
        return self._thrust is not None and self._thrust[0] >= stamp_ns - self._dt_ns

    def observe_command(self, emc: EmcCommand) -> None:
        """The embedded-model command of a tick (its thrust acceleration ``a`` of (12)/(17))."""
        if self._thrust is None or emc.stamp_ns >= self._thrust[0]:
            self._thrust = (emc.stamp_ns, float(emc.thrust_accel_m_s2))

    def observe_range(self, sample: RangeSample) -> None:
        """An ultrasound sample (any order; :meth:`update` reads those stamped up to its tick). A ``+inf``
        return (no echo, dropout) carries no information and is skipped."""
        if sample.range_m != math.inf and not math.isnan(sample.range_m):
            self._echoes.append((sample.stamp_ns, float(sample.range_m)))

    def _echo(self, stamp_ns: int) -> float | None:
        """The latest echo stamped in ``(stamp − range_fresh_s, stamp]`` (None: none)."""
        best: tuple[int, float] | None = None
        for e in self._echoes:
            if stamp_ns - self._fresh_ns < e[0] <= stamp_ns and (best is None or e[0] > best[0]):
                best = e
        return None if best is None else best[1]

    def drain_events(self) -> list[Event]:
        """The events since the last call (also kept, the last ``HISTORY_LEN``, in :attr:`history`)."""
        out, self.events = self.events, []
        return out

    # ------------------------------------------------------------------ the tick
    def observe(self, nav: NavEstimate) -> int:
        """Every estimate, in order, before the :meth:`update` of its tick: guidance's wind-envelope
        monitor (``Guidance.observe``), whose status changes become events. Returns the status."""
        status = self.guidance.observe(nav)
        self._watch_envelope(nav.stamp_ns, self.guidance.envelope_status)
        return status

    def update(self, stamp_ns: int, nav: NavEstimate | None) -> GuidanceState:
        """The reference control flies at ``stamp_ns`` (``nav`` may be None only when
        :meth:`needs_estimate` is False)."""
        if nav is None and self.needs_estimate(stamp_ns):
            raise ValueError(f"the supervisor's reference at {stamp_ns} ns needs the navigation estimate")
        self._stamp = stamp_ns
        g = self.guidance
        if nav is not None:
            self.prearm = prearm_failures(nav, self.params.prearm_max_height_model_error_m)
            self._watch_gap(stamp_ns, nav)
        if self._failsafe_new:
            self._failsafe_new = False
            ref = self._start_failsafe(stamp_ns, nav)
            if ref is not None:
                return ref
        if self.phase == Phase.STANDBY:
            assert nav is not None
            if not (g.idle and g.target is not None and g.takeoff_pending):
                return g.idle_reference(stamp_ns, nav)
            blockers = (self.prearm + ((f"failsafe active: {self.failsafe}",) if self._failsafe else ())
                        + ((self._grounded,) if self._grounded else ()))
            if blockers:
                if blockers != self._refused:
                    self._refused = blockers
                    self._emit(stamp_ns, WARN, "arming refused: " + "; ".join(blockers))
                return g.idle_reference(stamp_ns, nav)
            self._refused = None
            self._emit(stamp_ns, INFO, "pre-arm checks passed: armed")
            self._set_phase(stamp_ns, Phase.TAKEOFF, INFO,
                            f"take-off to {tuple(round(v, 2) for v in g.target)}")
            self.detector.reset()
            self._arming_z = nav.position_m[2]
            self._aloft = False
            self._stranded_s = 0.0
        if self.phase == Phase.FAILSAFE_HOLD:
            assert nav is not None and self._hold is not None
            onset, pos, yaw = self._hold
            if (stamp_ns - onset) / NS_PER_S < self.params.failsafe_hold_s:
                return self._hold_reference(stamp_ns, pos, yaw)
            ref = self._hold_reference(stamp_ns, pos, yaw)
            self._start_landing(stamp_ns, ref,
                                f"failsafe hold over ({self.params.failsafe_hold_s:g} s): landing")
            return self._land_reference(stamp_ns, nav, ref)
        if self.phase in (Phase.TAKEOFF, Phase.MISSION) and nav is not None and self._stranded(stamp_ns, nav):
            self.guidance.landed()
            self._grounded = ("the vehicle could not stay airborne this flight (propulsion short of its "
                              "model?): no new take-off")
            up = nav.position_m[2] - (self._arming_z or 0.0)
            self._disarm(stamp_ns, ERROR, f"on the ground while flying (ultrasound reads the ground for "
                         f"{self.params.land_detector.dwell_s:g} s, the estimate {up:.1f} m above the arming "
                         "point: lift-off failed or the vehicle sank back): disarmed")
            return g.idle_reference(stamp_ns, nav)
        ref = g.update(stamp_ns, nav)
        if self.phase == Phase.TAKEOFF and ref.phase_vertical == PHASE_HOLD:
            self._set_phase(stamp_ns, Phase.MISSION, INFO, "take-off complete: mission")
        if self.phase in (Phase.TAKEOFF, Phase.MISSION) and self._landing_wanted():
            why = ("wind beyond the envelope: landing where the wind takes the vehicle" if g.drifting
                   else f"landing at ({ref.target_m[0]:.2f}, {ref.target_m[1]:.2f})")
            self._start_landing(stamp_ns, ref, why)
        if self.phase == Phase.LAND:
            assert nav is not None
            return self._land_reference(stamp_ns, nav, ref)
        return ref

    # ------------------------------------------------------------------ phases
    def _stranded(self, stamp_ns: int, nav: NavEstimate) -> bool:
        """Outside a landing: the ultrasound has read the ground for ``dwell_s`` while the estimate was
        ``stranded_height_m`` above the arming point (the echoes are read only on ticks after such an
        estimate — :meth:`needs_landing_inputs` — so the graph reads what the batch reads)."""
        ld = self.params.land_detector
        if self._aloft:
            grounded = self.detector.ultrasound_ground(self._echo(stamp_ns))
            self._stranded_s = self._stranded_s + self.dt if grounded else 0.0
        else:
            self._stranded_s = 0.0
        z0 = nav.position_m[2] if self._arming_z is None else self._arming_z
        self._aloft = nav.position_m[2] - z0 >= ld.stranded_height_m
        return self._stranded_s >= ld.dwell_s - 1e-9

    def _landing_wanted(self) -> bool:
        g = self.guidance
        if g.idle or g.target is None:
            return False
        return g.drifting or g.target[2] <= g.params.landing_altitude_m

    def _start_failsafe(self, stamp_ns: int, nav: NavEstimate | None) -> GuidanceState | None:
        assert self._failsafe is not None and nav is not None
        source, action, reason = self._failsafe
        what = f"failsafe {action.name.lower()} ({source}: {reason})"
        if self.phase == Phase.STANDBY:
            self._emit(stamp_ns, WARN, f"{what} on the ground: take-off held")
            return None
        if action == FailsafeAction.CUT:
            self.guidance.landed()   # guidance IDLE: once the failsafe clears, a new target takes off again
            self._disarm(stamp_ns, ERROR, f"{what}: motors cut in flight")
            return self.guidance.idle_reference(stamp_ns, nav)
        if self.phase == Phase.LAND:
            self._emit(stamp_ns, WARN, f"{what}: already landing")
            return None
        if action == FailsafeAction.HOLD_THEN_LAND and self.params.failsafe_hold_s > 0.0:
            self._hold = (stamp_ns, nav.position_m, nav.yaw_rad)
            self._set_phase(stamp_ns, Phase.FAILSAFE_HOLD, ERROR,
                            f"{what}: holding {self.params.failsafe_hold_s:g} s, then landing")
            return None
        ref = self._hold_reference(stamp_ns, nav.position_m, nav.yaw_rad)
        self._start_landing(stamp_ns, ref, f"{what}: landing where the vehicle is", level=ERROR)
        return self._land_reference(stamp_ns, nav, ref)

    def _start_landing(self, stamp_ns: int, ref: GuidanceState, why: str, level: str = INFO) -> None:
        p = self.params
        hold = self._hold
        self._hold = None
        self._landing_horizontal = None if hold is None else (hold[1][0], hold[1][1], hold[2])
        if self._failsafe is not None and self._landing_horizontal is None:
            self._landing_horizontal = (ref.position_m[0], ref.position_m[1], ref.yaw_rad)
        self._descent = LandingDescent(ref.position_m[2], min(ref.velocity_m_s[2], 0.0), p.descent_speed_m_s,
                                       p.land_speed_m_s, p.slow_altitude_m, self.a_max, self.dt,
                                       min(-p.overrun_m, ref.position_m[2]))
        self._overrun_told = False
        self.detector.reset()
        self._set_phase(stamp_ns, Phase.LAND, level if not self.guidance.drifting else ERROR, why)

    def _land_reference(self, stamp_ns: int, nav: NavEstimate, ref: GuidanceState) -> GuidanceState:
        d = self._descent
        assert d is not None
        z_est = nav.position_m[2]
        vx, vy, vz = nav.velocity_m_s
        thrust = math.inf if self._thrust is None else self._thrust[1]
        echo = self._echo(stamp_ns)
        if self.detector.step(vz, math.hypot(vx, vy), z_est - d.z_m, thrust, echo):
            self.touchdowns += 1
            self.last_touchdown_s = stamp_ns / NS_PER_S
            how = ("ultrasound on the ground" if self.detector.ultrasound_ground(echo)
                   else "no motion, low thrust")
            self._emit(stamp_ns, INFO, f"touchdown detected ({how}; estimated altitude {z_est:.2f} m)")
            self.guidance.landed()
            self._descent = None
            self._disarm(stamp_ns, INFO, "landed: disarmed")
            return self.guidance.idle_reference(stamp_ns, nav)
        # height for the speed schedule: the estimate, or the ultrasound where it sees the ground nearer
        height = z_est
        if echo is not None:
            tilt = math.hypot(*nav.tilt)
            height = min(height, max(echo, 0.0) * math.cos(min(tilt, 1.5)))
        # the reference waits for the vehicle: it leads the height estimate by at most max_descent_lead_m, so
        # an estimate held up by its height measurement (gnss grade, ultrasound beyond its tilt in strong
        # wind) is not chased at the vertical law's position gain -- the descent flies at the scheduled speed
        # on the velocity estimate, as PX4's land mode flies a velocity setpoint
        if not d.at_floor:
            d.z_m = max(d.z_m, z_est - self.params.max_descent_lead_m)
        z, vz_r, az = d.step(height)
        if d.at_floor and not self._overrun_told:
            self._overrun_told = True
            self._emit(stamp_ns, ERROR, f"landing: no touchdown detected with the descent "
                       f"{self.params.overrun_m:g} m below home; holding there (ultrasound silent? "
                       "estimate off?)")
        if self._landing_horizontal is not None:
            x, y, yaw = self._landing_horizontal
            return GuidanceState(stamp_ns, (x, y, z), (0.0, 0.0, vz_r), (0.0, 0.0, az), _ZERO3, _ZERO3, yaw,
                                 (x, y, 0.0), PHASE_HOLD, PHASE_MANOEUVRE, 0.0, ref.envelope)
        px, py, _ = ref.position_m
        vx_r, vy_r, _ = ref.velocity_m_s
        ax_r, ay_r, _ = ref.acceleration_m_s2
        return GuidanceState(stamp_ns, (px, py, z), (vx_r, vy_r, vz_r), (ax_r, ay_r, az), ref.jerk_m_s3,
                             ref.snap_m_s4, ref.yaw_rad, ref.target_m, ref.phase_horizontal, PHASE_MANOEUVRE,
                             ref.manoeuvre_time_s, ref.envelope)

    def _hold_reference(self, stamp_ns: int, pos: tuple[float, float, float], yaw: float) -> GuidanceState:
        return GuidanceState(stamp_ns, pos, _ZERO3, _ZERO3, _ZERO3, _ZERO3, yaw, pos, PHASE_HOLD, PHASE_HOLD,
                             0.0, self.guidance.envelope_status)

    def _disarm(self, stamp_ns: int, level: str, text: str) -> None:
        self._descent = None
        self._hold = None
        self._set_phase(stamp_ns, Phase.STANDBY, level, text)

    def _set_phase(self, stamp_ns: int, phase: Phase, level: str, why: str) -> None:
        old, self.phase = self.phase, phase
        self._emit(stamp_ns, level, f"phase {old.label} -> {phase.label}: {why}")

    def _emit(self, stamp_ns: int, level: str, text: str) -> None:
        e = Event(stamp_ns, level, text)
        self.events.append(e)
        self.history.append(e)

    def _watch_envelope(self, stamp_ns: int, status: int) -> None:
        """Report the envelope monitor's status: a worse one at once, a better one once it held
        ``envelope_calm_s`` (near a threshold the monitor flickers several times a second)."""
        if status >= self._envelope:
            self._calm_since = None
            if status == self._envelope:
                return
        else:
            if self._calm_since is None:
                self._calm_since = stamp_ns
            if (stamp_ns - self._calm_since) * 1e-9 < self.params.envelope_calm_s:
                return
            self._calm_since = None
        old, self._envelope = self._envelope, status
        if status == ENVELOPE_TILT_LIMITED and old == ENVELOPE_OK:
            self._emit(stamp_ns, WARN, "wind envelope: tilt-limited (the wind uses most of the tilt "
                                       "authority)")
        elif status == ENVELOPE_EXCEEDED:
            self._emit(stamp_ns, ERROR, "wind envelope exceeded: the vehicle cannot hold station")
        elif status == ENVELOPE_OK:
            self._emit(stamp_ns, INFO, "wind envelope: back within the tilt authority")

    def _watch_gap(self, stamp_ns: int, nav: NavEstimate) -> None:
        """Re-acquisition (docs/mavlink.md §1b): an estimate invalid after valid ones in flight is a
        measurement gap; valid again → hold where the vehicle is, never fly on to a pre-gap plan."""
        if not self.armed:
            self._flown = self._gap = False
            return
        if nav.valid:
            if self._gap:
                self._gap = False
                g = self.guidance
                if self.phase == Phase.LAND and self._descent is not None:
                    d = self._descent   # the descent goes on from where the vehicle is, not from the ramp
                    d.z_m, d.vz_m_s = nav.position_m[2], min(nav.velocity_m_s[2], 0.0)
                    self.detector.reset()
                    self._emit(stamp_ns, WARN, "navigation re-acquired: landing descent from the estimate")
                elif g.target is not None and self.phase in (Phase.TAKEOFF, Phase.MISSION):
                    from borea_sim.guidance.planner import SetpointRejected
                    try:
                        g.hold_here(nav.position_m)
                        self._emit(stamp_ns, WARN, "navigation re-acquired: holding at the estimate")
                    except SetpointRejected as exc:
                        self._emit(stamp_ns, WARN, f"navigation re-acquired: hold rejected ({exc})")
                else:
                    self._emit(stamp_ns, WARN, "navigation re-acquired")
            self._flown = True
        elif self._flown and not self._gap:
            self._gap = True
            self._emit(stamp_ns, ERROR, "navigation estimate lost in flight: re-acquiring")
