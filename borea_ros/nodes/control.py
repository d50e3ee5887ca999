"""control node: the control law + dispatching (``borea_sim.control.base.Controller``).

The law is chosen by configuration, never here: the ``controller`` parameter (``emc`` | ``pid``; ""
= ``config/gnc.yaml`` ``control.law``) is handed to ``borea_sim.control.base.build_controller``.

On ``/borea/nav/state`` and ``/borea/guidance/state`` of the same tick: ``control.update`` →
``/borea/control/emc_command`` (to navigation) then ``/borea/cmd/rotors`` (to the plant / ESCs).
The simulated board arms itself (``armed = True``). ``/borea/failsafe`` (hardware mode, from the
mavlink_bridge): CUT → zero rotor command at once (the actuator side of the cut; the supervisor in the
guidance node disarms too); DESCEND is the supervisor's (``borea_sim.supervisor``: it lands where the
vehicle is and disarms on detected touchdown) — this node flies the reference it sends.
``/borea/board/rotors`` (hardware mode, the outputs the board applies): while the board reports that it
flies its own fallback, the EmcCommand sent to navigation is the applied outputs' one
(``RotorActuation.applied_command``), so the predictors integrate what the vehicle did and the hand-back
starts from a consistent state (docs/mavlink.md section 1b).
Re-acquisition (realtime graphs): an estimate that is not valid after valid ones is navigation
re-acquiring after link loss (``borea_ros.nodes.navigation``): no rotor command is published (the board
keeps flying its fallback), only the EmcCommand.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass
from typing import ClassVar

from borea_msgs_schema.idl.borea_msgs import BoardOutputs
from borea_ros import convert
from borea_ros.node import ERROR, OK, SimNode, run_node
from borea_ros.params import NodeParams
from borea_sim.guidance.failsafe import FailsafeMode
from borea_sim.stack import build_control


@dataclass(frozen=True, kw_only=True)
class ControlNodeParams(NodeParams):
    """:class:`NodeParams` plus ``controller``: the control law (``emc`` | ``pid``; "" = gnc.yaml's)."""

    controller: str = ""

    param_docs: ClassVar[dict[str, str]] = {"controller": "control law: emc | pid; '' = config/gnc.yaml's"}


class ControlNode(SimNode):
    params_type = ControlNodeParams

    def __init__(self, name, backend, params) -> None:
        super().__init__(name, backend, params)
        cfg = self.cfg
        self.law = params.controller or cfg.gnc.control.law
        self.control = build_control(cfg, self.law)
        self.failsafe = FailsafeMode.NONE
        self.nav: dict = {}
        self.ref: dict = {}
        self.last = None
        self.g = cfg.environment.gravity_m_s2
        self.board_fallback = False
        self.board_outputs: list[float] | None = None
        self.applied_ticks = 0  # ticks whose embedded-model command came from the board's applied outputs
        self.flown = False      # a valid estimate was served: an invalid one now means re-acquisition
        self.withholding = False
        self.withheld_ticks = 0  # ticks without a rotor command while navigation re-acquires
        self.p_emc = self.pub("/borea/control/emc_command", 1)
        self.p_cmd = self.pub("/borea/cmd/rotors", 1)
        self.sub_cdr("/borea/nav/state", lambda b: self.on_input(self.nav, convert.nav_from_cdr(b)))
        self.sub_cdr("/borea/guidance/state", lambda b: self.on_input(self.ref, convert.guidance_from_cdr(b)))
        self.sub("/borea/failsafe", self.on_failsafe, need=0)
        self.sub("/borea/board/rotors", self.on_board, need=0)

    def on_board(self, msg) -> None:
        fallback = int(msg.mode) == BoardOutputs.MODE_FALLBACK
        if fallback != self.board_fallback:
            self.log.warning("board %s", "flies its own fallback: embedded models follow its outputs"
                             if fallback else "flies our commands again")
        self.board_fallback = fallback
        self.board_outputs = [float(v) for v in msg.normalized]

    def on_failsafe(self, msg) -> None:
        mode = FailsafeMode.from_wire(msg.mode)
        if mode == self.failsafe:
            return
        self.failsafe = mode
        if mode == FailsafeMode.NONE:
            self.level, self.message = OK, "running"
            self.log_event("info", f"failsafe cleared: {msg.reason}" if msg.reason else "failsafe cleared")
        else:
            self.level, self.message = ERROR, f"failsafe {mode.label}: {msg.reason}"
            self.log_event("error", self.message)
        self.publish_status()

    def on_input(self, store: dict, value) -> None:
        store[value.stamp_ns] = value
        common = sorted(self.nav.keys() & self.ref.keys())
        for stamp in common:
            nav, ref = self.nav.pop(stamp), self.ref.pop(stamp)
            withhold = self.params.realtime and self.flown and not nav.valid
            if withhold != self.withholding:
                self.withholding = withhold
                self.log.warning("navigation re-acquiring after link loss: rotor commands withheld, the "
                                 "board flies its fallback" if withhold else
                                 "navigation re-acquired: rotor commands resume from the estimate")
            self.flown |= nav.valid
            cmd, emc = self.control.update(nav, ref, armed=self.failsafe != FailsafeMode.CUT)
            if self.board_fallback and self.board_outputs is not None:
                emc = self.control.applied_command(nav, self.board_outputs, self.g)
                self.applied_ticks += 1
            self.last = cmd
            # rotor command first: it is on the lockstep critical path (navigation needs the EmcCommand
            # of tick i only for tick i + 1, after the plant and the sensors ran)
            if withhold:
                self.withheld_ticks += 1
            else:
                self.p_cmd.publish_cdr(convert.rotor_to_cdr(cmd))
            self.p_emc.publish_cdr(convert.emc_to_cdr(emc))
            self.tick_served(stamp)
        if common:  # drop anything older than the tick just served (realtime: lost partners)
            for d in (self.nav, self.ref):
                for k in [k for k in d if k < common[-1]]:
                    del d[k]

    def status_values(self) -> dict[str, str]:
        c = self.last
        out = {"saturation_pct": f"{100 * self.control.saturation_fraction:.1f}",
               "controller": self.law,
               "failsafe": self.failsafe.label,
               "board_mode": "fallback" if self.board_fallback else "commanded",
               "applied_output_ticks": str(self.applied_ticks),
               "commands": "withheld (re-acquiring)" if self.withholding else "sent",
               "withheld_ticks": str(self.withheld_ticks)}
        if c is not None:
            out.update(sim_time_s=f"{c.stamp_ns * 1e-9:.3f}", armed=str(c.armed).lower())
        return out


def main(argv=None) -> int:
    return run_node(ControlNode, "control", argv)


if __name__ == "__main__":
    sys.exit(main())
