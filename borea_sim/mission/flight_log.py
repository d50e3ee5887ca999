"""The per-control-step flight log (``log.csv``) shared by the batch simulator and the node graph."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from borea_sim.frames import quat_to_euler123
from borea_sim.signals import GuidanceState, NavEstimate, RotorCommand, Truth

__all__ = ["COLUMNS", "FlightLog", "read_log"]

#: Column names of log.csv (SI units, frame L; q rotates body to L; angles are the 123 Euler angles).
COLUMNS: tuple[str, ...] = (
    "t", "x", "y", "z", "vx", "vy", "vz", "qw", "qx", "qy", "qz", "roll", "pitch", "yaw",
    "p", "q", "r",
    "x_ref", "y_ref", "z_ref", "vx_ref", "vy_ref", "vz_ref", "ax_ref", "ay_ref", "az_ref",
    "jx_ref", "jy_ref", "snap_x_ref", "snap_y_ref",
    "x_est", "y_est", "z_est", "vx_est", "vy_est", "vz_est", "roll_est", "pitch_est", "yaw_est",
    "dx_est", "dy_est", "dz_est", "tilt_x_est", "tilt_y_est", "tilt_x", "tilt_y",
    "ex_model", "ey_model", "ez_model",
    "f1", "f2", "f3", "f4", "w1", "w2", "w3", "w4", "cmd1", "cmd2", "cmd3", "cmd4",
    "wind_x", "wind_y", "wind_z", "phase_h", "phase_v", "on_ground",
)
_IDX = {c: k for k, c in enumerate(COLUMNS)}

Seq = list[float] | tuple[float, ...]


class FlightLog:
    """Preallocated log; :meth:`record` one row per control step."""

    def __init__(self, n_rows: int) -> None:
        self.data = np.full((n_rows, len(COLUMNS)), np.nan)
        self.n = 0

    def record(self, truth: Truth, ref: GuidanceState, est: NavEstimate, cmd: RotorCommand) -> None:
        """Append the row of one control step (truth at the step, before the command acts)."""
        self.record_parts(truth.stamp_ns, _seq(truth.position_L), _seq(truth.velocity_L), _seq(truth.quat_LB),
                          _seq(truth.omega_B), _seq(truth.rotor_thrust), _seq(truth.rotor_speed),
                          _seq(truth.wind_L), truth.on_ground, ref, est, cmd)

    def record_parts(self, stamp_ns: int, position: Seq, velocity: Seq, quat: Seq, omega: Seq, thrust: Seq,
                     speed: Seq, wind: Seq, on_ground: bool, ref: GuidanceState, est: NavEstimate,
                     cmd: RotorCommand) -> None:
        """:meth:`record` from the truth's parts as float sequences (the batch simulator has them packed,
        without a :class:`~borea_sim.signals.Truth`)."""
        phi, theta, psi = quat_to_euler123(quat)
        ephi, etheta, epsi = quat_to_euler123(est.orientation_wxyz)
        row = [
            stamp_ns * 1e-9, *position, *velocity, *quat, phi, theta, psi, *omega,
            *ref.position_m, *ref.velocity_m_s, *ref.acceleration_m_s2, ref.jerk_m_s3[0], ref.jerk_m_s3[1],
            ref.snap_m_s4[0], ref.snap_m_s4[1],
            *est.position_m, *est.velocity_m_s, ephi, etheta, epsi, *est.accel_disturbance_m_s2,
            *est.tilt, math.sin(phi) * math.cos(theta), math.sin(theta),
            *est.model_error_m,
            *thrust, *speed, *_seq(cmd.normalized), *wind,
            ref.phase_horizontal, ref.phase_vertical, float(on_ground),
        ]
        if self.n >= len(self.data):
            self.data = np.vstack([self.data, np.full_like(self.data, np.nan)])
        self.data[self.n] = row
        self.n += 1

    def rows(self) -> NDArray[np.float64]:
        return self.data[: self.n]

    def column(self, name: str) -> NDArray[np.float64]:
        return self.data[: self.n, _IDX[name]]

    def write_csv(self, path: str | Path) -> None:
        """Write ``log.csv`` with full float precision (``%.17g``: lossless round trip).

        The bytes of ``np.savetxt(path, rows, delimiter=",", header=…, comments="", fmt="%.17g")``, with
        the same ``%`` formatting, in one operation over the whole table instead of one per row (the
        per-row work was ~15 % of writing the log; the float formatting itself is the rest).
        """
        rows = self.rows()
        line = ",".join(["%.17g"] * rows.shape[1]) + "\n"
        text = ",".join(COLUMNS) + "\n" + (line * rows.shape[0]) % tuple(rows.ravel().tolist())
        Path(path).write_bytes(text.encode("latin-1"))


def _seq(v: NDArray[np.float64] | tuple[float, ...]) -> list[float] | tuple[float, ...]:
    """Python floats of a small vector (``tolist`` is far cheaper than iterating an array)."""
    return v.tolist() if type(v) is np.ndarray else v  # type: ignore[no-any-return]


def read_log(path: str | Path) -> dict[str, NDArray[np.float64]]:
    """Read a ``log.csv`` back into ``{column: array}``."""
    with open(path, encoding="utf-8") as fh:
        header = fh.readline().strip().split(",")
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return {name: data[:, k] for k, name in enumerate(header)}
