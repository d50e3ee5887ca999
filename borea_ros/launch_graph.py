"""What the ROS 2 launch files start: one process per registry node, its params-files and parameters.

``borea_ros/launch/sim.launch.py`` and ``hw.launch.py`` are one call of :func:`launch_description`: it
declares the :data:`ARGUMENTS` of the graph and, once launch has their values, turns each
:class:`LaunchedNode` of :func:`launched_nodes` into a ``launch_ros.actions.Node``. Everything but that
last step runs without ``launch`` imports, so that it is tested where launch is not installed
(``tests/test_ros_launch.py`` writes the parameter files exactly as launch_ros does and reads them back
through the nodes' loader).

The nodes, their order and params-files come from the registry (``borea_msgs_schema.graph``), the run
settings are the ones ``borea run`` passes (``borea_ros.runner``): a node added to the registry is
launched too; a graph-specific parameter is one entry of :data:`NODE_ARGUMENTS`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from borea_msgs_schema.graph import graph_nodes
from borea_ros.params import COMMON_PARAMS_FILE, load_node_params
from borea_sim.config import ConfigError, config_dir

__all__ = ["ARGUMENTS", "NODE_ARGUMENTS", "LaunchArgument", "LaunchedNode", "arguments", "launch_description",
           "launched_nodes", "resolve_scenario"]


@dataclass(frozen=True)
class LaunchArgument:
    """One launch argument: name, default (as launch passes it: a string) and its one-line description."""

    name: str
    default: str
    description: str
    graphs: tuple[str, ...] = ("sim", "hw")


#: Launch arguments of the graphs (``ros2 launch borea_ros sim.launch.py --show-args``).
ARGUMENTS: tuple[LaunchArgument, ...] = (
    LaunchArgument("namespace", "", "ROS namespace of this vehicle's graph, e.g. uav1 ('' = root)"),
    LaunchArgument("middleware", "", "rclpy | dds | auto for every node; '' = rclpy where rclpy and "
                                     "borea_msgs import (a ROS environment), else the embedded Cyclone DDS"),
    LaunchArgument("controller", "", "control law: emc | pid ('' = config/gnc.yaml control.law)"),
    LaunchArgument("sensor_grade", "rtk", "sensor grade of config/sensor_grades.yaml: rtk | gnss | paper"),
    LaunchArgument("config", "", "config folder ('' = the installed config/ of borea_ros)"),
    LaunchArgument("scenario", "", "scenario: a name in config/scenarios (paper, climb_move) or a YAML "
                                   "path; '' = none: wait landed for /borea/setpoint", ("sim",)),
    LaunchArgument("realtime", "false", "false = lockstep simulation time (as fast as the CPU allows); "
                                        "true = wall-clock plant", ("sim",)),
    LaunchArgument("seed", "1", "noise seed of the sensor models and the wind", ("sim",)),
    LaunchArgument("duration_s", "0.0", "run length in s of simulation time; 0 = until stopped", ("sim",)),
    LaunchArgument("mavlink_url", "udpin:127.0.0.1:14540", "MAVLink link to the board (pymavlink URL)",
                   ("hw",)),
    LaunchArgument("signing_key", "", "32-byte MAVLink 2 signing key file ('' = unsigned)", ("hw",)),
    LaunchArgument("insecure", "false", "allow an unsigned link on a non-loopback address", ("hw",)),
    LaunchArgument("tlog", "", "raw MAVLink recording (.tlog) path ('' = none)", ("hw",)),
    LaunchArgument("home", "first_fix", "navigation's origin O: first_fix (first good GNSS fix) | site",
                   ("hw",)),
    # the authenticated ground-station link (borea run --gcs-link): gcs_bridge, only when asked for
    LaunchArgument("gcs_link", "", "tls/ADDR:PORT the vehicle's gcs_bridge listens on ('' = no ground link)"),
    LaunchArgument("gcs_certs", "", "folder of ca.pem + vehicle.pem/.key ('' = gcs_bridge's params-file)"),
)
#: Launch argument → (parameter, nodes that take it; empty = every node whose params-files declare it).
NODE_ARGUMENTS: dict[str, tuple[str, tuple[str, ...]]] = {
    "controller": ("controller", ()),
    "sensor_grade": ("sensor_grade", ()),
    "mavlink_url": ("mavlink_url", ("mavlink_bridge",)),
    "signing_key": ("signing_key", ("mavlink_bridge",)),
    "insecure": ("insecure", ("mavlink_bridge",)),
    "tlog": ("tlog", ("mavlink_bridge",)),
    "home": ("home", ("navigation",)),
    "gcs_link": ("listen", ("gcs_bridge",)),
    "gcs_certs": ("certs_dir", ("gcs_bridge",)),
}
_BOOLS = {"true": True, "false": False}


@dataclass(frozen=True)
class LaunchedNode:
    """One node process of a launch: ``launch_ros.actions.Node(package="borea_ros", executable=name,
    name=name, namespace=namespace, parameters=[*params_files, parameters], additional_env=env)``."""

    name: str
    namespace: str
    params_files: tuple[str, ...]
    parameters: dict[str, Any]
    env: dict[str, str] = field(default_factory=dict)


def arguments(graph: str) -> tuple[LaunchArgument, ...]:
    """The launch arguments of ``graph``."""
    return tuple(a for a in ARGUMENTS if graph in a.graphs)


def _bool(name: str, text: str) -> bool:
    try:
        return _BOOLS[text.strip().lower()]
    except KeyError:
        raise ConfigError(f"launch argument {name}:={text!r}: expected true or false") from None


def _number(name: str, text: str, kind: type) -> Any:
    try:
        return kind(text)
    except ValueError:
        raise ConfigError(f"launch argument {name}:={text!r}: expected {kind.__name__}") from None


def resolve_scenario(text: str, config: Path) -> str:
    """``""`` → ``""``; a name (``paper``) → ``<config>/scenarios/<name>.yaml``; a path → its absolute
    path. Raises ConfigError (one line) when neither exists."""
    text = text.strip()
    if not text:
        return ""
    named = config / "scenarios" / f"{text}.yaml"
    if "/" not in text and not text.endswith((".yaml", ".yml")) and named.is_file():
        return str(named)
    path = Path(text).expanduser()
    if path.is_file():
        return str(path.resolve())
    known = ", ".join(sorted(p.stem for p in (config / "scenarios").glob("*.yaml")))
    raise ConfigError(f"launch argument scenario:={text!r}: no such file and no scenario of that name "
                      f"(known: {known})")


def launched_nodes(graph: str, values: dict[str, str]) -> list[LaunchedNode]:
    """The node processes of ``graph`` (``"sim"`` | ``"hw"``) for the launch arguments ``values``
    (strings, as launch gives them; missing ones take their defaults).

    Raises
    ------
    ConfigError
        A bad launch argument (one line).
    """
    args = {a.name: values.get(a.name, a.default) for a in arguments(graph)}
    unknown = set(values) - set(args)
    if unknown:
        raise ConfigError(f"unknown launch argument(s) for the {graph} graph: {', '.join(sorted(unknown))}")
    config = Path(args["config"]).expanduser().resolve() if args["config"].strip() else config_dir()
    run: dict[str, Any] = {"config_dir": str(config) if args["config"].strip() else ""}
    nodes = graph_nodes(graph, include=("gcs_bridge",) if args["gcs_link"].strip() else ())
    if graph == "sim":
        realtime = _bool("realtime", args["realtime"])
        run.update(scenario=resolve_scenario(args["scenario"], config), realtime=realtime,
                   seed=_number("seed", args["seed"], int),
                   duration_s=_number("duration_s", args["duration_s"], float),
                   use_sim_time=True)  # the simulator publishes /clock (as `borea run sim`)
    else:
        run.update(realtime=True, use_sim_time=False)
    middleware = args["middleware"].strip()
    env = {"PYTHONUNBUFFERED": "1", **({"BOREA_MIDDLEWARE": middleware} if middleware else {})}
    out = []
    for n in nodes:
        files = (str(config / COMMON_PARAMS_FILE), str(config / n.params_file))
        declared = load_node_params(n.name, list(files), params_type=None)
        params = dict(run)
        for arg, (param, only) in NODE_ARGUMENTS.items():
            if arg in args and (n.name in only if only else param in declared):
                text = args[arg]
                if param == "certs_dir" and not text.strip():
                    continue  # '' = the params-file's certs_dir
                params[param] = _bool(arg, text) if isinstance(declared.get(param), bool) else text
        if n.start == "last":  # it starts the clock once every other node is ready
            params["wait_for"] = [m.name for m in nodes if m is not n]
        out.append(LaunchedNode(n.name, args["namespace"].strip().strip("/"), files, params, dict(env)))
    return out


def launch_description(graph: str) -> Any:
    """The ``launch.LaunchDescription`` of ``graph``: its arguments, then its nodes (an ``OpaqueFunction``
    that reads the arguments' values). A bad argument ends the launch with its one-line reason."""
    from launch import LaunchDescription
    from launch.actions import DeclareLaunchArgument, OpaqueFunction
    from launch.substitutions import LaunchConfiguration
    from launch_ros.actions import Node

    def nodes(context: Any, *_: Any, **__: Any) -> list[Any]:
        values = {a.name: LaunchConfiguration(a.name).perform(context) for a in arguments(graph)}
        return [Node(package="borea_ros", executable=n.name, name=n.name, namespace=n.namespace or None,
                     output="screen", parameters=[*n.params_files, n.parameters], additional_env=n.env)
                for n in launched_nodes(graph, values)]

    return LaunchDescription([
        *(DeclareLaunchArgument(a.name, default_value=a.default, description=a.description)
          for a in arguments(graph)),
        OpaqueFunction(function=nodes),
    ])
