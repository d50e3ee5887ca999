"""What the vehicle flies on a ground-link loss: one pure rule of the policy and the estimate.

The ground link's watchdog (the ``gcs_bridge`` node, ``borea_ros.nodes.gcs_bridge``) calls
:func:`link_loss_target` while the link is lost and puts the target it returns on the graph's setpoint
topic: the supervisor (:mod:`borea_sim.supervisor.supervisor`) and guidance fly it as any setpoint —
minimum-time vertical and polynomial horizontal guidance (eqs. 18–22); a target at z = 0 is a landing, with
the supervisor's landing descent and land detector. Policy numbers: ``config/gcs.yaml`` ``vehicle.failsafe``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

from borea_sim.config import spec

__all__ = ["LAND_Z_M", "LinkLossPolicy", "link_loss_target"]


@dataclass(frozen=True)
class LinkLossPolicy:
    """What the vehicle does on a ground-link loss (:func:`link_loss_target`)."""

    action: Literal["hold", "land", "return"]
    hold_s: float = spec(ge=0.0)
    return_radius_m: float = spec(gt=0.0)
    return_min_altitude_m: float = spec(ge=0.0)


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
