"""The control and guidance kernels equal the Python code they replaced, bit for bit.

The reference is that code itself (``tests/reference_gnc.py``, main 8fe2d08). Inputs are seeded random
flight states, including saturated dispatches, tilt-limited demands, tie cases of the remainder and
non-finite input. With ``BOREA_NO_JIT=1`` the kernels run as Python and the file passes the same way.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
import reference_gnc as ref_gnc

from borea_sim._compiled.jit import JIT_ENABLED
from borea_sim._compiled.pymath import hypot, hypot_port, py_max, py_min, remainder, remainder_port
from borea_sim.control.dispatch import Dispatcher
from borea_sim.control.emc import EmcController
from borea_sim.control.horizontal import HorizontalLaw
from borea_sim.control.pid import PidController, attitude_error, attitude_from_thrust
from borea_sim.guidance.horizontal import PolynomialManoeuvre
from borea_sim.guidance.vertical import plan_minimum_time
from borea_sim.maths.frames import euler123_of, quat_to_euler123
from borea_sim.signals import (
    ENVELOPE_EXCEEDED,
    ENVELOPE_OK,
    ENVELOPE_TILT_LIMITED,
    PHASE_HOLD,
    PHASE_MANOEUVRE,
    GuidanceState,
    NavEstimate,
)

N = 3000 if JIT_ENABLED else 300   # the Python ports (exact fma by fractions) are slow without numba


def _same(a: float, b: float) -> bool:
    """Equal as doubles: same value and sign of zero, or both NaN."""
    return (a == b and math.copysign(1.0, a) == math.copysign(1.0, b)) or (a != a and b != b)


# ------------------------------------------------------------------------------------ pymath
def test_min_max_follow_the_builtins():
    vals = [0.0, -0.0, 1.0, -1.0, math.inf, -math.inf, math.nan, 5e-324]
    for a in vals:
        for b in vals:
            assert _same(py_min(a, b), min(a, b)) and _same(py_max(a, b), max(a, b)), (a, b)


def test_hypot_is_pythons_math_hypot():
    rng = np.random.default_rng(31)
    xs = (rng.standard_normal((N, 2)) * 10.0 ** rng.integers(-8, 5, (N, 2))).tolist()
    edge = [0.0, -0.0, 5e-324, 1e-310, 2.2250738585072014e-308, 1e-160, 1e300, 1.7976931348623157e308,
            math.inf, -math.inf, math.nan, 3.0, 4.0]
    xs += [[a, b] for a in edge for b in edge]
    for x, y in xs:
        assert _same(hypot_port(x, y), math.hypot(x, y)), (x, y)
        assert _same(hypot(x, y), math.hypot(x, y))


def test_remainder_is_pythons_math_remainder():
    rng = np.random.default_rng(32)
    two_pi = 2.0 * math.pi
    xs = (rng.standard_normal(N) * 10.0 ** rng.integers(-3, 4, N)).tolist()
    xs += [k * math.pi for k in range(-9, 10)] + [0.5, 1.5, 2.5, -2.5, 0.0, -0.0, 1e300, 5e-324]
    for x in xs:
        for y in (two_pi, 1.0, -3.0):
            assert _same(remainder_port(x, y), math.remainder(x, y)), (x, y)
            assert _same(remainder(x, y), math.remainder(x, y))
    assert math.isnan(remainder_port(math.inf, two_pi)) and math.isnan(remainder_port(1.0, 0.0))
    assert math.isnan(remainder_port(math.nan, two_pi)) and remainder_port(1.0, math.inf) == 1.0


def test_euler_kernel_equals_quat_to_euler123():
    rng = np.random.default_rng(33)
    qs = rng.standard_normal((N, 4)) * rng.choice([1.0, 0.3, 2.0], (N, 1))   # unit and not unit
    for q in [*qs.tolist(), [math.nan, 0.0, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0], [0.5, 0.5, 0.5, 0.5]]:
        a, b = euler123_of(*q), quat_to_euler123(tuple(q))
        assert all(_same(x, y) for x, y in zip(a, b, strict=True)), q


# ------------------------------------------------------------------------------------ random states
def _nav(rng: np.random.Generator, scale: float = 1.0) -> NavEstimate:
    tilt = rng.uniform(0.0, 0.7) * scale
    axis = rng.standard_normal(2)
    axis /= np.linalg.norm(axis)
    yaw = rng.uniform(-math.pi, math.pi)
    half = 0.5 * tilt
    qt = (math.cos(half), math.sin(half) * axis[0], math.sin(half) * axis[1], 0.0)
    qz = (math.cos(0.5 * yaw), 0.0, 0.0, math.sin(0.5 * yaw))
    q = ref_gnc._qmul(qz, qt)
    v = lambda n, s: tuple((rng.standard_normal(n) * s * scale).tolist())  # noqa: E731
    return NavEstimate(int(rng.integers(1, 10**9)) * 20_000_000, v(3, 20.0), v(3, 3.0), v(3, 2.0), v(2, 0.3),
                       v(2, 1.0), v(2, 5.0), yaw + rng.uniform(-0.1, 0.1), float(rng.normal(0.0, 1.0)),
                       float(rng.normal(0.0, 0.5)), q, v(3, 1.5), v(3, 0.1), True)


def _ref(rng: np.random.Generator, nav: NavEstimate, scale: float = 1.0) -> GuidanceState:
    v = lambda n, s: tuple((rng.standard_normal(n) * s * scale).tolist())  # noqa: E731
    p = tuple((np.array(nav.position_m) + rng.standard_normal(3) * 2.0 * scale).tolist())
    yaw = nav.yaw_rad + rng.choice([0.0, rng.uniform(-4.0, 4.0), math.pi])   # includes the ±π tie
    return GuidanceState(nav.stamp_ns, p, v(3, 3.0), v(3, 2.0), v(3, 5.0), v(3, 30.0), yaw, p,
                         PHASE_MANOEUVRE, PHASE_MANOEUVRE, 5.0)


def _emc(cfg, limit_total_tilt: bool, max_tilt_error_deg: float | None) -> EmcController:
    ctl = dataclasses.replace(cfg.gnc.control, limit_total_tilt=limit_total_tilt,
                              max_tilt_error_deg=max_tilt_error_deg)
    return EmcController(ctl, cfg.vehicle, cfg.environment.gravity_m_s2, cfg.gnc.timing.control_dt_s)


def _omega(rng: np.random.Generator, w_hover: float) -> np.ndarray:
    return w_hover * rng.uniform(0.0, 1.8, 4) * rng.choice([1.0, 0.0], 4, p=[0.95, 0.05])


# ------------------------------------------------------------------------------------ EMC
@pytest.mark.parametrize(("limit_total_tilt", "max_tilt_error_deg"),
                         [(True, 8.0), (False, None), (True, None)])
def test_emc_step_equals_former_python_step(cfg, limit_total_tilt, max_tilt_error_deg):
    ctrl = _emc(cfg, limit_total_tilt, max_tilt_error_deg)
    old = ref_gnc.Emc(ctrl)
    rng = np.random.default_rng(41)
    n_sat = n_lim = 0
    for k in range(N):
        scale = (3.0, 1.0, 0.02, 0.02)[k % 4]   # far outside the envelope … close to the reference
        nav = _nav(rng, scale)
        ref = _ref(rng, nav, scale)
        omega = _omega(rng, ctrl.w_hover)
        ctrl.omega_model = omega.copy()
        old.omega_model = omega.tolist()
        sat0, old_sat0 = ctrl.saturated_steps, old.saturated_steps
        cmd, emc = ctrl.update(nav, ref)
        target, normalized, (a, u_z, tilt, u_psi), limited = old.step(nav, ref)
        assert cmd.speed_rad_s.tolist() == target and cmd.normalized.tolist() == normalized
        assert ctrl.omega_model.tolist() == old.omega_model
        assert ctrl._omega_before.tolist() == omega.tolist()
        assert (emc.thrust_accel_m_s2, emc.u_z_m_s2, emc.u_tilt_1_s2, emc.u_yaw_rad_s2) == (a, u_z, tilt,
                                                                                            u_psi)
        assert ctrl.horizontal.tilt_limited == limited
        assert ctrl.saturated_steps - sat0 == old.saturated_steps - old_sat0
        n_sat += ctrl.saturated_steps - sat0
        n_lim += limited
    assert N // 20 < n_sat < N - N // 20       # saturated and free dispatches both exercised
    if limit_total_tilt or max_tilt_error_deg is not None:
        assert N // 20 < n_lim < N - N // 20   # and the tilt bound


def test_horizontal_law_equals_former_command(cfg):
    c = cfg.gnc.control
    rng = np.random.default_rng(42)
    for limit, dq in ((True, math.radians(8.0)), (False, None), (True, None)):
        law = HorizontalLaw(c.horizontal_eigenvalues, math.radians(c.max_tilt_deg), limit, dq)
        for _ in range(N // 3):
            nav = _nav(rng, 2.0)
            ref = _ref(rng, nav, 2.0)
            a, T = float(rng.uniform(3.0, 20.0)), 0.02
            out = law.command(ref, nav, a, T)
            assert (out, law.tilt_limited) == ref_gnc.horizontal_command(law, ref, nav, a, T)


def test_emc_non_finite_estimate_raises_and_keeps_the_model(cfg):
    ctrl = EmcController.from_config(cfg)
    rng = np.random.default_rng(43)
    nav = _nav(rng)
    ref = _ref(rng, nav)
    ctrl.omega_model = np.full(4, ctrl.w_hover)
    before = ctrl.omega_model
    for bad in ({"position_m": (0.0, 0.0, math.nan)}, {"yaw_rad": math.inf},
                {"angular_velocity_rad_s": (math.nan, 0.0, 0.0)}):
        with pytest.raises(ValueError, match=r"finite|math domain"):   # (Python: math.remainder raises)
            ctrl.update(dataclasses.replace(nav, **bad), ref)
        assert ctrl.omega_model is before and ctrl.saturated_steps == 0


# ------------------------------------------------------------------------------------ PID
def test_pid_steps_equal_former_python_steps(cfg):
    """A sequence of steps (the loop state carries over), with saturated stretches freezing the rate
    integrator, against the former code."""
    ctrl = PidController.from_config(cfg)
    old = ref_gnc.Pid(ctrl)
    rng = np.random.default_rng(44)
    nav = _nav(rng)
    n_sat = 0
    for k in range(N):
        if k % 50 == 0:   # a new flight state now and then; small steps in between
            nav = _nav(rng, scale=3.0 if k % 100 == 0 else 1.0)
            omega = _omega(rng, ctrl.w_hover)
            ctrl.omega_model = omega.copy()
            old.omega_model = omega.tolist()
        nav = dataclasses.replace(nav, stamp_ns=nav.stamp_ns + 20_000_000,
                                  angular_velocity_rad_s=tuple((np.array(nav.angular_velocity_rad_s)
                                                                + rng.normal(0.0, 0.05, 3)).tolist()))
        ref = _ref(rng, nav, scale=3.0 if k % 100 < 10 else 0.5)
        sat0 = ctrl.saturated_steps
        cmd, emc = ctrl.update(nav, ref)
        target, normalized, (a, u_z, tilt, u_psi) = old.step(nav, ref)
        assert cmd.speed_rad_s.tolist() == target and cmd.normalized.tolist() == normalized
        assert ctrl.omega_model.tolist() == old.omega_model
        assert (emc.thrust_accel_m_s2, emc.u_z_m_s2, emc.u_tilt_1_s2, emc.u_yaw_rad_s2) == (a, u_z, tilt,
                                                                                            u_psi)
        assert (ctrl.i_vel, ctrl.i_rate, ctrl.d_rate) == (old.i_vel, old.i_rate, old.d_rate)
        assert ctrl.saturated_steps == old.saturated_steps
        n_sat += ctrl.saturated_steps - sat0
    assert N // 50 < n_sat < N - N // 20
    ctrl.reset()
    assert ctrl.i_vel == ctrl.i_rate == ctrl.d_rate == [0.0, 0.0, 0.0]


def test_attitude_kernels_equal_former_functions():
    rng = np.random.default_rng(45)
    for _ in range(N):
        z = rng.standard_normal(3)
        z /= np.linalg.norm(z)
        yaw = float(rng.uniform(-4.0, 4.0))
        z_d = tuple(z.tolist())
        assert attitude_from_thrust(z_d, yaw) == ref_gnc.attitude_from_thrust(z_d, yaw)
        q, qd = (tuple((v / np.linalg.norm(v)).tolist()) for v in rng.standard_normal((2, 4)))
        w = float(rng.choice([0.0, 0.3, 1.0]))
        assert attitude_error(q, qd, w) == ref_gnc.attitude_error(q, qd, w)
        assert attitude_error(q, (-q[0], -q[1], -q[2], -q[3]), w) == ref_gnc.attitude_error(
            q, (-q[0], -q[1], -q[2], -q[3]), w)   # thrust axis opposite: the q_red = q_d branch


# ------------------------------------------------------------------------------------ dispatch
def test_dispatcher_kernel_equals_former_float_path(cfg):
    d = Dispatcher(cfg.vehicle)
    rng = np.random.default_rng(46)
    hover = cfg.vehicle.mass_kg * cfg.environment.gravity_m_s2
    branches = set()
    for _ in range(N):
        thrust = hover * float(rng.choice([rng.uniform(0.0, 2.5), -0.1, 50.0]))
        tau = (rng.standard_normal(3) * np.array([0.5, 0.5, 0.05]) * rng.uniform(0.0, 4.0)).tolist()
        f, sat = d.thrust_list(thrust, *tau)
        f_old, sat_old = ref_gnc.thrust_list(d, thrust, *tau)
        assert (f, sat) == (f_old, sat_old)
        branches.add((sat, bool(np.isclose(max(f) - min(f), d.f_max_N - d.f_min_N))))  # roll/pitch scaled
    assert branches == {(False, False), (True, False), (True, True)}


# ------------------------------------------------------------------------------------ guidance
def test_vertical_profile_kernel_equals_former_evaluate():
    rng = np.random.default_rng(47)
    for _ in range(N // 10):
        p = plan_minimum_time(float(rng.uniform(0.0, 50.0)), float(rng.normal(0.0, 10.0)),
                              float(rng.normal(0.0, 2.0)), float(rng.normal(0.0, 10.0)),
                              float(rng.uniform(0.5, 3.0)), float(rng.uniform(0.5, 3.0)))
        ts = [p.t0 - 1.0, p.t0, p.t0 + p.duration, p.t0 + p.duration + 1.0]
        t = p.t0
        for s in p.segments:   # segment boundaries, from both sides
            t += s.duration
            ts += [t, math.nextafter(t, -math.inf), math.nextafter(t, math.inf)]
        ts += rng.uniform(p.t0 - 0.5, p.t0 + p.duration + 0.5, 20).tolist()
        for t in ts:
            assert p.evaluate(t) == ref_gnc.profile_evaluate(p, t), t


def test_manoeuvre_powers_are_numpys():
    """τ² … τ⁷ as the former code formed them with numpy (0-d): the kernel's evaluation equals the
    former float evaluation with numpy's powers to 1e-12 (numpy 2.4's scalar power rounds differently
    from the kernel's in the last bit; the batch == graph identity does not depend on it)."""
    rng = np.random.default_rng(48)
    for _ in range(N // 10):
        x0 = [tuple(rng.standard_normal(4).tolist()) for _ in range(2)]
        m = PolynomialManoeuvre.plan(3.0, x0, tuple(rng.uniform(-40.0, 40.0, 2).tolist()),
                                     float(rng.uniform(2.0, 20.0)))
        for t in rng.uniform(2.9, 3.0 + 1.1 * m.t_m, 20).tolist():
            tau = min(max(t - m.t0, 0.0), m.t_m)
            ta = np.asarray(tau, dtype=float)
            tp = [tau] + [float(ta ** k) for k in range(2, 8)]
            out = m.evaluate(t)
            if t - m.t0 >= m.t_m:
                continue
            for k in range(2):
                (w0, q0, v0, p0), (a0, a1, a2, a3) = m.x0[k], m.coeffs[k]
                t1, t2, t3, t4, t5, t6, t7 = tp
                u = a0 + a1 * t1 + a2 * t2 + a3 * t3
                x = (p0 + v0 * t1 + q0 * t2 / 2 + w0 * t3 / 6 + a0 * t4 / 24 + a1 * t5 / 120 + a2 * t6 / 360
                     + a3 * t7 / 840)
                assert (out[k, 0], out[k, 4]) == pytest.approx((u, x), rel=1e-12, abs=1e-12)


def test_guidance_reference_phases(cfg):
    """The reference kernel's phases follow the plans' end times exactly (``t < t0 + duration``)."""
    from borea_sim.stack import build_guidance

    g = build_guidance(cfg)
    nav = NavEstimate(0, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0), (0.0, 0.0),
                      (0.0, 0.0), 0.0, 0.0, 0.0, (1.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), True)
    g.set_target((10.0, -5.0, 3.0))
    r = g.update(0, nav)
    assert (r.phase_vertical, r.phase_horizontal) == (PHASE_MANOEUVRE, PHASE_MANOEUVRE)
    v_end = g._vertical.t0 + g._vertical.duration
    h_end = g._h.manoeuvre.t0 + g._h.manoeuvre.t_m
    for t in sorted({v_end, h_end, math.nextafter(v_end, 0.0), math.nextafter(h_end, 0.0)}):
        stamp = math.ceil(t * 1e9)
        r = g.update(stamp, nav)
        tt = stamp * 1e-9
        assert r.phase_vertical == (PHASE_MANOEUVRE if tt < v_end else PHASE_HOLD)
        assert r.phase_horizontal == (PHASE_MANOEUVRE if tt < h_end else PHASE_HOLD)
        z, vz, az = ref_gnc.profile_evaluate(g._vertical, tt)
        assert (r.position_m[2], r.velocity_m_s[2], r.acceleration_m_s2[2]) == (z, vz, az)
    r = g.update(round((max(v_end, h_end) + 1.0) * 1e9), nav)
    assert r.position_m == (10.0, -5.0, 3.0) and r.velocity_m_s == (0.0, 0.0, 0.0)


# ------------------------------------------------------------------------------------ kernel cache
def test_cache_stamp_covers_the_kernels_callees(tmp_path):
    """A kernel's cache is invalidated by an edit of a callee in another module (numba alone keys on the
    kernel's own file: the EMC step kept an edited horizontal law's old code): its stamp carries the
    package's source digest, which any edit changes."""
    from pathlib import Path

    from borea_sim._compiled.jit import MODE, source_digest

    (tmp_path / "sub").mkdir()
    (tmp_path / "a.py").write_text("from borea_sim._compiled.jit import njit\n")
    (tmp_path / "sub" / "b.py").write_text("X = 1\n")
    d0 = source_digest(Path(tmp_path))
    (tmp_path / "sub" / "b.py").write_text("X = 2\n")
    assert source_digest(Path(tmp_path)) != d0
    if MODE == "jit":
        from borea_sim._compiled.jit_cache import package_stamp
        from borea_sim.control.emc import emc_step

        assert package_stamp() == source_digest()
        assert emc_step._cache._impl._locator.get_source_stamp()[1] == package_stamp()


# ------------------------------------------------------------------------------------ flight log
def test_flight_log_rows_hold_each_quantity_under_its_column_name():
    """The row kernel against the log's meaning column by column (an oracle keyed by name, not by the
    layout), from a :class:`Truth` (the node graph's path) and from the packed row (the batch's)."""
    from borea_sim.maths.frames import quat_to_euler123
    from borea_sim.maths.kinematics import tilt_from_euler
    from borea_sim.mission.flight_log import COLUMNS, FlightLog
    from borea_sim.plant.dynamics import Plant
    from borea_sim.signals import TRUTH_ROW, RotorCommand

    rng = np.random.default_rng(49)
    a, b = FlightLog(4), FlightLog(4)   # grows past 4 rows
    want: list[dict[str, float]] = []
    for k in range(N // 100 + 10):
        nav = _nav(rng, 2.0)
        ref = _ref(rng, nav, 2.0)
        row = rng.standard_normal(TRUTH_ROW.size) * 5.0
        row[TRUTH_ROW.slice("quat_LB")] = _nav(rng).orientation_wxyz
        row[TRUTH_ROW.on_ground] = float(k % 2)
        row.flags.writeable = False   # as Plant.advance returns it
        truth = Plant.truth_of_row(nav.stamp_ns, row)
        cmd = RotorCommand(nav.stamp_ns, rng.uniform(0, 900, 4), rng.uniform(0, 1, 4), True)
        a.record(truth, ref, nav, cmd)
        b.record_packed(nav.stamp_ns, row, ref, nav, cmd)
        phi, theta, psi = quat_to_euler123(truth.quat_LB)
        w: dict[str, float] = {"t": nav.stamp_ns * 1e-9, "roll": phi, "pitch": theta, "yaw": psi,
                               "on_ground": float(truth.on_ground), "phase_h": ref.phase_horizontal,
                               "phase_v": ref.phase_vertical}
        w.update(zip(("tilt_x", "tilt_y"), tilt_from_euler(phi, theta), strict=True))
        est_euler = quat_to_euler123(nav.orientation_wxyz)
        w.update(zip(("roll_est", "pitch_est", "yaw_est"), est_euler, strict=True))
        for names, values in ((("x", "y", "z"), truth.position_L), (("vx", "vy", "vz"), truth.velocity_L),
                              (("qw", "qx", "qy", "qz"), truth.quat_LB), (("p", "q", "r"), truth.omega_B),
                              (("f1", "f2", "f3", "f4"), truth.rotor_thrust),
                              (("w1", "w2", "w3", "w4"), truth.rotor_speed),
                              (("cmd1", "cmd2", "cmd3", "cmd4"), cmd.normalized),
                              (("wind_x", "wind_y", "wind_z"), truth.wind_L),
                              (("x_ref", "y_ref", "z_ref"), ref.position_m),
                              (("vx_ref", "vy_ref", "vz_ref"), ref.velocity_m_s),
                              (("ax_ref", "ay_ref", "az_ref"), ref.acceleration_m_s2),
                              (("jx_ref", "jy_ref"), ref.jerk_m_s3[:2]),
                              (("snap_x_ref", "snap_y_ref"), ref.snap_m_s4[:2]),
                              (("x_est", "y_est", "z_est"), nav.position_m),
                              (("vx_est", "vy_est", "vz_est"), nav.velocity_m_s),
                              (("dx_est", "dy_est", "dz_est"), nav.accel_disturbance_m_s2),
                              (("tilt_x_est", "tilt_y_est"), nav.tilt),
                              (("ex_model", "ey_model", "ez_model"), nav.model_error_m)):
            w.update(zip(names, (float(v) for v in values), strict=True))
        want.append(w)
    assert a.n == b.n == len(want) and a.rows().tolist() == b.rows().tolist()
    for name in want[0]:
        assert a.column(name).tolist() == [w[name] for w in want], name
    assert sorted(want[0]) == sorted(COLUMNS)  # every column is checked


def test_wind_envelope_kernel_equals_former_monitor(cfg):
    from borea_sim.guidance.wind_monitor import WindEnvelopeMonitor

    p = dataclasses.replace(cfg.gnc.guidance.wind_envelope, hold_s=0.5)
    rng = np.random.default_rng(50)
    seen = set()
    for _ in range(20):
        new = WindEnvelopeMonitor(p, cfg.environment.gravity_m_s2, 0.02, cfg.gnc.control.max_tilt_deg)
        old = ref_gnc.EnvelopeMonitor(new)
        wind = rng.uniform(0.0, 30.0)
        for k in range(400):
            nav = _nav(rng)
            d = (-wind * 0.35 + rng.normal(0.0, 0.5), rng.normal(0.0, 0.5), 0.0)
            nav = dataclasses.replace(nav, accel_disturbance_m_s2=d, valid=k % 97 != 5)
            flying, err = k % 350 != 3, float(rng.uniform(0.0, 12.0))
            assert new.update(nav, flying, err) == old.update(nav, flying, err)
            assert (new.ratio, new.status, new._above_s) == (old.ratio, old.status, old._above_s)
            seen.add(new.status)
    assert seen == {ENVELOPE_OK, ENVELOPE_TILT_LIMITED, ENVELOPE_EXCEEDED}
