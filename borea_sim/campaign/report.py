"""The campaign report: ``DIR/report.md`` and its PNG figures, from ``DIR/results.csv``.

Per controller × sensor grade: percentiles 50/90/99 of the RMS and maximum tracking error and of the
target errors, success rate with its 95 % Wilson interval, the tracking/model error ratio (the paper's
claim "tracking error ≈ model error") with its spread, CDF figures, a sensitivity table (Spearman rank
correlation of every drawn parameter with the error, :func:`scipy.stats.spearmanr`), the paired EMC−PID
comparison on the same draws (Wilcoxon signed-rank test) and the five worst runs with replay commands.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from borea_sim.campaign.run import ID_COLUMNS, TIMING_COLUMNS
from borea_sim.campaign.table import read_table

__all__ = ["envelope_lines", "group_summary", "sensitivity", "wind_bins", "wind_cells", "wind_table",
           "write_report"]

PERCENTILES = (50, 90, 99)
MIN_SENSITIVITY_RUNS = 10  # below this a rank correlation says nothing (n = 4: |rho| = 1 by chance 1/12)
METRICS = (("track_rms_3d", "RMS tracking error 3D [m]"), ("track_max_3d", "max tracking error 3D [m]"),
           ("target_err_max", "worst target error [m]"))


def _arr(rows: Sequence[dict[str, Any]], col: str) -> np.ndarray:
    return np.array([float(r.get(col, math.nan)) for r in rows], dtype=float)


def _wilson(k: int, n: int, z: float = 1.96) -> tuple[float, float]:
    if n == 0:
        return math.nan, math.nan
    p = k / n
    den = 1 + z * z / n
    c = (p + z * z / (2 * n)) / den
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    return max(0.0, c - h), min(1.0, c + h)  # exact bounds; rounding gave -0.0 for k = 0


def _pct(v: np.ndarray) -> list[float]:
    v = v[np.isfinite(v)]
    return [float(np.percentile(v, p)) for p in PERCENTILES] if v.size else [math.nan] * len(PERCENTILES)


def group_summary(rows: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """Figures of one controller × grade group (rows that flew: status ``ok`` or ``error``)."""
    flown = [r for r in rows if r["status"] in ("ok", "error")]
    n = len(flown)
    k = int(sum(1 for r in flown if r.get("success") == 1.0))
    out: dict[str, Any] = {"n": n, "success": k, "success_rate": k / n if n else math.nan,
                           "success_ci95": _wilson(k, n),
                           "errors": sum(1 for r in flown if r["status"] == "error"),
                           "ground_strikes": int(np.nansum(_arr(flown, "ground_strike"))),
                           "flips": int(np.nansum(_arr(flown, "flipped"))),
                           "hard_touchdowns": int(np.nansum(_arr(flown, "hard_touchdowns"))),
                           "free_falls": int(np.nansum(_arr(flown, "free_falls"))),
                           "runs_with_hard_touchdown": int(np.sum(_arr(flown, "hard_touchdowns") > 0))}
    for col, _ in (*METRICS, ("track_rms_h", ""), ("max_tilt_deg", ""), ("touchdown_vz_max_m_s", ""),
                   ("touchdown_vh_max_m_s", ""), ("tilt_err_p99_deg", "")):
        out[col] = _pct(_arr(flown, col))
    ratio = _arr([r for r in flown if r.get("success") == 1.0], "ratio_h")
    ratio = ratio[np.isfinite(ratio)]
    out["ratio_h"] = ([float(np.percentile(ratio, p)) for p in (10, 50, 90)] if ratio.size
                      else [math.nan] * 3)
    return out


def envelope_lines(groups: dict[tuple[str, str], list[dict[str, Any]]]) -> list[str]:
    """Success inside and outside the wind envelope, and whether the GNC said so outside it."""
    w_h = sorted({r["wind_envelope_m_s"] for g in groups.values() for r in g
                  if math.isfinite(r.get("wind_envelope_m_s", math.nan))})
    figure = (f"W_h = {w_h[0]:.2f} m/s" if len(w_h) == 1 else
              "W_h = " + ", ".join(f"{w:.2f}" for w in w_h) + " m/s (the grades' configurations differ)"
              if w_h else "W_h (not computed: no run flew)")
    L = ["", "### Inside / outside the wind envelope", "",
         "The dispersions draw wind beyond what the GNC claims to hold. *Inside*: the worst wind of the run "
         "(mean + 3 σ_u of the turbulence + gust peaks, `campaign/wind_exposure.py`) is within the hover "
         "station-keeping limit at the tilt demand limit `control.max_tilt_deg`, computed from the GNC's "
         f"own drag model (`design/wind_envelope.py` `hover_wind_limit`, docs/gnc.md §8): **{figure}**. "
         "Outside, the claim is only "
         "graceful degradation: no flip, and the GNC reports the envelope (`envelope` on the "
         "guidance state: 1 tilt-limited, 2 exceeded → drift-landing).", "",
         "| controller | sensors | inside: runs | inside: success [95 % CI] "
         "| inside: RMS 3D p50/p90/p99 [m] | inside: worst target p50/p90/p99 [m] | outside: runs "
         "| outside: success | outside: flips | outside: reported exceeded / tilt-limited |",
         "|---|---|---|---|---|---|---|---|---|---|"]
    for (c, g), grows in groups.items():
        flown = [r for r in grows if r["status"] in ("ok", "error")]
        if not flown:
            continue
        ins = [r for r in flown if r.get("inside_envelope") == 1.0]
        out = [r for r in flown if r.get("inside_envelope") == 0.0]
        ki = sum(1 for r in ins if r.get("success") == 1.0)
        ko = sum(1 for r in out if r.get("success") == 1.0)
        lo, hi = _wilson(ki, len(ins))
        rate = lambda k, n: f"{100 * k / n:.1f} %" if n else "–"  # noqa: E731
        flips = sum(1 for r in out if r.get("flipped") == 1.0)
        exc = sum(1 for r in out if r.get("envelope_reported") == 2.0)
        lim = sum(1 for r in out if r.get("envelope_reported") == 1.0)
        rms, tgt = ("/".join(_fmt(x) for x in _pct(_arr(ins, col)))
                    for col in ("track_rms_3d", "target_err_max"))
        L.append(f"| {c} | {g} | {len(ins)} | {rate(ki, len(ins))} [{100 * lo:.1f}, {100 * hi:.1f}] "
                 f"| {rms} | {tgt} | {len(out)} | {rate(ko, len(out))} | {flips} | {exc} / {lim} |")
    L.append("")
    return L


def sensitivity(rows: Sequence[dict[str, Any]], draw_cols: Sequence[str], target: str = "track_rms_3d"
                ) -> list[tuple[str, float, float]]:
    """``(parameter, Spearman rho, p-value)`` of each drawn column vs ``target``, by decreasing |rho|."""
    from scipy.stats import spearmanr

    y = _arr(rows, target)
    ok = np.isfinite(y)
    out = []
    for c in draw_cols:
        x = _arr(rows, c)
        m = ok & np.isfinite(x)
        if m.sum() < 4 or np.ptp(x[m]) == 0 or np.ptp(y[m]) == 0:
            continue
        res = spearmanr(x[m], y[m])
        out.append((c, float(res.statistic), float(res.pvalue)))
    return sorted(out, key=lambda t: -abs(t[1]))


def _fmt(v: float, nd: int = 3) -> str:
    return "n/a" if not math.isfinite(v) else f"{v:.{nd}f}"


def _cdf_figure(groups: dict[tuple[str, str], list[dict[str, Any]]], col: str, label: str,
                path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4.5))
    for (c, g), rows in groups.items():
        v = np.sort(_arr(rows, col))
        v = v[np.isfinite(v)]
        if v.size:
            ax.step(v, np.arange(1, v.size + 1) / v.size, where="post", label=f"{c} / {g} (n={v.size})")
    ax.set_xscale("log")
    ax.axvline(1.0, color="grey", lw=0.8, ls="--")
    ax.set_xlabel(label)
    ax.set_ylabel("fraction of runs ≤ x")
    ax.grid(True, which="both", alpha=0.3)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(loc="lower right", fontsize=8)
    ax.set_title(f"CDF of the {label.split('[')[0].strip()} (controller / sensor grade)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _ratio_figure(groups: dict[tuple[str, str], list[dict[str, Any]]], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    data, labels = [], []
    for (c, g), rows in groups.items():
        v = _arr([r for r in rows if r.get("success") == 1.0], "ratio_h")
        v = v[np.isfinite(v)]
        if v.size:
            data.append(v)
            labels.append(f"{c}/{g}")
    fig, ax = plt.subplots(figsize=(7, 4))
    if data:
        ax.boxplot(data, whis=(5, 95))
        ax.set_xticks(range(1, len(labels) + 1), labels)
    ax.axhline(1.0, color="grey", lw=0.8, ls="--")
    ax.set_ylabel("horizontal tracking RMS / model-error RMS")
    ax.set_title("Paper's claim 'tracking error ≈ model error' (successful runs; whiskers 5-95 %)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def wind_bins(speeds: np.ndarray) -> tuple[np.ndarray, list[str]]:
    """Bin index of each mean wind speed and the bin labels: the distinct values of a grid (at most 16),
    else 2.5 m/s wide bins."""
    ok = np.isfinite(speeds)
    values = np.unique(speeds[ok])
    if values.size <= 16:
        idx = np.where(ok, np.searchsorted(values, np.where(ok, speeds, 0.0)), -1)
        return idx, [f"{v:g}" for v in values]
    width = 2.5
    top = int(np.ceil(values.max() / width + 1e-9)) or 1
    idx = np.where(ok, np.minimum((np.where(ok, speeds, 0.0) / width).astype(int), top - 1), -1)
    return idx, [f"{k * width:g}–{(k + 1) * width:g}" for k in range(top)]


def wind_cells(rows: Sequence[dict[str, Any]], controllers: Sequence[str],
               grades: Sequence[str]) -> list[dict[str, Any]]:
    """The figures of the flown runs per controller × grade × mean-wind bin (issue 17 item 8):
    counts of runs with every checkpoint within the radius (and within 0.5 m) and of successes, RMS 3D
    p50, worst true tilt, the tilt-estimate error (median of the flights' p50, worst flight's p99),
    worst touchdown speeds, hard touchdowns and free falls."""
    flown = [r for r in rows if r["status"] in ("ok", "error")]
    idx, labels = wind_bins(_arr(flown, "wind_speed_m_s"))

    def worst(v: np.ndarray) -> float:
        v = v[np.isfinite(v)]
        return float(v.max()) if v.size else math.nan

    def median(v: np.ndarray) -> float:
        v = v[np.isfinite(v)]
        return float(np.median(v)) if v.size else math.nan

    out = []
    for c in controllers:
        for g in grades:
            for b, label in enumerate(labels):
                cell = [r for r, i in zip(flown, idx)
                        if i == b and r["controller"] == c and r["sensors"] == g]
                if not cell:
                    continue
                out.append({
                    "controller": c, "sensors": g, "wind_m_s": label, "runs": len(cell),
                    "checkpoints": sum(1 for r in cell if r.get("checkpoints_reached") == 1.0),
                    "checkpoints_0_5m": sum(1 for r in cell if r.get("checkpoints_reached") == 1.0
                                            and r.get("target_err_max", math.inf) <= 0.5),
                    "within_fix_accuracy": sum(1 for r in cell
                                               if r.get("checkpoints_within_fix_accuracy") == 1.0),
                    "success": sum(1 for r in cell if r.get("success") == 1.0),
                    "rms_3d_p50_m": median(_arr(cell, "track_rms_3d")),
                    "max_true_tilt_deg": worst(_arr(cell, "max_tilt_deg")),
                    "tilt_err_p50_deg": median(_arr(cell, "tilt_err_p50_deg")),
                    "tilt_err_p99_deg": worst(_arr(cell, "tilt_err_p99_deg")),
                    "touchdown_vz_max_m_s": worst(_arr(cell, "touchdown_vz_max_m_s")),
                    "touchdown_vh_max_m_s": worst(_arr(cell, "touchdown_vh_max_m_s")),
                    "hard_touchdowns": int(np.nansum(_arr(cell, "hard_touchdowns"))),
                    "free_falls": int(np.nansum(_arr(cell, "free_falls")))})
    return out


def wind_table(rows: Sequence[dict[str, Any]], controllers: Sequence[str],
               grades: Sequence[str]) -> list[str]:
    """:func:`wind_cells` as a markdown table."""
    L = ["| controller | sensors | wind [m/s] | runs | checkpoints ≤ 1 m | ≤ 0.5 m | ≤ 3 σ fix | success "
         "| RMS 3D p50 [m] | max true tilt [°] | tilt-est. err p50 / p99 [°] "
         "| touchdown max v_z / v_h [m/s] | hard td | free falls |",
         "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for e in wind_cells(rows, controllers, grades):
        n = e["runs"]
        L.append(f"| {e['controller']} | {e['sensors']} | {e['wind_m_s']} | {n} | {e['checkpoints']}/{n} "
                 f"| {e['checkpoints_0_5m']}/{n} | {e['within_fix_accuracy']}/{n} | {e['success']}/{n} "
                 f"| {_fmt(e['rms_3d_p50_m'])} "
                 f"| {_fmt(e['max_true_tilt_deg'], 1)} | {_fmt(e['tilt_err_p50_deg'], 2)} / "
                 f"{_fmt(e['tilt_err_p99_deg'], 2)} | {_fmt(e['touchdown_vz_max_m_s'], 2)} / "
                 f"{_fmt(e['touchdown_vh_max_m_s'], 2)} | {e['hard_touchdowns']} | {e['free_falls']} |")
    L.append("")
    return L


def _wind_figure(groups: dict[tuple[str, str], list[dict[str, Any]]], crit: Any, path: Path) -> None:
    """The reviewer's picture: completion and touchdown speeds against the mean wind, per grade and law."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(3, 1, figsize=(8, 9.5), sharex=True)
    all_rows = [r for g in groups.values() for r in g if r["status"] in ("ok", "error")]
    idx_all, _ = wind_bins(_arr(all_rows, "wind_speed_m_s"))
    centre = {}
    for r, i in zip(all_rows, idx_all):
        if i >= 0:
            centre.setdefault(int(i), []).append(float(r["wind_speed_m_s"]))
    xs_bin = {i: float(np.mean(v)) for i, v in centre.items()}
    w_h = sorted({r["wind_envelope_m_s"] for r in all_rows
                  if math.isfinite(r.get("wind_envelope_m_s", math.nan))})
    markers = "os^vD<>p"
    grid = len(centre) <= 16 and all(len(set(v)) == 1 for v in centre.values())
    spread = 0.12 * (min(np.diff(sorted(xs_bin.values()))) if len(xs_bin) > 1 else 1.0)
    for n_grp, ((c, g), rows) in enumerate(groups.items()):
        # grid winds: each group's points side by side around the grid value, not on top of each other
        dx = (n_grp - 0.5 * (len(groups) - 1)) * spread if grid else 0.0
        flown = [r for r in rows if r["status"] in ("ok", "error")]
        if not flown:
            continue
        lab = f"{c} / {g}"
        ls = "-" if c == "emc" else "--"
        m = markers[n_grp % len(markers)]
        w = _arr(flown, "wind_speed_m_s")
        idx = [idx_all[all_rows.index(r)] for r in flown]
        xs, comp, succ = [], [], []
        for b in sorted(set(i for i in idx if i >= 0)):
            cell = [r for r, i in zip(flown, idx) if i == b]
            xs.append(xs_bin[b])
            comp.append(100 * np.mean([r.get("checkpoints_reached") == 1.0 for r in cell]))
            succ.append(100 * np.mean([r.get("success") == 1.0 for r in cell]))
        line, = axes[0].plot(xs, succ, ls, marker=m, label=f"{lab}: success")
        axes[0].plot(xs, comp, ":", marker=m, color=line.get_color(), alpha=0.6, label=f"{lab}: checkpoints")
        for ax, col in ((axes[1], "touchdown_vz_max_m_s"), (axes[2], "touchdown_vh_max_m_s")):
            v = _arr(flown, col)
            ok = np.isfinite(v) & np.isfinite(w)
            ax.scatter(w[ok] + dx, v[ok], s=14, marker=m, color=line.get_color(), alpha=0.6, label=lab)
    axes[0].set_ylabel("runs [%]")
    axes[0].set_ylim(-3, 103)
    axes[0].set_title("Completion against mean wind (solid/dashed: success, dotted: every checkpoint)")
    axes[1].axhline(crit.touchdown_vertical_speed_max_m_s, color="red", lw=1, ls="--", label="limit")
    axes[1].set_ylabel("worst touchdown\nvertical speed [m/s]")
    axes[2].axhline(crit.touchdown_ground_speed_max_m_s, color="red", lw=1, ls="--", label="limit")
    axes[2].set_ylabel("worst touchdown\nground speed [m/s]")
    axes[2].set_xlabel("mean wind [m/s] (runs without a touchdown have no point)")
    for ax in axes:
        for x in w_h:
            ax.axvline(x, color="grey", lw=1, ls="-.")
        ax.grid(True, alpha=0.3)
    if w_h:
        axes[0].text(w_h[0], 50, f" W_h = {w_h[0]:.2f} m/s\n (the GNC's hover limit\n in steady wind)",
                     fontsize=7, color="grey")
    for ax in axes:
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7, loc="best")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _paired(rows: list[dict[str, Any]], grade: str) -> dict[str, Any] | None:
    from scipy.stats import wilcoxon

    emc = {r["run_index"]: r for r in rows if r["controller"] == "emc" and r["sensors"] == grade
           and r["status"] == "ok"}
    pid = {r["run_index"]: r for r in rows if r["controller"] == "pid" and r["sensors"] == grade
           and r["status"] == "ok"}
    common = sorted(set(emc) & set(pid))
    if len(common) < 2:
        return None
    a = np.array([emc[i]["track_rms_3d"] for i in common])
    b = np.array([pid[i]["track_rms_3d"] for i in common])
    d = a - b
    p = float(wilcoxon(a, b).pvalue) if np.any(d != 0) and len(common) >= 6 else math.nan
    return {"n": len(common), "median_diff": float(np.median(d)), "emc_better": float(np.mean(d < 0)),
            "emc_success": float(np.mean([emc[i]["success"] for i in common])),
            "pid_success": float(np.mean([pid[i]["success"] for i in common])), "p": p}


def write_report(out_dir: str | Path) -> Path:
    """Write ``report.md`` and the figures into the campaign directory; returns the report's path."""
    d = Path(out_dir)
    columns, rows = read_table(d / "results.csv")
    meta = json.loads((d / "campaign.json").read_text(encoding="utf-8"))
    metric_start = columns.index("track_rms_x")
    draw_cols = [c for c in columns[len(ID_COLUMNS):metric_start] if c not in TIMING_COLUMNS]
    groups: dict[tuple[str, str], list[dict[str, Any]]] = {}
    for c in meta["controllers"]:
        for g in meta["sensors"]:
            groups[(c, g)] = [r for r in rows if r["controller"] == c and r["sensors"] == g]
    flying = {k: v for k, v in groups.items() if any(r["status"] != "unavailable" for r in v)}
    dur = meta.get("duration_s")
    from borea_sim.config import config_file
    from borea_sim.mission.metrics import load_criteria

    crit = load_criteria(config_file("criteria.yaml", meta.get("config_dir")))
    L: list[str] = [
        "# Borea Monte Carlo campaign", "",
        f"Scenario `{meta['scenario']}`{f', {dur:g} s per run' if dur else ''}; dispersions "
        f"`{meta['dispersions']}`; campaign seed {meta['seed']}; {meta['runs']} "
        f"{'points of its grid' if meta.get('grid_points') else 'drawn plants'}; "
        f"controllers {', '.join(meta['controllers'])}; sensor grades {', '.join(meta['sensors'])}. "
        "The plant and sensors are dispersed, navigation/guidance/control keep the nominal configuration; "
        "every controller and grade of one run index flies the same draw (paired).", "",
        f"Success = every checkpoint within {crit.checkpoint_radius_m:g} m, every touchdown (ground contact "
        f"after being airborne, from the truth) at most {crit.touchdown_vertical_speed_max_m_s:g} m/s "
        f"vertical and {crit.touchdown_ground_speed_max_m_s:g} m/s ground speed (`config/criteria.yaml`), "
        "no ground strike, true tilt within the safety limit "
        "`control.safety_tilt_deg` (the demand limit `control.max_tilt_deg` is below it).", "",
        "## Results per controller × sensor grade", "",
        "| controller | sensors | runs | success [95 % CI] | RMS 3D p50/p90/p99 [m] | max 3D p50/p90/p99 [m] "
        "| worst target p50/p90/p99 [m] | ratio h p10/p50/p90 |",
        "|---|---|---|---|---|---|---|---|",
    ]
    summaries = {}
    for (c, g), grows in groups.items():
        if not any(r["status"] != "unavailable" for r in grows):
            continue
        s = group_summary(grows)
        summaries[(c, g)] = s
        lo, hi = s["success_ci95"]
        pc = lambda v: "/".join(_fmt(x) for x in v)  # noqa: E731
        L.append(f"| {c} | {g} | {s['n']} | {100 * s['success_rate']:.1f} % "
                 f"[{100 * lo:.1f}, {100 * hi:.1f}] "
                 f"| {pc(s['track_rms_3d'])} | {pc(s['track_max_3d'])} | {pc(s['target_err_max'])} "
                 f"| {'/'.join(_fmt(x, 2) for x in s['ratio_h'])} |")
    L.append("")
    for (c, g), s in summaries.items():
        L.append(f"- {c}/{g}: {s['hard_touchdowns']} hard touchdowns in {s['runs_with_hard_touchdown']} runs "
                 f"({s['free_falls']} free falls), touchdown vertical / ground speed p99 "
                 f"{_fmt(s['touchdown_vz_max_m_s'][2], 2)} / {_fmt(s['touchdown_vh_max_m_s'][2], 2)} m/s; "
                 f"{s['ground_strikes']} ground strikes, {s['flips']} flips (tilt > 90°), "
                 f"{s['errors']} simulation errors; max tilt p50/p90/p99 "
                 f"{'/'.join(_fmt(x, 1) for x in s['max_tilt_deg'])}°; tilt-estimate error p99 of the "
                 f"flight, p50/p90/p99 over flights {'/'.join(_fmt(x, 2) for x in s['tilt_err_p99_deg'])}°.")
    if "inside_envelope" in columns:
        L += envelope_lines(groups)
    if "wind_speed_m_s" in columns:
        L += ["", "### Against the mean wind", "",
              "Per mean-wind bin: runs, every checkpoint within the radius / within 0.5 m, success (the "
              "whole criterion), RMS 3D p50, worst true tilt, tilt-estimate error (median of the flights' "
              "p50 / worst flight's p99), worst touchdown vertical / ground speed, hard touchdowns, free "
              "falls.", ""]
        L += wind_table(rows, meta["controllers"], meta["sensors"])
    unavailable = {(c, g): next(r["message"] for r in v) for (c, g), v in groups.items()
                   if v and all(r["status"] == "unavailable" for r in v)}
    for (c, g), why in unavailable.items():
        L.append(f"- {c}/{g}: **unavailable** — {why}")
    notes = sorted({r["message"] for r in rows if r["status"] == "ok" and r["message"]})
    for n_ in notes:
        L.append(f"- note: {n_}")
    L.append("")
    figs = []
    if flying:
        for col, label in METRICS[:1] + METRICS[2:]:
            name = f"cdf_{col}.png"
            _cdf_figure(flying, col, label, d / name)
            figs.append(name)
        _ratio_figure(flying, d / "ratio_tracking_model.png")
        figs.append("ratio_tracking_model.png")
        if "wind_speed_m_s" in columns:
            _wind_figure(flying, crit, d / "wind_completion_touchdown.png")
            figs.insert(0, "wind_completion_touchdown.png")
    L += ["## Figures", ""] + [f"![{f}]({f})" for f in figs] + [""]
    # tracking/model ratio
    L += ["## Tracking error / model error (the paper's claim)", "",
          "Horizontal tracking RMS divided by the horizontal RMS of the position model error (23), "
          "successful runs: p10 / median / p90 in the table above (`ratio h`). A ratio of order 1 is "
          "the paper's 'of the same order'.", ""]
    # sensitivity
    L += ["## Sensitivity: which drawn parameter drives the error", "",
          "Spearman rank correlation of each drawn parameter with the 3D tracking RMS (all flown runs of "
          "the group; |rho| > 0.2 with p < 0.01 marked **bold**).", ""]
    for (c, g), grows in flying.items():
        flown = [r for r in grows if r["status"] in ("ok", "error")]
        if len(flown) < MIN_SENSITIVITY_RUNS:
            L += [f"### {c} / {g} (n = {len(flown)}): too few runs for rank correlations "
                  f"(at least {MIN_SENSITIVITY_RUNS})", ""]
            continue
        sens = sensitivity(flown, draw_cols)
        L += [f"### {c} / {g} (n = {len(flown)})", "", "| parameter | rho | p |", "|---|---|---|"]
        for name, rho, p in sens[:12]:
            b = "**" if abs(rho) > 0.2 and p < 0.01 else ""
            L.append(f"| {b}{name}{b} | {b}{rho:+.2f}{b} | {p:.2g} |")
        L.append("")
    # paired EMC - PID
    if "emc" in meta["controllers"] and "pid" in meta["controllers"]:
        L += ["## EMC vs PID, paired (same draw, noise and wind)", ""]
        any_pair = False
        for g in meta["sensors"]:
            pr = _paired(rows, g)
            if pr is None:
                continue
            any_pair = True
            L.append(f"- {g}: {pr['n']} pairs; median RMS 3D difference EMC−PID "
                     f"{pr['median_diff']:+.3f} m; "
                     f"EMC better in {100 * pr['emc_better']:.0f} % of pairs "
                     f"(Wilcoxon p = {_fmt(pr['p'], 3)}); "
                     f"success EMC {100 * pr['emc_success']:.0f} %, PID {100 * pr['pid_success']:.0f} %.")
        if not any_pair:
            L.append("- no pairs: one of the controllers did not fly (see *unavailable* above).")
        L.append("")
    # worst runs
    flown_all = [r for r in rows if r["status"] in ("ok", "error")]

    def badness(r: dict[str, Any]) -> tuple[float, float]:
        e = r.get("track_max_3d", math.nan)
        return (r.get("success") == 1.0, -(e if math.isfinite(e) else math.inf))

    worst = sorted(flown_all, key=badness)[:5]
    L += ["## The five worst runs", "", "| run | controller | sensors | success | RMS 3D [m] | max 3D [m] "
          "| max tilt [°] | wind [m/s] | replay |", "|---|---|---|---|---|---|---|---|---|"]
    for r in worst:
        wind = r.get("wind_speed_m_s", math.nan)
        L.append(f"| {r['run_id']} | {r['controller']} | {r['sensors']} | {int(r['success'])} "
                 f"| {_fmt(r['track_rms_3d'])} | {_fmt(r['track_max_3d'])} | {_fmt(r['max_tilt_deg'], 1)} "
                 f"| {_fmt(wind, 1)} | `borea sim --replay {d / 'runs' / (r['run_id'] + '.json')}` |")
    L.append("")
    path = d / "report.md"
    path.write_text("\n".join(L) + "\n", encoding="utf-8")
    return path
