"""Navigation (section 5): sensor fusion around the EMC state predictors (23)–(26).

Fusion design (the paper leaves it open; the derivation and the alternatives are in ``docs/gnc.md``):

* **Attitude** — the IMU is integrated at its own rate by the attitude filter (:mod:`ahrs`), corrected
  by the accelerometer (gravity direction after removing the translational acceleration estimated by
  the position predictors) and, at its lower rate, by the magnetometer (heading only). Its tilt
  ``q = (sin φ cos θ, sin θ)`` and the gyro rate through (14) are the measurements of the attitude
  predictors (25), which estimate the angular disturbances ``x_q, y_q``; the spin channel uses the same
  predictor on ``(ψ, ψ̇)``.
* **Position** — GNSS positions (converted from WGS-84 to L about the home) and, near the ground, the
  ultrasound altitude (beam geometry with the estimated tilt) are the measurements of the position
  predictors (24) (vertical, driven by ``u_z``) and (26) (per horizontal axis, driven by ``α q`` with
  the attitude filter's tilt ``q``). They
  are slower than control and late: every measurement is applied at its time of validity by the
  predictors' rewind–replay, with gains of the lifted (measurement-rate) eigenvalue design. When both
  GNSS and ultrasound altitude are valid at the same instant they are fused by inverse variance.

Call order per control step ``i``: :meth:`Navigation.ingest` for every sample delivered since the last
step, :meth:`update` (propagates the predictors with the command of step ``i−1``, then forms the model
errors of step ``i``) and, once control has run, :meth:`set_command` with the command of step ``i``.

Implementation: the whole state (attitude filter, the three attitude and three position predictors, the
accelerometer disturbance channel) is two flat arrays, ``float64`` and ``int64``, the predictors' and the
filter's own arrays being views into them. A control step is one call of the numba kernel
:func:`nav_update` (propagation, attitude step, estimate); Python handles the rare parts (first
attitude, position measurements: their bookkeeping is dicts and lists) with the same kernels of
:mod:`ahrs`, :mod:`attitude_predictor` and :mod:`position_predictor`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from borea_sim._compiled.jit import njit
from borea_sim._compiled.pymath import remainder_port
from borea_sim.design.bandwidth import (
    PredictorDesign,
    VelocityAidedDesign,
    aided_gains,
    design_for_fix,
    velocity_aided_design,
)
from borea_sim.gnc_params import NavigationParams, TimingParams
from borea_sim.layout import Layout
from borea_sim.maths import kinematics as _fl
from borea_sim.maths.frames import local_to_paper_xy, paper_xy_to_local
from borea_sim.maths.geodesy import LocalTangentPlane, _home, geodetic_to_ecef
from borea_sim.maths.pole_placement import attitude_predictor_gains, lifted_predictor_gains
from borea_sim.navigation.ahrs import (
    AHRS,
    Ahrs,
    _rot,
    ahrs_correct,
    ahrs_euler,
    ahrs_propagate,
    ahrs_set_aided,
    ahrs_set_mag_bias,
)
from borea_sim.navigation.attitude_predictor import (
    ATT,
    AttitudePredictor,
    attitude_measure,
    attitude_propagate,
    attitude_reset,
)
from borea_sim.navigation.initialisation import below_minimum_height, fuse_heights, initial_attitude
from borea_sim.navigation.position_predictor import (
    POS,
    PositionPredictor,
    position_measure,
    position_propagate,
    position_reset,
    position_sizes,
    velocity_measure,
)
from borea_sim.signals import (
    EmcCommand,
    GpsSample,
    GpsVelocitySample,
    ImuSample,
    MagSample,
    NavEstimate,
    RangeSample,
    SensorSample,
)

__all__ = ["Navigation", "nav_attitude", "nav_command", "nav_output", "nav_update"]

_MIN_VARIANCE = 1e-8  # m², floor for inverse-variance weights (ideal sensors report 0)

# ---------------------------------------------------------------------------- state layout
#: The navigation's float64 state: the attitude filter, the attitude predictors (tilt x, tilt y, spin), the
#: navigation's own values, then (from ``NAV.size`` on) the position predictors (vertical, paper x, paper y;
#: position_sizes(history) each). Its own values: the low-passed raw accelerometer disturbance (paper x,
#: paper y, vertical) and its high-frequency part (added to the estimated disturbance), the mean
#: bias-corrected body rate of the step, the unwrapped yaw (continuous across ±π), the attitude filter's
#: tilt of the last step (input α q of (26)) and 1 once it holds one, the gain of the disturbance
#: channel's low-pass, the control step ``T`` (s), gravity (m/s²), the mean specific force of the step (B),
#: the command of the last step (a, u_z, u_tilt x, u_tilt y, u_yaw; set_command), its model acceleration
#: a q̂ (paper x, paper y) and u_z (the disturbance channel's), the specific force integrated in L,
#: Σ (R̂ f̄_B − g e3) T (velocity-aided attitude), and a ring of VR_N rows (tick, that integral at the end
#: of the tick): the integral at past ticks.
VR_N = 32  # 0.64 s of ticks: a fix interval (velocity_aiding_max_interval_s) plus its latency
NAV = Layout("NavigationState", ahrs=AHRS.size, tilt_x=ATT.size, tilt_y=ATT.size, spin=ATT.size, d_raw=3,
             d_fast=3, gyro=3, yaw=1, tilt_m=2, has_tilt_m=1, lp=1, T=1, g=1, acc=3, cmd=5, a_model=3,
             v_ins=3, v_ring=4 * VR_N)
_TILT = (NAV.tilt_x, NAV.tilt_y)
#: The navigation's int64 state: tick, last IMU stamp and whether there is one, then (from ``NAV_I.size``
#: on) the position predictors.
NAV_I = Layout("NavigationTicks", tick=1, last=1, has_last=1)
#: The estimate written by nav_output (the fields of NavEstimate).
OUT = Layout("NavOutput", pos=3, vel=3, dist=3, tilt=2, tilt_rate=2, tilt_dist=2, yaw=1, yaw_rate=1,
             yaw_dist=1, quat=4, gyro=3)
_OUT_VECTORS = tuple(OUT.slice(n) for n in ("pos", "vel", "dist", "tilt", "tilt_rate", "tilt_dist", "quat",
                                             "gyro"))
#: The alignment's sums at rest: accelerometer samples and their sum, magnetometer samples and their sum.
_ALIGN = Layout("AlignmentSums", n_acc=1, acc=3, n_mag=1, mag=3)
# return codes of nav_update / nav_attitude
NAV_DONE = 0
NAV_NO_ATTITUDE = 1   # the attitude filter is not initialised: the caller initialises it, or waits


@njit
def _pos_sizes(X: NDArray[np.float64], I: NDArray[np.int64]) -> tuple[int, int]:
    """Lengths of one position predictor's float64 and int64 state: predictor ``k`` (0 vertical, 1 paper x,
    2 paper y) is ``X[NAV.size + k nf : NAV.size + (k+1) nf]``,
    ``I[NAV_I.size + k ni : NAV_I.size + (k+1) ni]``."""
    return (X.size - NAV.size) // 3, (I.size - NAV_I.size) // 3


@njit
def _propagate(X: NDArray[np.float64], I: NDArray[np.int64]) -> None:
    """Predictors (24)–(26) one step ahead with the command of the current step (``X[NAV.cmd:]``)."""
    u = NAV.cmd
    thrust, u_z, u_tx, u_ty, u_yaw = X[u], X[u + 1], X[u + 2], X[u + 3], X[u + 4]
    T = X[NAV.T]
    T2 = T * T
    alpha = thrust * T2
    nf, ni = _pos_sizes(X, I)
    position_propagate(X[NAV.size:NAV.size + nf], I[NAV_I.size:NAV_I.size + ni], u_z * T2)
    for k in range(2):
        # the input α q of (26) from the measured tilt, not the predictor (25)'s state: (25) is slow
        # (4-6 rad/s, robustness of the tilt loop, docs/gnc.md R5) and lags the tilt under model error
        tilt = X[_TILT[k]:_TILT[k] + ATT.size]
        q = tilt[ATT.q] if X[NAV.has_tilt_m] == 0.0 else X[NAV.tilt_m + k]
        a = NAV.size + (k + 1) * nf
        c = NAV_I.size + (k + 1) * ni
        position_propagate(X[a:a + nf], I[c:c + ni], alpha * q)
        attitude_propagate(tilt, (u_tx if k == 0 else u_ty) * T2)
    attitude_propagate(X[NAV.spin:NAV.spin + ATT.size], u_yaw * T2)
    I[NAV_I.tick] += 1


@njit
def nav_attitude(X: NDArray[np.float64], I: NDArray[np.int64], imu: NDArray[np.float64],
                 stamps: NDArray[np.int64], n: int, mag: NDArray[np.float64], has_mag: bool, first: bool,
                 started: bool) -> None:
    """The attitude step of a control step with ``n`` IMU samples (``imu[6k:6k+6]`` specific force and
    rate of sample ``k``, stamped ``stamps[k]``; mean specific force in ``X[NAV.acc:]``): attitude filter
    correction and propagation, accelerometer disturbance channel, and the measurements of the attitude
    predictors (25) (tilt (10), tilt rate (14), yaw and yaw rate (5)).

    The accelerometer correction is the velocity-aided one while fresh, else gated to near-hover on the
    estimated horizontal acceleration (:func:`ahrs_correct`); the specific force of the step is added to
    the integral the velocity aiding compares with GNSS (:func:`_integrate_specific_force`).
    ``first``: the filter has just been initialised; the attitude
    predictors start at the measured attitude.
    """
    T = X[NAV.T]
    ahrs = X[NAV.ahrs:NAV.ahrs + AHRS.size]
    tx = X[_TILT[0]:_TILT[0] + ATT.size]
    ty = X[_TILT[1]:_TILT[1] + ATT.size]
    spin = X[NAV.spin:NAV.spin + ATT.size]
    nf, _ = _pos_sizes(X, I)
    xz = X[NAV.size:NAV.size + nf]
    xh0 = X[NAV.size + nf:NAV.size + 2 * nf]
    xh1 = X[NAV.size + 2 * nf:NAV.size + 3 * nf]
    thrust, u_z = X[NAV.cmd], X[NAV.cmd + 1]
    # translational acceleration estimate in L (command + disturbance), for the attitude filter
    T2 = T * T
    ax = thrust * tx[ATT.q] + xh0[POS.d] / T2
    ay = thrust * ty[ATT.q] + xh1[POS.d] / T2
    az = u_z + xz[POS.d] / T2
    lx, ly = paper_xy_to_local(ax, ay)
    lz = az
    acc_x, acc_y, acc_z = X[NAV.acc], X[NAV.acc + 1], X[NAV.acc + 2]
    ahrs_correct(ahrs, acc_x, acc_y, acc_z, lx, ly, lz, has_mag, mag[0], mag[1], mag[2])
    at_rest = thrust == 0.0  # rotors idle: resting on the ground
    dts = np.empty(n)
    last = I[NAV_I.last]
    has_last = I[NAV_I.has_last] != 0
    for k in range(n):
        s = stamps[k]
        dts[k] = T / n if not has_last or s <= last else (s - last) * 1e-9
        last = s
        has_last = True
    I[NAV_I.last] = last
    I[NAV_I.has_last] = 1
    row = imu.size // n  # 6: specific force, then rate
    sx, sy, sz, _, _, _ = ahrs_propagate(ahrs, imu, row // 2, row, dts, n, at_rest)
    w = (sx / n, sy / n, sz / n)
    X[NAV.gyro] = w[0]
    X[NAV.gyro + 1] = w[1]
    X[NAV.gyro + 2] = w[2]
    if started:
        _accel_disturbance(X, acc_x, acc_y, acc_z, X[NAV.a_model], X[NAV.a_model + 1], X[NAV.a_model + 2])
    _integrate_specific_force(X, I[NAV_I.tick], acc_x, acc_y, acc_z)
    phi, theta, psi = ahrs_euler(ahrs)
    qx, qy = _fl.tilt_from_euler(phi, theta)  # eq. (10)
    Wx, Wy = _fl.tilt_rate_from_body_rate(phi, theta, psi, w)  # eq. (14)
    if first:  # the attitude predictors start at the measured attitude, at rest
        attitude_reset(tx, qx, 0.0, 0.0)
        attitude_reset(ty, qy, 0.0, 0.0)
        attitude_reset(spin, psi, 0.0, 0.0)
        X[NAV.yaw] = psi
    X[NAV.tilt_m] = qx
    X[NAV.tilt_m + 1] = qy
    X[NAV.has_tilt_m] = 1.0
    attitude_measure(tx, qx, Wx * T)
    attitude_measure(ty, qy, Wy * T)
    # spin: keep ψ continuous across ±π so the predictor never sees a 2π jump
    dpsi = remainder_port(psi - X[NAV.yaw], 2.0 * math.pi)
    X[NAV.yaw] += dpsi
    attitude_measure(spin, X[NAV.yaw], _fl.euler_rates_of(theta, psi, w[0], w[1], w[2])[2] * T)  # eq. (5)


@njit
def _integrate_specific_force(X: NDArray[np.float64], tick: int, ax: float, ay: float, az: float) -> None:
    """Add the step's ``(R̂ f̄_B − g e3) T`` to the integral ``X[NAV.v_ins:]`` and keep it as the value at
    ``tick`` in the ring (the velocity the IMU alone says was gained; docs/gnc.md, velocity aiding)."""
    q = NAV.ahrs + AHRS.q
    R = _rot((X[q], X[q + 1], X[q + 2], X[q + 3]))
    T = X[NAV.T]
    X[NAV.v_ins] += (R[0][0] * ax + R[0][1] * ay + R[0][2] * az) * T
    X[NAV.v_ins + 1] += (R[1][0] * ax + R[1][1] * ay + R[1][2] * az) * T
    X[NAV.v_ins + 2] += (R[2][0] * ax + R[2][1] * ay + R[2][2] * az - X[NAV.g]) * T
    r = NAV.v_ring + 4 * (tick % VR_N)
    X[r] = tick
    X[r + 1] = X[NAV.v_ins]
    X[r + 2] = X[NAV.v_ins + 1]
    X[r + 3] = X[NAV.v_ins + 2]


@njit
def _accel_disturbance(X: NDArray[np.float64], ax: float, ay: float, az: float, am_x: float, am_y: float,
                       am_z: float) -> None:
    """High-pass accelerometer disturbance: measured minus model acceleration ``a_model`` of the last step.

    ``r = (R̂ f̄_B − g e3) − a_model``; its low-frequency part (including accelerometer bias, which
    the GNSS-driven disturbance states already carry unbiased) is removed by a first-order
    complementary split with crossover ``accel_disturbance_crossover_s``. A tilt error enters both
    ``R̂ f̄_B`` and ``a q̂`` with the same sign and cancels.
    """
    q = NAV.ahrs + AHRS.q
    R = _rot((X[q], X[q + 1], X[q + 2], X[q + 3]))
    aL0 = R[0][0] * ax + R[0][1] * ay + R[0][2] * az
    aL1 = R[1][0] * ax + R[1][1] * ay + R[1][2] * az
    aL2 = R[2][0] * ax + R[2][1] * ay + R[2][2] * az - X[NAV.g]
    px, py = local_to_paper_xy(aL0, aL1)
    meas = (px, py, aL2)  # paper x, paper y, vertical
    a_model = (am_x, am_y, am_z)
    k = X[NAV.lp]
    for i in range(3):
        r = meas[i] - a_model[i]
        X[NAV.d_raw + i] += k * (r - X[NAV.d_raw + i])
        X[NAV.d_fast + i] = r - X[NAV.d_raw + i]


@njit
def nav_output(X: NDArray[np.float64], I: NDArray[np.int64], out: NDArray[np.float64]) -> None:
    """The estimate in physical units (layout :data:`OUT`; paper axes → L by the inverse of eq. (11))."""
    T = X[NAV.T]
    nf, _ = _pos_sizes(X, I)
    s = X[NAV.size:NAV.size + nf]
    hx = X[NAV.size + nf:NAV.size + 2 * nf]
    hy = X[NAV.size + 2 * nf:NAV.size + 3 * nf]
    out[OUT.pos], out[OUT.pos + 1] = paper_xy_to_local(hx[POS.z], hy[POS.z])
    out[OUT.pos + 2] = s[POS.z]
    out[OUT.vel], out[OUT.vel + 1] = paper_xy_to_local(hx[POS.v] / T, hy[POS.v] / T)
    out[OUT.vel + 2] = s[POS.v] / T
    # the predictors' disturbance plus its high-frequency part, both turned into L (a + (−b) is a − b)
    dx, dy = paper_xy_to_local(hx[POS.d] / (T * T), hy[POS.d] / (T * T))
    fx, fy = paper_xy_to_local(X[NAV.d_fast], X[NAV.d_fast + 1])
    out[OUT.dist] = dx + fx
    out[OUT.dist + 1] = dy + fy
    out[OUT.dist + 2] = s[POS.d] / (T * T) + X[NAV.d_fast + 2]
    for k in range(2):
        o = _TILT[k]
        out[OUT.tilt + k] = X[o + ATT.q]
        out[OUT.tilt_rate + k] = X[o + ATT.w] / T
        out[OUT.tilt_dist + k] = X[o + ATT.d] / (T * T)
    out[OUT.yaw] = X[NAV.spin + ATT.q]
    out[OUT.yaw_rate] = X[NAV.spin + ATT.w] / T
    out[OUT.yaw_dist] = X[NAV.spin + ATT.d] / (T * T)
    for k in range(4):
        out[OUT.quat + k] = X[NAV.ahrs + AHRS.q + k]
    for k in range(3):
        out[OUT.gyro + k] = X[NAV.gyro + k]


@njit
def nav_command(X: NDArray[np.float64], thrust: float, u_z: float, u_tx: float, u_ty: float,
                u_yaw: float) -> None:
    """The command of the current step (:meth:`Navigation.set_command`) and its model acceleration
    ``(a q̂_x, a q̂_y, u_z)`` with the tilt predictors' estimate now."""
    X[NAV.cmd] = thrust
    X[NAV.cmd + 1] = u_z
    X[NAV.cmd + 2] = u_tx
    X[NAV.cmd + 3] = u_ty
    X[NAV.cmd + 4] = u_yaw
    X[NAV.a_model] = thrust * X[_TILT[0] + ATT.q]
    X[NAV.a_model + 1] = thrust * X[_TILT[1] + ATT.q]
    X[NAV.a_model + 2] = u_z


@njit
def nav_update(X: NDArray[np.float64], I: NDArray[np.int64], tick: int, started: bool,
               position_initialised: bool, imu: NDArray[np.float64], stamps: NDArray[np.int64], n: int,
               mag: NDArray[np.float64], has_mag: bool, first: bool, out: NDArray[np.float64]) -> int:
    """One control step up to the position measurements (:meth:`Navigation.update`): propagate the
    predictors to ``tick`` with the command of the last step, hold the position predictors until the
    first fix, the attitude step (:func:`nav_attitude`) and the estimate (:func:`nav_output`).

    Returns ``NAV_DONE``, or ``NAV_NO_ATTITUDE`` (the filter is not initialised: the attitude step is left
    to the caller, the mean specific force in ``X[NAV.acc:]``). ``first`` is passed on to
    :func:`nav_attitude` (the caller's ``False``: an argument, not a constant here, see
    :mod:`position_predictor` on literals).
    """
    if started:
        while I[NAV_I.tick] < tick:
            _propagate(X, I)
    else:
        I[NAV_I.tick] = tick
    if not position_initialised:
        nf, ni = _pos_sizes(X, I)
        for k in range(3):  # held (at O) until the first fix initialises them
            a = NAV.size + k * nf
            c = NAV_I.size + k * ni
            position_reset(X[a:a + nf], I[c:c + ni], 0.0, 0.0, 0.0, tick)
    if n > 0:
        # mean specific force, summed in sample order (as numpy's sum over axis 0 does)
        ax, ay, az = imu[0], imu[1], imu[2]
        for k in range(1, n):
            ax += imu[6 * k]
            ay += imu[6 * k + 1]
            az += imu[6 * k + 2]
        X[NAV.acc] = ax / n
        X[NAV.acc + 1] = ay / n
        X[NAV.acc + 2] = az / n
        if X[NAV.ahrs + AHRS.init] == 0.0:
            return NAV_NO_ATTITUDE
        nav_attitude(X, I, imu, stamps, n, mag, has_mag, first, started)
    nav_output(X, I, out)
    return NAV_DONE


@dataclass
class _PositionFix:
    gps: tuple[float, float, float, float] | None = None   # paper x, paper y, z, var_z
    h_std: float = 0.0  # reported horizontal σ of the fix (m)
    alt: list[tuple[float, float]] = field(default_factory=list)  # (z, var) from the ultrasound


_concatenate, _array, _F64, _I64 = np.concatenate, np.array, np.float64, np.int64
_NO_MAG = np.zeros(3)
_NO_IMU = np.zeros(0)
_NO_STAMPS = np.zeros(0, dtype=np.int64)


class Navigation:
    """The navigation unit of one vehicle."""

    def __init__(self, params: NavigationParams, timing: TimingParams, gravity_m_s2: float,
                 home: tuple[float, float, float], mag_declination_rad: float) -> None:
        self.params = params
        self.T = timing.control_dt_s
        self.dt_ns = timing.control_dt_ns
        ratio = params.position_measurement_period_s / timing.control_dt_s
        n = round(ratio)
        if n < 1 or abs(ratio - n) > 1e-9:
            raise ValueError("position_measurement_period_s must be a multiple of control_dt_s")
        hist = max(8, math.ceil(params.max_latency_s / timing.control_dt_s) + 2)
        self._max_late = math.ceil(params.max_latency_s / timing.control_dt_s)
        self._n_fix = n
        nf, ni = position_sizes(hist)
        self._x = X = np.zeros(NAV.size + 3 * nf)
        self._i = I = np.zeros(NAV_I.size + 3 * ni, dtype=np.int64)
        self._out = np.zeros(OUT.size)

        def pos_view(k: int) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
            x0, i0 = NAV.size + k * nf, NAV_I.size + k * ni
            return X[x0:x0 + nf], I[i0:i0 + ni]

        gz = lifted_predictor_gains(params.vertical_eigenvalues, n)
        gh = lifted_predictor_gains(params.horizontal_eigenvalues, n)
        self._pos_state = tuple(pos_view(k) for k in range(3))  # vertical, paper x, paper y
        self.vertical = PositionPredictor(gz, hist, *self._pos_state[0])
        self._nominal_gains = (gh, gz)
        # paper x, paper y
        self.horiz = (PositionPredictor(gh, hist, *self._pos_state[1]),
                      PositionPredictor(gh, hist, *self._pos_state[2]))
        ga = attitude_predictor_gains(params.attitude_eigenvalues)
        self.tilt = tuple(AttitudePredictor(ga, X[o:o + ATT.size]) for o in _TILT)
        self.spin = AttitudePredictor(attitude_predictor_gains(params.spin_eigenvalues),
                                      X[NAV.spin:NAV.spin + ATT.size])
        self.ahrs = Ahrs(params.ahrs, gravity_m_s2, mag_declination_rad, X[NAV.ahrs:NAV.ahrs + AHRS.size])
        self.g = gravity_m_s2
        X[NAV.T], X[NAV.g] = self.T, gravity_m_s2
        self.home = home
        self._ltp: tuple[object, LocalTangentPlane] | None = None  # (home, its ENU frame), see _enu
        self._started = False
        #: position predictors initialised from a first GNSS fix (until then the estimate is not valid)
        self.position_initialised = False
        #: predictor designs chosen from the first fix's reported accuracy (bandwidth rule B2, docs/gnc.md)
        self.designs: dict[str, PredictorDesign] = {}
        #: the pre-flight alignment at rest is complete (:meth:`_align_step`, docs/gnc.md)
        self.aligned = False
        self._in_flight_start = False  # initialised with the rotors running: valid without an alignment
        self._align_steps = round(params.alignment_s / self.T)
        self._align: list[float] | None = None  # still steps, Σ f̄ (3), magnetometer samples, Σ field (3)
        self._vels: dict[int, tuple[tuple[float, float, float], bool]] = {}  # tick -> ENU velocity, has up
        # ... and for the velocity-aided predictors: tick -> (east, north, up, has up, σ_h, σ_v)
        self._pvels: dict[int, tuple[float, float, float, bool, float, float]] = {}
        self._aided = (False, False)  # velocity-aided gains set (horizontal, vertical): _choose_aided
        self._aided_chosen = False
        #: the velocity-aided designs in use (rules D4-D6, docs/gnc.md §3.9), by channel
        self.velocity_aided_designs: dict[str, VelocityAidedDesign] = {}
        self._vel_base: tuple[int, tuple[float, float, float], bool, list[float]] | None = None
        self._vel_max_ticks = round(params.velocity_aiding_max_interval_s / self.T)
        self._vel_hold = float(round(params.velocity_aiding_timeout_s / self.T))
        # GNSS-aided heading: velocities of the last interval (tick, ENU v, specific-force integral), the
        # least-squares sums (Σ β |Δv_h|², Σ |Δv_h|²) and the tick of their last update
        self._hd_ticks = round(params.heading_aiding_interval_s / self.T)
        self._hd_hist: list[tuple[int, tuple[float, float, float], list[float]]] = []
        self._hd_sums = [0.0, 0.0, -1]
        self._hd_tilt2 = math.sin(math.radians(params.heading_aiding_max_tilt_error_deg)) ** 2
        X[NAV.v_ring:NAV.v_ring + 4 * VR_N:4] = -1.0  # no tick in the ring yet
        self._imu_v: list[Any] = []   # accel_B, gyro_B, accel_B, ... of the IMU samples of the step
        self._imu_t: list[int] = []   # their stamps
        self._mag: MagSample | None = None
        self._fixes: dict[int, _PositionFix] = {}
        self._fixes_used = False  # a position step (or the alignment) changed the state: form the estimate
        self._cmd = EmcCommand(0, 0.0, 0.0, (0.0, 0.0), 0.0)  # idle until control says otherwise
        self._model_error = [0.0, 0.0, 0.0]  # L axes
        # accelerometer disturbance channel (complementary to the predictors' disturbance states)
        X[NAV.lp] = 1.0 - math.exp(-self.T / params.accel_disturbance_crossover_s)
        # GNSS height offset from the ultrasound (height reference, docs/gnc.md)
        period = params.position_measurement_period_s
        self._z_offset, self._z_offset_n = 0.0, 0
        self._z_offset_gain = 1.0 - math.exp(-period / params.gnss_height_offset_average_s)
        self._z_offset_decay = math.exp(-period / params.gnss_height_offset_correlation_s)
        #: position measurements applied / ignored by the predictors (older than their history, or a
        #: second one for an instant already corrected): a live graph's timing health, on /borea/status
        self.counters = {"gnss_applied": 0, "gnss_dropped": 0, "altitude_applied": 0, "altitude_dropped": 0,
                         "velocity_applied": 0, "velocity_dropped": 0, "predictor_velocity_applied": 0,
                         "predictor_velocity_dropped": 0, "ground_contact_steps": 0}

    @property
    def tick(self) -> int:
        """The control step the predictors are at."""
        return self._i.item(NAV_I.tick)  # type: ignore[no-any-return]

    # ------------------------------------------------------------------ inputs
    def ingest(self, sample: SensorSample) -> None:
        """Queue one sensor sample (any order within a step)."""
        if isinstance(sample, ImuSample):
            v = self._imu_v
            v.append(sample.accel_B)
            v.append(sample.gyro_B)
            self._imu_t.append(sample.stamp_ns)
        elif isinstance(sample, MagSample):
            self._mag = sample
        elif isinstance(sample, GpsSample):
            if sample.status < 0:
                return
            east, north, up = self._enu(sample.latitude_deg, sample.longitude_deg, sample.altitude_m)
            fix = self._fixes.setdefault(sample.stamp_ns // self.dt_ns, _PositionFix())
            px, py = local_to_paper_xy(east, north)
            fix.gps = (px, py, up, max(sample.v_std_m ** 2, _MIN_VARIANCE))
            fix.h_std = float(sample.h_std_m)
        elif isinstance(sample, GpsVelocitySample):
            ve, vn, vu = (float(c) for c in sample.velocity_L_m_s)
            if not (math.isfinite(ve) and math.isfinite(vn) and math.isfinite(sample.h_std_m_s)):
                self.counters["velocity_dropped"] += 1  # junk: no horizontal velocity in it
                return
            has_up = math.isfinite(vu) and math.isfinite(sample.v_std_m_s)
            j = sample.stamp_ns // self.dt_ns
            self._vels[j] = ((ve, vn, vu if has_up else 0.0), has_up)
            self._pvels[j] = (ve, vn, vu, has_up, float(sample.h_std_m_s), float(sample.v_std_m_s))
        elif isinstance(sample, RangeSample):
            self._ingest_range(sample)

    def ingest_imu_block(self, stamps_ns: Sequence[int], samples: NDArray[np.float64]) -> None:
        """Queue IMU samples given packed: ``samples[m]`` is the specific force (m/s², B) and the rate
        (rad/s, B) of the sample at ``stamps_ns[m]`` (``SensorSuite.sample_block``); the same as
        :meth:`ingest` of each as an ``ImuSample``, in order."""
        y = np.ascontiguousarray(samples, dtype=np.float64)
        if y.ndim != 2 or y.shape[1] != 6 or y.shape[0] != len(stamps_ns):
            raise ValueError(f"IMU block of shape {samples.shape} for {len(stamps_ns)} stamps (needs (n, 6))")
        self._imu_v.append(y.reshape(-1))
        self._imu_t += stamps_ns

    def _enu(self, lat_deg: float, lon_deg: float, alt_m: float) -> tuple[float, float, float]:
        """ENU position about ``self.home`` (:func:`borea_sim.maths.geodesy.geodetic_to_enu`, as floats; the
        frame is looked up again when ``home`` is replaced)."""
        if self._ltp is None or self._ltp[0] != self.home:
            self._ltp = (tuple(self.home), _home(self.home))
        return self._ltp[1].ecef_to_enu(*geodetic_to_ecef(lat_deg, lon_deg, alt_m))

    def _ingest_range(self, s: RangeSample) -> None:
        if s.range_m < s.min_range_m:  # REP-117 -inf: closer than min_range to the ground, at any tilt
            fix = self._fixes.setdefault(s.stamp_ns // self.dt_ns, _PositionFix())
            fix.alt.append(below_minimum_height(s.min_range_m))
            return
        if not s.valid or not self.ahrs.initialised:
            return
        q = self.ahrs.quat
        cos_tilt = 1.0 - 2.0 * (q[1] * q[1] + q[2] * q[2])  # R[2,2]
        tilt = math.acos(max(-1.0, min(1.0, cos_tilt)))
        if tilt > math.radians(self.params.ultrasound_max_tilt_deg):
            return
        half = 0.5 * s.field_of_view_rad
        z = s.range_m if tilt <= half else s.range_m * math.cos(tilt - half)
        if z > self.params.ultrasound_max_altitude_m:
            return
        fix = self._fixes.setdefault(s.stamp_ns // self.dt_ns, _PositionFix())
        fix.alt.append((z, max(s.variance_m2, _MIN_VARIANCE)))

    def set_command(self, cmd: EmcCommand) -> None:
        """The command of the current step, used to propagate the embedded models to the next."""
        self._cmd = cmd
        ut = cmd.u_tilt_1_s2
        nav_command(self._x, float(cmd.thrust_accel_m_s2), float(cmd.u_z_m_s2), float(ut[0]), float(ut[1]),
                    float(cmd.u_yaw_rad_s2))

    # ------------------------------------------------------------------ step
    def update(self, stamp_ns: int) -> NavEstimate:
        """Estimate at ``stamp_ns`` (a multiple of the control step)."""
        tick = stamp_ns // self.dt_ns
        n = len(self._imu_t)
        if n:
            v = self._imu_v  # one packed block (ingest_imu_block) as it is, else the vectors joined
            imu = v[0] if len(v) == 1 else _concatenate(v, dtype=_F64)
            if imu.size != 6 * n or imu.ndim != 1:
                raise ValueError("IMU samples must have 3-vectors accel_B and gyro_B")
            stamps = _array(self._imu_t, dtype=_I64)
            self._imu_v, self._imu_t = [], []
        else:
            imu, stamps = _NO_IMU, _NO_STAMPS
        mag, self._mag = self._mag, None
        mag_B = _NO_MAG if mag is None else np.asarray(mag.field_B, dtype=np.float64)
        if mag_B.shape != (3,):
            raise ValueError("a magnetometer sample must have a 3-vector field_B")
        X, I, out = self._x, self._i, self._out
        status = nav_update(X, I, tick, self._started, self.position_initialised, imu, stamps, n, mag_B,
                            mag is not None, False, out)
        # not initialised: heading comes from the magnetometer, else wait for its first sample
        if status == NAV_NO_ATTITUDE and mag is not None:
            self.ahrs.initialise(X[NAV.acc:NAV.acc + 3].tolist(), mag.field_B)
            I[NAV_I.last], I[NAV_I.has_last] = stamps.item(n - 1), 1
            nav_attitude(X, I, imu, stamps, n, _NO_MAG, False, True, self._started)
        if self._fixes:
            self._position_step(tick)
        if self._pvels:
            self._predictor_velocity_step(tick)
        if self.position_initialised and n and tick % self._n_fix == 0 and self._on_ground():
            self._ground_contact_step(tick)
        if self._vels:
            self._velocity_step(tick)
        if not self.aligned:
            self._align_step(imu, n, mag)
        if status != NAV_DONE or self._fixes_used:
            nav_output(X, I, out)
            self._fixes_used = False
        self._started = True
        o = out.tolist()
        pos, vel, dist, tilt, tilt_rate, tilt_dist, quat, gyro = (tuple(o[f]) for f in _OUT_VECTORS)
        return NavEstimate(
            stamp_ns, pos, vel, dist, tilt, tilt_rate, tilt_dist, o[OUT.yaw], o[OUT.yaw_rate],
            o[OUT.yaw_dist], quat, gyro, tuple(self._model_error),
            X.item(NAV.ahrs + AHRS.init) != 0.0 and self.position_initialised
            and (self.aligned or self._in_flight_start), self.aligned)

    def restart(self) -> None:
        """Forget the state: the next measurements initialise navigation again, as at power-up.

        For a vehicle handed back after an outage (at rest): attitude from the accelerometer and the
        magnetometer, position from the next GNSS fix (:mod:`borea_sim.navigation.initialisation`).
        """
        self.ahrs.initialised = False
        self.position_initialised = False
        self._fixes.clear()
        self._model_error = [0.0, 0.0, 0.0]
        self._z_offset, self._z_offset_n = 0.0, 0
        self._x[NAV.has_tilt_m] = 0.0  # no measured tilt: (26) takes the predictor's until the next one
        self.aligned = self._in_flight_start = False
        self._align = None
        self._vels.clear()
        self._pvels.clear()
        self._aided = (False, False)
        self._aided_chosen = False
        self.velocity_aided_designs = {}
        self._vel_base = None
        ahrs_set_aided(self._x[NAV.ahrs:NAV.ahrs + AHRS.size], 0.0, 0.0, 0.0, 0.0)
        self._hd_hist.clear()
        self._hd_sums = [0.0, 0.0, -1]
        ahrs_set_mag_bias(self._x[NAV.ahrs:NAV.ahrs + AHRS.size], 0.0)

    # ------------------------------------------------------------------ pre-flight alignment
    def _align_step(self, imu: NDArray[np.float64], n: int, mag: MagSample | None) -> None:
        """One step of the pre-flight alignment at rest (docs/gnc.md "Pre-flight alignment").

        From the first step with attitude and position initialised: if the rotors run (navigation started
        in flight) the estimate is valid at once and the alignment waits for the next rest (after a landing);
        otherwise every still step
        (rotors idle, each gyro sample below ``rest_gyro_max_rad_s`` — the filter learns the gyro bias
        meanwhile —, mean specific force within ``alignment_accel_tolerance_m_s2`` of g) adds its mean
        specific force and magnetometer field, any other step restarts the window. After
        ``alignment_s`` still: level and heading by TRIAD of the means, the attitude predictors (25)
        restarted at it, and the estimate is aligned (and valid).
        """
        if not (self.ahrs.initialised and self.position_initialised):
            return
        X = self._x
        rest = self._cmd.thrust_accel_m_s2 == 0.0
        if self._align is None:
            if not rest:
                self._in_flight_start = True
                return
            self._align = [0.0] * _ALIGN.size
        a = self._align
        ax, ay, az = X[NAV.acc:NAV.acc + 3].tolist()
        g_max = self.params.ahrs.rest_gyro_max_rad_s
        still = rest and n > 0 and abs(math.sqrt(ax * ax + ay * ay + az * az) - self.g) \
            < self.params.alignment_accel_tolerance_m_s2
        if still:
            rates = imu.reshape(n, 6)[:, 3:]
            still = bool(np.max(np.sum(rates * rates, axis=1)) < g_max * g_max)
        if not still:
            a[:] = [0.0] * _ALIGN.size
            return
        a[_ALIGN.n_acc] += 1.0
        a[_ALIGN.acc] += ax
        a[_ALIGN.acc + 1] += ay
        a[_ALIGN.acc + 2] += az
        if mag is not None:
            mx, my, mz = (float(c) for c in mag.field_B)
            a[_ALIGN.n_mag] += 1.0
            a[_ALIGN.mag] += mx
            a[_ALIGN.mag + 1] += my
            a[_ALIGN.mag + 2] += mz
        if a[_ALIGN.n_acc] < self._align_steps:
            return
        if a[_ALIGN.n_mag] > 0.0:
            k, m = a[_ALIGN.n_acc], a[_ALIGN.n_mag]
            f, h = _ALIGN.acc, _ALIGN.mag
            acc, mag_B = (a[f] / k, a[f + 1] / k, a[f + 2] / k), (a[h] / m, a[h + 1] / m, a[h + 2] / m)
            self.ahrs.quat = initial_attitude(acc, mag_B, self.ahrs.mag_ref_heading)
            self._restart_attitude_predictors()
        self.aligned = True

    def _restart_attitude_predictors(self) -> None:
        """The attitude predictors (25) at the filter's attitude, at rest; the velocity aiding restarts."""
        X = self._x
        phi, theta, psi = ahrs_euler(X[NAV.ahrs:NAV.ahrs + AHRS.size])
        qx, qy = _fl.tilt_from_euler(phi, theta)
        attitude_reset(X[_TILT[0]:_TILT[0] + ATT.size], qx, 0.0, 0.0)
        attitude_reset(X[_TILT[1]:_TILT[1] + ATT.size], qy, 0.0, 0.0)
        attitude_reset(X[NAV.spin:NAV.spin + ATT.size], psi, 0.0, 0.0)
        X[NAV.yaw] = psi
        X[NAV.tilt_m], X[NAV.tilt_m + 1], X[NAV.has_tilt_m] = qx, qy, 1.0
        ahrs_set_aided(X[NAV.ahrs:NAV.ahrs + AHRS.size], 0.0, 0.0, 0.0, 0.0)
        self._vel_base = None
        self._fixes_used = True  # the estimate is formed again

    # ------------------------------------------------------------------ velocity-aided attitude
    def _ins_velocity_at(self, j: int) -> list[float] | None:
        """The specific-force integral ``NAV.v_ins`` at the end of tick ``j``, if still in the ring."""
        r = NAV.v_ring + 4 * (j % VR_N)
        row = self._x[r:r + 4].tolist()
        return row[1:] if row[0] == j else None

    def _velocity_step(self, tick: int) -> None:
        """Velocity-aided tilt error from the GNSS velocities valid up to ``tick`` (docs/gnc.md).

        Between two velocities valid at ticks ``j0 < j`` (at most ``velocity_aiding_max_interval_s``
        apart, aligned on their time of validity: the integral is read back at those ticks, so latency
        does not bias it) the IMU says the specific force in L was ``b = ΔV_imu/Δt + g e3``, GNSS that it
        was ``a = Δv/Δt + g e3`` (the acceleration the vehicle really had, plus gravity). The estimate is
        then rotated from the truth by the angle between them: the tilt error ``e = b × a / (|a| |b|)``,
        its vertical (heading) part left to the magnetometer, is handed to the attitude filter
        (:func:`~borea_sim.navigation.ahrs.ahrs_set_aided`). Without a vertical velocity ``a_z = b_z``.
        """
        for j in sorted(self._vels):
            if j > tick:
                continue
            v, has_up = self._vels.pop(j)
            s = self._ins_velocity_at(j)
            base = self._vel_base
            if s is None or (base is not None and j <= base[0]):
                self.counters["velocity_dropped"] += 1  # before the attitude, too late, or out of order
                continue
            self._vel_base = (j, v, has_up, s)
            self._heading_step(j, v, s)
            if base is None or j - base[0] > self._vel_max_ticks:
                continue  # the first of a new comparison
            j0, v0, has_up0, s0 = base
            dt = (j - j0) * self.T
            g = self.g
            bx = (s[0] - s0[0]) / dt
            by = (s[1] - s0[1]) / dt
            bz = (s[2] - s0[2]) / dt + g
            ax = (v[0] - v0[0]) / dt
            ay = (v[1] - v0[1]) / dt
            az = (v[2] - v0[2]) / dt + g if has_up and has_up0 else bz
            na = math.sqrt(ax * ax + ay * ay + az * az)
            nb = math.sqrt(bx * bx + by * by + bz * bz)
            if not (na > 0.5 * g and nb > 0.0):  # (free fall: no direction to compare)
                self.counters["velocity_dropped"] += 1
                continue
            d = na * nb
            ahrs_set_aided(self._x[NAV.slice("ahrs")], (by * az - bz * ay) / d, (bz * ax - bx * az) / d,
                           0.0, self._vel_hold)
            self.counters["velocity_applied"] += 1

    def _heading_step(self, j: int, v: tuple[float, float, float], s: list[float]) -> None:
        """GNSS-aided heading (docs/gnc.md): the magnetometer's heading bias from the GNSS velocity ``v``
        valid at tick ``j`` and the specific-force integral ``s`` there.

        Over the last ``heading_aiding_interval_s`` the IMU says the horizontal velocity changed by
        ``b_h`` (rotated into L with the estimated heading), GNSS by ``a_h``; a heading error ε of the
        estimate makes ``(b_h × a_h)_z ≈ −ε |b_h|²``, and the magnetometer's heading error is ``β − ε``
        (``β`` its bias). So ``β |b_h|² ≈ e_m |b_h|² − (b_h × a_h)_z``: accumulated with exponential
        forgetting (``heading_aiding_memory_s``) against a zero-bias prior, the least-squares ``β`` is
        handed to the attitude filter (:func:`~borea_sim.navigation.ahrs.ahrs_set_mag_bias`)."""
        hist = self._hd_hist
        hist.append((j, v, s))
        while j - hist[0][0] > self._hd_ticks:
            hist.pop(0)
        j0, v0, s0 = hist[0]
        if 2 * (j - j0) < self._hd_ticks:
            return
        bx, by = s[0] - s0[0], s[1] - s0[1]
        ax, ay = v[0] - v0[0], v[1] - v0[1]
        bb = bx * bx + by * by
        # the window's tilt error (b × a with gravity, horizontal part): a magnetometer read through a
        # wrong tilt is off by the vertical field's leak, not biased -- learn only with the tilt right
        gdt = self.g * (j - j0) * self.T
        bz, az = s[2] - s0[2] + gdt, v[2] - v0[2] + gdt
        ex, ey = by * az - bz * ay, bz * ax - bx * az
        if ex * ex + ey * ey > self._hd_tilt2 * (bx * bx + by * by + bz * bz) * (ax * ax + ay * ay + az * az):
            return
        sums = self._hd_sums
        p = self.params
        lam = 1.0 if sums[2] < 0 else math.exp(-(j - sums[2]) * self.T / p.heading_aiding_memory_s)
        e_m = self._x.item(NAV.ahrs + AHRS.mag_err)
        sums[0] = lam * sums[0] + e_m * bb - (bx * ay - by * ax)
        sums[1] = lam * sums[1] + bb
        sums[2] = j
        ahrs_set_mag_bias(self._x[NAV.slice("ahrs")], sums[0] / (sums[1] + p.heading_aiding_prior_m2_s2))

    def _position_step(self, tick: int) -> None:
        max_late = self._max_late
        for j in sorted(self._fixes):
            fix = self._fixes[j]
            if j > tick:
                continue
            if fix.gps is None and tick - j <= max_late:
                continue  # GNSS for this instant may still arrive
            del self._fixes[j]
            self._fixes_used = True
            zs = list(fix.alt)
            if not self.position_initialised:
                if fix.gps is not None and self.ahrs.initialised:
                    self._initialise_position(tick, fix.gps, zs, fix.h_std)
                continue
            if fix.gps is not None:
                x, y, z, var = fix.gps
                z = self._gnss_height(z, zs)
                ex = self._measure(1, j, x)
                ey = self._measure(2, j, y)
                if ex is not None and ey is not None:
                    self._model_error[0], self._model_error[1] = paper_xy_to_local(ex, ey)
                self.counters["gnss_dropped" if ex is None or ey is None else "gnss_applied"] += 1
                zs.append((z, var))
            if zs:
                w = sum(1.0 / v for _, v in zs)
                z = sum(zz / v for zz, v in zs) / w
                ez = self._measure(0, j, z)
                if ez is not None:
                    self._model_error[2] = ez
                self.counters["altitude_dropped" if ez is None else "altitude_applied"] += 1

    def _predictor_velocity_step(self, tick: int) -> None:
        """The GNSS velocities valid up to ``tick`` as measurements of the position predictors (docs/gnc.md
        §3.9): each step with one takes the velocity-aided correction (a late one rewinds and replays)."""
        if not self.position_initialised:
            self._pvels = {j: v for j, v in self._pvels.items() if j > tick}
            return
        T = self.T
        for j in sorted(self._pvels):
            if j > tick:
                continue
            ve, vn, vu, has_up, sh, sv = self._pvels.pop(j)
            if not self._aided_chosen:
                self._choose_aided(sh, sv if has_up else math.inf)
            used = True
            if self._aided[0]:
                px, py = local_to_paper_xy(ve * T, vn * T)  # m/step, paper axes (eq. 11)
                used &= velocity_measure(*self._pos_state[1], j, px)[0]
                used &= velocity_measure(*self._pos_state[2], j, py)[0]
            if self._aided[1] and has_up:
                used &= velocity_measure(*self._pos_state[0], j, vu * T)[0]
            self._fixes_used = True
            self.counters["predictor_velocity_applied" if used else "predictor_velocity_dropped"] += 1

    def _choose_aided(self, h_std_m_s: float, v_std_m_s: float) -> None:
        """Velocity-aided gains from the reported Doppler σ (rules D4–D6, :func:`aided_gains`), per channel
        where they estimate the velocity better than the position-only design (its σ_v of B1)."""
        p = self.params
        out = []
        for k, (sd, name, preds) in enumerate(((h_std_m_s, "horizontal", self.horiz),
                                               (v_std_m_s, "vertical", (self.vertical,)))):
            d = self.designs.get(name)
            if d is None:
                out.append(False)
                continue
            g, va = aided_gains(d, preds[0].gains, tuple(p.velocity_aided_eigenvalues), self._n_fix, self.T,
                                self._fix_std[k], sd, p.velocity_aided_min_position_rad_s,
                                k == 1 and not p.velocity_aided_vertical_at_full_bandwidth)
            if va is not None:
                for pr in preds:
                    pr.gains = g
                self.velocity_aided_designs[name] = va
            out.append(va is not None)
        self._aided = (out[0], out[1])
        self._aided_chosen = True

    def _on_ground(self) -> bool:
        """Ground contact (docs/gnc.md §3.9): the command asks less than ``ground_contact_thrust_ratio`` of
        g of thrust, yet the step's mean specific force is g (within ``alignment_accel_tolerance_m_s2``):
        the ground carries the rest of the weight (in flight the specific force would be the thrust)."""
        p = self.params
        if not self._cmd.thrust_accel_m_s2 < p.ground_contact_thrust_ratio * self.g:
            return False
        ax, ay, az = self._x[NAV.acc:NAV.acc + 3].tolist()
        return abs(math.sqrt(ax * ax + ay * ay + az * az) - self.g) < p.alignment_accel_tolerance_m_s2

    def _ground_contact_step(self, tick: int) -> None:
        """The ground-contact constraint: a zero velocity (σ ``ground_contact_velocity_std_m_s``) as the
        velocity measurement of every position predictor at this step (unless a GNSS velocity holds it),
        so a vehicle on the ground does not integrate its low-thrust command into a fall."""
        for k in range(3):
            velocity_measure(*self._pos_state[k], tick, 0.0)
        self._fixes_used = True
        self.counters["ground_contact_steps"] += 1

    def _measure(self, k: int, tick: int, y: float) -> float | None:
        """:meth:`PositionPredictor.measure` of predictor ``k`` (0 vertical, 1 paper x, 2 paper y) for a
        fix of a past or the current step."""
        used, e = position_measure(*self._pos_state[k], tick, y)
        return e if used else None

    def _initialise_position(self, tick: int, gps: tuple[float, float, float, float],
                             heights: list[tuple[float, float]], h_std: float) -> None:
        """Start the position predictors at rest at the first fix (paper axes), height fused with the
        ultrasound of the same instant (:func:`~borea_sim.navigation.initialisation.fuse_heights`).

        The predictor gains follow from the fix's reported accuracy (:func:`design_for_fix`, B2). At
        rest the pre-flight alignment starts here (:meth:`_align_step`): the gyro offset is learned, the
        slow predictors settle before take-off (docs/gnc.md §3.5).
        """
        x, y, z, var = gps
        self._choose_gains(tick, h_std, math.sqrt(var))
        z, _ = fuse_heights([(self._gnss_height(z, heights), var), *heights])
        self.horiz[0].reset(x, tick=tick)
        self.horiz[1].reset(y, tick=tick)
        self.vertical.reset(z, tick=tick)
        self.position_initialised = True
        self.counters["gnss_applied"] += 1


    def _choose_gains(self, tick: int, h_std: float, v_std: float) -> None:
        p = self.params
        self._fix_std = (h_std, v_std)
        bound = p.max_velocity_error_std_m_s
        hd = design_for_fix(tuple(p.horizontal_eigenvalues), self._n_fix, self.T, h_std, bound)
        vd = design_for_fix(tuple(p.vertical_eigenvalues), self._n_fix, self.T, v_std, bound)
        self.designs = {"horizontal": hd, "vertical": vd}
        gh, gz = self._nominal_gains  # s = 1: exactly the configured design
        gh = hd.gains if hd.scale < 1.0 else gh
        gz = vd.gains if vd.scale < 1.0 else gz
        # the velocity-aided gains of the ground-contact constraint (a Doppler velocity replaces them)
        for g, std, preds in ((gh, h_std, self.horiz), (gz, v_std, (self.vertical,))):
            va = velocity_aided_design(tuple(p.velocity_aided_eigenvalues), self._n_fix, self.T, std,
                                       p.ground_contact_velocity_std_m_s, p.velocity_aided_min_position_rad_s)
            for pr in preds:
                pr.gains = replace(g, lz=va.lz, kv=va.kv, kd=va.kd)

    def _gnss_height(self, z_gnss: float, heights: list[tuple[float, float]]) -> float:
        """The GNSS height on the ultrasound's reference: minus the averaged GNSS−ultrasound offset.

        While the ultrasound sees the ground (``heights`` of the same instant, below-minimum returns
        included) the offset is a running mean (gain ``max(1/n, T_fix/τ_avg)``); without it the offset's
        expected value decays with the GNSS error's correlation time (first-order Gauss–Markov), so the
        height measurement has no step where the ultrasound's range ends.
        """
        if heights:
            h, _ = fuse_heights(heights)
            self._z_offset_n += 1
            k = max(1.0 / self._z_offset_n, self._z_offset_gain)
            self._z_offset += k * ((z_gnss - h) - self._z_offset)
        else:
            self._z_offset *= self._z_offset_decay
        return z_gnss - self._z_offset

