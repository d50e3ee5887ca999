"""plant_sim node: the nonlinear plant (``borea_sim.plant.dynamics``); owns ``/clock``.

Lockstep (default): publish the truth after reset, then on each ``/borea/cmd/rotors`` of the current
control tick apply ``normalized · v_max`` (if armed) for ``steps_per_control`` plant steps, then
publish the truths of all those steps in one ``/borea/truth/batch`` (internal, for the sensor models:
one DDS message per tick on the lockstep critical path) and, after it, ``/borea/truth/state``,
``/clock``, ``/borea/truth/odometry`` and ``map → base_link_truth`` on ``/tf`` of the control tick.
``realtime``: step on a wall-clock timer with the latest command held, a one-truth batch per step.

Lockstep with the runner's recorder (``recorder``): a tick is stepped only once
``/borea/recorder/progress`` reports every stream up to ``recorder_max_lag_ticks`` ticks earlier, so a
recorder that falls behind (it runs at idle priority) holds the graph instead of losing samples; the
ticks held are counted in the status value ``recorder_waits``.

The simulated board is a :class:`borea_sim.board.FlightBoard`, the same rules as the MAVLink emulator:
it arms itself at start (a bare setpoint flies it) and answers ``/borea/cmd/arm`` by the shared rule
(:func:`borea_sim.board.decide_arm`: arm on the ground or when already armed; disarm on the ground, in
flight only with ``force``); the answer is in the status values ``arm_request_id`` / ``arm_result`` /
``arm_reason`` / ``armed``. Voltages are ``normalized · v_max`` (:func:`borea_sim.board.rotor_voltages`).
In ``realtime`` the board also watches the command stream: a command older than the newest is dropped
(``commands_stale``), and when commands stop for ``command_timeout_s`` (config/board.yaml: control
starved, a dead node) it flies the board's own fallback (level hold, descent) from an ideal IMU and
altimeter of the truth until commands resume (``command_losses``, ``handbacks``, ``board_mode``), and
reports what it applies on /borea/board/rotors each control tick and on a mode change, as the MAVLink
bridge does for a real board (control follows it while the board flies its fallback).
"""

from __future__ import annotations

import math
import sys

import numpy as np

from borea_msgs_schema.cdr import header
from borea_msgs_schema.idl.borea_msgs import BoardOutputs
from borea_msgs_schema.topics import FRAME_BODY
from borea_ros import convert
from borea_ros.node import ERROR, SimNode, run_node
from borea_ros.params import PlantSimParams
from borea_ros.tf import FRAME_TRUTH, tf_cdr
from borea_sim.board import load_board
from borea_sim.mission.scenario import Scenario, load_scenario
from borea_sim.stack import build_board, build_plant

#: the node that hosts the flight supervisor (borea_msgs_schema.graph NODES; its status carries ``prearm``)
_SUPERVISOR_NODE = "guidance"


class PlantSimNode(SimNode):
    params_type = PlantSimParams

    def __init__(self, name, backend, params) -> None:
        super().__init__(name, backend, params)
        cfg = self.cfg
        scenario = (load_scenario(params.scenario) if params.scenario
                    else Scenario("none", "", 1.0, params.seed))
        self.timing = cfg.gnc.timing
        self.k_sub = self.timing.steps_per_control
        self.board = build_board(cfg, load_board(params.config_path() / "board.yaml"), armed=True)
        self.plant = build_plant(cfg, scenario, params.seed)
        d = params.duration_s
        self.n_steps = self.timing.control_steps(d) if d > 0 else None
        self.tick = 0
        self.volts = np.zeros(4)
        self.started = self.finished = False
        self.seen: set[str] = set()
        self.arm_ack: dict[str, str] = {}
        #: the GNC supervisor's pre-arm verdict (guidance node status ``prearm``; None: not seen yet)
        self.gnc_prearm: str | None = None
        self.p_batch = self.pub("/borea/truth/batch", need=1)
        self.p_truth = self.pub("/borea/truth/state")
        self.p_clock = self.pub("/clock")
        self.p_odom = self.pub("/borea/truth/odometry")
        self.p_tf = self.pub("/tf")
        self.p_board = self.pub("/borea/board/rotors")
        self._board_mode = self.board.mode
        self.sub_cdr("/borea/cmd/rotors", self.on_command)
        self.flow_control = params.recorder and not params.realtime
        self.recorded_tick = -1  # newest tick the recorder has complete (flow control)
        self.recorder_waits = 0
        self.step_due = False  # a command for self.tick arrived and the tick is not stepped yet
        if self.flow_control:
            self.sub_cdr("/borea/recorder/progress", self.on_progress)
        self.sub("/borea/status", self.on_status, need=0)
        self.sub("/borea/cmd/arm", self.on_arm, need=0)

    @property
    def armed(self) -> bool:
        return self.board.armed

    def on_arm(self, msg) -> None:
        truth = self.plant.truth()
        verdict = self.board.request_arm(bool(msg.arm), on_ground=bool(truth.on_ground),
                                         force=bool(getattr(msg, "force", False)), prearm=self.gnc_prearm)
        self.volts = self.board.voltages(truth.stamp_ns)
        self.arm_ack = {"arm_request_id": str(msg.request_id),
                        "arm_result": "acked" if verdict.accepted else "denied", "arm_reason": verdict.reason}
        word = "arm" if msg.arm else "disarm"
        self.log_event("info" if verdict.accepted else "warn",
                       f"{word} request {msg.request_id} {'acked' if verdict.accepted else 'denied'}: "
                       f"{verdict.reason}; board {'armed' if self.armed else 'disarmed'}")
        self.publish_status()

    def on_status(self, msg) -> None:
        for st in msg.status:
            if any(kv.key == "ready" and kv.value == "true" for kv in st.values):
                self.seen.add(st.name)
            if st.name == _SUPERVISOR_NODE:   # the GNC's pre-arm verdict decides an arm request too
                self.gnc_prearm = next((kv.value for kv in st.values if kv.key == "prearm"), self.gnc_prearm)
        self._maybe_start()

    def on_ready(self) -> None:
        self._maybe_start()

    def _maybe_start(self) -> None:
        if self.started or not self.ready or not set(self.params.wait_for) <= self.seen:
            return
        self.started = True
        self.message = "running"
        self.log_event("info", f"clock started; simulated board {'armed' if self.armed else 'disarmed'}")
        self.publish([self.plant.truth()])
        if self.params.realtime:
            self.backend.create_timer(self.timing.plant_dt_s, self.step_realtime)

    def publish(self, truths: list) -> None:
        """The batch for the sensors first (lockstep critical path), then the control-tick streams."""
        self.p_batch.publish_cdr(convert.truth_batch_to_cdr(truths))
        truth = truths[-1]
        if truth.stamp_ns % self.timing.control_dt_ns == 0:  # nothing needs them faster (fewer messages)
            self.p_truth.publish_cdr(convert.truth_to_cdr(truth))
            self.p_clock.publish_cdr(convert.clock_cdr(truth.stamp_ns))
            if self.viewer_due(truth.stamp_ns):  # viewer-only topics (viewer_rate_hz)
                self.p_odom.publish_cdr(convert.truth_odometry_cdr(truth))
                self.p_tf.publish_cdr(tf_cdr(truth.stamp_ns, truth.position_L, truth.quat_LB, FRAME_TRUTH))

    def on_command(self, data: bytes) -> None:
        cmd = convert.rotor_from_cdr(data)
        now = self.plant.truth().stamp_ns
        self.board.command(cmd.normalized, now, cmd.stamp_ns, enabled=cmd.armed)
        self.volts = self.board.voltages(now)
        if self.params.realtime or not self.started or self.finished:
            return
        if cmd.stamp_ns != self.tick * self.timing.control_dt_ns:
            self.level, self.message = ERROR, f"command for {cmd.stamp_ns} ns at tick {self.tick}"
            self.log.error(self.message)
            return
        if self.n_steps is not None and self.tick >= self.n_steps:
            self.finish()
            return
        self.step_due = True
        self.step_lockstep()
        self.recorder_waits += self.step_due  # held until the recorder reports progress

    def on_progress(self, data: bytes) -> None:
        self.recorded_tick = convert.stamp_from_cdr(data) // self.timing.control_dt_ns
        self.step_lockstep()

    def step_lockstep(self) -> None:
        """Step the due tick with the command's voltages, unless the recorder is too far behind."""
        if not self.step_due:
            return
        if self.flow_control and self.tick - self.recorded_tick > self.params.recorder_max_lag_ticks:
            return
        self.step_due = False
        truths = []
        for _ in range(self.k_sub):
            self.plant.step(self.volts)
            truths.append(self.plant.truth())
        self.publish(truths)
        self.tick += 1

    def step_realtime(self) -> None:
        if self.finished:
            return
        before = self.plant.truth()
        self.volts = self.board.voltages(before.stamp_ns, self.plant.dt_ns)
        self.plant.step(self.volts)
        truth = self.plant.truth()
        # the simulated board's own sensors (for its fallback): an ideal IMU and altimeter of the truth
        self.board.imu(truth.specific_force_B, truth.omega_B, truth.stamp_ns, bool(truth.on_ground))
        if truth.stamp_ns % self.timing.control_dt_ns == 0:
            self.board.altitude(float(truth.position_L[2]), truth.stamp_ns)
        stamp = truth.stamp_ns
        self.publish([truth])  # realtime: one-truth batches, the sensors sample without delay
        mode = self.board.mode
        if stamp % self.timing.control_dt_ns == 0 or mode != self._board_mode:
            self._board_mode = mode
            self.p_board.publish(BoardOutputs(
                header=header(before.stamp_ns, FRAME_BODY),
                normalized=[float(v) / self.board.v_max_V for v in self.volts],
                mode=BoardOutputs.MODE_FALLBACK if mode == "fallback" else BoardOutputs.MODE_COMMANDED))
        if stamp % self.timing.control_dt_ns == 0:
            self.tick_served(stamp)  # the plant's own clock against the wall: a late timer is a miss too
        self.tick = stamp // self.timing.control_dt_ns
        if self.n_steps is not None and self.tick >= self.n_steps:
            self.finish()

    def finish(self) -> None:
        self.finished = True
        self.message = "finished"
        self.publish_status()

    def status_values(self) -> dict[str, str]:
        t = self.plant.truth()
        return {"sim_time_s": f"{t.stamp_ns * 1e-9:.3f}", "finished": str(self.finished).lower(),
                "altitude_m": f"{t.position_L[2]:.2f}",
                "speed_m_s": f"{math.sqrt(float(np.dot(t.velocity_L, t.velocity_L))):.2f}",
                "armed": str(self.armed).lower(), "recorder_waits": str(self.recorder_waits),
                "board_mode": self.board.mode, "fallback_latched": str(self.board.latched).lower(),
                **{k: str(self.board.counters[k]) for k in ("commands_stale", "command_losses", "handbacks")},
                **self.arm_ack}


def main(argv=None) -> int:
    return run_node(PlantSimNode, "plant_sim", argv)


if __name__ == "__main__":
    sys.exit(main())
