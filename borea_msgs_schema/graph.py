"""The Borea node graph — one table: every node, its process, its params-file, its place in the graphs.

Everything that needs to know the nodes derives from :data:`NODES`: the runners (``borea run sim`` /
``borea run hw``: which processes, in which order, pinned how), the params loader (the node's
params-file), the launch file, the topic table's publisher check (``borea_msgs_schema.topics``), the
entry points (a test compares ``pyproject.toml`` with :attr:`NodeSpec.entry_point`) and the tests.

What a node *publishes* is not repeated here: it is each topic's ``publisher`` in
``borea_msgs_schema.topics`` (:attr:`NodeSpec.publishes` reads it). What it *subscribes* is listed here,
the superset over its modes (e.g. guidance takes ``/clock`` only in lockstep); a test drives every node
and checks it against the table.

Adding a node: one row here, its module under ``borea_ros/nodes/`` (a ``main(argv)``), its params-file
``config/ros/<name>.yaml``, and its entry point in pyproject.toml (a test names the missing line).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal

if TYPE_CHECKING:
    from borea_msgs_schema.topics import TopicSpec

__all__ = [
    "BOARD_NODES",
    "GRAPHS",
    "LOCKSTEP_CHAIN",
    "NODES",
    "NODE_NAMES",
    "NodeSpec",
    "graph_nodes",
    "node_spec",
]

GRAPHS = ("sim", "hw")
#: Topic a board node (the flight board: simulated, or the MAVLink bridge to the real one) answers.
_ARM_TOPIC = "/borea/cmd/arm"


@dataclass(frozen=True)
class NodeSpec:
    """One node of the graph.

    Attributes
    ----------
    name : str
        Node name (also its process, entry point and params-file name).
    module : str
        Python module with ``main(argv=None) -> int``.
    graphs : tuple of str
        The graphs it is part of: ``"sim"`` (``borea run sim``), ``"hw"`` (``borea run hw``).
    subscribes : tuple of str
        ROS names of the topics it may subscribe to (superset over its modes).
    start : {"first", "any", "last"}
        Start order in its graph: ``first`` binds a resource the others need (the MAVLink port),
        ``last`` starts the clock once every other node (and the recorder) is ready.
    lockstep_stage : int or None
        Position on the lockstep critical path (plant → sensors → navigation → control): chain
        neighbours are pinned to different CPUs (``borea_ros.runner.lockstep_cpu_layout``).
    pin_beside : str or None
        Off the chain: the node whose CPU it shares when no CPU is left over (it runs while that one
        waits).
    optional : bool
        Started only when asked for (``gcs_bridge``: ``borea run ... --gcs-link``; :func:`graph_nodes`
        ``include``).
    description : str
    """

    name: str
    module: str
    graphs: tuple[str, ...]
    subscribes: tuple[str, ...]
    description: str
    start: Literal["first", "any", "last"] = "any"
    lockstep_stage: int | None = None
    pin_beside: str | None = None
    optional: bool = False

    def __post_init__(self) -> None:
        if not set(self.graphs) <= set(GRAPHS) or not self.graphs:
            raise ValueError(f"node {self.name}: graphs must be a non-empty subset of {GRAPHS}")
        if self.start not in ("first", "any", "last"):
            raise ValueError(f"node {self.name}: start must be first, any or last")

    @property
    def entry_point(self) -> str:
        """The console-script target (``pyproject.toml`` ``[project.scripts]``)."""
        return f"{self.module}:main"

    @property
    def params_file(self) -> str:
        """Its params-file, relative to the config folder."""
        return f"ros/{self.name}.yaml"

    @property
    def publishes(self) -> tuple[TopicSpec, ...]:
        """The topics whose ``publisher`` names this node (``borea_msgs_schema.topics``)."""
        from borea_msgs_schema.topics import TOPICS

        return tuple(t for t in TOPICS.values() if self.name in t.publishers)

    @property
    def is_board(self) -> bool:
        """It plays the flight board: answers arm requests on ``/borea/cmd/arm``."""
        return _ARM_TOPIC in self.subscribes


NODES: tuple[NodeSpec, ...] = (
    NodeSpec("mavlink_bridge", "borea_ros.nodes.mavlink_bridge", ("hw",),
             ("/borea/cmd/rotors", "/borea/cmd/arm"),
             "MAVLink link to the vehicle's board: its sensors in, rotor commands and arming out.",
             start="first"),
    NodeSpec("sensors", "borea_ros.nodes.sensors", ("sim",), ("/borea/truth/batch",),
             "IMU, GNSS, ultrasound and magnetometer models on the plant's truth.", lockstep_stage=1),
    NodeSpec("navigation", "borea_ros.nodes.navigation", ("sim", "hw"),
             ("/borea/imu", "/borea/gps/fix", "/borea/gps/velocity", "/borea/range", "/borea/mag",
              "/borea/sensors/sync",
              "/borea/control/emc_command"),
             "Attitude filter and EMC state predictors (23)-(26).", lockstep_stage=2),
    NodeSpec("guidance", "borea_ros.nodes.guidance", ("sim", "hw"),
             ("/borea/nav/state", "/clock", "/borea/setpoint", "/borea/control/emc_command", "/borea/range",
              "/borea/sensors/sync", "/borea/failsafe"),
             "Setpoints to the reference trajectory (18)-(22), under the flight supervisor (phases, "
             "pre-arm checks, landing, land detector).", pin_beside="navigation"),
    NodeSpec("control", "borea_ros.nodes.control", ("sim", "hw"),
             ("/borea/nav/state", "/borea/guidance/state", "/borea/failsafe", "/borea/board/rotors"),
             "The control law (EMC (27) or the PID baseline: gnc.yaml control.law), dispatching, rotors.",
             lockstep_stage=3),
    NodeSpec("plant_sim", "borea_ros.nodes.plant_sim", ("sim",),
             ("/borea/cmd/rotors", "/borea/recorder/progress", "/borea/status", "/borea/cmd/arm"),
             "The simulated vehicle and board: plant (1)-(14) at 5 ms, /clock.", start="last",
             lockstep_stage=0),
    NodeSpec("px4_bridge", "borea_ros.nodes.px4_bridge", ("hw",),
             ("/borea/cmd/rotors", "/borea/cmd/arm", "/fmu/out/sensor_combined", "/fmu/out/vehicle_status"),
             "PX4 as the board over uXRCE-DDS offboard (direct_actuator): ActuatorMotors + "
             "OffboardControlMode only with fresh rotor commands, SensorCombined in (borea_ros/px4).",
             optional=True),
    NodeSpec("gcs_bridge", "borea_ros.nodes.gcs_bridge", ("sim", "hw"),
             ("/borea/status", "/borea/nav/odometry", "/borea/guidance/state", "/tf", "/rosout",
              "/diagnostics"),
             "The authenticated ground-station link (Zenoh, mutual TLS): the allow-list of "
             "borea_msgs_schema.gcs_link, link state and the link-loss failsafe.", optional=True),
)

NODE_NAMES: tuple[str, ...] = tuple(n.name for n in NODES)
_BY_NAME = {n.name: n for n in NODES}
_START_RANK = {"first": 0, "any": 1, "last": 2}


def node_spec(name: str) -> NodeSpec:
    """The row of node ``name``. Raises ValueError (one line, the known names) for an unknown one."""
    try:
        return _BY_NAME[name]
    except KeyError:
        raise ValueError(f"unknown node {name!r} (known: {', '.join(NODE_NAMES)})") from None


def graph_nodes(graph: str, include: tuple[str, ...] = ()) -> tuple[NodeSpec, ...]:
    """The nodes of ``graph`` in start order (table order within a start rank); optional nodes only when
    named in ``include``."""
    if graph not in GRAPHS:
        raise ValueError(f"unknown graph {graph!r} (known: {', '.join(GRAPHS)})")
    for name in include:
        node_spec(name)
    return tuple(sorted((n for n in NODES if graph in n.graphs and (not n.optional or n.name in include)),
                        key=lambda n: _START_RANK[n.start]))


#: The lockstep critical path, in order (the cycle closes: control wakes the plant).
LOCKSTEP_CHAIN: tuple[str, ...] = tuple(
    n.name for n in sorted((n for n in NODES if n.lockstep_stage is not None),
                           key=lambda n: n.lockstep_stage))
#: Nodes that play the flight board and answer ``/borea/cmd/arm``.
BOARD_NODES: tuple[str, ...] = tuple(n.name for n in NODES if n.is_board)
