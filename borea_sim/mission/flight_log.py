"""The per-control-step flight log (``log.csv``) shared by the batch simulator and the node graph.

One numba kernel writes every row (:func:`_write_row`): the batch simulator gives it the plant's packed
truth (:meth:`FlightLog.record_packed`), the node graph a :class:`Truth` packed into the same layout
(:meth:`FlightLog.record`). The columns are declared once, by name (:data:`ROW`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from borea_sim._compiled.jit import njit
from borea_sim.layout import Layout, table_layout
from borea_sim.maths.arrays import Vec
from borea_sim.maths.frames import euler123_of
from borea_sim.maths.kinematics import tilt_from_euler
from borea_sim.signals import TRUTH_ROW, GuidanceState, NavEstimate, RotorCommand, Truth

__all__ = ["COLUMNS", "CSV_HEADER", "EST", "REF", "ROW", "FlightLog", "format_rows", "read_log"]

#: the fields of :class:`Truth` that are arrays (all but ``stamp_ns`` and ``on_ground``), as in its row
_TRUTH_FIELDS = TRUTH_ROW._fields[:-2]

#: log.csv, its column groups in file order (SI units, frame L; q rotates body to L; angles are the 123 Euler
#: angles; ``ref_*`` guidance, ``est_*`` navigation; ``tilt`` eq. (10) of the true attitude). The one
#: statement of the columns: :data:`COLUMNS` and the row kernel's offsets follow from it.
ROW = table_layout(
    "FlightLogRow",
    t=("t",), position_L=("x", "y", "z"), velocity_L=("vx", "vy", "vz"), quat_LB=("qw", "qx", "qy", "qz"),
    euler=("roll", "pitch", "yaw"), omega_B=("p", "q", "r"),
    ref_position=("x_ref", "y_ref", "z_ref"), ref_velocity=("vx_ref", "vy_ref", "vz_ref"),
    ref_acceleration=("ax_ref", "ay_ref", "az_ref"), ref_jerk_xy=("jx_ref", "jy_ref"),
    ref_snap_xy=("snap_x_ref", "snap_y_ref"),
    est_position=("x_est", "y_est", "z_est"), est_velocity=("vx_est", "vy_est", "vz_est"),
    est_euler=("roll_est", "pitch_est", "yaw_est"), est_disturbance=("dx_est", "dy_est", "dz_est"),
    est_tilt=("tilt_x_est", "tilt_y_est"), tilt=("tilt_x", "tilt_y"),
    model_error=("ex_model", "ey_model", "ez_model"),
    rotor_thrust=("f1", "f2", "f3", "f4"), rotor_speed=("w1", "w2", "w3", "w4"),
    command=("cmd1", "cmd2", "cmd3", "cmd4"), wind_L=("wind_x", "wind_y", "wind_z"),
    phase_h=("phase_h",), phase_v=("phase_v",), on_ground=("on_ground",),
)
#: Column names of log.csv.
COLUMNS: tuple[str, ...] = ROW.columns()
_IDX = {c: k for k, c in enumerate(COLUMNS)}
#: The first line of log.csv.
CSV_HEADER: str = ",".join(COLUMNS) + "\n"
_CSV_LINE = ",".join(["%.17g"] * len(COLUMNS)) + "\n"

#: what the row kernel takes of the reference (:class:`GuidanceState`) and of the estimate
#: (:class:`NavEstimate`), packed by :func:`_pack_reference` and :func:`_pack_estimate`
REF = Layout("LogReference", position=3, velocity=3, acceleration=3, jerk_xy=2, snap_xy=2, phase_h=1,
             phase_v=1)
EST = Layout("LogEstimate", position=3, velocity=3, quat=4, disturbance=3, tilt=2, model_error=3)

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
        self._truth = np.zeros(TRUTH_ROW.size)
        self._ref = np.zeros(REF.size)
        self._est = np.zeros(EST.size)

    def record(self, truth: Truth, ref: GuidanceState, est: NavEstimate, cmd: RotorCommand) -> None:
        """Append the row of one control step (truth at the step, before the command acts): the
        :class:`Truth` packed (:data:`~borea_sim.signals.TRUTH_ROW`), then :meth:`record_packed`."""
        row = self._truth
        for name in _TRUTH_FIELDS:
            row[TRUTH_ROW.slice(name)] = getattr(truth, name)
        row[TRUTH_ROW.on_ground] = 1.0 if truth.on_ground else 0.0
        self.record_packed(truth.stamp_ns, row, ref, est, cmd)

    def record_packed(self, stamp_ns: int, truth: NDArray[np.float64], ref: GuidanceState, est: NavEstimate,
                      cmd: RotorCommand) -> None:
        """:meth:`record` from the packed truth row (:data:`~borea_sim.signals.TRUTH_ROW`: what the
        plant's kernels give the batch simulator), in one kernel call (:func:`_write_row`)."""
        self._grow()
        _write_row(self.data[self.n], stamp_ns * 1e-9, truth, cmd.normalized, _pack_reference(ref, self._ref),
                   _pack_estimate(est, self._est))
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


def _pack_reference(ref: GuidanceState, out: Vec) -> Vec:
    """``ref`` into ``out``, in :data:`REF` order (one assignment: ~2 µs a step less than field by field;
    tests/test_control_kernels.py checks every log column by name)."""
    j, s = ref.jerk_m_s3, ref.snap_m_s4
    out[:] = (*ref.position_m, *ref.velocity_m_s, *ref.acceleration_m_s2, j[0], j[1], s[0], s[1],
              ref.phase_horizontal, ref.phase_vertical)
    return out


def _pack_estimate(est: NavEstimate, out: Vec) -> Vec:
    """``est`` into ``out``, in :data:`EST` order (as :func:`_pack_reference`)."""
    out[:] = (*est.position_m, *est.velocity_m_s, *est.orientation_wxyz, *est.accel_disturbance_m_s2,
              *est.tilt,
              *est.model_error_m)
    return out


@njit
def _write_row(row: Vec, t_s: float, truth: Vec, command: Vec, ref: Vec, est: Vec) -> None:
    """One row of log.csv (layout :data:`ROW`): the truth (layout :data:`~borea_sim.signals.TRUTH_ROW`)
    with its Euler angles and tilt (eq. 10), the reference (:data:`REF`), the estimate (:data:`EST`, its
    Euler angles from ``q``), the command."""
    row[ROW.t] = t_s
    for k in range(3):
        row[ROW.position_L + k] = truth[TRUTH_ROW.position_L + k]
        row[ROW.velocity_L + k] = truth[TRUTH_ROW.velocity_L + k]
        row[ROW.omega_B + k] = truth[TRUTH_ROW.omega_B + k]
        row[ROW.wind_L + k] = truth[TRUTH_ROW.wind_L + k]
        row[ROW.ref_position + k] = ref[REF.position + k]
        row[ROW.ref_velocity + k] = ref[REF.velocity + k]
        row[ROW.ref_acceleration + k] = ref[REF.acceleration + k]
        row[ROW.est_position + k] = est[EST.position + k]
        row[ROW.est_velocity + k] = est[EST.velocity + k]
        row[ROW.est_disturbance + k] = est[EST.disturbance + k]
        row[ROW.model_error + k] = est[EST.model_error + k]
    for k in range(4):
        row[ROW.quat_LB + k] = truth[TRUTH_ROW.quat_LB + k]
        row[ROW.rotor_thrust + k] = truth[TRUTH_ROW.rotor_thrust + k]
        row[ROW.rotor_speed + k] = truth[TRUTH_ROW.rotor_speed + k]
        row[ROW.command + k] = command[k]
    for k in range(2):
        row[ROW.ref_jerk_xy + k] = ref[REF.jerk_xy + k]
        row[ROW.ref_snap_xy + k] = ref[REF.snap_xy + k]
        row[ROW.est_tilt + k] = est[EST.tilt + k]
    q = TRUTH_ROW.quat_LB
    phi, theta, psi = euler123_of(truth[q], truth[q + 1], truth[q + 2], truth[q + 3])
    row[ROW.euler], row[ROW.euler + 1], row[ROW.euler + 2] = phi, theta, psi
    e = EST.quat
    ephi, etheta, epsi = euler123_of(est[e], est[e + 1], est[e + 2], est[e + 3])
    row[ROW.est_euler], row[ROW.est_euler + 1], row[ROW.est_euler + 2] = ephi, etheta, epsi
    row[ROW.tilt], row[ROW.tilt + 1] = tilt_from_euler(phi, theta)
    row[ROW.phase_h], row[ROW.phase_v] = ref[REF.phase_h], ref[REF.phase_v]
    row[ROW.on_ground] = 1.0 if truth[TRUTH_ROW.on_ground] > 0.5 else 0.0


def read_log(path: str | Path) -> dict[str, NDArray[np.float64]]:
    """Read a ``log.csv`` back into ``{column: array}``."""
    with open(path, encoding="utf-8") as fh:
        header = fh.readline().strip().split(",")
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return {name: data[:, k] for k, name in enumerate(header)}
