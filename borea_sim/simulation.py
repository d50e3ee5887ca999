"""Lockstep batch simulation: plant at 5 ms, sensors at their rates, GNC at 20 ms (Table 2).

One control step ``i`` (time ``t_i``) does, in this order — the node graph does exactly the same over
topics, which is why it reproduces this loop to the last digit:

1. navigation ingests the sensor samples delivered during ``(t_{i-1}, t_i]`` and estimates at ``t_i``;
2. guidance applies the setpoints due at ``t_i``; the supervisor (:mod:`borea_sim.supervisor`: phases,
   pre-arm checks, landing, land detector) runs guidance and gives the reference;
3. control computes the rotor command and the embedded-model command (the supervisor's land detector
   reads its thrust on the next tick);
4. the plant integrates ``steps_per_control`` RK4 steps with the command held, the sensors sample the
   truth after every plant step.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

from borea_sim.board import rotor_voltages
from borea_sim.guidance.planner import SetpointRejected
from borea_sim.mission.flight_log import FlightLog
from borea_sim.mission.scenario import Scenario
from borea_sim.plant.dynamics import Plant
from borea_sim.sensors.suite import IMU_TRUTH, SensorSuite
from borea_sim.signals import ENVELOPE_OK, RangeSample
from borea_sim.sim_config import SimConfig
from borea_sim.stack import (
    Stack,
    build_plant,
    build_stack,
)
from borea_sim.supervisor import Event

__all__ = ["BatchResult", "run_batch"]


@dataclass
class BatchResult:
    log: FlightLog
    wall_s: float
    saturation_fraction: float
    rejected_setpoints: list[str]
    #: worst wind-envelope status of the flight (signals.ENVELOPE_*) and when it was first reached
    envelope_status: int = 0
    envelope_time_s: float | None = None
    #: the supervisor's events (phase changes, arming, failsafes, landing, touchdown), in order
    events: list[Event] = field(default_factory=list)


def run_batch(cfg: SimConfig, scenario: Scenario, *, seed: int | None = None, duration_s: float | None = None,
              ideal_sensors: bool = False, progress: Callable[[int], None] | None = None,
              controller: str | None = None, plant_cfg: SimConfig | None = None,
              stack: Stack | None = None, log: FlightLog | None = None) -> BatchResult:
    """Fly ``scenario`` in lockstep; returns the log and timing.

    ``cfg`` is what the GNC knows (its model of vehicle, environment and sensors: the nominal
    configuration). ``plant_cfg`` (default ``cfg``) is what the plant and the sensors *are*: a
    Monte Carlo campaign passes a dispersed copy here, so control, guidance and navigation never see
    the drawn values. ``stack`` (default ``build_stack(cfg, controller)``) gives pre-built GNC units;
    ``controller`` names the control law (default ``config/gnc.yaml`` ``control.law``). ``progress``
    (optional) is called with the number of control steps done, every 50 steps. ``log`` (optional) is
    an empty :class:`FlightLog` of at least ``duration / control_dt + 1`` rows to record into (``borea
    sim`` streams it to ``log.csv`` during the flight: :mod:`borea_sim.mission.log_stream`).
    """
    seed = scenario.seed if seed is None else seed
    duration = scenario.duration_s if duration_s is None else duration_s
    truth_cfg = cfg if plant_cfg is None else plant_cfg
    timing = cfg.gnc.timing
    n_steps = timing.control_steps(duration)
    k_sub = timing.steps_per_control
    plant = build_plant(truth_cfg, scenario, seed)
    sensors = SensorSuite(truth_cfg.sensors, truth_cfg.site, timing.plant_dt_ns, seed, ideal=ideal_sensors)
    stack = build_stack(cfg, controller) if stack is None else stack
    nav, guidance, control, supervisor = stack.navigation, stack.guidance, stack.control, stack.supervisor
    log = FlightLog(n_steps + 1) if log is None else log
    v_max = truth_cfg.vehicle.rotor.v_max_V
    setpoints = [(round(sp.t_s * 1e9), sp.position_m) for sp in scenario.setpoints]  # (due stamp, target)
    rejected: list[str] = []
    t_wall = time.perf_counter()
    truth_of_row = Plant.truth_of_row
    row = plant.truth_row()  # the truth, packed (T_* layout): the log reads it without a Truth object
    # the IMU samples packed (stamps, (n, 6) array) straight to navigation, the others as sample objects
    imu_t, imu_y, samples = sensors.sample_block(plant.stamp_ns, row.reshape(1, -1), *IMU_TRUTH, truth_of_row)
    dt_ns = timing.control_dt_ns
    envelope_worst, envelope_t = ENVELOPE_OK, None
    for i in range(n_steps + 1):
        stamp = i * dt_ns
        nav.ingest_imu_block(imu_t, imu_y)
        for s in samples:
            nav.ingest(s)
            if s.__class__ is RangeSample:
                supervisor.observe_range(s)
        est = nav.update(stamp)
        envelope = supervisor.observe(est)
        if envelope > envelope_worst:
            envelope_worst, envelope_t = envelope, stamp * 1e-9
        while setpoints and setpoints[0][0] <= stamp:
            try:
                guidance.set_target(setpoints.pop(0)[1])
            except SetpointRejected as exc:
                rejected.append(str(exc))
        ref = supervisor.update(stamp, est)
        cmd, emc = control.update(est, ref)
        supervisor.observe_command(emc)
        nav.set_command(emc)
        log.record_packed(plant.stamp_ns, row, ref, est, cmd)
        if i == n_steps:
            break
        volts = rotor_voltages(cmd.normalized, v_max, cmd.armed)
        # k_sub plant steps in one kernel call, the sensors on each (a Truth only where one is read)
        first = plant.stamp_ns + plant.dt_ns
        rows = plant.advance(volts, k_sub)
        imu_t, imu_y, samples = sensors.sample_block(first, rows, *IMU_TRUTH, truth_of_row)
        row = rows[k_sub - 1]
        if progress is not None and i % 50 == 0:
            progress(i)
    wall = time.perf_counter() - t_wall
    return BatchResult(log, wall, control.saturation_fraction, rejected, envelope_worst, envelope_t,
                       supervisor.drain_events())
