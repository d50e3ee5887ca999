"""Wind: the envelope the tilt limit and the drag model allow, and flight inside and beyond it (issue 9 §3).

Regression for the 6 m/s cliff: before the fix a 6 m/s mean wind flipped the vehicle 2.3 s after take-off
(the tilt demand of the position loop was unbounded; saturated attitude control rang into a flip).
"""

from __future__ import annotations

import dataclasses
import itertools
import math

import numpy as np
import pytest

from borea_sim.config import ConfigError, config_dir, load_dataclass
from borea_sim.design.wind_envelope import (
    equilibrium_tilt,
    first_order_hover_wind_limit,
    hover_wind_limit,
)
from borea_sim.guidance.wind_monitor import WindEnvelopeMonitor
from borea_sim.mission.flight_log import COLUMNS
from borea_sim.mission.metrics import mission_metrics
from borea_sim.mission.scenario import Scenario, Setpoint, load_scenario
from borea_sim.plant.wind import GustParams
from borea_sim.signals import ENVELOPE_EXCEEDED, ENVELOPE_OK, ENVELOPE_TILT_LIMITED, NavEstimate
from borea_sim.sim_config import plant_environment
from borea_sim.simulation import run_batch
from borea_sim.stack import build_plant


# ------------------------------------------------------------------------------------------ envelope
def test_hover_envelope_of_the_tilt_limit(cfg):
    v, e = cfg.vehicle, cfg.environment
    # docs/gnc.md §8: 8.88 m/s at 20 deg, 14.79 at the 34 deg demand limit (derived from the thrust
    # headroom, A1-A4; 7.61 at the 17 deg configured before issue 17)
    for tilt_deg, lo, hi in ((20.0, 8.5, 9.3), (cfg.gnc.control.max_tilt_deg, 14.5, 15.1)):
        tilt = math.radians(tilt_deg)
        exact = hover_wind_limit(tilt, v, e.gravity_m_s2, e.air_density_kg_m3)
        approx = first_order_hover_wind_limit(tilt, v, e.gravity_m_s2, e.air_density_kg_m3)
        assert lo < exact < hi, (tilt_deg, exact)
        assert abs(exact - approx) < 0.05 * exact  # (W4) is the first-order form of (W1)-(W2)
    # hover tilt grows with the wind and is zero in still air
    tilts = [equilibrium_tilt((-w, 0.0, 0.0), (0.0, 0.0, 0.0), v, e.gravity_m_s2, e.air_density_kg_m3)
             for w in (0.0, 2.0, 4.0, 8.0)]
    assert tilts[0] == pytest.approx(0.0, abs=1e-9)
    assert all(b > a for a, b in itertools.pairwise(tilts))
    # direction does not matter for hover
    t_y = equilibrium_tilt((0.0, -4.0, 0.0), (0.0, 0.0, 0.0), v, e.gravity_m_s2, e.air_density_kg_m3)
    assert t_y == pytest.approx(tilts[2], rel=1e-6)


# ------------------------------------------------------------------------------------------ scenario key
def test_scenario_wind_reaches_the_plant_only(cfg):
    sc = load_scenario(config_dir() / "scenarios" / "paper.yaml")
    windy = dataclasses.replace(sc, wind_mean_L_m_s=(0.0, -7.0, 0.0))
    env = plant_environment(cfg.environment, windy)
    assert env.wind.mean_L_m_s == (0.0, -7.0, 0.0)
    assert env.wind.turbulence == cfg.environment.wind.turbulence
    assert cfg.environment.wind.mean_L_m_s != (0.0, -7.0, 0.0)   # GNC's copy untouched
    assert plant_environment(cfg.environment, sc) is cfg.environment
    plant = build_plant(cfg, windy, seed=1)
    plant.step(np.zeros(4))
    assert plant.truth().wind_L[1] < -3.0      # mean -7 m/s plus turbulence (sigma 1.3 m/s)


def test_scenario_wind_key_is_validated():
    base = {"name": "w", "description": "", "duration_s": 1.0, "seed": 1}
    assert load_dataclass(Scenario, {**base, "wind_mean_L_m_s": [3, 0, 0]}).wind_mean_L_m_s == (3.0, 0.0, 0.0)
    for bad in ([1, 2], [float("nan"), 0, 0], [80, 0, 0], "east"):
        with pytest.raises(ConfigError):
            load_dataclass(Scenario, {**base, "wind_mean_L_m_s": bad})


# ------------------------------------------------------------------------------------------ monitor
def _nav(stamp_ns: int, d_L: tuple[float, float], v_L: tuple[float, float] = (0.0, 0.0)) -> NavEstimate:
    z3 = (0.0, 0.0, 0.0)
    return NavEstimate(stamp_ns, (0.0, 0.0, 10.0), (v_L[0], v_L[1], 0.0), (d_L[0], d_L[1], 0.0), (0.0, 0.0),
                       (0.0, 0.0), (0.0, 0.0), 0.0, 0.0, 0.0, (1.0, 0.0, 0.0, 0.0), z3, z3, True)


def test_monitor_statuses(cfg):
    p = cfg.gnc.guidance.wind_envelope
    dt = cfg.gnc.timing.control_dt_s
    tilt_deg = cfg.gnc.control.max_tilt_deg     # the demand limit: the tilt the wind may use up
    auth = cfg.environment.gravity_m_s2 * math.tan(math.radians(tilt_deg))

    def run(d, v=(0.0, 0.0), seconds=10.0):
        m = WindEnvelopeMonitor(p, cfg.environment.gravity_m_s2, dt, tilt_deg)
        out = [m.update(_nav(i, d, v), flying=True) for i in range(int(seconds / dt))]
        return out, m

    out, _ = run((0.3 * auth, 0.0))
    assert set(out) == {ENVELOPE_OK}
    out, _ = run((0.0, -0.9 * auth))
    assert out[-1] == ENVELOPE_TILT_LIMITED
    out, _ = run((1.2 * auth, 0.0))
    first = out.index(ENVELOPE_EXCEEDED) * dt
    assert p.hold_s <= first < p.hold_s + 3.0 * p.filter_s
    assert out[-1] == ENVELOPE_EXCEEDED
    # the vehicle's own motion through still air is not wind: d = -k v
    k = p.drag_rate_per_s
    out, _ = run((-k * 5.0, 0.0), v=(5.0, 0.0))
    assert set(out) == {ENVELOPE_OK}


# ------------------------------------------------------------------------------------------ flights
def _short(cfg, wind_L, *, duration=26.0, seed=1, gusts=()):
    """Climb to 10 m, move 10 m east at 12 s; checkpoints at 11.5 s and 25.5 s."""
    sc = Scenario("wind-test", "", duration, seed,
                  (Setpoint(0.0, (0.0, 0.0, 10.0)), Setpoint(12.0, (10.0, 0.0, 10.0))),
                  wind_mean_L_m_s=wind_L)
    c = cfg
    if gusts:
        w = dataclasses.replace(cfg.environment.wind, gusts=tuple(gusts))
        c = dataclasses.replace(cfg, environment=dataclasses.replace(cfg.environment, wind=w))
    r = run_batch(c, sc)
    cols = {n: r.log.column(n) for n in COLUMNS}
    return r, cols, mission_metrics(cols, sc)


@pytest.mark.slow
# 4.5 m/s: inside the checkpoint envelope W_h - 2 sigma_u = 5.0 m/s at the 17 deg demand limit (6.2 m/s at
# the 20 deg of before, when these cases flew 6 m/s; docs/gnc.md §8)
@pytest.mark.parametrize("speed,direction_deg", [(4.5, 0.0), (4.5, 135.0), (4.0, 270.0), (2.0, 45.0)])
def test_inside_the_envelope_every_checkpoint_within_1_m(cfg, speed, direction_deg):
    a = math.radians(direction_deg)
    r, cols, m = _short(cfg, (speed * math.cos(a), speed * math.sin(a), 0.0))
    assert m["max_tilt_deg"] < 30.0, m["max_tilt_deg"]
    assert all(t["error_m"] < 1.0 for t in m["targets"]), m["targets"]
    assert r.envelope_status != ENVELOPE_EXCEEDED
    assert np.all(cols["z"] >= 0.0)


@pytest.mark.slow
def test_gust_on_a_breeze(cfg):
    """A 4 m/s 1-cos gust across a 3.5 m/s breeze while holding (breeze + gust 7.5 m/s, W_h 7.61 m/s at the
    17 deg demand limit; a 5 m/s breeze with the 20 deg of before)."""
    gust = GustParams(start_s=6.0, duration_s=3.0, amplitude_L_m_s=(0.0, 4.0, 0.0))
    _, _, m = _short(cfg, (3.5, 0.0, 0.0), gusts=(gust,))
    assert m["max_tilt_deg"] < 30.0
    assert all(t["error_m"] < 1.0 for t in m["targets"]), m["targets"]


@pytest.mark.slow
def test_the_six_metre_breeze_no_longer_flips_the_paper_mission(cfg):
    """The issue's case: paper mission, mean wind (6, 0, 0), seeds 1 and 6 flipped 2.3 s after take-off."""
    paper = load_scenario(config_dir() / "scenarios" / "paper.yaml")
    sc = dataclasses.replace(paper, wind_mean_L_m_s=(6.0, 0.0, 0.0))
    for seed in (1, 6):
        r = run_batch(cfg, sc, seed=seed, duration_s=32.0)
        m = mission_metrics({n: r.log.column(n) for n in COLUMNS}, sc)
        assert m["max_tilt_deg"] < 30.0, (seed, m["max_tilt_deg"])
        assert m["targets"][0]["error_m"] < 1.0, (seed, m["targets"])


@pytest.mark.slow
def test_beyond_the_envelope_holds_the_tilt_limit_drifts_and_lands(cfg):
    # 18 m/s: beyond the 14.8 m/s the 34 deg demand limit holds (13 m/s before issue 17, at 17 deg)
    r, cols, m = _short(cfg, (0.0, 18.0, 0.0), duration=40.0)
    assert r.envelope_status == ENVELOPE_EXCEEDED and r.envelope_time_s < 12.0
    assert m["max_tilt_deg"] < cfg.gnc.control.safety_tilt_deg   # holds the demand limit, never flips (33.6)
    assert cols["on_ground"][-1] == 1.0 and cols["phase_v"][-1] == 2   # landed, motors idle
    assert cols["y"][-1] > 5.0                             # it drifted downwind (north) on the way down
    assert any("wind beyond the envelope" in s for s in r.rejected_setpoints)  # and said so


@pytest.mark.slow
def test_borea_sim_says_when_it_gave_up_the_mission(tmp_path):
    """A user flying beyond the envelope reads why the checkpoints were missed: summary.json and stdout."""
    import json
    import subprocess
    import sys

    paper = (config_dir() / "scenarios" / "paper.yaml").read_text()
    scenario = tmp_path / "gale.yaml"
    scenario.write_text(paper + "wind_mean_L_m_s: [0.0, 18.0, 0.0]\n")   # beyond the 14.8 m/s envelope
    r = subprocess.run([sys.executable, "-m", "borea_ros.cli", "sim", "--scenario", str(scenario), "--out",
                        str(tmp_path / "out"), "--duration", "30", "--figures", "none", "-q"],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    env = json.loads((tmp_path / "out" / "summary.json").read_text())["wind_envelope"]
    assert env["status"] == "exceeded" and 0.0 < env["first_t_s"] < 12.0
    assert f"wind envelope EXCEEDED at t={env['first_t_s']:.1f} s" in r.stdout
