"""HIL parity metric (pure): tracking error of truth against the guidance reference."""

from __future__ import annotations

import numpy as np
import pytest

from borea_tools.harness.hil_parity import tracking_errors


def test_tracking_error_of_a_known_offset_from_the_first_moving_tick():
    dt = 20_000_000
    t = np.arange(200) * dt
    z_ref = np.where(t < 50 * dt, 0.0, np.minimum((t - 50 * dt) * 1e-9, 3.0))   # hold, then climb at 1 m/s
    ref = [(int(s), 0.0, 0.0, float(z)) for s, z in zip(t, z_ref, strict=True)]
    # truth every 5 ms, 0.1 m east of the reference, and 0.5 m off before the climb (not counted)
    tt = np.arange(800) * dt // 4
    z_tr = np.interp(tt, t, z_ref)
    truth = [(int(s), 0.1 if s >= 51 * dt else 0.5, 0.0, float(z)) for s, z in zip(tt, z_tr, strict=True)]
    assert tracking_errors(ref, truth, 0, (0.0, 0.0, 3.0))["tracking_max_m"] == pytest.approx(0.5)
    e = tracking_errors(ref, truth, None, (0.0, 0.0, 3.0))             # from the first moving tick, 51
    assert e["tracking_rms_m"] == pytest.approx(0.1) and e["tracking_max_m"] == pytest.approx(0.1)
    assert e["arrival_error_m"] == pytest.approx(np.hypot(0.1, 3.0 - z_tr[-1]))


def test_no_samples_is_an_error():
    with pytest.raises(RuntimeError, match="no reference"):
        tracking_errors([], [(0, 0.0, 0.0, 0.0)], None, (0.0, 0.0, 0.0))
