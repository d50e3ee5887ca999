"""ROS 2 params-files (``node_name: ros__parameters: {...}``) → one frozen dataclass per graph node.

The same files (``config/ros/<node>.yaml``) are read by our Cyclone DDS nodes and would be passed to
``ros2 run borea_ros <node> --ros-args --params-file ...`` on a ROS install. Overrides use the ROS
syntax ``-p key:=value`` (value parsed as YAML). Unknown keys are rejected (:class:`ConfigError`).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import yaml

from borea_sim.config import ConfigError, config_dir, load_dataclass, load_yaml, spec

__all__ = ["NODE_NAMES", "NodeParams", "PlantSimParams", "load_node_params", "params_file", "parse_override"]

#: The simulation graph, in start order (plant_sim last: it starts the clock once the others are ready).
NODE_NAMES = ("sensors", "navigation", "guidance", "control", "plant_sim")


@dataclass(frozen=True)
class NodeParams:
    """Parameters every graph node understands (each node reads the ones it needs).

    ``config_dir`` ("" = the repository's config/), ``scenario`` ("" = none: wait landed for
    setpoints), ``duration_s`` (0 = until stopped), ``recorder`` (a recorder subscribes to every
    topic: one more reader to match before ready), ``wait_for`` the node names plant_sim waits for
    (status ``ready``) before publishing the first truth, ``home`` the origin O of L used by
    navigation: ``site`` (config/site.yaml, the simulator's) or ``first_fix`` (the first good GNSS
    fix, as PX4 sets its home; ``borea run hw`` passes config/mavlink.yaml ``hw.home``).
    """

    config_dir: str
    scenario: str
    seed: int = spec(ge=0)
    duration_s: float = spec(ge=0.0)
    ideal_sensors: bool
    realtime: bool
    recorder: bool
    status_period_s: float = spec(gt=0.0)
    ready_poll_s: float = spec(gt=0.0)
    wait_for: tuple[str, ...] = ()
    home: Literal["site", "first_fix"] = "site"

    def config_path(self) -> Path:
        return Path(self.config_dir) if self.config_dir else config_dir()


@dataclass(frozen=True, kw_only=True)
class PlantSimParams(NodeParams):
    """:class:`NodeParams` plus ``recorder_max_lag_ticks``: in a lockstep run with a recorder, the plant
    steps control tick ``i`` only once the recorder reports every stream up to tick
    ``i - recorder_max_lag_ticks`` (``/borea/recorder/progress``)."""

    recorder_max_lag_ticks: int = spec(ge=1)


def params_file(node_name: str) -> Path:
    """The shipped params-file of a node: ``config/ros/<node>.yaml``."""
    return config_dir() / "ros" / f"{node_name}.yaml"


def parse_override(text: str) -> tuple[str, Any]:
    """``"seed:=3"`` → ``("seed", 3)`` (value parsed as YAML). Raises ConfigError."""
    key, sep, value = text.partition(":=")
    if not sep or not key.strip():
        raise ConfigError(f"parameter override {text!r}: expected key:=value")
    try:
        return key.strip(), yaml.safe_load(value) if value.strip() else ""
    except yaml.YAMLError:
        raise ConfigError(f"parameter override {text!r}: value is not valid YAML") from None


def load_node_params(path: str | Path | None, node_name: str, overrides: list[str] | None = None,
                     params_type: type[NodeParams] = NodeParams) -> Any:
    """Read ``node_name``'s ``ros__parameters`` from ``path`` (or ``/**``), apply overrides, validate
    as ``params_type`` (e.g. :class:`PlantSimParams`).

    Raises
    ------
    ConfigError
        Missing/malformed file, no section for the node, unknown key or bad value (one line).
    """
    p = Path(path) if path is not None else params_file(node_name)
    data = load_yaml(p)
    section = data.get(node_name, data.get("/**"))
    if not isinstance(section, dict) or not isinstance(section.get("ros__parameters"), dict):
        raise ConfigError(f"{p}: no '{node_name}: ros__parameters:' mapping")
    values = dict(section["ros__parameters"])
    for text in overrides or []:
        k, v = parse_override(text)
        values[k] = v
    if values.get("wait_for") is None:
        values["wait_for"] = []
    return load_dataclass(params_type, values, f"{p}:{node_name}")
