"""ROS 2 params-files (``node_name: ros__parameters: {...}``) → one frozen dataclass per graph node.

The same files (``config/ros/<node>.yaml``) are read by every node, whatever its middleware, and are
what ``ros2 launch borea_ros sim.launch.py`` passes (``--params-file``, with launch_ros's own ``yaml.dump``
file of the launch parameters after them). They are read as rcl's parser and rclpy read them
(:func:`load_params_file`). Overrides use the ROS syntax ``-p key:=value`` (value parsed as YAML).
Unknown keys and bad values are rejected (:class:`ConfigError`, one line).
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar, Literal

import yaml

from borea_sim.config import ConfigError, config_dir, load_dataclass, load_yaml, spec

__all__ = ["COMMON_PARAMS_FILE", "NodeParams", "PlantSimParams", "RosParamsLoader", "load_node_params",
           "load_params_file", "node_fqn", "node_key_matches", "parameter_descriptions", "params_files",
           "parse_override"]

#: Parameters every graph node shares, in the ROS wildcard section ``/**`` (read before the node's own file).
COMMON_PARAMS_FILE = "ros/common.yaml"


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


class RosParamsLoader(yaml.SafeLoader):
    """``yaml.safe_load``'s loader plus the one Python tag ROS tools write into parameter files:
    ``!!python/tuple``, read as a list. launch_ros writes a node's ``parameters=[{...}]`` with
    ``yaml.dump`` (``launch_ros.actions.Node``), and its evaluated list values are tuples; rcl's parser
    ignores the tag. Every other Python tag (objects, names, modules) stays an error."""


RosParamsLoader.add_constructor("tag:yaml.org,2002:python/tuple",
                                lambda loader, node: loader.construct_sequence(node))


def parse_override(text: str) -> tuple[str, Any]:
    """``"seed:=3"`` → ``("seed", 3)`` (value parsed as YAML, as rcl does: launch_ros writes
    ``name:=<yaml.dump(value)>``, e.g. ``wait_for:=!!python/tuple [...]``). Raises ConfigError."""
    key, sep, value = text.partition(":=")
    if not sep or not key.strip():
        raise ConfigError(f"parameter override {text!r}: expected key:=value")
    try:
        parsed = yaml.load(value, Loader=RosParamsLoader) if value.strip() else ""
    except yaml.YAMLError:
        raise ConfigError(f"parameter override {text!r}: value is not valid YAML") from None
    return key.strip(), _check_value(parsed, f"parameter override {key.strip()!r}")


#: The key under a node entry that holds its parameters (rcl compares this prefix).
_PARAMS_KEY = "ros__parameters"
_NAME_TOKEN = re.compile(r"[A-Za-z_][A-Za-z0-9_]*|\*\*?")


def node_fqn(node_name: str, namespace: str = "/") -> str:
    """Fully qualified node name: ``/uav1/guidance`` (namespace ``/uav1`` or ``uav1``)."""
    ns = "/".join(p for p in str(namespace).split("/") if p)
    return f"/{ns}/{node_name}" if ns else f"/{node_name}"


def node_key_matches(key: str, fqn: str) -> bool:
    """Does the params-file node entry ``key`` apply to the node ``fqn``? As rclpy (``node.cpp``,
    ``_populate_node_parameters_from_rcl_params``): a leading ``/`` is implied, ``/*`` is one name
    token, ``/**`` any number of them (``/**`` every node, ``/**/guidance`` guidance in any namespace,
    ``guidance`` only ``/guidance``)."""
    key = key if key.startswith("/") else "/" + key
    parts = [p for p in key.split("/") if p]
    pattern = "".join(r"(/\w+)*" if p == "**" else r"(/\w+)" if p == "*" else "/" + re.escape(p)
                      for p in parts)
    return re.fullmatch(pattern, fqn) is not None


def _check_value(value: Any, where: str) -> Any:
    """A parameter value as rcl accepts it: bool, int, float, str or a list of one of them."""
    if isinstance(value, list):
        kinds = {type(v) for v in value}
        if not kinds <= {bool, int, float, str}:
            raise ConfigError(f"{where}: a list parameter holds only bool, int, float or str values, "
                              f"got {value!r}")
        if len(kinds) > 1:
            raise ConfigError(f"{where}: a list parameter holds values of one type (as rcl), got {value!r}")
        return value
    if value is not None and not isinstance(value, bool | int | float | str):
        raise ConfigError(f"{where}: not a parameter value (bool, int, float, str or a list of one), "
                          f"got {type(value).__name__}")
    return value


def _flatten(params: Mapping, prefix: str, where: str) -> dict[str, Any]:
    """``ros__parameters`` mapping → ``{name: value}``; nested mappings are dotted names (``a.b``)."""
    out: dict[str, Any] = {}
    for k, v in params.items():
        if not isinstance(k, str) or not k:
            raise ConfigError(f"{where}: parameter name {k!r} is not a non-empty string")
        name = f"{prefix}.{k}" if prefix else k
        if isinstance(v, Mapping):
            out.update(_flatten(v, name, where))
        else:
            out[name] = _check_value(v, f"{where}: parameter '{name}'")
    return out


def _node_entries(data: Mapping, path: str, above: tuple[str, ...]) -> list[tuple[str, dict[str, Any]]]:
    """``[(node_key, params)]`` of a params file in the order rcl reads them: nested keys above
    ``ros__parameters`` are joined into the node name (``uav1: {guidance: {ros__parameters: ...}}``
    is ``/uav1/guidance``)."""
    out: list[tuple[str, dict[str, Any]]] = []
    for key, section in data.items():
        if not isinstance(key, str):
            raise ConfigError(f"{path}: node key {key!r} is not a string")
        if key.startswith(_PARAMS_KEY):
            if not above:
                raise ConfigError(f"{path}: '{key}' needs a node name above it (e.g. '/**:')")
            where = "/".join(above)
            if section is None:
                section = {}
            if not isinstance(section, Mapping):
                raise ConfigError(f"{path}: '{where}.{key}' must be a mapping, got {type(section).__name__}")
            name = "/" + "/".join(p for a in above for p in a.split("/") if p)
            out.append((name, _flatten(section, "", f"{path}: '{where}'")))
            continue
        tokens = [p for p in key.split("/") if p]
        if not tokens or not all(_NAME_TOKEN.fullmatch(t) for t in tokens):
            raise ConfigError(f"{path}: '{key}' is not a node name, namespace or wildcard (/**, /*)")
        if not isinstance(section, Mapping):
            raise ConfigError(f"{path}: '{key}' must contain '{_PARAMS_KEY}:' (or a node name under a "
                              f"namespace), got {type(section).__name__}")
        inner = _node_entries(section, path, (*above, key))
        if not inner:
            raise ConfigError(f"{path}: '{key}' must contain '{_PARAMS_KEY}:'")
        out += inner
    return out


def load_params_file(path: str | Path, node_name: str, namespace: str = "/") -> dict[str, Any]:
    """This node's parameters from one ROS 2 params file, read as rcl and rclpy read it.

    Accepted: what ``ros2 param dump`` and launch_ros write (``yaml.dump``: ``!!python/tuple`` lists) and
    every node-key form rcl parses: ``/**`` (every node), ``/**/name`` and ``/*/name`` (wildcards),
    ``name`` (= ``/name``, the root namespace), ``/ns/name`` and nested ``ns: {name: {...}}``;
    nested parameter mappings are dotted names (``a: {b: 1}`` is ``a.b``). Every entry that matches the
    node's fully qualified name (:func:`node_key_matches`) applies, in file order, key by key (later
    wins), as rclpy does. A file without an entry for the node gives ``{}``.

    Raises
    ------
    ConfigError
        Missing/malformed file, a node entry without ``ros__parameters: {mapping}``, a value that is no
        ROS parameter value (one line).
    """
    data = load_yaml(path, loader=RosParamsLoader)
    fqn = node_fqn(node_name, namespace)
    merged: dict[str, Any] = {}
    for key, params in _node_entries(data, str(path), ()):
        if node_key_matches(key, fqn):
            merged.update(params)
    return merged


def load_node_params(node_name: str, files: list[str | Path] | None = None,
                     overrides: list[str] | None = None, params_type: type | None = NodeParams, *,
                     shipped_as: str | None = None, namespace: str = "/") -> Any:
    """``node_name``'s parameters: ``files`` in order (default: the shipped :func:`params_files` of
    ``shipped_as`` or ``node_name``; later files win key by key; entries matched against the node's
    name in ``namespace``), then ``-p`` ``overrides``, validated as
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
        values.update(load_params_file(p, node_name, namespace))
    if not values:
        raise ConfigError(f"{', '.join(map(str, paths))}: no parameters for node '{node_name}'")
    for text in overrides or []:
        k, v = parse_override(text)
        values[k] = v
    if params_type is None:
        return values
    return load_dataclass(params_type, values, f"{paths[-1]}:{node_name}")
