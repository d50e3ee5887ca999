"""The paper's figures (2–6) from a flight log, as PNG files (matplotlib, Agg backend)."""

from __future__ import annotations

import os
import sys
from collections.abc import Mapping
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from numpy.typing import NDArray

__all__ = ["FIGURES", "main", "write_figures"]

Cols = Mapping[str, NDArray[np.float64]]
FIGURES = ("fig2_vertical_reference.png", "fig3_horizontal_reference.png", "fig4_model_error.png",
           "fig5_positions.png", "fig6_3d_motion.png")


def _save(fig: plt.Figure, path: Path, tight: bool = True) -> None:
    """Lay out (unless ``tight=False``: 3-D axes), write at 110 dpi and release the figure.

    Written under a temporary name and renamed: a reader (a viewer, a test polling for the figures of
    a background run) never sees a half-written PNG."""
    if tight:
        fig.tight_layout()
    part = path.with_name(path.name + ".part")
    fig.savefig(part, dpi=110, format="png")
    plt.close(fig)
    os.replace(part, path)


def _fig2(c: Cols, path: Path) -> None:
    fig, ax = plt.subplots(3, 1, sharex=True, figsize=(8, 7))
    ax[0].plot(c["t"], c["z_ref"], label="reference")
    ax[0].plot(c["t"], c["z"], "--", label="true")
    ax[0].set_ylabel("altitude z [m]")
    ax[0].legend()
    ax[1].plot(c["t"], c["vz_ref"])
    ax[1].set_ylabel("vertical speed [m/s]")
    ax[2].plot(c["t"], c["az_ref"])
    ax[2].set_ylabel("vertical accel. [m/s²]")
    ax[2].set_xlabel("time [s]")
    fig.suptitle("Fig. 2 — vertical reference profiles (minimum time)")
    _save(fig, path)


def _fig3(c: Cols, path: Path) -> None:
    rows = (("snap_x_ref", "snap [m/s⁴]"), ("jx_ref", "jerk [m/s³]"), ("ax_ref", "accel. [m/s²]"),
            ("vx_ref", "speed [m/s]"), ("x_ref", "x [m]"))
    fig, ax = plt.subplots(len(rows), 1, sharex=True, figsize=(8, 9))
    for a, (col, label) in zip(ax, rows):
        a.plot(c["t"], c[col])
        a.set_ylabel(label)
    ax[-1].set_xlabel("time [s]")
    fig.suptitle("Fig. 3 — horizontal reference (east axis): angular acceleration ... displacement")
    _save(fig, path)


def _fig4(c: Cols, path: Path) -> None:
    fig, ax = plt.subplots(3, 1, sharex=True, figsize=(8, 7))
    for a, col, label in zip(ax, ("ex_model", "ey_model", "ez_model"), ("e_x", "e_y", "e_z")):
        a.plot(c["t"], c[col] * 100.0)
        a.set_ylabel(f"{label} [cm]")
    ax[-1].set_xlabel("time [s]")
    fig.suptitle("Fig. 4 — position model error (23) of the predictors (24), (26)")
    _save(fig, path)


def _fig5(c: Cols, path: Path) -> None:
    fig, ax = plt.subplots(3, 1, sharex=True, figsize=(8, 7))
    for a, k in zip(ax, ("x", "y", "z")):
        a.plot(c["t"], c[f"{k}_ref"], label="reference")
        a.plot(c["t"], c[k], "--", label="true")
        a.plot(c["t"], c[f"{k}_est"], ":", label="estimate")
        a.set_ylabel(f"{k} [m]")
    ax[0].legend(loc="best")
    ax[-1].set_xlabel("time [s]")
    fig.suptitle("Fig. 5 — vehicle positions (L = ENU)")
    _save(fig, path)


def _fig6(c: Cols, path: Path) -> None:
    fig = plt.figure(figsize=(8, 6))
    ax = fig.add_subplot(projection="3d")
    ax.plot(c["x"], c["y"], c["z"], label="true")
    ax.plot(c["x_ref"], c["y_ref"], c["z_ref"], "--", label="reference")
    ax.set_xlabel("east [m]")
    ax.set_ylabel("north [m]")
    ax.set_zlabel("up [m]")
    ax.legend()
    fig.suptitle("Fig. 6 — 3D vehicle motion")
    _save(fig, path, tight=False)


def write_figures(cols: Cols, out_dir: str | Path) -> list[Path]:
    """Write the five figures into ``out_dir``; returns their paths."""
    d = Path(out_dir)
    paths = [d / name for name in FIGURES]
    for fn, p in zip((_fig2, _fig3, _fig4, _fig5, _fig6), paths):
        fn(cols, p)
    return paths


def main(argv: list[str] | None = None) -> int:
    """``python -m borea_sim.mission.figures OUT_DIR``: the figures of ``OUT_DIR/log.csv`` (what
    ``borea sim`` starts in the background once the log and the summary are written). Exit 2 with one
    line on a missing or unreadable log."""
    from borea_sim.mission.flight_log import read_log

    args = sys.argv[1:] if argv is None else argv
    if len(args) != 1:
        print("usage: python -m borea_sim.mission.figures OUT_DIR", file=sys.stderr)
        return 2
    d = Path(args[0])
    try:
        cols = read_log(d / "log.csv")
    except (OSError, ValueError) as exc:
        print(f"figures: cannot read {d / 'log.csv'}: {exc}", file=sys.stderr)
        return 2
    write_figures(cols, d)
    return 0


if __name__ == "__main__":
    sys.exit(main())
