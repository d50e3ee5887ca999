"""Pre-arm "height estimate settled" (issue 17; borea_sim/supervisor/prearm.py, PX4's COM_ARM_EKF_HGT).

Campaign seed 1 (`borea campaign --runs 170 --sensors all --controller emc --seed 1`), run 56, gnss grade,
3.2 m/s: its first fix is ~15 m off (gnss_accuracy_scale 1.9) and the slow vertical predictor is still
converging at rest (model error (23) +4.3 m) when the alignment completes at 3 s. It took off on that
estimate, rose 0.2 m, was read "on the ground while flying" (the estimate 2.4 m above the arming point),
disarmed at 0.4 m and hit at 1.81 m/s. With the check the take-off waits until the estimate has settled.
"""

from __future__ import annotations

import numpy as np

from borea_sim.sim_config import load_sim_config
from tests.campaign_draws import fly_draw


def test_takeoff_waits_for_the_height_estimate_to_settle_and_the_vehicle_climbs():
    cfg = load_sim_config(sensor_grade="gnss")
    limit = cfg.gnc.supervisor.prearm_max_height_model_error_m
    r, col = fly_draw(56, "gnss", 12.0)
    refused = [t for t in (e.text for e in r.events)
               if t.startswith("arming refused") and "height estimate not settled" in t]
    assert refused, "the take-off on an unsettled height estimate was not refused"
    armed = [e.stamp_ns for e in r.events if e.text == "pre-arm checks passed: armed"]
    assert len(armed) == 1
    at = np.searchsorted(col["t"], armed[0] / 1e9)
    assert abs(col["ez_model"][at]) <= limit + 1e-9
    # and it flies: climbing towards the first checkpoint, no "on the ground while flying" disarm
    assert col["z"][-1] > 3.0
    assert not any("on the ground while flying" in e.text for e in r.events)
