"""What the vehicle flies on a ground-link loss: one pure function of the policy and the estimate.

The link's watchdog (``borea_ros.gcs.bridge``) calls :func:`link_loss_target` on every estimate while the
link is lost and puts the target it returns on the graph's setpoint topic (the guidance node validates
and flies it as any setpoint: minimum-time vertical and polynomial horizontal guidance, eq. 18-22; a
target at z = 0 is a landing with touchdown test). This is the one place that decides it: a
flight-phase supervisor can take the decision over by replacing this function's caller.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from borea_ros.gcs.config import LinkLossPolicy

__all__ = ["LAND_Z_M", "link_loss_target"]

#: The landing target's altitude: the landing plane of L (paper section 2); guidance lands on a target at
#: or below its landing altitude (config/gnc.yaml guidance.landing_altitude_m).
LAND_Z_M = 0.0


def link_loss_target(policy: LinkLossPolicy, lost_for_s: float, onset_m: Sequence[float],
                     estimate_m: Sequence[float]) -> tuple[str, tuple[float, float, float]]:
    """The phase (``hold`` | ``land`` | ``return``) and the target (m, L) ``lost_for_s`` after the loss.

    First hold at the position of the loss (``onset_m``) for ``policy.hold_s``; then ``land`` where the
    loss found the vehicle, ``return`` to home (O) at the onset altitude (at least
    ``return_min_altitude_m``) and land there once within ``return_radius_m`` of it (``estimate_m``), or
    keep holding (``hold``).
    """
    x0, y0, z0 = (float(v) for v in onset_m)
    if lost_for_s < policy.hold_s or policy.action == "hold":
        return "hold", (x0, y0, z0)
    if policy.action == "land":
        return "land", (x0, y0, LAND_Z_M)
    if math.hypot(float(estimate_m[0]), float(estimate_m[1])) <= policy.return_radius_m:
        return "land", (0.0, 0.0, LAND_Z_M)
    return "return", (0.0, 0.0, max(z0, policy.return_min_altitude_m))
