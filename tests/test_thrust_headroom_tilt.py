"""The tilt demand limit gives way to the thrust headroom actually achieved (issue 17; W11 of
borea_sim/control/horizontal.py).

Campaign seed 1 (`borea campaign --runs 170 --sensors all --controller emc --seed 1`), run 98, rtk: a
heavy plant (1.58 kg against the model's 1.49), a sagging battery (0.085 ohm), 10.6 m/s of wind. The rotors
deliver ~0.6 of the model's thrust (vertical disturbance estimate -11 m/s^2); at the 34 deg demand limit the
collective sits at its cap, the true tilt reaches 50-56 deg, and at 12-13 s the attitude loop limit-cycles
over (the campaign's one flip). Bounded also by cos(tilt) = (g - d_z)/a_c (A3's collective cap), the demand
falls to ~29 deg while the deficit lasts, and the vehicle climbs to its checkpoint.
"""

from __future__ import annotations

from tests.campaign_draws import fly_draw, true_tilt_deg


def test_weak_heavy_plant_in_strong_wind_does_not_flip():
    _, col = fly_draw(98, "rtk", 18.0)
    tilt = true_tilt_deg(col)
    assert tilt.max() < 45.0, f"true tilt {tilt.max():.1f} deg (flipped at 13 s without the headroom limit)"
    assert col["z"][-1] > 12.0   # and it climbs on towards the 30 m checkpoint
