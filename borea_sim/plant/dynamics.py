"""The nonlinear quadrotor plant: CoM (3), attitude (quaternion + Euler eq. 7), rotors (6), wind, ground.

State (flat ``float64``, layout :data:`X`): position ``r`` in L (ENU), m; velocity ``v`` in L, m/s; the
body-to-L quaternion ``q`` (w, x, y, z); body rate ``omega_B``, rad/s; rotor speeds ``omega_k`` (>= 0), rad/s.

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
from borea_sim.layout import Layout
from borea_sim.maths.arrays import Vec
from borea_sim.maths.frames import quat_matrix_entries, quat_to_euler123
from borea_sim.plant.aerodynamics import parasitic_drag, rotor_drag
from borea_sim.plant.battery import bus_voltage
from borea_sim.plant.rotor import speed_rate
from borea_sim.plant.vehicle import VehicleParams
from borea_sim.plant.wind import EnvironmentParams, WindField
from borea_sim.signals import NS_PER_S, TRUTH_ROW, Truth, s_to_ns

__all__ = ["AUX", "N_STATE", "P", "Plant", "X", "benchmark_step", "pack_params"]


#: the continuous state (module docstring), named as in :class:`~borea_sim.signals.Truth`
X = Layout("PlantState", position_L=3, velocity_L=3, quat_LB=4, omega_B=3, rotor_speed=4)
N_STATE = X.size

#: the kernels' parameter vector (:func:`pack_params`): SI, as in :class:`VehicleParams`
P = Layout("PlantParams", mass=1, g=1, J=3, c_f=1, c_m=1, J_r=1, q=1, b=1, v_max=1, c_w=1, rho=1, CdA=3,
           hub_B=12, thrust_dir_B=12, spin_sign=4, reaction=1, dt=1, thrust_scale=4, battery_R=1, k_e=1,
           R_m=1, I_0=1)

#: the discrete state: contact flag, held yaw and horizontal position
AUX = Layout("PlantAux", on_ground=1, yaw=1, x=1, y=1)

#: the kernels' scratch: 4 RK stages, 1 stage state, 1 derivative, 4 zero volts, the bus voltages
WS = Layout("PlantWorkspace", k1=N_STATE, k2=N_STATE, k3=N_STATE, k4=N_STATE, stage=N_STATE, deriv=N_STATE,
            zero_volts=4, bus_volts=4)

#: the packed truth (:data:`borea_sim.signals.TRUTH_ROW`) starts with the state: one copy fills it
assert TRUTH_ROW.omega_B == X.omega_B and TRUTH_ROW.quat_LB == X.quat_LB
#: the truth row's fields as slices (the :class:`Truth` of a row, :meth:`Plant.truth_of_row`)
_T_R, _T_V, _T_Q, _T_W, _T_ROT, _T_F, _T_SF, _T_WIND = (TRUTH_ROW.slice(f) for f in TRUTH_ROW._fields[:8])


@njit
def _derivative(x, volt, wind, p, dx):
    """Right-hand side of the plant ODE at ``x`` with held ``volt`` (4,) and ``wind`` (3,) -> ``dx``."""
    qw, qx, qy, qz = x[X.quat_LB], x[X.quat_LB + 1], x[X.quat_LB + 2], x[X.quat_LB + 3]
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = quat_matrix_entries(qw, qx, qy, qz)
    # body velocity w.r.t. the air, B axes: R^T (v - wind)
    ax_, ay_, az_ = x[X.velocity_L] - wind[0], x[X.velocity_L + 1] - wind[1], x[X.velocity_L + 2] - wind[2]
    ux = r00 * ax_ + r10 * ay_ + r20 * az_
    uy = r01 * ax_ + r11 * ay_ + r21 * az_
    uz = r02 * ax_ + r12 * ay_ + r22 * az_
    wx, wy, wz = x[X.omega_B], x[X.omega_B + 1], x[X.omega_B + 2]

    cf, cm, jr, cw = p[P.c_f], p[P.c_m], p[P.J_r], p[P.c_w]
    q, b, vmax = p[P.q], p[P.b], p[P.v_max]
    react = p[P.reaction]
    fx = fy = fz = 0.0
    mx = my = mz = 0.0
    hx = hy = hz = 0.0
    for k in range(4):
        om = x[X.rotor_speed + k]
        if om < 0.0:
            om = 0.0
        px, py, pz = p[P.hub_B + 3 * k], p[P.hub_B + 3 * k + 1], p[P.hub_B + 3 * k + 2]
        nx, ny, nz = p[P.thrust_dir_B + 3 * k], p[P.thrust_dir_B + 3 * k + 1], p[P.thrust_dir_B + 3 * k + 2]
        s = p[P.spin_sign + k]
        f = cf * om * om * p[P.thrust_scale + k]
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
        dx[X.rotor_speed + k] = omd
        if react != 0.0:
            rr = s * jr * omd           # -sigma_k J_r w_k'
            mx += rr * nx
            my += rr * ny
            mz += rr * nz
    dpx, dpy, dpz = parasitic_drag(p[P.rho], p[P.CdA], p[P.CdA + 1], p[P.CdA + 2], ux, uy, uz)
    fx += dpx
    fy += dpy
    fz += dpz

    m = p[P.mass]
    dx[X.position_L] = x[X.velocity_L]
    dx[X.position_L + 1] = x[X.velocity_L + 1]
    dx[X.position_L + 2] = x[X.velocity_L + 2]
    dx[X.velocity_L] = (r00 * fx + r01 * fy + r02 * fz) / m
    dx[X.velocity_L + 1] = (r10 * fx + r11 * fy + r12 * fz) / m
    dx[X.velocity_L + 2] = (r20 * fx + r21 * fy + r22 * fz) / m - p[P.g]
    dx[X.quat_LB] = 0.5 * (-qx * wx - qy * wy - qz * wz)
    dx[X.quat_LB + 1] = 0.5 * (qw * wx + qy * wz - qz * wy)
    dx[X.quat_LB + 2] = 0.5 * (qw * wy - qx * wz + qz * wx)
    dx[X.quat_LB + 3] = 0.5 * (qw * wz + qx * wy - qy * wx)
    jx, jy, jz = p[P.J], p[P.J + 1], p[P.J + 2]
    lx, ly, lz = jx * wx + hx, jy * wy + hy, jz * wz + hz
    dx[X.omega_B] = (mx - (wy * lz - wz * ly)) / jx
    dx[X.omega_B + 1] = (my - (wz * lx - wx * lz)) / jy
    dx[X.omega_B + 2] = (mz - (wx * ly - wy * lx)) / jz


@njit
def _ground_contact(x, aux, wind, p, ws):
    """Apply the landing rule after a step (see module docstring); updates ``x`` and ``aux``."""
    if x[X.position_L + 2] > 0.0:
        aux[AUX.on_ground] = 0.0
        return
    if aux[AUX.on_ground] > 0.5:  # still standing: legs hold heading and place
        yaw, gx, gy = aux[AUX.yaw], aux[AUX.x], aux[AUX.y]
    else:  # touchdown: keep the current heading (123 psi) and place
        qw, qx, qy, qz = x[X.quat_LB], x[X.quat_LB + 1], x[X.quat_LB + 2], x[X.quat_LB + 3]
        yaw = math.atan2(-2.0 * (qx * qy - qw * qz), 1.0 - 2.0 * (qy * qy + qz * qz))
        gx, gy = x[X.position_L], x[X.position_L + 1]
    xl = ws[WS.stage:WS.stage + N_STATE]
    for i in range(N_STATE):
        xl[i] = x[i]
    for i in range(X.quat_LB):  # at rest: position (set below) and velocity
        xl[i] = 0.0
    xl[X.position_L], xl[X.position_L + 1] = gx, gy
    xl[X.quat_LB] = math.cos(0.5 * yaw)
    xl[X.quat_LB + 1] = 0.0
    xl[X.quat_LB + 2] = 0.0
    xl[X.quat_LB + 3] = math.sin(0.5 * yaw)
    xl[X.omega_B] = xl[X.omega_B + 1] = xl[X.omega_B + 2] = 0.0
    d = ws[WS.deriv:WS.deriv + N_STATE]
    _derivative(xl, ws[WS.zero_volts:WS.zero_volts + 4], wind, p, d)
    if d[X.velocity_L + 2] <= 0.0:
        for i in range(X.rotor_speed):  # all but the rotors
            x[i] = xl[i]
        aux[AUX.on_ground] = 1.0
        aux[AUX.yaw] = yaw
        aux[AUX.x] = gx
        aux[AUX.y] = gy
    else:
        x[X.position_L + 2] = 0.0
        if x[X.velocity_L + 2] < 0.0:
            x[X.velocity_L + 2] = 0.0
        aux[AUX.on_ground] = 0.0


@njit
def _step(x, aux, volt, wind_block, idx, p, ws):
    """One RK4 step of ``p[P.dt]`` with ``volt`` and ``wind_block[idx]`` held, then ground contact.

    With a battery resistance (``p[P.battery_R] > 0``, a dispersed plant) the motors see the command on
    the sagging bus, :func:`~borea_sim.plant.battery.bus_voltage` at the step's start (held over it)."""
    if p[P.battery_R] > 0.0:
        vmax = p[P.v_max]
        w = X.rotor_speed
        ratio = bus_voltage(vmax, p[P.battery_R], x[w], x[w + 1], x[w + 2], x[w + 3], p[P.c_m], p[P.k_e],
                            p[P.R_m], p[P.I_0]) / vmax
        va = ws[WS.bus_volts:WS.bus_volts + 4]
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
    h = p[P.dt]
    k1 = ws[WS.k1:WS.k1 + N_STATE]
    k2 = ws[WS.k2:WS.k2 + N_STATE]
    k3 = ws[WS.k3:WS.k3 + N_STATE]
    k4 = ws[WS.k4:WS.k4 + N_STATE]
    xs = ws[WS.stage:WS.stage + N_STATE]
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
    q = X.quat_LB
    n = math.sqrt(x[q] * x[q] + x[q + 1] * x[q + 1] + x[q + 2] * x[q + 2] + x[q + 3] * x[q + 3])
    for i in range(X.quat_LB, X.quat_LB + 4):
        x[i] /= n
    for i in range(X.rotor_speed, X.rotor_speed + 4):
        if x[i] < 0.0:
            x[i] = 0.0


@njit
def _truth_vector(x, aux, wind, p, ws, out):
    """Fill the truth vector (layout :data:`~borea_sim.signals.TRUTH_ROW`): state, thrusts, specific force
    in B, wind."""
    for i in range(X.rotor_speed):  # the state without the rotors: the truth row's head
        out[i] = x[i]
    if x[X.quat_LB] < 0.0:  # canonical quaternion, w >= 0
        for i in range(X.quat_LB, X.quat_LB + 4):
            out[i] = -x[i]
    for k in range(4):
        om = x[X.rotor_speed + k]
        out[TRUTH_ROW.rotor_speed + k] = om
        out[TRUTH_ROW.rotor_thrust + k] = p[P.c_f] * om * om * p[P.thrust_scale + k]
    qw, qx, qy, qz = x[X.quat_LB], x[X.quat_LB + 1], x[X.quat_LB + 2], x[X.quat_LB + 3]
    r02 = 2.0 * (qx * qz + qw * qy)
    r12 = 2.0 * (qy * qz - qw * qx)
    r22 = 1.0 - 2.0 * (qx * qx + qy * qy)
    g = p[P.g]
    if aux[AUX.on_ground] > 0.5:  # at rest on the legs: the ground supplies exactly -(weight + forces)
        ax_, ay_, az_ = 0.0, 0.0, g
    else:
        d = ws[WS.deriv:WS.deriv + N_STATE]
        _derivative(x, ws[WS.zero_volts:WS.zero_volts + 4], wind, p, d)
        ax_, ay_, az_ = d[X.velocity_L], d[X.velocity_L + 1], d[X.velocity_L + 2] + g
    r00 = 1.0 - 2.0 * (qy * qy + qz * qz)
    r10 = 2.0 * (qx * qy + qw * qz)
    r20 = 2.0 * (qx * qz - qw * qy)
    r01 = 2.0 * (qx * qy - qw * qz)
    r11 = 1.0 - 2.0 * (qx * qx + qz * qz)
    r21 = 2.0 * (qy * qz + qw * qx)
    out[TRUTH_ROW.specific_force_B] = r00 * ax_ + r10 * ay_ + r20 * az_
    out[TRUTH_ROW.specific_force_B + 1] = r01 * ax_ + r11 * ay_ + r21 * az_
    out[TRUTH_ROW.specific_force_B + 2] = r02 * ax_ + r12 * ay_ + r22 * az_
    out[TRUTH_ROW.wind_L] = wind[0]
    out[TRUTH_ROW.wind_L + 1] = wind[1]
    out[TRUTH_ROW.wind_L + 2] = wind[2]
    out[TRUTH_ROW.on_ground] = aux[AUX.on_ground]


@njit
def _advance(x, aux, volt, wind_block, idx, n, p, ws, out):
    """``n`` steps of :func:`_step` from wind row ``idx`` (``idx + n <= WIND_BLOCK``), the truth vector
    after each one into ``out[j]`` (what :meth:`Plant.step` then :meth:`Plant.truth` compute, n times)."""
    for j in range(n):
        _step(x, aux, volt, wind_block, idx + j, p, ws)
        _truth_vector(x, aux, wind_block[idx + j + 1], p, ws, out[j])


def pack_params(vehicle: VehicleParams, environment: EnvironmentParams, dt_s: float) -> Vec:
    """Flatten the vehicle/environment into the kernel's parameter vector (layout :data:`P`)."""
    r = vehicle.rotor
    p = np.zeros(P.size)
    p[P.mass] = vehicle.mass_kg
    p[P.g] = environment.gravity_m_s2
    p[P.slice("J")] = vehicle.inertia_kg_m2
    p[P.c_f], p[P.c_m], p[P.J_r], p[P.q], p[P.b] = r.c_f, r.c_m, r.J_r, r.q_per_s, r.b_rad_per_s_per_V
    p[P.v_max], p[P.c_w], p[P.rho] = r.v_max_V, r.drag_coeff, environment.air_density_kg_m3
    p[P.CdA:P.CdA + 3] = vehicle.parasitic_drag_area_m2
    p[P.hub_B:P.hub_B + 12] = vehicle.rotor_positions_B().ravel()
    p[P.thrust_dir_B:P.thrust_dir_B + 12] = vehicle.thrust_directions_B().ravel()
    p[P.spin_sign:P.spin_sign + 4] = vehicle.spin_sign
    p[P.reaction] = 1.0 if vehicle.rotor_reaction_torque else 0.0
    p[P.dt] = dt_s
    p[P.thrust_scale:P.thrust_scale + 4] = vehicle.rotor_thrust_scale
    p[P.battery_R] = vehicle.battery_resistance_ohm
    p[P.k_e], p[P.R_m] = vehicle.motor_k_e, vehicle.motor_resistance_ohm
    p[P.I_0] = vehicle.motor_no_load_current_A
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
        self._aux = np.zeros(AUX.size)
        self._ws = np.zeros(WS.size)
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
        x[X.position_L:X.position_L + 2] = pos[0:2]
        x[X.quat_LB] = math.cos(0.5 * yaw_rad)
        x[X.quat_LB + 3] = math.sin(0.5 * yaw_rad)
        self._aux[AUX.on_ground] = 1.0
        self._aux[AUX.yaw] = math.atan2(math.sin(yaw_rad), math.cos(yaw_rad))
        self._aux[AUX.x], self._aux[AUX.y] = pos[0], pos[1]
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
        x[X.slice("position_L")], x[X.slice("velocity_L")], x[X.slice("quat_LB")] = r, v, q / nq
        x[X.slice("omega_B")], x[X.slice("rotor_speed")] = w, rot
        self._aux[AUX.on_ground] = 0.0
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

        Row ``j`` (read-only, layout :data:`~borea_sim.signals.TRUTH_ROW`) is what :meth:`truth` would give
        after step ``j + 1``; :meth:`truth_of_row` makes the :class:`~borea_sim.signals.Truth` of a row. The
        batch simulator uses this for the plant steps of one control step (one kernel call instead of
        ``2 n``).

        Raises
        ------
        ValueError
            ``voltage_V`` not of 4 elements.
        """
        v = _voltages(voltage_V)
        out = np.empty((n, TRUTH_ROW.size))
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
            stamp_ns, row[_T_R], row[_T_V], row[_T_Q], row[_T_W], row[_T_ROT], row[_T_F], row[_T_SF],
            row[_T_WIND], row.item(TRUTH_ROW.on_ground) > 0.5)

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
        """The packed truth vector at ``stamp_ns`` (read-only, layout :data:`~borea_sim.signals.TRUTH_ROW`;
        :meth:`truth` unpacks it)."""
        if self._row is None:
            buf = np.empty(TRUTH_ROW.size)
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
        return bool(self._aux[AUX.on_ground] > 0.5)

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
        return quat_to_euler123(self._x[X.slice("quat_LB")])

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
