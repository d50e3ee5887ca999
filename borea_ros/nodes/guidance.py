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
values ``setpoint_stamp_ns`` / ``setpoint_result``.
"""

from __future__ import annotations

import sys

from borea_msgs_schema.cdr import stamp_ns
from borea_ros import convert
from borea_ros.node import OK, WARN, SimNode, run_node
from borea_sim.guidance.planner import SetpointRejected
from borea_sim.mission.scenario import load_scenario
from borea_sim.signals import NavEstimate, s_to_ns
from borea_sim.simulation import build_guidance


class GuidanceNode(SimNode):
    def __init__(self, name, backend, params) -> None:
        super().__init__(name, backend, params)
        cfg = self.cfg
        self.watch_deadline(cfg.gnc.timing.control_dt_ns)  # realtime: deadline misses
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

    def set_target(self, target) -> str:
        try:
            self.guidance.set_target(target)
        except SetpointRejected as exc:
            self.level, self.message = WARN, f"setpoint rejected: {exc}"
            self.log.warning(self.message)
            return f"rejected: {exc}"
        self.level, self.message = OK, f"target {tuple(round(v, 3) for v in self.guidance.target)}"
        return "accepted"

    def on_setpoint(self, msg) -> None:
        """Validate and apply; a repeat of the last setpoint (same stamp, a CLI retry) is only re-acked."""
        stamp = str(stamp_ns(msg.header.stamp))
        if self.ack.get("setpoint_stamp_ns") != stamp:
            p = msg.point
            self.ack = {"setpoint_stamp_ns": stamp, "setpoint_result": self.set_target((p.x, p.y, p.z))}
        self.publish_status()

    def on_nav(self, data: bytes) -> None:
        est = convert.nav_from_cdr(data)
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
            self.set_target(self.setpoints.pop(0)[1])

    def serve(self, stamp: int, est: NavEstimate | None) -> None:
        self.apply_due_setpoints(stamp)
        ref = self.guidance.update(stamp, est)
        self.served = stamp
        self.last = ref
        self.p_state.publish_cdr(convert.guidance_to_cdr(ref))
        self.p_ref.publish_cdr(convert.reference_odometry_cdr(ref))
        self.tick_served(stamp)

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
