"""The whole hardware path in one process, in lockstep: GNC stack ↔ GncLink ↔ UDP ↔ emulator ↔ plant.

What ``borea run hw`` + ``borea vehicle-emulator`` do, without DDS, node processes or the wall clock:
every control tick the emulator steps the real plant and sensor suite ``steps_per_control`` times
(frames cross real loopback sockets, through the emulator's fault channels), the GNC end decodes
and supervises (``GncLink``, time sync ``passthrough`` so that stamps are simulation time), and
navigation, the supervisor with guidance, and control (``borea_sim``, as the graph nodes run them; the
link failsafe goes to ``Supervisor.request_failsafe``: ``descend`` lands under the land detector, ``cut``
disarms) compute the command that goes back as #139. The supervisor's pre-arm checks run on the board's
real samples (navigation ingests them): the take-off waits until they pass. The GNC's
clocks are the emulator's, so every timeout is exact and a run is deterministic for a seed.
While the board reports that it flies its own fallback (ACTUATOR_OUTPUT_STATUS / HEARTBEAT), the
embedded models are driven by the outputs it applies (``RotorActuation.applied_command``), as the
control node does with /borea/board/rotors: the hand-back then starts from predictors that integrated
what the vehicle did.

Used by the link-loss tests (tests/test_board.py) and ``borea bench --only outage``
(:func:`outage_survival`): a run is judged by what the plant did (touchdown speed, altitude).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from borea_sim.guidance.failsafe import FailsafeMode
from borea_sim.guidance.planner import SetpointRejected
from borea_sim.navigation.reacquisition import ReacquisitionGate
from borea_sim.sensors.ultrasound import tilt_angle
from borea_sim.signals import NS_PER_S, GpsSample, ImuSample, MagSample, RangeSample
from borea_sim.sim_config import load_sim_config
from borea_sim.stack import build_stack
from borea_sim.supervisor import Event, FailsafeAction

from .config import load_mavlink_config
from .emulator import LinkFaults, VehicleEmulator
from .emulator_cli import build_world
from .faults import ChannelFaults, GilbertElliott
from .gnc_link import GncLink
from .link import MavLink

__all__ = ["ClosedLoop", "FlapOutcome", "FlightOutcome", "bench_outage", "fly_flapping", "fly_outage",
           "outage_survival"]

_NAV_INPUTS = (ImuSample, MagSample, GpsSample, RangeSample)
#: truth altitude at or below which the vehicle touches the ground plane (z = 0 in L), m
_CONTACT_M = 1e-3


@dataclass(frozen=True)
class FlightOutcome:
    """What the plant did after the outage started."""

    touched_down: bool
    touchdown_speed_m_s: float      # |vz| at the first ground contact after the outage (nan if none)
    min_altitude_m: float           # after the outage started
    final_altitude_m: float
    final_error_m: float            # |truth - target| at the end
    board_counters: dict[str, int]
    gnc_status: str
    reacquisition: dict[str, int] | None = None  # ReacquisitionGate counters (restarts, resumes, ...)


class ClosedLoop:
    """One vehicle and its GNC, coupled by a real MAVLink link (see the module docstring)."""

    def __init__(self, faults: LinkFaults | None = None, seed: int = 1,
                 failsafe: FailsafeMode | None = None) -> None:
        sim = load_sim_config()
        mcfg = load_mavlink_config()
        mcfg = replace(mcfg, time_sync=replace(mcfg.time_sync, policy="passthrough"))
        self.gl = MavLink.for_gnc("udpin:127.0.0.1:0", mcfg).open()
        self.vl = MavLink.for_vehicle(f"udpout:127.0.0.1:{self.gl.local_address[1]}", mcfg).open()
        plant, sensors, board, seed = build_world(mcfg, seed, None)
        self.plant = plant
        self.emu = VehicleEmulator(self.vl, plant, sensors, mcfg, board, faults, seed=seed)
        mode = sim.gnc.control.failsafe if failsafe is None else failsafe
        self.gnc = GncLink(self.gl, mcfg, failsafe=mode, monotonic_ns=lambda: self.emu.t_ns,
                           stamp_clock_ns=lambda: self.emu.t_ns)
        stack = build_stack(sim)
        self.nav, self.guidance, self.control = stack.navigation, stack.guidance, stack.control
        self.supervisor = stack.supervisor
        self.events: list[Event] = []   # the supervisor's, in order
        self.g = sim.environment.gravity_m_s2
        self.k_sub = sim.gnc.timing.steps_per_control
        self.dt_ns = sim.gnc.timing.control_dt_ns
        self.gate = ReacquisitionGate(mcfg.link.reacquire_gap_s, mcfg.link.reacquire_settle_s)
        self.gate_message = ""
        self.tick = 0

    def close(self) -> None:
        self.gl.close()
        self.vl.close()

    def arm(self, max_ticks: int = 100) -> bool:
        """Let the link come up, then arm through the supervisor; True once acknowledged."""
        for _ in range(10):
            self.step()
        self.gnc.request_arm(True)
        return any(self.step() for _ in range(max_ticks))

    def step(self, on_tick=None) -> bool:
        """One control tick; returns True if an arm/disarm request was acknowledged in it."""
        acked = False
        for _ in range(self.k_sub):
            self.emu.step()
            if on_tick is not None:
                on_tick(self.emu.truth)
            res = self.gnc.poll(0.0)
            acked |= any(o.outcome == "acked" for o in res.outcomes)
            for s in res.samples:
                if isinstance(s, _NAV_INPUTS):
                    if self.gate.measured(s.stamp_ns):  # a long gap ends: the estimate is stale
                        self.nav.restart()
                    self.nav.ingest(s)
                    if isinstance(s, RangeSample):
                        self.supervisor.observe_range(s)
        stamp = self.emu.t_ns // self.dt_ns * self.dt_ns
        est = self.nav.update(stamp)
        gate = self.gate.step(stamp, est.valid)
        self.gate_message = gate.message
        sup = self.supervisor
        out = self.gnc.output
        if out.failsafe == FailsafeMode.NONE:
            sup.clear_failsafe("mavlink link")
        else:
            action = FailsafeAction.CUT if out.failsafe == FailsafeMode.CUT else FailsafeAction.LAND
            sup.request_failsafe("mavlink link", action, "link lost")
        # re-acquisition (the estimate invalid, then valid again): the supervisor holds where the vehicle
        # is, or restarts a landing descent from it; commands resume after the gate's settle time
        sup.observe(est)
        ref = sup.update(stamp, est)
        self.events += sup.drain_events()
        cmd, emc = self.control.update(est, ref, armed=out.failsafe != FailsafeMode.CUT)
        sup.observe_command(emc)
        applied = self.gnc.board_outputs
        if self.gnc.board_fallback and applied is not None:  # the board flies: model what it applies
            emc = self.control.applied_command(est, applied.normalized, self.g)
        self.nav.set_command(emc)
        if not gate.withhold:  # re-acquiring: no #139, the board keeps flying its fallback (docs 1b)
            self.gnc.send_rotors(cmd)
        self.tick += 1
        return acked

    def set_target(self, target: tuple[float, float, float]) -> None:
        try:
            self.guidance.set_target(target)
        except SetpointRejected as exc:  # pragma: no cover - the callers' targets are in the envelope
            raise ValueError(str(exc)) from None

    def take_off(self, altitude_m: float) -> None:
        """Arm, stay 2 s armed on the ground (rotors idle: both ends calibrate their gyros), then climb
        to ``altitude_m`` above O (the flights of :func:`fly_outage` and :func:`fly_flapping`)."""
        if not self.arm():
            raise RuntimeError("the emulator did not acknowledge arming")
        for _ in range(100):
            self.step()
        self.set_target((0.0, 0.0, altitude_m))


def fly_outage(outage_start_s: float, outage_s: float, *, altitude_m: float = 15.0, both_ways: bool = False,
               after_s: float = 40.0, seed: int = 1) -> FlightOutcome:
    """Climb to ``altitude_m``, lose the uplink (or both directions) for ``outage_s`` from
    ``outage_start_s`` (simulation time), fly ``after_s`` more; judge by the plant's truth."""
    window = ((outage_start_s, outage_s),)
    up = ChannelFaults(outages=window)
    down = ChannelFaults(outages=window) if both_ways else ChannelFaults()
    loop = ClosedLoop(LinkFaults(downlink=down, uplink=up), seed=seed)
    try:
        loop.take_off(altitude_m)
        t_start_ns = round(outage_start_s * NS_PER_S)
        end_ns = round((outage_start_s + outage_s + after_s) * NS_PER_S)
        track = {"down": False, "speed": math.nan, "min_z": math.inf}

        def watch(truth) -> None:
            if truth.stamp_ns < t_start_ns:
                return
            z = float(truth.position_L[2])
            track["min_z"] = min(track["min_z"], z)
            # contact = the ground plane reached (the plant's on_ground means *resting*: a vehicle meeting
            # the ground under near-hover thrust is clamped at z = 0 first, on_ground only once it rests)
            if (truth.on_ground or z <= _CONTACT_M) and not track["down"]:
                track["down"] = True
                track["speed"] = abs(float(prev["vz"]))
            prev["vz"] = float(truth.velocity_L[2])

        prev = {"vz": 0.0}
        while loop.emu.t_ns < end_ns:
            loop.step(watch)
        truth = loop.emu.truth
        err = float(np.linalg.norm(np.asarray(truth.position_L) - np.array([0.0, 0.0, altitude_m])))
        return FlightOutcome(track["down"], track["speed"], track["min_z"], float(truth.position_L[2]), err,
                             dict(loop.emu.board.counters), loop.gnc.status().message,
                             dict(loop.gate.counters))
    finally:
        loop.close()


@dataclass(frozen=True)
class FlapOutcome:
    """A flight on a flapping uplink, judged by the plant."""

    max_tilt_deg: float
    touched_down: bool
    touchdown_speed_m_s: float      # |vz| at the first ground contact after take-off (nan if none)
    final_altitude_m: float
    board_counters: dict[str, int]


def fly_flapping(burst: GilbertElliott, *, downlink: bool = False, altitude_m: float = 3.0,
                 duration_s: float = 20.0, seed: int = 1) -> FlapOutcome:
    """Arm, climb to ``altitude_m`` and fly ``duration_s`` while the uplink loses bursts of commands
    (Gilbert-Elliott ``burst``): the board's fallback, hand-back and latch (config/board.yaml). With
    ``downlink`` the bursts hit the vehicle's stream instead (the GNC blind in bursts: its link-loss
    failsafe)."""
    channel = ChannelFaults(burst=burst)
    faults = LinkFaults(downlink=channel) if downlink else LinkFaults(uplink=channel)
    loop = ClosedLoop(faults, seed=seed)
    try:
        loop.take_off(altitude_m)
        end_ns = loop.emu.t_ns + round(duration_s * NS_PER_S)
        track = {"tilt": 0.0, "air": False, "down": False, "speed": math.nan, "vz": 0.0}

        def watch(truth) -> None:
            track["tilt"] = max(track["tilt"], math.degrees(tilt_angle(truth.quat_LB)))
            z = float(truth.position_L[2])
            if not truth.on_ground and z > _CONTACT_M:
                track["air"] = True
            elif track["air"] and not track["down"]:
                track["down"], track["speed"] = True, abs(track["vz"])
            track["vz"] = float(truth.velocity_L[2])

        while loop.emu.t_ns < end_ns:
            loop.step(watch)
        b = loop.emu.board
        return FlapOutcome(track["tilt"], bool(track["down"]), track["speed"],
                           float(loop.emu.truth.position_L[2]), dict(b.counters))
    finally:
        loop.close()


def outage_survival(trials: int = 20, seed: int = 7, both_ways: bool = True) -> dict[str, float]:
    """``trials`` flights at 15 m with a random outage (start 10-20 s, length 0.5-12 s): how many
    recovered, how many touched down and how hard (``borea bench --only outage``)."""
    rng = np.random.default_rng(seed)
    speeds, recovered, crashed = [], 0, 0
    for k in range(trials):
        start, length = float(rng.uniform(10.0, 20.0)), float(rng.uniform(0.5, 12.0))
        o = fly_outage(start, length, both_ways=both_ways, after_s=35.0, seed=k + 1)
        if o.touched_down:
            speeds.append(o.touchdown_speed_m_s)
            crashed += int(o.touchdown_speed_m_s >= 2.0)
        else:
            recovered += int(o.final_error_m < 1.0)
    return {"trials": trials, "recovered": recovered, "touched_down": len(speeds), "hard_landings": crashed,
            "touchdown_speed_max_m_s": max(speeds) if speeds else math.nan,
            "touchdown_speed_median_m_s": float(np.median(speeds)) if speeds else math.nan}


def bench_outage(trials: int = 20, seed: int = 7) -> dict[str, float]:
    """``borea bench --only outage``: :func:`outage_survival` for uplink-only outages (the board flies
    its fallback and reports it; the GNC sees everything) and for outages of both directions (the GNC
    is blind too), ``trials`` flights each, same random starts and lengths."""
    out: dict[str, float] = {}
    for tag, both in (("uplink", False), ("both_ways", True)):
        out.update({f"{tag}_{k}": v for k, v in outage_survival(trials, seed, both_ways=both).items()})
    return out
