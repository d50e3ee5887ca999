"""Weak propulsion (issue 17): dispersed plants with a sagging battery, a low motor gain or a heavy airframe
flipped in the default 510-run campaign (69 flips). Two of those draws, replayed: they must not flip.

* campaign seed 1, run 21, rtk, calm air: rests 0.46 s on the ground under rising thrust, its vertical
  disturbance estimate winds up, it leaves the ground with the collective at the cap; the former dispatch
  priority (collective before roll/pitch) scaled the attitude torque away: 175 deg at 5 s. Fixed by the
  attitude-priority desaturation (control/dispatch.py).
* run 110, gnss, 3.7 m/s: never lifts (its model-driven height estimate climbs with the reference to
  24 m), sits 13 s on the ground with the attitude loop winding up and tips over at 16 s. The
  supervisor's "on the ground while flying" disarm stopped the flip; since the GNSS Doppler velocity is
  fused in the predictors the estimate sees that it is not climbing, and it flies.
"""

from __future__ import annotations

import pytest

from tests.campaign_draws import fly_draw, true_tilt_deg


@pytest.mark.parametrize(("grade", "run", "seconds"), [("rtk", 21, 12.0), ("gnss", 110, 20.0)],
                         ids=["rtk-run21", "gnss-run110"])
def test_weak_propulsion_takes_off_without_flipping(grade, run, seconds):
    r, col = fly_draw(run, grade, seconds)
    tilt = true_tilt_deg(col)
    assert tilt.max() < 90.0, f"flipped: true tilt {tilt.max():.1f} deg"   # the campaign's flip criterion
    # and it flies on, climbing towards the first checkpoint. rtk: wobbling, its rotors are 1.5x slower than
    # modelled (docs/gnc.md sec. 8 "Not covered"). gnss: before the GNSS Doppler velocity was fused in the
    # predictors this plant never lifted (the height estimate followed the nominal model up while it sat on
    # the ground) and was disarmed by the "on the ground while flying" rule; the vertical Doppler now shows
    # the estimate that it is not climbing, so the thrust rises until it does
    assert col["z"][-1] > 5.0
    assert not any("on the ground while flying" in e.text for e in r.events)
