"""Re-acquisition gate (borea_sim.navigation.reacquisition): restart after a long measurement gap,
withhold commands until the restarted estimate has settled, then resume once."""

from __future__ import annotations

import pytest

from borea_sim.navigation.reacquisition import ReacquisitionGate

MS = 1_000_000
TICK = 20 * MS


def _run(gate: ReacquisitionGate, t0: int, t1: int, valid) -> list:
    """Ticks t0..t1 (ns) with an IMU sample every 5 ms; ``valid(t)`` is the estimate's validity."""
    out, restarts = [], 0
    for t in range(t0, t1, TICK):
        for k in range(4):
            restarts += gate.measured(t + 5 * MS * k)
        out.append((t, restarts, gate.step(t, valid(t))))
    return out


def test_short_gaps_never_restart_or_withhold():
    gate = ReacquisitionGate(1.0, 2.0)
    steps = _run(gate, 0, 2000 * MS, lambda t: True)
    steps += _run(gate, 2900 * MS, 4000 * MS, lambda t: True)   # 0.9 s gap < 1 s limit
    assert all(r == 0 and not g.withhold and not g.resumed and g.message == "" for _, r, g in steps)
    assert gate.counters == {"restarts": 0, "resumes": 0, "ticks_withheld": 0}


def test_long_gap_restarts_and_withholds_until_valid_for_the_settle_time():
    gate = ReacquisitionGate(1.0, 2.0)
    _run(gate, 0, 2000 * MS, lambda t: True)
    assert gate.measured(5000 * MS)               # 3 s without measurements: restart navigation
    assert not gate.measured(5000 * MS)           # a duplicate stamp is no new gap
    valid_from = 5500 * MS                        # restarted estimate valid at the first GNSS fix
    steps = _run(gate, 5000 * MS, 9000 * MS, lambda t: t >= valid_from)
    withheld = [t for t, _, g in steps if g.withhold]
    resumed = [t for t, _, g in steps if g.resumed]
    assert resumed == [valid_from + 2000 * MS]    # valid for exactly the settle time
    assert withheld[0] == 5000 * MS and withheld[-1] == resumed[0] - TICK
    assert "re-acquiring after link loss" in steps[0][2].message and "3.0 s" in steps[0][2].message
    assert gate.counters["restarts"] == 1 and gate.counters["resumes"] == 1
    assert not gate.reacquiring


def test_validity_lost_while_settling_restarts_the_settle_clock():
    gate = ReacquisitionGate(1.0, 1.0)
    _run(gate, 0, 1000 * MS, lambda t: True)
    gate.measured(3000 * MS)
    flicker = 3600 * MS                            # one invalid tick after 0.6 s valid
    steps = _run(gate, 3000 * MS, 6000 * MS, lambda t: t != flicker)
    assert [t for t, _, g in steps if g.resumed] == [flicker + TICK + 1000 * MS]


@pytest.mark.parametrize("gap, settle", [(0.0, 1.0), (float("nan"), 1.0), (1.0, -0.1), (1.0, float("inf"))])
def test_bad_parameters_are_one_line_errors(gap, settle):
    with pytest.raises(ValueError, match="re-acquisition"):
        ReacquisitionGate(gap, settle)
