"""guidance node: the flight supervisor around the reference generator (``borea_sim.supervisor``,
``borea_sim.guidance.planner.Guidance``) — a thin shell: every rule is the supervisor's.

Tick ``i``: apply the scenario setpoints due at its stamp, then ``supervisor.update`` (phases, pre-arm
checks, take-off, landing, land detector; guidance inside) → ``/borea/guidance/state`` and
``/borea/guidance/reference``. The supervisor's events are logged at their level (INFO/WARN/ERROR →
/rosout) and the last one is the status message. While landing, the land detector reads the previous
tick's ``/borea/control/emc_command`` thrust and the ``/borea/range`` echoes up to the tick (lockstep:
the tick waits for them, counted by ``/borea/sensors/sync``). ``/borea/failsafe`` (hardware mode) is
handed to the supervisor (``request_failsafe``: DESCEND → land where the vehicle is, CUT → disarm).
A tick is served on its ``/borea/nav/state``,
or, lockstep, already on its ``/clock`` when the reference does not read the estimate
(``Supervisor.needs_estimate``: in flight, outside manoeuvre starts and landings). Guidance then runs
while sensors and navigation do, and leaves the lockstep critical path
(plant → sensors → navigation → control); the outputs are the same either way, ticks are served in order.
Live targets on
``/borea/setpoint`` (any ROS tool) are validated on arrival; a rejected one keeps the last valid target
and is reported on ``/borea/status`` at WARN. Each received setpoint is acknowledged in the status
values ``setpoint_stamp_ns`` / ``setpoint_result``. A setpoint whose ``frame_id`` is neither ``map`` nor
empty is rejected (WARN); ``ros2 topic pub`` setpoints (stamp 0) are applied each time the point changes.
``/borea/guidance/path`` (nav_msgs/Path, latched) holds the reference flown so far and the target.
Guidance is the only subscriber of ``/borea/setpoint`` (``ros2 topic pub --once`` waits for one
subscriber); each accepted target is republished on ``/borea/guidance/setpoint`` (what the bag
records). Operator events (setpoint accepted/refused, take-off, phases, landing, wind-envelope failsafe)
are log lines (``BoreaNode.log_event``: stderr and ``/rosout``).
"""

from __future__ import annotations

import math
import sys
from collections import deque

from borea_msgs_schema.cdr import header, stamp_ns
from borea_msgs_schema.idl.geometry_msgs import Point, PointStamped, Pose, PoseStamped, Quaternion
from borea_msgs_schema.idl.nav_msgs import Path
from borea_msgs_schema.topics import FRAME_LOCAL
from borea_ros import convert
from borea_ros.node import ERROR, OK, WARN, SimNode, run_node
from borea_sim.guidance.failsafe import FailsafeMode
from borea_sim.guidance.planner import SetpointRejected
from borea_sim.mission.scenario import load_scenario
from borea_sim.signals import NavEstimate, s_to_ns
from borea_sim.stack import build_guidance, build_supervisor
from borea_sim.supervisor import FailsafeAction, Phase
from borea_sim.supervisor import events as ev

#: /borea/guidance/path: one reference pose every 25 control ticks (0.5 s at T = 20 ms, Table 2), the path
#: published every 50 ticks (1 s of sim time); 240 poses = the last 2 minutes of flight.
_PATH_EVERY_TICKS = 25
_PATH_POSES = 240


def _yaw_quat(yaw: float) -> Quaternion:
    return Quaternion(x=0.0, y=0.0, z=math.sin(0.5 * yaw), w=math.cos(0.5 * yaw))


class GuidanceNode(SimNode):
    def __init__(self, name, backend, params) -> None:
        super().__init__(name, backend, params)
        cfg = self.cfg
        self.guidance = build_guidance(cfg)
        self.supervisor = build_supervisor(cfg, self.guidance)
        self.ranges_in = 0                    # /borea/range samples received (lockstep: vs the sync counts)
        self.sync_ranges: dict[int, int] = {}  # lockstep: tick stamp -> range samples counted up to it
        scenario = load_scenario(params.scenario) if params.scenario else None
        points = () if scenario is None else scenario.setpoints
        self.setpoints = [(s_to_ns(s.t_s), s.position_m) for s in points]
        self.ack: dict[str, str] = {}
        self.last = None
        self.dt_ns = cfg.gnc.timing.control_dt_ns
        self.served = -1  # stamp of the last tick served
        self.clock_ns = -1  # newest /clock (lockstep)
        self.navs: dict[int, NavEstimate] = {}  # lockstep: estimates of ticks not served yet
        self.p_state = self.pub("/borea/guidance/state", 1)
        self.p_ref = self.pub("/borea/guidance/reference")
        self.sub_cdr("/borea/nav/state", self.on_nav)
        if not params.realtime:
            self.sub_cdr("/clock", self.on_clock)
        self.sub("/borea/setpoint", self.on_setpoint, need=0)
        self.p_accepted = self.pub("/borea/guidance/setpoint")
        self.sub_cdr("/borea/control/emc_command", self.on_emc)
        self.sub_cdr("/borea/range", self.on_range)
        self.sub_cdr("/borea/sensors/sync", self.on_sync)
        self.sub("/borea/failsafe", self.on_failsafe, need=0)
        self.p_path = self.pub("/borea/guidance/path")
        self.path: deque = deque(maxlen=_PATH_POSES)
        self.last_key: tuple | None = None  # (stamp, frame, x, y, z) of the last setpoint received

    def set_target(self, target, hold: bool = False, stamp_ns: int | None = None,
                   what: str = "setpoint") -> str:
        """Apply a setpoint (``hold``: the vehicle's own position, brought into the envelope); an accepted
        one is republished on ``/borea/guidance/setpoint`` stamped ``stamp_ns`` (default: node time)."""
        try:
            (self.guidance.hold_here if hold else self.guidance.set_target)(target)
        except SetpointRejected as exc:
            self.level, self.message = WARN, f"{what} rejected: {exc}"
            self.log_event("warn", self.message)
            return f"rejected: {exc}"
        flown = tuple(float(v) for v in self.guidance.target)
        self.level, self.message = OK, f"target {tuple(round(v, 3) for v in flown)}"
        if not hold:
            self.log_event("info", f"{what} accepted: target ({', '.join(f'{v:.2f}' for v in flown)}) m")
        stamp = self.backend.now_ns() if stamp_ns is None else stamp_ns
        self.p_accepted.publish(PointStamped(header=header(stamp, FRAME_LOCAL), point=Point(*flown)))
        return "accepted"

    def on_setpoint(self, msg) -> None:
        """Validate and apply. A repeat of the last setpoint (same stamp, frame and point: a CLI retry, or
        ``ros2 topic pub -r 1`` with stamp 0) is only re-acknowledged; any other setpoint is applied, whatever
        its stamp (``ros2 topic pub`` stamps 0). ``frame_id`` must be ``map`` or empty (read as ``map``):
        any other frame is rejected at WARN, never flown."""
        p, frame = msg.point, msg.header.frame_id
        stamp = stamp_ns(msg.header.stamp)
        key = (stamp, frame, p.x, p.y, p.z)
        if key != self.last_key:
            self.last_key = key
            if frame not in ("", FRAME_LOCAL):
                self.guidance.rejections += 1
                self.level, self.message = WARN, (f"setpoint rejected: frame_id {frame!r} is not "
                                                  f"'{FRAME_LOCAL}' (targets are in the map frame L, ENU)")
                self.log_event("warn", self.message)
                result = f"rejected: frame_id {frame!r} is not '{FRAME_LOCAL}'"
            else:
                result = self.set_target((p.x, p.y, p.z))
            self.ack = {"setpoint_stamp_ns": str(stamp), "setpoint_result": result}
        self.publish_status()

    # ------------------------------------------------------------------ supervisor inputs
    def on_emc(self, data: bytes) -> None:
        self.supervisor.observe_command(convert.emc_from_cdr(data))
        if not self.params.realtime:
            self.serve_lockstep()

    def on_range(self, data: bytes) -> None:
        self.supervisor.observe_range(convert.range_from_cdr(data))
        self.ranges_in += 1
        if not self.params.realtime:
            self.serve_lockstep()

    def on_sync(self, data: bytes) -> None:
        if self.params.realtime:
            return
        stamp, counts = convert.sync_from_cdr(data)
        self.sync_ranges[stamp] = counts[2]
        self.serve_lockstep()

    def on_failsafe(self, msg) -> None:
        """The bridge's link failsafe, handed to the supervisor (its one entry for outside failsafes)."""
        mode = FailsafeMode.from_wire(msg.mode)
        if mode == FailsafeMode.NONE:
            self.supervisor.clear_failsafe("mavlink link")
        else:
            action = FailsafeAction.CUT if mode == FailsafeMode.CUT else FailsafeAction.LAND
            self.supervisor.request_failsafe("mavlink link", action, str(msg.reason))

    def landing_inputs_ready(self, stamp: int) -> bool:
        """Lockstep: the land detector's inputs of tick ``stamp`` are in (command of the tick before, every
        ultrasound sample up to the tick) — or the tick does not read them."""
        sup = self.supervisor
        if self.params.realtime or not sup.needs_landing_inputs(stamp):
            return True
        counted = self.sync_ranges.get(stamp)
        return sup.command_ready(stamp) and counted is not None and self.ranges_in >= counted

    def log_supervisor_events(self) -> None:
        """The supervisor's events to the node's logger (→ /rosout, :meth:`log_events`) at their level; the
        last is the status message."""
        events = self.supervisor.drain_events()
        self.log_events(events)
        if events:
            last = events[-1]
            self.level = {ev.ERROR: ERROR, ev.WARN: WARN}.get(last.level, OK)
            self.message = last.text
            self.publish_status()

    def on_nav(self, data: bytes) -> None:
        est = convert.nav_from_cdr(data)
        # every estimate, in order, to the wind-envelope monitor (as run_batch does before each update)
        self.supervisor.observe(est)
        self.log_supervisor_events()
        if est.stamp_ns <= self.served:
            return  # served on its /clock already
        if self.params.realtime:
            self.serve(est.stamp_ns, est)
        else:
            self.navs[est.stamp_ns] = est
            self.serve_lockstep()

    def on_clock(self, data: bytes) -> None:
        self.clock_ns = max(self.clock_ns, convert.stamp_from_cdr(data))
        self.serve_lockstep()

    def serve_lockstep(self) -> None:
        """Serve the ticks in order, each on its estimate or, if it needs none, on its clock."""
        while True:
            stamp = self.served + self.dt_ns if self.served >= 0 else 0
            est = self.navs.get(stamp)
            if est is None:
                if self.clock_ns < stamp:
                    return
                self.apply_due_setpoints(stamp)
                if self.supervisor.needs_estimate(stamp):
                    return
            if not self.landing_inputs_ready(stamp):
                return
            self.navs.pop(stamp, None)
            for k in [k for k in self.sync_ranges if k < stamp]:
                del self.sync_ranges[k]
            self.serve(stamp, est)

    def apply_due_setpoints(self, stamp: int) -> None:
        while self.setpoints and self.setpoints[0][0] <= stamp:
            self.set_target(self.setpoints.pop(0)[1], stamp_ns=stamp, what="scenario setpoint")

    def serve(self, stamp: int, est: NavEstimate | None) -> None:
        self.apply_due_setpoints(stamp)
        ref = self.supervisor.update(stamp, est)
        self.log_supervisor_events()
        self.served = stamp
        self.last = ref
        self.p_state.publish_cdr(convert.guidance_to_cdr(ref))
        if self.viewer_due(stamp):  # viewer-only topic (viewer_rate_hz)
            self.p_ref.publish_cdr(convert.reference_odometry_cdr(ref))
        self.tick_served(stamp)
        tick = stamp // self.dt_ns
        if tick % _PATH_EVERY_TICKS == 0:
            self.path.append(ref)
            if tick % (2 * _PATH_EVERY_TICKS) == 0:
                self.p_path.publish(self.path_msg(stamp))

    def path_msg(self, stamp: int) -> Path:
        """``nav_msgs/Path`` in ``map``: the reference poses kept (yaw-only orientation), then the target."""
        poses = [PoseStamped(header=header(r.stamp_ns, FRAME_LOCAL), pose=Pose(
            position=Point(*map(float, r.position_m)), orientation=_yaw_quat(r.yaw_rad))) for r in self.path]
        t = self.guidance.target
        if t is not None:
            yaw = self.path[-1].yaw_rad if self.path else 0.0
            poses.append(PoseStamped(header=header(stamp, FRAME_LOCAL), pose=Pose(
                position=Point(*map(float, t)), orientation=_yaw_quat(yaw))))
        return Path(header=header(stamp, FRAME_LOCAL), poses=poses)

    def status_values(self) -> dict[str, str]:
        g = self.guidance
        sup = self.supervisor
        out = {"target_m": "none" if g.target is None else ",".join(f"{v:g}" for v in g.target),
               "rejections": str(g.rejections), **self.ack,
               "flight_phase": sup.phase.label, "armed": str(sup.armed).lower(),
               "prearm": "ok" if not sup.prearm else "; ".join(sup.prearm),
               "failsafe": sup.failsafe or "none", "touchdowns": str(sup.touchdowns)}
        if sup.phase == Phase.STANDBY and sup.prearm:
            out["arming"] = "refused: " + "; ".join(sup.prearm)
        if self.last is not None:
            out["phase"] = f"{self.last.phase_horizontal}/{self.last.phase_vertical}"
        return out


def main(argv=None) -> int:
    return run_node(GuidanceNode, "guidance", argv)


if __name__ == "__main__":
    sys.exit(main())
