"""``borea run hw``, ``borea arm`` / ``borea disarm`` and the bridge node's process entry point.

``borea run hw`` starts navigation, guidance, control and the ``mavlink_bridge`` (in place of
plant_sim + sensors) as processes with :class:`borea_ros.runner.GraphRun`'s machinery (process
management, rosbag2 recording of every topic, live status, clean stop), on the wall clock
(``realtime``). There is no truth in hardware mode, so no flight log: the outputs are the bag and a
``summary.json`` with every node's last status. Navigation takes the home O from the first good GNSS
fix (as PX4 does) unless ``config/mavlink.yaml`` ``hw.home: site`` pins it to config/site.yaml.

The raw MAVLink link is recorded beside the bag as ``<out>/mavlink.tlog`` (every frame received,
accepted or rejected, and every frame sent; pymavlink's ``mavutil.mavlink_connection`` reads it). An
unsigned link on a non-loopback address is refused unless ``insecure`` (``--insecure``) is given.

``send_arm`` publishes one ``borea_msgs/ArmCommand`` on /borea/cmd/arm and waits for the board node
(mavlink_bridge, or plant_sim in simulation) to report the outcome of that request id on /borea/status.
An arm issued before the vehicle link is up waits for it in the bridge (``arm_link_wait_s``); the CLI
says so once and waits too.
"""

from __future__ import annotations

import json
import logging
import secrets
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from borea_msgs_schema.graph import BOARD_NODES
from borea_ros.runner import GraphRun, RunOptions
from borea_ros.runner_config import load_runner_config

__all__ = ["HwOptions", "HwRun", "run_hw", "send_arm"]

_log = logging.getLogger(__name__)
#: The tlog's name in the output directory.
TLOG_NAME = "mavlink.tlog"
#: After the board's status is seen, time for our writer to match its reader (DDS discovery, loopback).
_MATCH_SETTLE_S = 0.2


@dataclass
class HwOptions:
    mavlink_url: str
    signing_key: str | None = None
    out_dir: Path | None = None
    domain_id: int | None = None
    config_dir: str | None = None
    duration_s: float | None = None
    show: bool = True
    record_bag: bool = True
    insecure: bool = False
    gcs_link: str | None = None    # ``--gcs-link``: also run the ground-station link (borea_ros/gcs)
    gcs_certs: str | None = None


class HwRun(GraphRun):
    """One run of the hardware graph (see the module docstring)."""

    graph = "hw"  # the bridge first (it binds the MAVLink port): its start="first" in the registry

    def __init__(self, hw: HwOptions) -> None:
        from borea_ros.mavlink.config import load_mavlink_config
        from borea_ros.mavlink.signing import load_signing_key
        from borea_ros.nodes.mavlink_bridge import check_link_security

        self.mavlink_config = str(Path(hw.config_dir).resolve() / "mavlink.yaml") if hw.config_dir else ""
        cfg = load_mavlink_config(self.mavlink_config or None)
        if hw.signing_key:
            load_signing_key(hw.signing_key)
        refusal = check_link_security(hw.mavlink_url, bool(hw.signing_key), hw.insecure,
                                      cfg.link.serial_default_baud)  # also: a bad URL fails here, in one line
        if refusal:
            raise ValueError(refusal)
        super().__init__(RunOptions(out_dir=hw.out_dir, realtime=True, domain_id=hw.domain_id,
                                    config_dir=hw.config_dir, show=hw.show, record_bag=hw.record_bag,
                                    figures=False, gcs_link=hw.gcs_link, gcs_certs=hw.gcs_certs))
        self.hw = hw
        self.home = cfg.hw.home
        self.ticks = 0

    def _overrides(self, name: str) -> list[str]:
        out = super()._overrides(name)
        if name == "mavlink_bridge":
            key = str(Path(self.hw.signing_key).resolve()) if self.hw.signing_key else ""
            tlog = str(Path(self.opts.out_dir).resolve() / TLOG_NAME) if self.opts.out_dir is not None else ""
            out += [f"mavlink_url:={json.dumps(self.hw.mavlink_url)}", f"signing_key:={json.dumps(key)}",
                    f"mavlink_config:={json.dumps(self.mavlink_config)}",
                    f"insecure:={str(self.hw.insecure).lower()}", f"tlog:={json.dumps(tlog)}"]
        if name == "navigation":
            out.append(f"home:={self.home}")
        return out

    def _put(self, kind: str, stamp: int, value: object) -> None:  # no truth: no flight log
        if self.t_first is None:
            self.t_first = time.perf_counter()
        if kind == "cmd":
            self.ticks += 1
            self.last_progress = time.monotonic()

    @property
    def done(self) -> bool:
        d = self.hw.duration_s
        return bool(d) and self.t_start is not None and time.perf_counter() - self.t_start >= d

    def run(self) -> int:
        code = super().run()
        if self.opts.out_dir is not None:
            self.summary = self.write_summary()
        return code

    def write_summary(self) -> dict:
        status = {n: {"level": int(s.level), "message": s.message,
                      "values": {kv.key: kv.value for kv in s.values}} for n, s in self.status.items()}
        summary = {"mode": "hw", "mavlink_url": self.hw.mavlink_url, "signed": bool(self.hw.signing_key),
                   "domain_id": self.domain, "wall_s": self.wall_s, "control_ticks": self.ticks,
                   "failed": self.failed, "cpu_s": self.cpu_s, "status": status,
                   "scheduling": self.scheduling, "deadline": self.deadline_report()}
        path = Path(self.opts.out_dir) / "summary.json"
        path.write_text(json.dumps(summary, indent=2, default=str))
        return summary


def run_hw(hw: HwOptions) -> tuple[int, HwRun]:
    """Run the hardware graph until Ctrl-C/SIGTERM, ``duration_s`` or a dead node; (exit code, run)."""
    run = HwRun(hw)
    return run.run(), run


#: the node that hosts the flight supervisor (its status carries ``prearm``: "ok" or the failing checks)
_SUPERVISOR_NODE = "guidance"
#: how long an arm request waits for the supervisor's status (its period is 1 s) before going to the board
_PREARM_WAIT_S = 2.5


def send_arm(arm: bool, domain_id: int | None = None, timeout_s: float | None = None,
             force: bool = False, progress: Callable[[str], None] | None = None,
             namespace: str | None = None, via: dict | None = None) -> tuple[int, str]:
    """Ask the board to arm/disarm and wait for its answer on /borea/status.

    ``force`` (``borea disarm --force``): the board disarms even in flight (MAV_CMD 400 param2 = 21196);
    without it, a disarm in flight is denied by the board (``borea_sim.board.decide_arm``).
    ``progress`` gets one line when the bridge reports that the arm waits for the vehicle link.
    ``timeout_s`` None: config/runner.yaml ``commands.arm_timeout_s``. ``via``: over the authenticated
    ground link (``borea_ros.status_request``).
    An arm request is refused, before it reaches the board, while the GNC supervisor's pre-arm checks
    fail (guidance node status ``prearm``, e.g. "navigation not aligned ..."): the message says why.

    Returns
    -------
    (code, message)
        0 acknowledged; 1 denied, refused, timed out at the vehicle, or no board node answered.
    """
    from borea_msgs_schema.cdr import header
    from borea_msgs_schema.idl.borea_msgs import ArmCommand
    from borea_ros.status_request import status_request

    if timeout_s is None:
        timeout_s = load_runner_config().commands.arm_timeout_s
    what = ("arm" if arm else "disarm") + (" --force" if force else "")
    request_id = secrets.randbelow(2**32 - 1) + 1
    answer: dict[str, str] = {}
    boards: set[str] = set()
    sent = [False]
    told = [False]

    prearm: dict[str, str] = {}   # the GNC supervisor's pre-arm verdict (guidance node status)

    def on_status(msg: Any) -> None:
        for st in msg.status:
            values = {kv.key: kv.value for kv in st.values}
            if st.name == _SUPERVISOR_NODE and "prearm" in values:
                prearm["prearm"] = values["prearm"]
            if st.name in BOARD_NODES:
                boards.add(st.name)
            if sent[0] and not told[0] and values.get("arm_waiting") == "true" and progress is not None:
                told[0] = True
                progress(f"{what}: waiting for the vehicle link ({st.message})")
            if st.name in BOARD_NODES and values.get("arm_request_id") == str(request_id):
                answer.update(values, board=st.name, message=st.message)

    def exchange(backend: Any, pub: Any, deadline: float) -> str | None:
        # the recorder of `borea run` matches at once: wait for a board node's status (its reader exists)
        # and let the match settle; an arm request is sent once (a MAVLink arm command is not idempotent)
        backend.spin_until(lambda: bool(boards) and pub.matched_count >= 1, deadline)
        backend.spin_until(lambda: False, min(time.monotonic() + _MATCH_SETTLE_S, deadline))
        if not boards or pub.matched_count < 1:
            return f"{what}: no board node answered within {timeout_s:g} s (is `borea run` running?)"
        if arm:  # the GNC's pre-arm checks decide first (borea_sim.supervisor.prearm), as PX4's commander
            backend.spin_until(lambda: bool(prearm), min(time.monotonic() + _PREARM_WAIT_S, deadline))
            if prearm and prearm["prearm"] != "ok":
                return f"{what} refused by the GNC pre-arm checks: {prearm['prearm']}"
        pub.publish(ArmCommand(header=header(time.time_ns(), ""), arm=arm, request_id=request_id,
                               force=force))
        sent[0] = True
        if not backend.spin_until(lambda: bool(answer), deadline):
            return f"{what}: no answer from the board within {timeout_s:g} s"
        return None

    error = status_request("borea_arm", domain_id, namespace, "/borea/cmd/arm", on_status, timeout_s,
                           exchange, via=via)
    if error:
        return 1, error
    result = answer.get("arm_result", "")
    if result != "acked":
        why = answer.get("arm_reason") or answer["message"]
        hint = ("; the board refuses to disarm in flight: `borea disarm --force` stops the motors anyway"
                if not arm and not force and result == "denied" else "")
        return 1, f"{what} {result} by {answer['board']} ({why}){hint}"
    return 0, f"{what} acknowledged by {answer['board']}"
