"""guidance node: reference generator (``borea_sim.guidance.planner.Guidance``).

Tick ``i``: apply the scenario setpoints due at its stamp, then ``guidance.update`` →
``/borea/guidance/state`` and ``/borea/guidance/reference``. A tick is served on its ``/borea/nav/state``,
or, lockstep, already on its ``/clock`` when the reference does not read the estimate
(``Guidance.needs_estimate``: in flight, outside manoeuvre starts and touchdown tests). Guidance then runs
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
from borea_ros.flight_events import PhaseWatch
from borea_ros.node import OK, WARN, SimNode, run_node
from borea_sim.guidance.planner import SetpointRejected
from borea_sim.mission.scenario import load_scenario
from borea_sim.signals import NavEstimate, s_to_ns
from borea_sim.simulation import build_guidance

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
        self.phases = PhaseWatch()
        self.p_path = self.pub("/borea/guidance/path")
        self.path: deque = deque(maxlen=_PATH_POSES)
        self.nav_flown = self.nav_lost = False  # re-acquisition after link loss (realtime)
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

    def on_nav(self, data: bytes) -> None:
        est = convert.nav_from_cdr(data)
        # every estimate, in order, to the wind-envelope monitor (as run_batch does before each update)
        self.guidance.observe(est)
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
            est = self.navs.pop(stamp, None)
            if est is None:
                if self.clock_ns < stamp:
                    return
                self.apply_due_setpoints(stamp)
                if self.guidance.needs_estimate(stamp):
                    return
            self.serve(stamp, est)

    def apply_due_setpoints(self, stamp: int) -> None:
        while self.setpoints and self.setpoints[0][0] <= stamp:
            self.set_target(self.setpoints.pop(0)[1], stamp_ns=stamp, what="scenario setpoint")

    def serve(self, stamp: int, est: NavEstimate | None) -> None:
        self.apply_due_setpoints(stamp)
        if est is not None and self.params.realtime:
            self.reacquisition(est)
        ref = self.guidance.update(stamp, est)
        self.served = stamp
        self.last = ref
        self.log_events(self.phases.update(ref))
        self.p_state.publish_cdr(convert.guidance_to_cdr(ref))
        if self.viewer_due(stamp):  # viewer-only topic (viewer_rate_hz)
            self.p_ref.publish_cdr(convert.reference_odometry_cdr(ref))
        self.tick_served(stamp)
        tick = stamp // self.dt_ns
        if tick % _PATH_EVERY_TICKS == 0:
            self.path.append(ref)
            if tick % (2 * _PATH_EVERY_TICKS) == 0:
                self.p_path.publish(self.path_msg(stamp))

    def reacquisition(self, est: NavEstimate) -> None:
        """Realtime: an estimate valid again after invalid ones that followed valid ones is navigation
        re-acquired after link loss: hold where the vehicle is (docs/mavlink.md section 1b)."""
        if est.valid and self.nav_lost and self.guidance.target is not None:
            res = self.set_target(est.position_m, hold=True)
            self.log.warning("navigation re-acquired after link loss: holding at the estimate (%s)", res)
        if est.valid:
            self.nav_flown, self.nav_lost = True, False
        elif self.nav_flown:
            self.nav_lost = True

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
        out = {"target_m": "none" if g.target is None else ",".join(f"{v:g}" for v in g.target),
               "rejections": str(g.rejections), **self.ack}
        if self.last is not None:
            out["phase"] = f"{self.last.phase_horizontal}/{self.last.phase_vertical}"
        return out


def main(argv=None) -> int:
    return run_node(GuidanceNode, "guidance", argv)


if __name__ == "__main__":
    sys.exit(main())
