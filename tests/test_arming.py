"""Arm/disarm and failsafe: the bridge parameters, plant_sim's arming (the failsafe landing itself:
tests/test_supervisor.py)."""

from __future__ import annotations

import pytest

from borea_ros.mavlink.bridge_params import BridgeParams
from borea_ros.params import load_node_params
from borea_sim.config import ConfigError, load_dataclass


def test_bridge_params_file_loads_and_rejects_unknown_keys(tmp_path):
    values = load_node_params("mavlink_bridge", params_type=None)  # config/ros/common.yaml + its own file
    p = load_dataclass(BridgeParams, values, "x")
    assert p.realtime and p.poll_period_s == 0.02 and p.mavlink_url.startswith("udpin:")
    with pytest.raises(ConfigError, match="unknown"):
        load_dataclass(BridgeParams, {**values, "mavlink_uri": "x"}, "x")
    with pytest.raises(ConfigError):
        load_dataclass(BridgeParams, {**values, "poll_period_s": 0.0}, "x")
