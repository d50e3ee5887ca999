"""The nonlinear quadrotor plant: CoM (3), attitude (quaternion + Euler eq. 7), rotors (6), wind, ground.

State (flat ``float64``, length 17)::

    x[0:3]   r    position in L (ENU), m          x[3:6]   v        velocity in L, m/s
    x[6:10]  q    body-to-L quaternion (w,x,y,z)  x[10:13] omega_B  body rate, rad/s
    x[13:17] omega_k rotor speeds (>= 0), rad/s

Dynamics (paper eqs. 2–7, body axes B = FLU)::

    r' = v
    v' = -g e3 + R_LB sum_k F_k / m,   F_k = c_f s_f,k w_k^2 v_k + d_k + (parasitic drag, in sum)
    q' = 1/2 q ⊗ (0, omega_B)
    J omega' = -omega x (J omega + h_r) + sum_k (a_k x F_k + s_k c_m w_k^2 v_k) - J_r sum_k sigma_k w_k' v_k
    w_k' = -q w_k + q b V_k,  V_k in [0, V_max]

with ``h_r = J_r sum_k sigma_k w_k v_k`` the rotor angular momentum (``sigma_k = -s_k``), ``d_k`` the
rotor drag (:mod:`borea_sim.plant.aerodynamics`) and the last Euler term the reaction torque of accelerating
rotors (switchable, ``VehicleParams.rotor_reaction_torque``). ``s_f,k`` is a per-rotor thrust scale
(``VehicleParams.rotor_thrust_scale``, 1 nominal: a weak rotor of a dispersed plant) and the hub
positions ``a_k`` are taken from the centre of mass (``VehicleParams.com_offset_B_m``). Integration:
fixed-step RK4, voltages and wind held over the step (zero-order hold), quaternion renormalised after
each step.

Battery: the command voltage reaches the motors as is (an ideal supply, the paper's eq. 6), unless the
vehicle has a pack resistance (``VehicleParams.battery_resistance_ohm``, a dispersed plant): then on the
bus voltage that sags under the motors' load (:mod:`borea_sim.plant.battery`).

Ground contact: after each step, if ``z <= 0`` the net vertical acceleration of the vehicle standing
level on its legs (velocity and rate zero, yaw kept) is evaluated; if it is not lifting (``<= 0``) the
vehicle is put in that landed state (``on_ground``), else only ``z = 0`` and ``v_z >= 0`` are enforced
and it lifts off. While landed, heading and horizontal position are held (leg friction).

The step kernel is numba-compiled (:mod:`borea_sim._compiled.jit`); ``Plant.step`` does no allocation.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from borea_sim._compiled.jit import njit
from borea_sim.maths.arrays import Vec
from borea_sim.maths.frames import quat_matrix_entries, quat_to_euler123
from borea_sim.plant.aerodynamics import parasitic_drag, rotor_drag
from borea_sim.plant.battery import bus_voltage
from borea_sim.plant.rotor import speed_rate
from borea_sim.plant.vehicle import VehicleParams
from borea_sim.plant.wind import EnvironmentParams, WindField
from borea_sim.signals import NS_PER_S, Truth, s_to_ns

__all__ = ["N_STATE", "Plant", "benchmark_step", "pack_params"]


# --- state layout -----------------------------------------------------------------------------------
N_STATE = 17
IX_R, IX_V, IX_Q, IX_W, IX_ROT = 0, 3, 6, 10, 13

# --- parameter vector layout ------------------------------------------------------------------------
P_MASS, P_G, P_JX, P_JY, P_JZ = 0, 1, 2, 3, 4
P_CF, P_CM, P_JR, P_Q, P_B, P_VMAX, P_CW, P_RHO = 5, 6, 7, 8, 9, 10, 11, 12
P_CDA = 13          # 3 values
P_POS = 16          # 4 x 3 rotor hub positions
P_DIR = 28          # 4 x 3 thrust directions
P_S = 40            # 4 moment signs s_k
P_REACT = 44
P_DT = 45
P_FSCALE = 46       # 4 per-rotor thrust scales (1.0 nominal; a weak rotor < 1)
P_BATT_R, P_KE, P_RM, P_I0 = 50, 51, 52, 53  # pack resistance (0: ideal supply), motor k_e, R_m, I_0
N_PARAMS = 54

# --- aux (discrete) state -----------------------------------------------------------------------------
A_ON_GROUND, A_YAW, A_X, A_Y = 0, 1, 2, 3     # contact flag, held yaw and horizontal position
N_AUX = 4

# --- workspace: 4 RK stages, 1 stage state, 1 scratch derivative, 4 zero volts -----------------------
_WS_K1, _WS_K2, _WS_K3, _WS_K4, _WS_X, _WS_D = (i * N_STATE for i in range(6))
_WS_ZERO_V = 6 * N_STATE
_WS_VOLT = 6 * N_STATE + 4  # the voltages the motors see on a sagging battery bus
N_WS = 6 * N_STATE + 8

# --- truth vector layout ----------------------------------------------------------------------------
T_R, T_V, T_Q, T_W, T_ROT, T_F, T_SF, T_WIND, T_GROUND = 0, 3, 6, 10, 13, 17, 21, 24, 27
N_TRUTH = 28


@njit
def _derivative(x, volt, wind, p, dx):
    """Right-hand side of the plant ODE at ``x`` with held ``volt`` (4,) and ``wind`` (3,) -> ``dx``."""
    qw, qx, qy, qz = x[6], x[7], x[8], x[9]
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = quat_matrix_entries(qw, qx, qy, qz)
    # body velocity w.r.t. the air, B axes: R^T (v - wind)
    ax_, ay_, az_ = x[3] - wind[0], x[4] - wind[1], x[5] - wind[2]
    ux = r00 * ax_ + r10 * ay_ + r20 * az_
    uy = r01 * ax_ + r11 * ay_ + r21 * az_
    uz = r02 * ax_ + r12 * ay_ + r22 * az_
    wx, wy, wz = x[10], x[11], x[12]

    cf, cm, jr, cw = p[P_CF], p[P_CM], p[P_JR], p[P_CW]
    q, b, vmax = p[P_Q], p[P_B], p[P_VMAX]
    react = p[P_REACT]
    fx = fy = fz = 0.0
    mx = my = mz = 0.0
    hx = hy = hz = 0.0
    for k in range(4):
        om = x[13 + k]
        if om < 0.0:
            om = 0.0
        px, py, pz = p[P_POS + 3 * k], p[P_POS + 3 * k + 1], p[P_POS + 3 * k + 2]
        nx, ny, nz = p[P_DIR + 3 * k], p[P_DIR + 3 * k + 1], p[P_DIR + 3 * k + 2]
        s = p[P_S + k]
        f = cf * om * om * p[P_FSCALE + k]
        # hub air velocity u + omega x a_k, rotor drag on its in-plane part (eq. 2)
        dxk, dyk, dzk = rotor_drag(cw, om, ux + (wy * pz - wz * py), uy + (wz * px - wx * pz),
                                   uz + (wx * py - wy * px), nx, ny, nz)
        fkx, fky, fkz = f * nx + dxk, f * ny + dyk, f * nz + dzk
        fx += fkx
        fy += fky
        fz += fkz
        # moment (4): a_k x F_k + s_k c_m w^2 v_k
        tq = s * cm * om * om
        mx += py * fkz - pz * fky + tq * nx
        my += pz * fkx - px * fkz + tq * ny
        mz += px * fky - py * fkx + tq * nz
        # rotor angular momentum sigma_k J_r w_k v_k, sigma_k = -s_k
        hr = -s * jr * om
        hx += hr * nx
        hy += hr * ny
        hz += hr * nz
        # rotor dynamics (6) and the reaction torque of its acceleration
        omd = speed_rate(om, volt[k], q, b, vmax)
        dx[13 + k] = omd
        if react != 0.0:
            rr = s * jr * omd           # -sigma_k J_r w_k'
            mx += rr * nx
            my += rr * ny
            mz += rr * nz
    dpx, dpy, dpz = parasitic_drag(p[P_RHO], p[P_CDA], p[P_CDA + 1], p[P_CDA + 2], ux, uy, uz)
    fx += dpx
    fy += dpy
    fz += dpz

    m = p[P_MASS]
    dx[0] = x[3]
    dx[1] = x[4]
    dx[2] = x[5]
    dx[3] = (r00 * fx + r01 * fy + r02 * fz) / m
    dx[4] = (r10 * fx + r11 * fy + r12 * fz) / m
    dx[5] = (r20 * fx + r21 * fy + r22 * fz) / m - p[P_G]
    dx[6] = 0.5 * (-qx * wx - qy * wy - qz * wz)
    dx[7] = 0.5 * (qw * wx + qy * wz - qz * wy)
    dx[8] = 0.5 * (qw * wy - qx * wz + qz * wx)
    dx[9] = 0.5 * (qw * wz + qx * wy - qy * wx)
    jx, jy, jz = p[P_JX], p[P_JY], p[P_JZ]
    lx, ly, lz = jx * wx + hx, jy * wy + hy, jz * wz + hz
    dx[10] = (mx - (wy * lz - wz * ly)) / jx
    dx[11] = (my - (wz * lx - wx * lz)) / jy
    dx[12] = (mz - (wx * ly - wy * lx)) / jz


@njit
def _ground_contact(x, aux, wind, p, ws):
    """Apply the landing rule after a step (see module docstring); updates ``x`` and ``aux``."""
    if x[2] > 0.0:
        aux[A_ON_GROUND] = 0.0
        return
    if aux[A_ON_GROUND] > 0.5:  # still standing: legs hold heading and place
        yaw, gx, gy = aux[A_YAW], aux[A_X], aux[A_Y]
    else:  # touchdown: keep the current heading (123 psi) and place
        qw, qx, qy, qz = x[6], x[7], x[8], x[9]
        yaw = math.atan2(-2.0 * (qx * qy - qw * qz), 1.0 - 2.0 * (qy * qy + qz * qz))
        gx, gy = x[0], x[1]
    xl = ws[_WS_X:_WS_X + N_STATE]
    for i in range(N_STATE):
        xl[i] = x[i]
    for i in range(6):
        xl[i] = 0.0
    xl[0], xl[1] = gx, gy
    xl[6] = math.cos(0.5 * yaw)
    xl[7] = 0.0
    xl[8] = 0.0
    xl[9] = math.sin(0.5 * yaw)
    xl[10] = xl[11] = xl[12] = 0.0
    d = ws[_WS_D:_WS_D + N_STATE]
    _derivative(xl, ws[_WS_ZERO_V:_WS_ZERO_V + 4], wind, p, d)
    if d[5] <= 0.0:
        for i in range(13):
            x[i] = xl[i]
        aux[A_ON_GROUND] = 1.0
        aux[A_YAW] = yaw
        aux[A_X] = gx
        aux[A_Y] = gy
    else:
        x[2] = 0.0
        if x[5] < 0.0:
            x[5] = 0.0
        aux[A_ON_GROUND] = 0.0


@njit
def _step(x, aux, volt, wind_block, idx, p, ws):
    """One RK4 step of ``p[P_DT]`` with ``volt`` and ``wind_block[idx]`` held, then ground contact.

    With a battery resistance (``p[P_BATT_R] > 0``, a dispersed plant) the motors see the command on
    the sagging bus, :func:`~borea_sim.plant.battery.bus_voltage` at the step's start (held over it)."""
    if p[P_BATT_R] > 0.0:
        vmax = p[P_VMAX]
        ratio = bus_voltage(vmax, p[P_BATT_R], x[13], x[14], x[15], x[16], p[P_CM], p[P_KE], p[P_RM],
                            p[P_I0]) / vmax
        va = ws[_WS_VOLT:_WS_VOLT + 4]
        for k in range(4):
            v = volt[k]
            if not v > 0.0:
                v = 0.0
            elif v > vmax:
                v = vmax
            va[k] = v * ratio
        _rk4(x, va, wind_block[idx], p, ws)
    else:
        _rk4(x, volt, wind_block[idx], p, ws)
    _ground_contact(x, aux, wind_block[idx + 1], p, ws)


@njit
def _rk4(x, volt, wind, p, ws):
    """The RK4 step of :func:`_step` (no contact), quaternion renormalised, rotor speeds >= 0."""
    h = p[P_DT]
    k1 = ws[_WS_K1:_WS_K1 + N_STATE]
    k2 = ws[_WS_K2:_WS_K2 + N_STATE]
    k3 = ws[_WS_K3:_WS_K3 + N_STATE]
    k4 = ws[_WS_K4:_WS_K4 + N_STATE]
    xs = ws[_WS_X:_WS_X + N_STATE]
    _derivative(x, volt, wind, p, k1)
    for i in range(N_STATE):
        xs[i] = x[i] + 0.5 * h * k1[i]
    _derivative(xs, volt, wind, p, k2)
    for i in range(N_STATE):
        xs[i] = x[i] + 0.5 * h * k2[i]
    _derivative(xs, volt, wind, p, k3)
    for i in range(N_STATE):
        xs[i] = x[i] + h * k3[i]
    _derivative(xs, volt, wind, p, k4)
    for i in range(N_STATE):
        x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
    n = math.sqrt(x[6] * x[6] + x[7] * x[7] + x[8] * x[8] + x[9] * x[9])
    for i in range(6, 10):
        x[i] /= n
    for i in range(13, 17):
        if x[i] < 0.0:
            x[i] = 0.0


@njit
def _truth_vector(x, aux, wind, p, ws, out):
    """Fill the truth vector (layout ``T_*``): state, thrusts, specific force in B, wind."""
    for i in range(13):
        out[i] = x[i]
    if x[6] < 0.0:  # canonical quaternion, w >= 0
        for i in range(6, 10):
            out[i] = -x[i]
    for k in range(4):
        om = x[13 + k]
        out[T_ROT + k] = om
        out[T_F + k] = p[P_CF] * om * om * p[P_FSCALE + k]
    qw, qx, qy, qz = x[6], x[7], x[8], x[9]
    r02 = 2.0 * (qx * qz + qw * qy)
    r12 = 2.0 * (qy * qz - qw * qx)
    r22 = 1.0 - 2.0 * (qx * qx + qy * qy)
    g = p[P_G]
    if aux[A_ON_GROUND] > 0.5:  # at rest on the legs: the ground supplies exactly -(weight + forces)
        ax_, ay_, az_ = 0.0, 0.0, g
    else:
        d = ws[_WS_D:_WS_D + N_STATE]
        _derivative(x, ws[_WS_ZERO_V:_WS_ZERO_V + 4], wind, p, d)
        ax_, ay_, az_ = d[3], d[4], d[5] + g
    r00 = 1.0 - 2.0 * (qy * qy + qz * qz)
    r10 = 2.0 * (qx * qy + qw * qz)
    r20 = 2.0 * (qx * qz - qw * qy)
    r01 = 2.0 * (qx * qy - qw * qz)
    r11 = 1.0 - 2.0 * (qx * qx + qz * qz)
    r21 = 2.0 * (qy * qz + qw * qx)
    out[T_SF] = r00 * ax_ + r10 * ay_ + r20 * az_
    out[T_SF + 1] = r01 * ax_ + r11 * ay_ + r21 * az_
    out[T_SF + 2] = r02 * ax_ + r12 * ay_ + r22 * az_
    out[T_WIND] = wind[0]
    out[T_WIND + 1] = wind[1]
    out[T_WIND + 2] = wind[2]
    out[T_GROUND] = aux[A_ON_GROUND]


@njit
def _advance(x, aux, volt, wind_block, idx, n, p, ws, out):
    """``n`` steps of :func:`_step` from wind row ``idx`` (``idx + n <= WIND_BLOCK``), the truth vector
    after each one into ``out[j]`` (what :meth:`Plant.step` then :meth:`Plant.truth` compute, n times)."""
    for j in range(n):
        _step(x, aux, volt, wind_block, idx + j, p, ws)
        _truth_vector(x, aux, wind_block[idx + j + 1], p, ws, out[j])


def pack_params(vehicle: VehicleParams, environment: EnvironmentParams, dt_s: float) -> Vec:
    """Flatten the vehicle/environment into the kernel's parameter vector (layout ``P_*``)."""
    r = vehicle.rotor
    p = np.zeros(N_PARAMS)
    p[P_MASS] = vehicle.mass_kg
    p[P_G] = environment.gravity_m_s2
    p[P_JX:P_JZ + 1] = vehicle.inertia_kg_m2
    p[P_CF], p[P_CM], p[P_JR], p[P_Q], p[P_B] = r.c_f, r.c_m, r.J_r, r.q_per_s, r.b_rad_per_s_per_V
    p[P_VMAX], p[P_CW], p[P_RHO] = r.v_max_V, r.drag_coeff, environment.air_density_kg_m3
    p[P_CDA:P_CDA + 3] = vehicle.parasitic_drag_area_m2
    p[P_POS:P_POS + 12] = vehicle.rotor_positions_B().ravel()
    p[P_DIR:P_DIR + 12] = vehicle.thrust_directions_B().ravel()
    p[P_S:P_S + 4] = vehicle.spin_sign
    p[P_REACT] = 1.0 if vehicle.rotor_reaction_torque else 0.0
    p[P_DT] = dt_s
    p[P_FSCALE:P_FSCALE + 4] = vehicle.rotor_thrust_scale
    p[P_BATT_R] = vehicle.battery_resistance_ohm
    p[P_KE], p[P_RM] = vehicle.motor_k_e, vehicle.motor_resistance_ohm
    p[P_I0] = vehicle.motor_no_load_current_A
    return p


def _vec(value: ArrayLike, n: int, name: str) -> Vec:
    a = np.array(value, dtype=float).reshape(-1)
    if a.shape != (n,):
        raise ValueError(f"{name} must have {n} elements, got shape {np.shape(value)}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be finite, got {a.tolist()}")
    return a


def _voltages(voltage_V: ArrayLike) -> NDArray[np.float64]:
    """The motor voltages as a float64 (4,) array (no copy when they already are one)."""
    v = voltage_V if type(voltage_V) is np.ndarray and voltage_V.dtype == np.float64 \
        else np.asarray(voltage_V, dtype=np.float64)
    if v.shape != (4,):
        raise ValueError(f"voltage_V must have shape (4,), got {v.shape}")
    return v


class Plant:
    """Fixed-step nonlinear plant of the Borea quadrotor.

    Parameters
    ----------
    vehicle : VehicleParams
    environment : EnvironmentParams
        Gravity, air density and wind; ``environment.gravity_m_s2`` must equal ``vehicle.gravity_m_s2``.
    dt_s : float
        Plant time unit (Table 2: 5 ms); must be a whole number of nanoseconds.
    seed : int
        Seed of the wind turbulence (``numpy.random.default_rng(seed)``); :meth:`reset` restarts it.

    Raises
    ------
    ValueError
        Bad ``dt_s`` or gravity mismatch.
    """

    WIND_BLOCK = 4096

    def __init__(self, vehicle: VehicleParams, environment: EnvironmentParams, dt_s: float,
                 seed: int) -> None:
        if not (isinstance(dt_s, int | float) and math.isfinite(dt_s) and 0.0 < dt_s <= 0.1):
            raise ValueError(f"dt_s must be in (0, 0.1] s, got {dt_s!r}")
        dt_ns = s_to_ns(dt_s)
        if abs(dt_ns / NS_PER_S - dt_s) > 1e-15:
            raise ValueError(f"dt_s must be a whole number of nanoseconds, got {dt_s!r}")
        if abs(vehicle.gravity_m_s2 - environment.gravity_m_s2) > 1e-12:
            raise ValueError(f"vehicle was derived for g = {vehicle.gravity_m_s2} but the environment has "
                             f"g = {environment.gravity_m_s2}")
        self.vehicle = vehicle
        self.environment = environment
        self.dt_s = float(dt_s)
        self.dt_ns: int = dt_ns
        self.seed = int(seed)
        self._p = pack_params(vehicle, environment, self.dt_s)
        self._x = np.zeros(N_STATE)
        self._aux = np.zeros(N_AUX)
        self._ws = np.zeros(N_WS)
        self.stamp_ns: int = 0
        self._truth: Truth | None = None
        self._row: Vec | None = None  # truth vector of the current step, when :meth:`advance` made it
        self.reset()

    # -- state management ---------------------------------------------------------------------------
    def reset(self, position_L: Sequence[float] = (0.0, 0.0, 0.0), yaw_rad: float = 0.0) -> None:
        """Landed at ``position_L`` (z must be 0) with heading ``yaw_rad``, at rest, rotors stopped.

        Time restarts at 0 and the wind restarts from the seed.

        Raises
        ------
        ValueError
            Non-finite input or ``z != 0``.
        """
        pos = _vec(position_L, 3, "position_L")
        if pos[2] != 0.0:
            raise ValueError(f"reset() lands the vehicle: position_L z must be 0 (ground), got {pos[2]}")
        if not math.isfinite(yaw_rad):
            raise ValueError(f"yaw_rad must be finite, got {yaw_rad!r}")
        x = self._x
        x[:] = 0.0
        x[0:2] = pos[0:2]
        x[6] = math.cos(0.5 * yaw_rad)
        x[9] = math.sin(0.5 * yaw_rad)
        self._aux[A_ON_GROUND] = 1.0
        self._aux[A_YAW] = math.atan2(math.sin(yaw_rad), math.cos(yaw_rad))
        self._aux[A_X], self._aux[A_Y] = pos[0], pos[1]
        self.stamp_ns = 0
        self._truth = None
        self._row = None
        self._wind = WindField(self.environment.wind, self.dt_s, np.random.default_rng(self.seed),
                               block_len=self.WIND_BLOCK)
        self._wind_block = np.zeros((self.WIND_BLOCK + 1, 3))
        self._wind_block[:self.WIND_BLOCK] = self._wind.next_block()
        self._next_block = self._wind.next_block()
        self._wind_block[self.WIND_BLOCK] = self._next_block[0]
        self._k = 0

    def set_state(self, position_L: ArrayLike, velocity_L: ArrayLike, quat_LB: ArrayLike,
                  omega_B: ArrayLike, rotor_speed: ArrayLike) -> None:
        """Overwrite the continuous state (free flight; time and wind are not touched).

        The quaternion is normalised; ``on_ground`` is cleared (the contact rule runs at the next step).

        Raises
        ------
        ValueError
            Wrong shapes, non-finite values, ``z < 0``, zero quaternion or negative rotor speed.
        """
        r = _vec(position_L, 3, "position_L")
        v = _vec(velocity_L, 3, "velocity_L")
        q = _vec(quat_LB, 4, "quat_LB")
        w = _vec(omega_B, 3, "omega_B")
        rot = _vec(rotor_speed, 4, "rotor_speed")
        if r[2] < 0.0:
            raise ValueError(f"position_L z must be >= 0 (ground), got {r[2]}")
        nq = float(np.linalg.norm(q))
        if nq == 0.0:
            raise ValueError("quat_LB must be non-zero")
        if np.any(rot < 0.0):
            raise ValueError(f"rotor_speed must be >= 0, got {rot.tolist()}")
        x = self._x
        x[0:3], x[3:6], x[6:10], x[10:13], x[13:17] = r, v, q / nq, w, rot
        self._aux[A_ON_GROUND] = 0.0
        self._truth = None
        self._row = None

    # -- stepping -----------------------------------------------------------------------------------
    def step(self, voltage_V: NDArray[np.float64]) -> None:
        """Advance one ``dt`` with the motor voltages (4,) held; they are saturated to ``[0, V_max]``.

        Raises
        ------
        ValueError
            ``voltage_V`` not of 4 elements.
        """
        v = _voltages(voltage_V)
        k = self._k
        _step(self._x, self._aux, v, self._wind_block, k, self._p, self._ws)
        self.stamp_ns += self.dt_ns
        self._truth = None
        self._row = None
        k += 1
        if k == self.WIND_BLOCK:
            self._refill_wind()
            k = 0
        self._k = k

    def advance(self, voltage_V: NDArray[np.float64], n: int) -> Vec:
        """``n`` × :meth:`step` with ``voltage_V`` held; returns the truth after each step, packed.

        Row ``j`` (read-only, layout ``T_*``) is what :meth:`truth` would give after step ``j + 1``;
        :meth:`truth_of_row` makes the :class:`~borea_sim.signals.Truth` of a row. The batch simulator
        uses this for the plant steps of one control step (one kernel call instead of ``2 n``).

        Raises
        ------
        ValueError
            ``voltage_V`` not of 4 elements.
        """
        v = _voltages(voltage_V)
        out = np.empty((n, N_TRUTH))
        done, k = 0, self._k
        while done < n:
            m = min(n - done, self.WIND_BLOCK - k)
            _advance(self._x, self._aux, v, self._wind_block, k, m, self._p, self._ws, out[done:done + m])
            done += m
            k += m
            if k == self.WIND_BLOCK:
                self._refill_wind()
                k = 0
        self._k = k
        self.stamp_ns += n * self.dt_ns
        out.flags.writeable = False
        self._truth = None
        self._row = out[n - 1] if n else None
        return out

    @staticmethod
    def truth_of_row(stamp_ns: int, row: Vec) -> Truth:
        """The :class:`~borea_sim.signals.Truth` of a packed truth vector (a row of :meth:`advance`)."""
        # positional, in field order: stamp, position, velocity, quat, omega, rotor speed and thrust,
        # specific force, wind, on_ground (keywords cost ~0.4 µs per call on this hot path)
        return Truth(
            stamp_ns, row[T_R:T_R + 3], row[T_V:T_V + 3], row[T_Q:T_Q + 4], row[T_W:T_W + 3],
            row[T_ROT:T_ROT + 4], row[T_F:T_F + 4], row[T_SF:T_SF + 3], row[T_WIND:T_WIND + 3],
            row.item(T_GROUND) > 0.5)

    def _refill_wind(self) -> None:
        blk = self._wind_block
        blk[:self.WIND_BLOCK] = self._next_block
        self._next_block = self._wind.next_block()
        blk[self.WIND_BLOCK] = self._next_block[0]

    # -- outputs ------------------------------------------------------------------------------------
    def truth(self) -> Truth:
        """:class:`~borea_sim.signals.Truth` at ``stamp_ns`` (read-only arrays; built once per step)."""
        if self._truth is None:
            self._truth = self.truth_of_row(self.stamp_ns, self.truth_row())
        return self._truth

    def truth_row(self) -> Vec:
        """The packed truth vector at ``stamp_ns`` (read-only, layout ``T_*``; :meth:`truth` unpacks it)."""
        if self._row is None:
            buf = np.empty(N_TRUTH)
            _truth_vector(self._x, self._aux, self._wind_block[self._k], self._p, self._ws, buf)
            buf.flags.writeable = False
            self._row = buf
        return self._row

    @property
    def state(self) -> Vec:
        """Copy of the continuous state vector (layout in the module docstring)."""
        return self._x.copy()

    @property
    def on_ground(self) -> bool:
        """The ground contact holds the vehicle."""
        return bool(self._aux[A_ON_GROUND] > 0.5)

    @property
    def time_s(self) -> float:
        """Simulation time, s."""
        return self.stamp_ns / NS_PER_S

    @property
    def wind_L(self) -> Vec:
        """Wind in L at ``stamp_ns`` (held over the next step)."""
        return self._wind_block[self._k].copy()

    def euler123(self) -> tuple[float, float, float]:
        """Current ``(phi, theta, psi)`` (123 sequence, eq. 1)."""
        return quat_to_euler123(self._x[6:10])

    def state_derivative(self, voltage_V: ArrayLike) -> Vec:
        """ODE right-hand side at the current state, current wind and ``voltage_V`` (no contact forces)."""
        v = _vec(voltage_V, 4, "voltage_V")
        dx = np.zeros(N_STATE)
        _derivative(self._x, v, self._wind_block[self._k], self._p, dx)
        return dx


def benchmark_step(vehicle: VehicleParams, environment: EnvironmentParams, n_steps: int = 20000,
                   repeats: int = 5) -> float:
    """Best-of-``repeats`` cost of :meth:`Plant.step` in µs (hover-ish flight, wind as configured)."""
    plant = Plant(vehicle, environment, 0.005, seed=0)
    volts = np.full(4, vehicle.hover_voltage_V * 1.02)
    plant.step(volts)  # compile / warm up
    best = math.inf
    for _ in range(repeats):
        plant.reset()
        t0 = time.perf_counter()
        for _ in range(n_steps):
            plant.step(volts)
        best = min(best, (time.perf_counter() - t0) / n_steps)
    return best * 1e6
