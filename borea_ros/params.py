"""ROS 2 params-files (``node_name: ros__parameters: {...}``) → one frozen dataclass per graph node.

The same files (``config/ros/<node>.yaml``) are read by our Cyclone DDS nodes and would be passed to
``ros2 run borea_ros <node> --ros-args --params-file ...`` on a ROS install. Overrides use the ROS
syntax ``-p key:=value`` (value parsed as YAML). Unknown keys are rejected (:class:`ConfigError`).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar, Literal

import yaml

from borea_sim.config import ConfigError, config_dir, load_dataclass, load_yaml, spec

__all__ = ["COMMON_PARAMS_FILE", "NodeParams", "PlantSimParams", "load_node_params", "load_params_file",
           "parameter_descriptions", "params_files", "parse_override"]

#: Parameters every graph node shares, in the ROS wildcard section ``/**`` (read before the node's own file).
COMMON_PARAMS_FILE = "ros/common.yaml"
_WILDCARDS = ("/**", "**")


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
    use_sim_time: bool = False
    viewer_rate_hz: float = spec(ge=0.0, default=0.0)
    sensor_grade: str = "rtk"

    #: One line per parameter: the ParameterDescriptor description other ROS nodes see.
    param_docs: ClassVar[dict[str, str]] = {
        "config_dir": "config folder (vehicle, sensors, site, gnc); '' = the shipped config/",
        "scenario": "scenario YAML; '' = none: wait landed at O for /borea/setpoint targets",
        "seed": "noise seed of the sensor models and the wind",
        "duration_s": "run length in s of simulation time; 0 = until stopped",
        "ideal_sensors": "noise-free, bias-free sensors",
        "realtime": "false = lockstep simulation time; true = wall-clock pacing",
        "recorder": "a recorder subscribes to every topic: one more reader to match before ready",
        "status_period_s": "period (s) of /borea/status and /diagnostics; the one parameter settable live",
        "ready_poll_s": "discovery check period (s) before the node reports ready",
        "wait_for": "node names to see ready before the clock starts (plant_sim)",
        "home": "origin O of the map frame: 'site' (config/site.yaml) or 'first_fix' (first good GNSS fix)",
        "use_sim_time": "node time (status and log stamps) follows /clock",
        "viewer_rate_hz": "lockstep: sim-time rate (Hz) of the viewer-only topics (/tf, odometry, model "
                          "error, reference); 0 = every control tick. Realtime: every control tick",
        "sensor_grade": "sensor grade of config/sensor_grades.yaml: rtk | gnss | paper (the sensors' models, "
                        "navigation's covariance)",
    }

    def config_path(self) -> Path:
        return Path(self.config_dir) if self.config_dir else config_dir()


@dataclass(frozen=True, kw_only=True)
class PlantSimParams(NodeParams):
    """:class:`NodeParams` plus ``recorder_max_lag_ticks``: in a lockstep run with a recorder, the plant
    steps control tick ``i`` only once the recorder reports every stream up to tick
    ``i - recorder_max_lag_ticks`` (``/borea/recorder/progress``)."""

    recorder_max_lag_ticks: int = spec(ge=1)

    param_docs: ClassVar[dict[str, str]] = {
        "recorder_max_lag_ticks": "lockstep: control ticks the plant may run ahead of the recorder"}


def parameter_descriptions(cls: type) -> dict[str, str]:
    """``{name: description}`` of a params dataclass (its and its bases' ``param_docs``)."""
    out: dict[str, str] = {}
    for klass in reversed(cls.__mro__):
        out.update(vars(klass).get("param_docs", {}))
    return out


def params_files(node_name: str) -> list[Path]:
    """The shipped params-files of a node: ``config/ros/common.yaml``, then its own
    (:attr:`borea_msgs_schema.graph.NodeSpec.params_file`). Raises ValueError for an unknown node."""
    from borea_msgs_schema.graph import node_spec

    return [config_dir() / COMMON_PARAMS_FILE, config_dir() / node_spec(node_name).params_file]


def parse_override(text: str) -> tuple[str, Any]:
    """``"seed:=3"`` → ``("seed", 3)`` (value parsed as YAML). Raises ConfigError."""
    key, sep, value = text.partition(":=")
    if not sep or not key.strip():
        raise ConfigError(f"parameter override {text!r}: expected key:=value")
    try:
        return key.strip(), yaml.safe_load(value) if value.strip() else ""
    except yaml.YAMLError:
        raise ConfigError(f"parameter override {text!r}: value is not valid YAML") from None


def load_params_file(path: str | Path, node_name: str) -> dict[str, Any]:
    """This node's parameters from one ROS 2 params file.

    The file is ``{node: {ros__parameters: {...}}}`` where ``node`` is the node name, ``/name``,
    ``/namespace/name`` or the wildcard ``/**``; wildcard entries apply first, the node's own entry
    overrides them key by key. A file without an entry for the node gives ``{}``.

    Raises
    ------
    ConfigError
        Missing/malformed file or a section that is not ``ros__parameters: {mapping}`` (one line).
    """
    data = load_yaml(path)
    merged: dict[str, Any] = {}
    own: dict[str, Any] = {}
    for key, section in data.items():
        if not isinstance(key, str):
            raise ConfigError(f"{path}: node key {key!r} is not a string")
        if not isinstance(section, Mapping) or set(section) != {"ros__parameters"}:
            raise ConfigError(f"{path}: '{key}' must contain exactly 'ros__parameters:'")
        params = section["ros__parameters"]
        if params is None:
            params = {}
        if not isinstance(params, Mapping):
            raise ConfigError(
                f"{path}: '{key}.ros__parameters' must be a mapping, got {type(params).__name__}")
        if key in _WILDCARDS:
            merged.update(params)
        elif key.rsplit("/", 1)[-1] == node_name:
            own.update(params)
    merged.update(own)
    return merged


def load_node_params(node_name: str, files: list[str | Path] | None = None,
                     overrides: list[str] | None = None, params_type: type | None = NodeParams, *,
                     shipped_as: str | None = None) -> Any:
    """``node_name``'s parameters: ``files`` in order (default: the shipped :func:`params_files` of
    ``shipped_as`` or ``node_name``; later files win key by key), then ``-p`` ``overrides``, validated as
    ``params_type`` (e.g. :class:`PlantSimParams`; None: the plain mapping). The one params loader of
    the project: nodes, runners and tests all read params-files through it.

    Raises
    ------
    ConfigError
        Missing/malformed file, unknown key or bad value (one line).
    """
    paths = [Path(f) for f in files] if files else params_files(shipped_as or node_name)
    values: dict[str, Any] = {}
    for p in paths:
        values.update(load_params_file(p, node_name))
    if not values:
        raise ConfigError(f"{', '.join(map(str, paths))}: no parameters for node '{node_name}'")
    for text in overrides or []:
        k, v = parse_override(text)
        values[k] = v
    if params_type is None:
        return values
    return load_dataclass(params_type, values, f"{paths[-1]}:{node_name}")
