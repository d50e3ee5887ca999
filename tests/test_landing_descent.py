"""The landing descent's reference waits for the vehicle (issue 17; borea_sim/supervisor/supervisor.py,
``supervisor.max_descent_lead_m``).

Campaign seed 1 (`borea campaign --runs 170 --sensors all --controller emc --seed 1`), run 61, gnss grade,
an envelope landing at 14.1 m/s mean wind: tilted beyond the ultrasound's trusted tilt, the height estimate
is held up by the GNSS height (it runs up to 1.7 m above the truth near the ground) while the velocity
estimate (GNSS Doppler) stays right. The descent reference ran on at 0.5 m/s, the estimate lagged it by
0.5-0.6 m and the vertical law's position gain chased it at 1.0-1.1 m/s: touchdown at 1.15 m/s. With the
reference bounded to 0.3 m below the estimate the vehicle descends at the scheduled speed plus at most
the bounded chase, and touches down softly.
"""

from __future__ import annotations

import numpy as np

from borea_sim.sim_config import load_sim_config
from tests.campaign_draws import fly_draw


def test_envelope_landing_in_strong_wind_descends_at_the_scheduled_speed():
    cfg = load_sim_config(sensor_grade="gnss")
    r, col = fly_draw(61, "gnss", 27.0)
    texts = [e.text for e in r.events]
    assert any("landed: disarmed" in t for t in texts), texts
    lead = cfg.gnc.supervisor.max_descent_lead_m
    landing = [e.stamp_ns / 1e9 for e in r.events if "-> land:" in e.text]
    assert landing
    low = (col["t"] > landing[0] + 1.0) & (col["z"] < 3.0) & (col["on_ground"] == 0)
    assert low.any()
    # the reference never ran further below the estimate than the bound (one tick of descent aside) ...
    assert np.all(col["z_est"][low] - col["z_ref"][low] <= lead + 0.05)
    # ... and the last 3 m are flown below the campaign's 1 m/s touchdown limit (was 1.0-1.1 m/s)
    assert -col["vz"][low].min() < 1.0
    first = np.argmax(col["on_ground"] == 1)
    assert -col["vz"][max(first - 1, 0)] < 1.0
