"""HIL parity: the same short mission through the MAVLink bridge and in the realtime simulation graph.

Hardware graph: ``borea run hw`` (bridge, navigation, guidance, control) + :class:`EmulatorThread` (the
vehicle emulator on loopback UDP, in this process, so its plant truth is readable). Simulation graph:
``borea run sim --realtime`` (plant_sim + sensors in place of the bridge and emulator). Both are armed
with ``borea arm`` and get the scenario's setpoints live (``borea setpoint``) at their ``t_s``, so that
the only difference is the vehicle end: MAVLink, time sync, sync ticks from the link, command latency.

Tracking error = truth position − guidance reference position at each reference tick
(/borea/guidance/state). In simulation the truth is /borea/truth/odometry at the same stamps; in
hardware it is the emulator's plant truth, mapped onto the graph's clock with the offset the bridge's
time sync converges to (min over steps of wall time at emission − vehicle time, see
:mod:`.timesync`; loopback transport adds ~0.3 ms, i.e. millimetres at these speeds).
"""

from __future__ import annotations

import logging
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np

from borea_ros.procs import stop_processes
from borea_sim.config import config_dir

__all__ = ["MISSION", "EmulatorThread", "arm_when_ready", "fly", "hil_parity", "setpoint_when_ready",
           "tracking_errors"]

log = logging.getLogger(__name__)

#: The shortened mission, relative to config/.
MISSION = "scenarios/hil_short.yaml"
_WARMUP_S = 3.0      # graph start-up, DDS discovery, navigation initialised (the e2e tests wait as long)
_DOMAINS = (188, 189)  # DDS domains of the two benchmark graphs (away from the tests' 141..177)
_PORT = 25188          # loopback MAVLink port of the hardware graph
#: Bound on arming / the first setpoint: the graph (4-5 Python processes, DDS discovery) and the link
#: (first vehicle heartbeat after the bridge bound its port: up to 1 s) may come up slowly on a loaded
#: machine; until then requests are refused or unanswered, and are retried.
READY_TIMEOUT_S = 30.0
_RETRY_PERIOD_S = 0.5
_NOT_YET = ("no board", "no guidance", "waiting for", "heartbeat lost", "stale", "pre-arm checks")


def _when_ready(request: Any, timeout_s: float) -> tuple[int, str]:
    deadline = time.monotonic() + timeout_s
    while True:
        code, msg = request(max(1.0, min(5.0, deadline - time.monotonic())))
        if code == 0 or not any(w in msg for w in _NOT_YET) or time.monotonic() > deadline:
            return code, msg
        time.sleep(_RETRY_PERIOD_S)


def arm_when_ready(arm: bool, domain_id: int, timeout_s: float = READY_TIMEOUT_S) -> tuple[int, str]:
    """``borea arm``/``disarm``, retried while no board answers or the link is not up yet."""
    from borea_ros.hw_runner import send_arm

    return _when_ready(lambda t: send_arm(arm, domain_id, timeout_s=t), timeout_s)


def setpoint_when_ready(target: tuple[float, float, float], domain_id: int,
                        timeout_s: float = READY_TIMEOUT_S) -> tuple[int, str]:
    """``borea setpoint``, retried while guidance has not answered (the same target again is harmless:
    ``send_setpoint`` may publish before guidance's reader matched, the recorder's matching first)."""
    from borea_ros.commands import send_setpoint

    return _when_ready(lambda t: send_setpoint(target, domain_id, timeout_s=t), timeout_s)


class EmulatorThread:
    """The vehicle emulator (real plant + sensors, seed and start from ``scenario``) in a thread.

    ``truth`` collects ``(wall_ns, vehicle_ns, x, y, z)`` per plant step.
    """

    def __init__(self, url: str, scenario: Any, drop: float = 0.0, stack: str = "borea",
                 ack_message_interval: bool = True) -> None:
        import math

        from borea_ros.mavlink.config import load_mavlink_config
        from borea_ros.mavlink.emulator import LinkFaults, VehicleEmulator
        from borea_ros.mavlink.emulator_cli import build_world
        from borea_ros.mavlink.link import MavLink

        cfg = load_mavlink_config()
        self.plant, sensors, board, seed = build_world(cfg, scenario.seed, None)
        self.plant.reset(scenario.initial_position_m, math.radians(scenario.initial_yaw_deg))
        if stack == "mavsdk":   # MAVSDK's MAVLink stack in the autopilot role (mavsdk_board.py)
            from borea_ros.mavlink.mavsdk_board import MavsdkLink

            self.link: Any = MavsdkLink(url, cfg, ack_message_interval)
        else:
            self.link = MavLink.for_vehicle(url, cfg).open()
        self.emu = VehicleEmulator(self.link, self.plant, sensors, cfg, board, LinkFaults(drop), seed=seed)
        if stack == "mavsdk":
            self.link.arm_rule = self.emu.arm_flags
        self.truth: list[tuple[int, int, float, float, float]] = []
        step = self.emu.step

        def logged_step() -> None:
            step()
            t = self.emu.truth
            self.truth.append((time.time_ns(), t.stamp_ns, *map(float, t.position_L)))

        self.emu.step = logged_step  # type: ignore[method-assign]
        self.stop = threading.Event()
        self.policy = "normal"

        def run() -> None:
            # the board is its own computer: here it shares the graph's cores, so it gets the graph's
            # scheduling (config/realtime.yaml; this thread only), else a busy machine starves the
            # "vehicle" and the bridge rightly declares the link lost (IMU silent 0.1 s)
            from borea_ros.realtime import describe_policy, elevate, load_realtime

            elevate(load_realtime().scheduling.for_vehicle())
            self.policy = describe_policy(threading.get_native_id())
            if hasattr(self.link, "share_scheduling"):   # MAVSDK's threads carry this board's frames
                self.link.share_scheduling()
            self.emu.run(realtime=True, stop=self.stop)

        self.thread = threading.Thread(target=run, name="emulator", daemon=True)
        self.thread.start()

    def close(self) -> None:
        self.stop.set()
        self.thread.join(timeout=5.0)
        self.link.close()


def _stamp(header: Any) -> int:
    return int(header.stamp.sec) * 1_000_000_000 + int(header.stamp.nanosec)


def fly(mode: str, domain_id: int, out_dir: Path, scenario_path: Path | None = None) -> dict[str, Any]:
    """Fly the mission in ``mode`` (``"hw"`` or ``"sim"``); reference and truth samples (stamp, x, y, z)."""
    from borea_msgs_schema.topics import topic
    from borea_ros.middleware.base import make_backend
    from borea_sim.mission.scenario import load_scenario

    sc = load_scenario(scenario_path or config_dir() / MISSION)
    limit = f"{_WARMUP_S + sc.duration_s + 30.0:g}"  # the graph stops itself if we die
    base = [sys.executable, "-m", "borea_ros.cli", "run", mode, "--domain-id", str(domain_id), "--out",
            str(out_dir), "-q", "--duration", limit]
    hw = ["--mavlink", f"udpin:127.0.0.1:{_PORT}"]
    extra = hw if mode == "hw" else ["--realtime", "--seed", str(sc.seed)]
    graph = subprocess.Popen(base + extra, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                             stderr=subprocess.PIPE)
    vehicle = EmulatorThread(f"udpout:127.0.0.1:{_PORT}", sc) if mode == "hw" else None
    ref: list[tuple[int, float, float, float]] = []
    truth: list[tuple[int, float, float, float]] = []
    be = make_backend(f"hil_parity_{mode}", domain_id)
    stop = threading.Event()
    try:
        be.create_subscription(topic("/borea/guidance/state"),
                               lambda m: ref.append((_stamp(m.header), *map(float, m.position_m))))
        be.create_subscription(topic("/borea/truth/odometry"), lambda m: truth.append(
            (_stamp(m.header), m.pose.pose.position.x, m.pose.pose.position.y, m.pose.pose.position.z)))
        spin = threading.Thread(target=lambda: [be.spin_once(0.01) for _ in iter(stop.is_set, True)],
                                daemon=True)
        spin.start()
        time.sleep(_WARMUP_S)
        code, msg = arm_when_ready(True, domain_id)
        if code != 0:
            raise RuntimeError(f"hil parity ({mode}): {msg}")
        t0 = None  # mission clock: the first setpoint accepted
        for sp in sc.setpoints:
            if t0 is not None:
                time.sleep(max(0.0, t0 + sp.t_s - time.monotonic()))
            code, msg = setpoint_when_ready(sp.position_m, domain_id)
            if code != 0:
                raise RuntimeError(f"hil parity ({mode}): {msg}")
            t0 = time.monotonic() - sp.t_s if t0 is None else t0
        time.sleep(max(0.0, (t0 or 0.0) + sc.duration_s - time.monotonic()))
        stop.set()
        spin.join(timeout=2.0)
    finally:
        stop.set()
        if vehicle is not None:
            vehicle.close()
        be.shutdown()
        stop_processes((graph,), 15.0)
    if vehicle is not None:
        tr = np.array(vehicle.truth, dtype=float)
        offset = float(np.min(tr[:, 0] - tr[:, 1]))  # wall - vehicle time, as the time sync converges
        truth = [(int(v + offset), x, y, z) for _, v, x, y, z in tr]
    return {"ref": ref, "truth": truth, "scenario": sc}


def tracking_errors(ref: list, truth: list, t_from_ns: int | None, target_m: tuple[float, ...]
                    ) -> dict[str, float]:
    """RMS and max of |truth − reference| over the reference ticks from ``t_from_ns`` (None: all with
    a moving reference) and the final distance to ``target_m``."""
    r = np.array(ref, dtype=float)
    t = np.array(truth, dtype=float)
    if len(r) == 0 or len(t) < 2:
        raise RuntimeError("hil parity: no reference or truth samples were received")
    t = t[np.argsort(t[:, 0])]
    if t_from_ns is None:  # the first tick whose reference left the start (the first setpoint took effect)
        moved = np.nonzero(np.linalg.norm(r[:, 1:] - r[0, 1:], axis=1) > 1e-6)[0]
        t_from_ns = int(r[moved[0], 0]) if len(moved) else int(r[0, 0])
    r = r[(r[:, 0] >= t_from_ns) & (r[:, 0] <= t[-1, 0])]
    pos = np.column_stack([np.interp(r[:, 0], t[:, 0], t[:, k]) for k in (1, 2, 3)])
    err = np.linalg.norm(pos - r[:, 1:], axis=1)
    return {"tracking_rms_m": float(np.sqrt(np.mean(err ** 2))), "tracking_max_m": float(err.max()),
            "arrival_error_m": float(np.linalg.norm(t[-1, 1:] - np.asarray(target_m)))}


def hil_parity() -> dict[str, float]:
    """Fly :data:`MISSION` through the bridge and in realtime simulation; the figures of both."""
    out: dict[str, float] = {}
    with tempfile.TemporaryDirectory(prefix="borea_hil_") as tmp:
        runs = {}
        for mode, domain in zip(("hw", "sim"), _DOMAINS, strict=True):
            runs[mode] = fly(mode, domain, Path(tmp) / mode)
    for mode, run in runs.items():
        target = run["scenario"].setpoints[-1].position_m
        for k, v in tracking_errors(run["ref"], run["truth"], None, target).items():
            out[f"{mode}_{k}"] = v
    out["parity_tracking_rms_pct"] = 100.0 * (out["hw_tracking_rms_m"] / out["sim_tracking_rms_m"] - 1.0)
    return out
