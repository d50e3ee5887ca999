"""Pre-arm checks: the conditions under which the vehicle may leave the ground (PX4's health checks).

The take-off is held, motors idle, until every check passes; each failing check is one line of text,
the reason an arm request is refused (``borea arm``, /borea/status, /rosout). The checks read only the
navigation estimate, so they run the same on the simulator's samples and, on the MAVLink path, on the
board's real samples (the GNC's navigation ingests those).

* the estimate is **valid** — the predictors (23)-(26) are initialised from measurements;
* navigation is **aligned** — the at-rest alignment (gyro bias, accelerometer level, magnetometer heading)
  is complete (``NavEstimate.aligned``; navigation's own rule, docs/gnc.md "Start and height reference");
* the **height estimate has settled** at rest — the vertical model error (23), measured height minus
  predicted, is within ``max_height_model_error_m`` (PX4's COM_ARM_EKF_HGT, "height estimate not stable").
  A first fix far off (gnss grade: σ 4.2 m) leaves the slow vertical predictor converging for seconds at
  rest; a take-off on it climbs on an estimate that still runs, the vehicle never leaves the ground and
  drops when the estimate reads it aloft. The model error is the innovation the predictor still has to
  absorb, with or without an ultrasound (on the ground it is the fused height's, else the fix's);
* every estimated quantity is **finite**.
"""

from __future__ import annotations

import math

from borea_sim.signals import NavEstimate

__all__ = ["prearm_failures"]


def prearm_failures(nav: NavEstimate | None, max_height_model_error_m: float = math.inf) -> tuple[str, ...]:
    """The failing pre-arm checks on ``nav``, one line each; ``()`` = ready to arm (``config/gnc.yaml``
    ``supervisor.prearm_max_height_model_error_m`` for the height check; ``inf`` skips it)."""
    if nav is None:
        return ("no navigation estimate received",)
    out: list[str] = []
    if not nav.valid:
        out.append("navigation estimate not valid yet (initialising from the first measurements)")
    if not nav.aligned:
        out.append("navigation not aligned (at-rest gyro-bias / level / heading alignment under way)")
    e_z = nav.model_error_m[2]
    if nav.valid and abs(e_z) > max_height_model_error_m:
        out.append(f"height estimate not settled ({e_z:+.2f} m from the measured height, limit "
                   f"{max_height_model_error_m:g} m)")
    values = (*nav.position_m, *nav.velocity_m_s, *nav.tilt, nav.yaw_rad, *nav.orientation_wxyz)
    if not all(math.isfinite(v) for v in values):
        out.append("navigation estimate not finite")
    return tuple(out)
