"""The per-control-step flight log (``log.csv``) shared by the batch simulator and the node graph.

The batch simulator writes a row with one numba kernel (:meth:`FlightLog.record_packed`, from the
plant's packed truth); the node graph with :meth:`FlightLog.record` (from a :class:`Truth`). Both give
the same row.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from borea_sim._compiled.jit import njit
from borea_sim.maths.frames import euler123_of, quat_to_euler123
from borea_sim.maths.kinematics import tilt_from_euler
from borea_sim.plant.dynamics import T_F, T_GROUND, T_Q, T_R, T_ROT, T_V, T_W, T_WIND
from borea_sim.signals import GuidanceState, NavEstimate, RotorCommand, Truth

__all__ = ["COLUMNS", "CSV_HEADER", "FlightLog", "format_rows", "read_log"]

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
#: The first line of log.csv.
CSV_HEADER: str = ",".join(COLUMNS) + "\n"
_CSV_LINE = ",".join(["%.17g"] * len(COLUMNS)) + "\n"

Seq = list[float] | tuple[float, ...]


class FlightLog:
    """Preallocated log; :meth:`record` one row per control step."""

    def __init__(self, n_rows: int, storage: NDArray[np.float64] | None = None) -> None:
        """``n_rows`` rows of NaN; in ``storage`` (shape ``(n_rows, len(COLUMNS))``, e.g. shared memory:
        :mod:`borea_sim.mission.log_stream`) when given."""
        if storage is None:
            self.data = np.full((n_rows, len(COLUMNS)), np.nan)
        else:
            if storage.shape != (n_rows, len(COLUMNS)):
                raise ValueError(f"log storage of shape {storage.shape}, expected {(n_rows, len(COLUMNS))}")
            storage.fill(np.nan)
            self.data = storage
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
            *est.tilt, *tilt_from_euler(phi, theta),
            *est.model_error_m,
            *thrust, *speed, *_seq(cmd.normalized), *wind,
            ref.phase_horizontal, ref.phase_vertical, float(on_ground),
        ]
        self._grow()
        self.data[self.n] = row
        self.n += 1

    def record_packed(self, stamp_ns: int, truth: NDArray[np.float64], ref: GuidanceState, est: NavEstimate,
                      cmd: RotorCommand) -> None:
        """:meth:`record` from the plant's packed truth row (``borea_sim.plant.dynamics`` ``T_*``
        layout), in one kernel call (:func:`_write_row`): the same row as :meth:`record_parts`."""
        self._grow()
        rj, rs = ref.jerk_m_s3, ref.snap_m_s4
        _write_row(self.data, self.n, stamp_ns * 1e-9, truth, cmd.normalized,
                   *ref.position_m, *ref.velocity_m_s, *ref.acceleration_m_s2, rj[0], rj[1], rs[0], rs[1],
                   ref.phase_horizontal, ref.phase_vertical,
                   *est.position_m, *est.velocity_m_s, *est.orientation_wxyz, *est.accel_disturbance_m_s2,
                   *est.tilt, *est.model_error_m)
        self.n += 1

    def _grow(self) -> None:
        if self.n >= len(self.data):
            self.data = np.vstack([self.data, np.full_like(self.data, np.nan)])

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
        Path(path).write_bytes((CSV_HEADER + format_rows(self.rows())).encode("latin-1"))


def format_rows(rows: NDArray[np.float64]) -> str:
    """The lines of log.csv for ``rows`` (after :data:`CSV_HEADER`): ``%.17g``, comma-separated. Rows
    format independently, so the lines of consecutive slices concatenate to those of the whole table."""
    return (_CSV_LINE * rows.shape[0]) % tuple(rows.ravel().tolist())


@njit
def _write_row(data: NDArray[np.float64], n: int, t_s: float, truth: NDArray[np.float64],
               normalized: NDArray[np.float64], ref_x: float, ref_y: float, ref_z: float, ref_vx: float,
               ref_vy: float, ref_vz: float, ref_ax: float, ref_ay: float, ref_az: float, ref_jx: float,
               ref_jy: float, ref_sx: float, ref_sy: float, phase_h: int, phase_v: int,
               est_x: float, est_y: float, est_z: float, est_vx: float, est_vy: float, est_vz: float,
               qw: float, qx: float, qy: float, qz: float, est_dx: float, est_dy: float, est_dz: float,
               tilt_x: float, tilt_y: float, ex: float, ey: float, ez: float) -> None:
    """Row ``n`` of ``data`` in :data:`COLUMNS` order: the truth (packed, ``T_*``) with its Euler angles
    and tilt (eq. 10), the reference, the estimate (its Euler angles from ``q``), the command."""
    row = data[n]
    row[0] = t_s
    for k in range(3):
        row[1 + k] = truth[T_R + k]
        row[4 + k] = truth[T_V + k]
        row[14 + k] = truth[T_W + k]
        row[61 + k] = truth[T_WIND + k]
    for k in range(4):
        row[7 + k] = truth[T_Q + k]
        row[49 + k] = truth[T_F + k]
        row[53 + k] = truth[T_ROT + k]
        row[57 + k] = normalized[k]
    phi, theta, psi = euler123_of(truth[T_Q], truth[T_Q + 1], truth[T_Q + 2], truth[T_Q + 3])
    row[11], row[12], row[13] = phi, theta, psi
    row[17], row[18], row[19] = ref_x, ref_y, ref_z
    row[20], row[21], row[22] = ref_vx, ref_vy, ref_vz
    row[23], row[24], row[25] = ref_ax, ref_ay, ref_az
    row[26], row[27], row[28], row[29] = ref_jx, ref_jy, ref_sx, ref_sy
    row[30], row[31], row[32] = est_x, est_y, est_z
    row[33], row[34], row[35] = est_vx, est_vy, est_vz
    ephi, etheta, epsi = euler123_of(qw, qx, qy, qz)
    row[36], row[37], row[38] = ephi, etheta, epsi
    row[39], row[40], row[41] = est_dx, est_dy, est_dz
    row[42], row[43] = tilt_x, tilt_y
    row[44], row[45] = tilt_from_euler(phi, theta)
    row[46], row[47], row[48] = ex, ey, ez
    row[64], row[65] = phase_h, phase_v
    row[66] = 1.0 if truth[T_GROUND] > 0.5 else 0.0


def _seq(v: NDArray[np.float64] | tuple[float, ...]) -> list[float] | tuple[float, ...]:
    """Python floats of a small vector (``tolist`` is far cheaper than iterating an array)."""
    return v.tolist() if type(v) is np.ndarray else v  # type: ignore[no-any-return]


def read_log(path: str | Path) -> dict[str, NDArray[np.float64]]:
    """Read a ``log.csv`` back into ``{column: array}``."""
    with open(path, encoding="utf-8") as fh:
        header = fh.readline().strip().split(",")
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return {name: data[:, k] for k, name in enumerate(header)}
