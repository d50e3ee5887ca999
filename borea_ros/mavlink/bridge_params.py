"""Parameters of the ``mavlink_bridge`` node (``config/ros/mavlink_bridge.yaml``).

The common graph-node parameters (:class:`borea_ros.params.NodeParams`) plus the link's own, in one
ROS 2 params-file section; loaded strictly by :func:`borea_ros.node.main` (``params_type``).
"""

from __future__ import annotations

from dataclasses import dataclass

from borea_ros.params import NodeParams
from borea_sim.config import spec

__all__ = ["BridgeParams"]


@dataclass(frozen=True, kw_only=True)
class BridgeParams(NodeParams):
    """``mavlink_url`` (pymavlink style), ``signing_key`` (key file, "" = unsigned), ``insecure`` (allow
    an unsigned link on a non-loopback address), ``mavlink_config`` ("" = config/mavlink.yaml),
    ``tlog`` (raw link recording path, "" = none), ``poll_period_s`` (longest idle wait of the MAVLink
    loop)."""

    mavlink_url: str
    signing_key: str
    insecure: bool
    mavlink_config: str
    tlog: str
    poll_period_s: float = spec(gt=0.0, le=0.1)
