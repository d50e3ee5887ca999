"""Navigation on the ground and at touchdown (issue 17): the velocity-aided predictors and the ground-contact
constraint (docs/gnc.md §3.9) keep a landed gnss-grade vehicle's estimate from running off, so the land
detector fires and the vehicle stays down — what an operator sees as "landed: disarmed"."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from borea_sim.config import config_dir
from borea_sim.mission.flight_log import COLUMNS
from borea_sim.mission.metrics import load_criteria, touchdowns
from borea_sim.mission.scenario import load_scenario
from borea_sim.signals import PHASE_IDLE, GpsVelocitySample
from borea_sim.sim_config import load_sim_config
from borea_sim.simulation import run_batch
from borea_sim.stack import build_stack


def _hop_without(cfg, *, doppler: bool):
    """The hop scenario (2 m, land at 7 s) for 60 s with the supervisor deaf to the ultrasound and, unless
    ``doppler``, navigation given no GNSS velocity (a board that sends none)."""
    sc = replace(load_scenario(config_dir() / "scenarios" / "hop.yaml"), duration_s=60.0)
    stack = build_stack(cfg)
    stack.supervisor.observe_range = lambda sample: None
    if not doppler:
        nav = stack.navigation
        ingest = nav.ingest
        nav.ingest = lambda s: None if isinstance(s, GpsVelocitySample) else ingest(s)
    return run_batch(cfg, sc, stack=stack), stack


@pytest.mark.slow  # a 60 s batch flight
def test_without_doppler_or_ultrasound_the_ground_contact_constraint_still_lands_the_gnss_grade():
    """No GNSS velocity and no ultrasound for the supervisor: the estimate follows the descent reference
    under the ground (the contact at hover thrust is not visible to it), the overrun backstop stops the
    descent, thrust drops — and the constraint (low thrust, specific force = g: the ground carries the
    weight) zeroes the predicted velocity, so the detector fires and the vehicle stays down, the estimate
    back at the ground. Without the constraint (ground_contact_thrust_ratio ~0) the same flight never
    detects a touchdown in 60 s and hops on (measured 2026-12-25). Not met here (docs/gnc.md §3.9): before
    the backstop the vehicle hops (touchdowns to 2.6 m/s vertical, 7.5 m/s ground speed) — with the GNSS
    velocity (every grade's receiver) it lands on the first contact (tests/test_supervisor.py)."""
    cfg = load_sim_config(sensor_grade="gnss")
    r, stack = _hop_without(cfg, doppler=False)
    detected = [e for e in r.events if "touchdown detected (no motion, low thrust" in e.text]
    assert detected, [e.text for e in r.events]
    assert r.log.data[-1, COLUMNS.index("phase_v")] == PHASE_IDLE
    cols = {n: r.log.column(n) for n in COLUMNS}
    assert not any(d.free_fall for d in touchdowns(cols, load_criteria()))
    assert stack.navigation.counters["ground_contact_steps"] > 0
    after = cols["t"] > detected[0].stamp_ns * 1e-9
    assert np.all(cols["z"][after] < 0.05)                     # stayed on the ground
    assert abs(cols["z_est"][-1]) < 1.0                        # and the estimate came back to it


def test_the_constraint_holds_a_resting_estimate_still():
    """Rotors idle on the ground (the pre-flight rest, 5 s of a gnss-grade hop that never arms): the
    estimated velocity stays within a few cm/s, the constraint ran at every fix period after the first fix."""
    cfg = load_sim_config(sensor_grade="gnss")
    sc = replace(load_scenario(config_dir() / "scenarios" / "hop.yaml"), duration_s=2.5)
    stack = build_stack(cfg)
    r = run_batch(cfg, sc, stack=stack)
    v = np.column_stack([r.log.column(c) for c in ("vx_est", "vy_est", "vz_est")])
    assert np.max(np.abs(v)) < 0.1, np.max(np.abs(v), axis=0)
    assert stack.navigation.counters["ground_contact_steps"] >= 20
