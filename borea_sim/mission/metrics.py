"""Mission figures of merit for ``summary.json`` and the campaign table, computed from the flight log.

Besides tracking, navigation and model errors: every **touchdown** (a ground contact after being
airborne) with its vertical and ground speed at contact, read from the plant's truth, and whether it was
a free fall; the **tilt-estimate error** (angle between the true and the estimated thrust axis b3); and
the mission **success** against ``config/criteria.yaml`` (every checkpoint within the radius, every
touchdown within the speed limits: a criterion that cannot see a crash is not one).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from borea_sim.config import load_config, spec
from borea_sim.mission.scenario import Scenario

__all__ = ["MissionCriteria", "Touchdown", "error_stats", "load_criteria", "mission_metrics",
           "tilt_estimate_error_deg", "touchdowns",
           "within_fix_accuracy"]

Cols = Mapping[str, NDArray[np.float64]]
@dataclass(frozen=True)
class MissionCriteria:
    """The success criterion of a flight (``config/criteria.yaml``, sources there)."""

    checkpoint_radius_m: float = spec(gt=0.0)
    touchdown_vertical_speed_max_m_s: float = spec(gt=0.0)
    touchdown_ground_speed_max_m_s: float = spec(gt=0.0)
    free_fall_min_drop_m: float = spec(gt=0.0)
    free_fall_acceleration_m_s2: float = spec(gt=0.0)
    contact_acceleration_min_m_s2: float = spec(gt=0.0)
    fix_accuracy_sigmas: float = spec(gt=0.0)


_CRITERIA: dict[str, MissionCriteria] = {}


def load_criteria(path: str | Path | None = None) -> MissionCriteria:
    """``config/criteria.yaml`` (or ``path``), loaded once per process and path."""
    key = str(path)
    if key not in _CRITERIA:
        _CRITERIA[key] = load_config(MissionCriteria, "criteria.yaml", path)
    return _CRITERIA[key]


@dataclass(frozen=True)
class Touchdown:
    """One ground contact after being airborne (from the truth)."""

    t_s: float                  #: time of the first log row in contact
    vertical_speed_m_s: float   #: descent speed at contact (>= 0)
    ground_speed_m_s: float     #: horizontal speed at contact
    drop_m: float               #: height lost in free fall (mean vertical acceleration < -g/2) before it
    free_fall: bool

    def within(self, c: MissionCriteria) -> bool:
        return (self.vertical_speed_m_s <= c.touchdown_vertical_speed_max_m_s
                and self.ground_speed_m_s <= c.touchdown_ground_speed_max_m_s)


def touchdowns(cols: Cols, criteria: MissionCriteria) -> list[Touchdown]:
    """Every transition from airborne to ground contact in the log.

    Contact: the plant holds the vehicle landed (``on_ground``) or has just stopped it at ``z = 0``
    (a contact while the rotors still lift), or the vertical velocity jumped upwards near the ground
    faster than the rotors can accelerate it (a contact the vehicle lifted off from within the row).
    The plant zeroes the velocity on contact, so the speeds are those of the last airborne row, the
    descent extrapolated to ``z = 0`` with that row's vertical acceleration when it accelerates
    downwards (exact for a free fall; the rows are 20 ms apart).
    """
    t, z, vz = cols["t"], cols["z"], cols["vz"]
    vh = np.hypot(cols["vx"], cols["vy"])
    contact = (cols["on_ground"] > 0.5) | (z <= 0.0)
    if len(t) > 1:  # a contact lifted off again between two rows: the ground stopped the descent
        jump = np.diff(vz) / np.diff(t) > criteria.contact_acceleration_min_m_s2
        contact[1:] |= jump & (z[1:] < 0.05) & (vz[:-1] < 0.0)
    events = []
    for j in np.flatnonzero(contact[1:] & ~contact[:-1]) + 1:
        k = j - 1  # last airborne row
        a = (vz[k] - vz[k - 1]) / (t[k] - t[k - 1]) if k > 0 and not contact[k - 1] else 0.0
        v_down = max(-vz[k], 0.0)
        if a < 0.0:
            v_down = math.sqrt(v_down * v_down - 2.0 * a * z[k])
        i = k  # the free-fall phase: rows falling at a mean vertical acceleration below -g/2
        fall = -criteria.free_fall_acceleration_m_s2
        while i > 0 and not contact[i - 1] and (vz[i] - vz[i - 1]) / (t[i] - t[i - 1]) < fall:
            i -= 1
        drop = float(z[i]) if i < k else 0.0
        events.append(Touchdown(float(t[j]), float(v_down), float(vh[k]), drop,
                                drop >= criteria.free_fall_min_drop_m))
    return events


def tilt_estimate_error_deg(cols: Cols) -> NDArray[np.float64]:
    """Angle (deg) between the true thrust axis b3 (truth quaternion) and the estimated one (the
    estimate's 123 Euler angles: b3 = (sin θ, −sin φ cos θ, cos φ cos θ), eq. 10), airborne rows only."""
    qw, qx, qy, qz = cols["qw"], cols["qx"], cols["qy"], cols["qz"]
    b3 = np.column_stack([2 * (qx * qz + qw * qy), 2 * (qy * qz - qw * qx), 1 - 2 * (qx * qx + qy * qy)])
    phi, theta = cols["roll_est"], cols["pitch_est"]
    e3 = np.column_stack([np.sin(theta), -np.sin(phi) * np.cos(theta), np.cos(phi) * np.cos(theta)])
    ang = np.degrees(np.arctan2(np.linalg.norm(np.cross(b3, e3), axis=1), np.sum(b3 * e3, axis=1)))
    airborne = (cols["on_ground"] < 0.5) & (cols["z"] > 0.0)
    return ang[airborne]


def error_stats(err: NDArray[np.float64]) -> dict[str, list[float]]:
    """Per-axis RMS and max-abs of an ``(n, 3)`` error array (NaN where it has no rows: e.g. no flight)."""
    if len(err) == 0:
        return {"rms": [math.nan] * err.shape[1], "max": [math.nan] * err.shape[1]}
    return {"rms": [float(v) for v in np.sqrt(np.mean(err ** 2, axis=0))],
            "max": [float(v) for v in np.max(np.abs(err), axis=0)]}


def _stack(cols: Cols, names: tuple[str, str, str]) -> NDArray[np.float64]:
    return np.column_stack([cols[n] for n in names])


def within_fix_accuracy(error_m: tuple[float, float, float], fix_std_m: tuple[float, float],
                        sigmas: float) -> bool:
    """A checkpoint error (L axes) inside ``sigmas`` times the receiver's reported accuracy: the horizontal
    miss within ``sigmas σ_h`` (per-axis σ; a circular normal stays inside 3 σ with 98.9 %) and the vertical
    within ``sigmas σ_v`` (99.7 % at 3 σ). The criterion a GNSS-only vehicle can be held to (issue 17)."""
    sh, sv = fix_std_m
    return bool(math.hypot(error_m[0], error_m[1]) <= sigmas * sh and abs(error_m[2]) <= sigmas * sv)


def mission_metrics(cols: Cols, scenario: Scenario,
                    criteria: MissionCriteria | None = None,
                    fix_std_m: tuple[float, float] | None = None) -> dict[str, Any]:
    """Tracking, navigation and model errors, tilt and its estimate error, saturation, target checks,
    touchdowns and the success verdict (``criteria``: default ``config/criteria.yaml``). With the GNSS
    receiver's reported 1-σ accuracies ``fix_std_m = (σ_h, σ_v)`` every checkpoint is also checked against
    ``criteria.fix_accuracy_sigmas`` of them (:func:`within_fix_accuracy`)."""
    crit = load_criteria() if criteria is None else criteria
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
        d = pos - np.asarray(sp.position_m)
        err = float(np.linalg.norm(d))
        tg = {"t_s": float(t[k]), "target_m": list(sp.position_m), "position_m": [float(v) for v in pos],
              "error_m": err, "reached": err < crit.checkpoint_radius_m}
        if fix_std_m is not None:
            tg["within_fix_accuracy"] = within_fix_accuracy(
                (float(d[0]), float(d[1]), float(d[2])), fix_std_m, crit.fix_accuracy_sigmas)
        targets.append(tg)
    h_track = math.sqrt(tracking["rms"][0] ** 2 + tracking["rms"][1] ** 2)
    h_model = math.sqrt(model_err["rms"][0] ** 2 + model_err["rms"][1] ** 2)
    tde = touchdowns(cols, crit)
    tilt_err = tilt_estimate_error_deg(cols)
    nan = math.nan
    touch = {
        "count": len(tde),
        "max_vertical_speed_m_s": max((e.vertical_speed_m_s for e in tde), default=nan),
        "max_ground_speed_m_s": max((e.ground_speed_m_s for e in tde), default=nan),
        "hard": sum(not e.within(crit) for e in tde),
        "free_falls": sum(e.free_fall for e in tde),
        "events": [{"t_s": e.t_s, "vertical_speed_m_s": e.vertical_speed_m_s,
                    "ground_speed_m_s": e.ground_speed_m_s, "free_fall_drop_m": e.drop_m,
                    "free_fall": e.free_fall, "within_limits": e.within(crit)} for e in tde],
        "limits_m_s": {"vertical": crit.touchdown_vertical_speed_max_m_s,
                       "ground": crit.touchdown_ground_speed_max_m_s},
    }
    all_reached = all(tg["reached"] for tg in targets)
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
        "tilt_estimate_error_deg": {
            "p50": float(np.percentile(tilt_err, 50)) if tilt_err.size else nan,
            "p99": float(np.percentile(tilt_err, 99)) if tilt_err.size else nan,
            "max": float(np.max(tilt_err)) if tilt_err.size else nan},
        "rotor_saturation_fraction": float(np.mean(sat)) if len(sat) else 0.0,
        "targets": targets,
        "all_targets_reached": all_reached,
        # every checkpoint within fix_accuracy_sigmas of the reported fix accuracy (None: not given)
        "targets_within_fix_accuracy": None if fix_std_m is None else all(
            tg["within_fix_accuracy"] for tg in targets),
        "touchdowns": touch,
        # the criterion of config/criteria.yaml; the campaign adds the tilt safety limit and ground strikes
        "success": bool(all_reached and touch["hard"] == 0),
    }
