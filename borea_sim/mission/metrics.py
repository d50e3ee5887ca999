"""Mission figures of merit for ``summary.json``, computed from the flight log columns."""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np
from numpy.typing import NDArray

from borea_sim.mission.scenario import Scenario

__all__ = ["error_stats", "mission_metrics"]

Cols = Mapping[str, NDArray[np.float64]]


def error_stats(err: NDArray[np.float64]) -> dict[str, list[float]]:
    """Per-axis RMS and max-abs of an ``(n, 3)`` error array (NaN where it has no rows: e.g. no flight)."""
    if len(err) == 0:
        return {"rms": [math.nan] * err.shape[1], "max": [math.nan] * err.shape[1]}
    return {"rms": [float(v) for v in np.sqrt(np.mean(err ** 2, axis=0))],
            "max": [float(v) for v in np.max(np.abs(err), axis=0)]}


def _stack(cols: Cols, names: tuple[str, str, str]) -> NDArray[np.float64]:
    return np.column_stack([cols[n] for n in names])


def mission_metrics(cols: Cols, scenario: Scenario) -> dict[str, Any]:
    """Tracking, navigation and model errors, tilt, saturation and target checks."""
    t = cols["t"]
    flying = cols["phase_v"] != 2
    truth = _stack(cols, ("x", "y", "z"))
    ref = _stack(cols, ("x_ref", "y_ref", "z_ref"))
    est = _stack(cols, ("x_est", "y_est", "z_est"))
    model = _stack(cols, ("ex_model", "ey_model", "ez_model"))
    tracking = error_stats((truth - ref)[flying])
    nav = error_stats(truth - est)
    model_err = error_stats(model)
    tilt = np.degrees(np.arccos(np.clip(np.cos(cols["roll"]) * np.cos(cols["pitch"]), -1.0, 1.0)))
    cmds = np.column_stack([cols[f"cmd{k}"] for k in range(1, 5)])
    sat = np.any((cmds >= 1.0 - 1e-9) | (cmds <= 1e-9), axis=1) & flying
    targets = []
    for t_check, sp in scenario.check_times():
        k = int(np.searchsorted(t, t_check - 1e-9))
        if k >= len(t):
            continue
        pos = truth[k]
        err = float(np.linalg.norm(pos - np.asarray(sp.position_m)))
        targets.append({"t_s": float(t[k]), "target_m": list(sp.position_m),
                        "position_m": [float(v) for v in pos], "error_m": err, "reached": err < 1.0})
    h_track = math.sqrt(tracking["rms"][0] ** 2 + tracking["rms"][1] ** 2)
    h_model = math.sqrt(model_err["rms"][0] ** 2 + model_err["rms"][1] ** 2)
    return {
        "final_position_m": [float(v) for v in truth[-1]],
        "tracking_error_m": tracking,
        "navigation_error_m": nav,
        "model_error_m": model_err,
        "tracking_to_model_error_ratio": {
            "horizontal": h_track / h_model if h_model > 0 else None,
            "vertical": tracking["rms"][2] / model_err["rms"][2] if model_err["rms"][2] > 0 else None,
        },
        "max_tilt_deg": float(np.max(tilt)),
        "rotor_saturation_fraction": float(np.mean(sat)) if len(sat) else 0.0,
        "targets": targets,
        "all_targets_reached": all(tg["reached"] for tg in targets),
    }
