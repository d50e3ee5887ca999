"""The flight supervisor (borea_sim/supervisor): pre-arm refusal with its reason, the take-off held on the
ground, the land detector (touchdown detected, never read off an estimate; no false touchdown in free
fall), external failsafes (hold, then land), and flights that judge the touchdown by the plant's truth."""

from __future__ import annotations

import math
from dataclasses import replace
from types import SimpleNamespace

import numpy as np
import pytest

from borea_sim.mission.flight_log import COLUMNS
from borea_sim.mission.scenario import Scenario, Setpoint
from borea_sim.signals import PHASE_IDLE, PHASE_MANOEUVRE, NavEstimate, RangeSample
from borea_sim.sim_config import load_sim_config
from borea_sim.simulation import run_batch
from borea_sim.stack import build_guidance, build_supervisor
from borea_sim.supervisor import FailsafeAction, LandDetector, Phase, prearm_failures

CFG = load_sim_config()
DT = CFG.gnc.timing.control_dt_ns
LD = CFG.gnc.supervisor.land_detector
G = CFG.environment.gravity_m_s2
Z3 = (0.0, 0.0, 0.0)


def _nav(stamp: int = 0, pos=Z3, vel=Z3, valid: bool = True, aligned: bool = True) -> NavEstimate:
    return NavEstimate(stamp, pos, vel, Z3, (0.0, 0.0), (0.0, 0.0), (0.0, 0.0), 0.0, 0.0, 0.0,
                       (1.0, 0.0, 0.0, 0.0), Z3, Z3, valid, aligned)


def _supervisor():
    g = build_guidance(CFG)
    return g, build_supervisor(CFG, g)


# ---------------------------------------------------------------------------------------------- pre-arm
def test_prearm_reasons_name_each_failing_check():
    assert prearm_failures(_nav()) == ()
    assert "not valid" in prearm_failures(_nav(valid=False))[0]
    assert [r for r in prearm_failures(_nav(aligned=False)) if "not aligned" in r]
    assert any("not finite" in r for r in prearm_failures(_nav(pos=(math.nan, 0.0, 0.0))))
    assert prearm_failures(None) == ("no navigation estimate received",)
    unsettled = replace(_nav(), model_error_m=(0.0, 0.0, 4.3))   # a vertical predictor still converging
    assert prearm_failures(unsettled) == ()   # the check needs its limit (config: supervisor)
    assert any("height estimate not settled" in r for r in prearm_failures(unsettled, 0.5))
    assert prearm_failures(replace(unsettled, model_error_m=(3.0, 3.0, -0.4)), 0.5) == ()


def test_takeoff_is_held_on_the_ground_until_the_checks_pass_and_the_refusal_says_why():
    g, sup = _supervisor()
    g.set_target((0.0, 0.0, 5.0))
    for i in range(10):   # navigation not valid yet: motors idle, the reason once
        ref = sup.update(i * DT, _nav(i * DT, valid=False))
        assert ref.phase_vertical == PHASE_IDLE and not sup.armed
    refusals = [e for e in sup.drain_events() if "arming refused" in e.text]
    assert len(refusals) == 1 and refusals[0].level == "WARN" and "not valid" in refusals[0].text
    ref = sup.update(10 * DT, _nav(10 * DT))
    assert sup.phase == Phase.TAKEOFF and ref.phase_vertical == PHASE_MANOEUVRE
    texts = [e.text for e in sup.drain_events()]
    assert "pre-arm checks passed: armed" in texts and any("take-off" in t for t in texts)


def test_an_active_failsafe_blocks_the_takeoff():
    g, sup = _supervisor()
    sup.request_failsafe("ground link", FailsafeAction.HOLD_THEN_LAND, "no heartbeat")
    g.set_target((0.0, 0.0, 5.0))
    for i in range(3):
        assert sup.update(i * DT, _nav(i * DT)).phase_vertical == PHASE_IDLE
    assert any("failsafe active" in e.text for e in sup.history)
    sup.clear_failsafe("ground link")
    sup.update(3 * DT, _nav(3 * DT))
    assert sup.phase == Phase.TAKEOFF


# ---------------------------------------------------------------------------------------------- land detector
def _detect(ticks: int, **kw) -> bool:
    d = LandDetector(LD, G, DT * 1e-9)
    args = {"vz": 0.0, "v_h": 0.0, "height_above_ref_m": 1.0, "thrust_m_s2": 0.2 * G, "range_m": None} | kw
    return any(d.step(**args) for _ in range(ticks))


def test_land_detector_needs_the_dwell():
    n = round(LD.dwell_s / (DT * 1e-9))
    assert not _detect(n - 1) and _detect(n)                # no motion, low thrust: after the dwell
    assert not _detect(n - 1, range_m=-math.inf) and _detect(n, range_m=-math.inf, thrust_m_s2=G,
                                                           height_above_ref_m=0.0)   # ultrasound alone


@pytest.mark.parametrize("kw", [{"vz": -3.0}, {"thrust_m_s2": G}, {"height_above_ref_m": 0.0},
                                {"v_h": 3.0}, {"range_m": 1.5, "thrust_m_s2": G}])
def test_land_detector_refuses_free_fall_hover_following_and_sliding(kw):
    """Free fall has low thrust but a growing descent speed; a vehicle that follows the descent or needs
    hover thrust is not on the ground; an echo above the ground is no contact."""
    assert not _detect(500, **kw)


def test_a_dropout_echo_is_no_information():
    _, sup = _supervisor()
    sup.observe_range(RangeSample(DT, -math.inf, 0.2, 7.65, 0.3, 1e-4))
    sup.observe_range(RangeSample(2 * DT, math.inf, 0.2, 7.65, 0.3, 1e-4))   # no echo (dropout)
    assert sup._echo(2 * DT) == -math.inf
    assert sup._echo(DT + round(LD.range_fresh_s * 1e9)) is None             # stale


# ---------------------------------------------------------------------------------------------- failsafes
def _airborne(sup, g, z: float = 10.0) -> int:
    g.set_target((0.0, 0.0, z))
    stamp = 0
    for _ in range(3):
        sup.update(stamp, _nav(stamp, (0.0, 0.0, 0.0)))
        stamp += DT
    assert sup.armed
    return stamp


def test_external_failsafe_holds_then_lands_and_clearing_in_time_resumes():
    g, sup = _supervisor()
    stamp = _airborne(sup, g)
    sup.request_failsafe("ground link", FailsafeAction.HOLD_THEN_LAND, "heartbeat lost")
    here = (1.0, 2.0, 8.0)
    ref = sup.update(stamp, _nav(stamp, here))
    assert sup.phase == Phase.FAILSAFE_HOLD and ref.position_m == here and ref.velocity_m_s == Z3
    assert sup.history[-1].level == "ERROR" and "ground link" in sup.history[-1].text
    hold_ticks = round(CFG.gnc.supervisor.failsafe_hold_s * 1e9 / DT)
    for _ in range(hold_ticks):
        stamp += DT
        ref = sup.update(stamp, _nav(stamp, (3.0, 3.0, 8.0)))
    assert sup.phase == Phase.LAND and ref.velocity_m_s[2] < 0.0 and ref.position_m[:2] == here[:2]
    sup.clear_failsafe("ground link")                    # a landing, once begun, is completed
    assert sup.phase == Phase.LAND

    g, sup = _supervisor()
    stamp = _airborne(sup, g)
    sup.request_failsafe("ground link", FailsafeAction.HOLD_THEN_LAND, "heartbeat lost")
    sup.update(stamp, _nav(stamp, here))
    sup.clear_failsafe("ground link")
    assert sup.phase == Phase.MISSION and g.target == (0.0, 0.0, 10.0)


def test_cut_disarms_at_once():
    g, sup = _supervisor()
    stamp = _airborne(sup, g)
    sup.request_failsafe("mavlink link", FailsafeAction.CUT, "link lost")
    assert sup.update(stamp, _nav(stamp, (0.0, 0.0, 5.0))).phase_vertical == PHASE_IDLE
    assert not sup.armed and sup.history[-1].level == "ERROR"
    g.set_target((0.0, 0.0, 3.0))                             # on the ground, failsafe still active: held
    assert sup.update(stamp + DT, _nav(stamp + DT)).phase_vertical == PHASE_IDLE
    sup.clear_failsafe("mavlink link")
    sup.update(stamp + 2 * DT, _nav(stamp + 2 * DT))
    assert sup.phase == Phase.TAKEOFF                         # cleared: it flies again


# ---------------------------------------------------------------------------------------------- flights
def _touchdowns(data: np.ndarray) -> list[tuple[float, float]]:
    """(time, vertical speed) of each ground contact after flight, from the plant's truth."""
    t, z, vz = (data[:, COLUMNS.index(c)] for c in ("t", "z", "vz"))
    out, airborne = [], False
    for k in range(1, len(z)):
        airborne |= z[k] > 0.2
        if airborne and z[k] <= 1e-3:
            out.append((float(t[k]), float(-min(vz[k - 1], vz[k]))))
            airborne = False
    return out


@pytest.mark.slow
def test_gnss_landing_in_wind_touches_down_softly_and_cuts_only_on_the_ground():
    """gnss grade, 7 m/s mean wind, light turbulence and gust: the height estimate is metres off near the
    ground, yet the vehicle meets it at the landing speed and the motors stop only once it is down."""
    cfg = load_sim_config(sensor_grade="gnss")
    sc = Scenario("land", "climb and land in wind", 30.0, 1,
                  (Setpoint(0.0, (0.0, 0.0, 6.0)), Setpoint(10.0, (0.0, 0.0, 0.0))),
                  wind_mean_L_m_s=(7.0, 0.0, 0.0))
    r = run_batch(cfg, sc)
    d = r.log.data
    downs = _touchdowns(d)
    assert len(downs) == 1, downs                            # one touchdown: no bounce, no free fall
    t_down, speed = downs[0]
    assert speed <= 1.0, f"touchdown at {speed:.2f} m/s"
    detected = [e for e in r.events if "touchdown detected" in e.text]
    assert len(detected) == 1 and detected[0].stamp_ns * 1e-9 >= t_down   # cut after the contact
    after = d[:, COLUMNS.index("t")] > detected[0].stamp_ns * 1e-9 + 0.05
    cmds = d[after][:, [COLUMNS.index(f"cmd{k}") for k in range(1, 5)]]
    assert len(cmds) and np.all(cmds == 0.0)                 # motors idle after the detection
    assert any("landed: disarmed" in e.text for e in r.events)


def test_calm_rtk_landing_is_soft_and_reported():
    from borea_sim.config import config_dir
    from borea_sim.mission.scenario import load_scenario

    sc = load_scenario(config_dir() / "scenarios" / "hop.yaml")
    r = run_batch(CFG, replace(sc, duration_s=13.0))
    downs = _touchdowns(r.log.data)
    assert len(downs) == 1 and downs[0][1] <= CFG.gnc.supervisor.land_speed_m_s + 0.05
    texts = [e.text for e in r.events]
    assert any("touchdown detected" in t for t in texts) and texts[-1].endswith("landed: disarmed")


# ---------------------------------------------------------------------------------------------- borea arm
def _fake_status_request(statuses, sent):
    """A stand-in for ``status_request``: the given /borea/status arrays are delivered while spinning."""
    def run(_name, _domain, _ns, _topic, on_status, _timeout, exchange, via=None):
        class Backend:
            def spin_until(self, pred, deadline):
                for st in statuses:
                    on_status(SimpleNamespace(status=[st]))
                return pred()

        class Pub:
            matched_count = 1

            def publish(self, msg):
                sent.append(msg)
                for st in statuses:   # the board answers the request it got
                    if st.name == "plant_sim":
                        st.values.append(SimpleNamespace(key="arm_request_id", value=str(msg.request_id)))
                        st.values.append(SimpleNamespace(key="arm_result", value="acked"))
                        on_status(SimpleNamespace(status=[st]))

        return exchange(Backend(), Pub(), float("inf"))
    return run


@pytest.mark.parametrize("prearm", ["navigation not aligned (at-rest gyro-bias / level / heading "
                                    "alignment under way)", "ok"])
def test_borea_arm_prints_the_prearm_refusal_and_never_sends_it(monkeypatch, prearm):
    import borea_ros.hw_runner as hw
    import borea_ros.status_request as sr

    kv = lambda k, v: SimpleNamespace(key=k, value=v)  # noqa: E731
    statuses = [SimpleNamespace(name="plant_sim", values=[kv("armed", "false")], message="running"),
                SimpleNamespace(name="guidance", values=[kv("prearm", prearm)], message="")]
    sent: list = []
    monkeypatch.setattr(sr, "status_request", _fake_status_request(statuses, sent))
    monkeypatch.setattr(hw, "_MATCH_SETTLE_S", 0.0)
    code, msg = hw.send_arm(True, 0, timeout_s=1.0)
    if prearm == "ok":
        assert code == 0 and len(sent) == 1, msg
    else:
        assert code == 1 and not sent
        assert msg == f"arm refused by the GNC pre-arm checks: {prearm}"


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason=(
    "measured 2026-12-25 on the merged issue-17 code: with the attitude-priority desaturation the "
    "attitude loop, winding up on the ground, keeps rotor pairs apart after the contact, so without the "
    "ultrasound the touchdown is detected only at 38 s and the vehicle hops 6.6 cm first (PX4's "
    "ground-contact handling - level demand, frozen integrators - not done)"))
def test_without_the_ultrasound_the_backstop_still_lands_the_gnss_grade():
    """Ultrasound lost to the supervisor, gnss grade (metres of fix error): the vertical estimate must not
    run on below the ground after the contact. The GNSS Doppler velocity in the vertical predictor
    (docs/gnc.md §3.9) stops it at the contact, the no-motion/low-thrust test detects the touchdown before
    the overrun backstop is needed, and the vehicle stays down: one touchdown, soft, motors idle after.
    (Before the velocity-aided predictor the estimate followed the descent reference 12 m under the
    ground, the backstop held it there and the vehicle lifted off again.)"""
    from borea_sim.config import config_dir
    from borea_sim.mission.scenario import load_scenario
    from borea_sim.stack import build_stack

    cfg = load_sim_config(sensor_grade="gnss")
    sc = replace(load_scenario(config_dir() / "scenarios" / "hop.yaml"), duration_s=60.0)
    stack = build_stack(cfg)
    stack.supervisor.observe_range = lambda sample: None        # the supervisor never hears the ultrasound
    r = run_batch(cfg, sc, stack=stack)
    downs = _touchdowns(r.log.data)
    assert len(downs) == 1 and downs[0][1] <= 1.0, downs
    texts = [e.text for e in r.events]
    assert any("touchdown detected (no motion, low thrust" in t for t in texts)
    assert r.log.data[-1, COLUMNS.index("phase_v")] == PHASE_IDLE
    z, z_est = r.log.data[:, COLUMNS.index("z")], r.log.data[:, COLUMNS.index("z_est")]
    landed = r.log.data[:, COLUMNS.index("t")] > downs[0][0]
    assert np.all(z[landed] < 0.05)                             # stayed on the ground
    assert np.max(np.abs(z_est[landed])) < 1.0                  # the estimate did not run off either


# ---------------------------------------------------------------------------------------- wind envelope
def test_envelope_events_worse_at_once_better_once_it_held():
    """The monitor flickers near its thresholds: a worse status is one line at once, a better one a line
    only once it held ``supervisor.envelope_calm_s`` — an operator's log is not a flicker counter."""
    from borea_sim.signals import ENVELOPE_EXCEEDED, ENVELOPE_OK, ENVELOPE_TILT_LIMITED

    _, sup = _supervisor()
    calm = round(CFG.gnc.supervisor.envelope_calm_s * 1e9 / DT)
    seq = [ENVELOPE_TILT_LIMITED, ENVELOPE_OK] * 10 + [ENVELOPE_OK] * (calm + 1) + [ENVELOPE_EXCEEDED]
    for i, status in enumerate(seq):
        sup._watch_envelope(i * DT, status)
    texts = [(e.level, e.text.split(":")[0]) for e in sup.drain_events()]
    assert texts == [("WARN", "wind envelope"), ("INFO", "wind envelope"),
                     ("ERROR", "wind envelope exceeded")]



# ---------------------------------------------------------------------------------------------- stranded
def _climb_with_echo(echo: float, ticks: int):
    """Armed, the estimate climbing 0.05 m per tick, every echo reading ``echo``."""
    g, sup = _supervisor()
    g.set_target((0.0, 0.0, 10.0))
    for k in range(ticks):
        stamp = k * DT
        sup.observe_range(RangeSample(stamp, echo, 0.2, 7.65, 0.3, 1e-4))
        sup.update(stamp, _nav(stamp, (0.0, 0.0, 0.05 * k)))
    return sup


def test_on_the_ground_while_the_estimate_climbs_is_detected_and_disarmed():
    """Weak propulsion with the gnss grade: the vehicle never lifts (or sinks back) while the
    model-driven estimate climbs with the reference. The ultrasound reading the ground for the dwell
    with the estimate >= stranded_height_m up disarms it (PX4: auto-disarm on a landing in any mode);
    before, it sat on the ground with the attitude loop winding up until it tipped over."""
    dwell = round(LD.dwell_s * 1e9 / DT)
    up = math.ceil(LD.stranded_height_m / 0.05)           # ticks until the estimate is that high
    sup = _climb_with_echo(-math.inf, up + dwell + 3)
    assert not sup.armed and sup.phase == Phase.STANDBY
    err = [e for e in sup.history if e.level == "ERROR" and "on the ground while flying" in e.text]
    assert err and "disarmed" in err[-1].text
    assert _climb_with_echo(-math.inf, up + dwell - 3).armed   # not before the dwell
    assert _climb_with_echo(3.0, up + 3 * dwell).armed     # an echo that sees height: flying
    # ... and the flight is over: a new target does not take off again (each retry was another hop)
    sup = _climb_with_echo(-math.inf, up + dwell + 3)
    sup.guidance.set_target((0.0, 0.0, 5.0))
    stamp = (up + dwell + 4) * DT
    sup.update(stamp, _nav(stamp))
    assert not sup.armed and "could not stay airborne" in sup.history[-1].text
