"""The Borea ROS 2 graph: every topic, its type, QoS, nominal rate and publisher — one table.

Frames (REP-103/105): ``"map"`` is L (ENU, origin O at the landing point, paper section 2),
``"base_link"`` is B (FLU, CoM, ``b3`` the thrust axis), ``"range_link"`` is the down-looking
ultrasound sensor frame (its +x axis is the beam, pointing along -b3). Header stamps are the **time of
validity** of the data (simulation time in lockstep), not the time of publication.

QoS: everything is reliable (lockstep determinism tolerates no loss) and volatile except the DDS-only
``ros_discovery_info`` (transient-local, depth 1, as every ROS 2 RMW publishes it). ``/clock`` is
reliable depth 100 although ROS' own default for ``/clock`` is best-effort depth 1: the recorder of a
lockstep run may lag the graph by up to ``recorder_max_lag_ticks`` (config/ros/plant_sim.yaml) and must
lose nothing. Streams get depth 100 so that a 200 Hz topic can buffer 0.5 s of burst (a late subscriber
or a stalled process) without dropping: a reliable keep-last writer drops its oldest unacknowledged
sample when the history is full. The nominal rates are informational
(docs, monitors); the authoritative rates live in the components' YAML files.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from borea_msgs_schema.graph import NODE_NAMES
from borea_msgs_schema.idl import IDL_TYPES, idl_type_for
from borea_msgs_schema.naming import check_ros_topic_name, dds_topic_name, dds_type_name

__all__ = [
    "DISCOVERY_INFO",
    "FRAME_BODY",
    "FRAME_LOCAL",
    "FRAME_RANGE",
    "PUBLISHERS",
    "QOS_ACCEPTED",
    "QOS_CLOCK",
    "QOS_COMMAND",
    "QOS_DISCOVERY",
    "QOS_LATCHED",
    "QOS_ROSOUT",
    "QOS_SENSOR",
    "QOS_STREAM",
    "RECORDED_TOPICS",
    "SENSOR_READER_QOS",
    "TOPICS",
    "QosSpec",
    "TopicSpec",
    "idl_type_for",
    "topic",
]

FRAME_LOCAL = "map"  # L = ENU (REP-105 "map": world-fixed, origin O)
FRAME_BODY = "base_link"  # B = FLU (REP-103)
FRAME_RANGE = "range_link"  # ultrasound beam along +x, pointing down (sensor_msgs/Range convention)

# Depths (keep-last history) — derivations, see the module docstring and docs/messages.md.
_DEPTH_STREAM = 100  # 0.5 s at the 200 Hz plant/IMU rate (Table 2 time unit 5 ms)
_DEPTH_CLOCK = 100  # one per control tick: covers the recorder's lag bound (config/ros/plant_sim.yaml
#                     recorder_max_lag_ticks) with room; ROS' SystemDefaultsQoS depth for /clock is 1
_DEPTH_COMMAND = 10  # operator setpoints are sporadic; rclpy's default depth
_DEPTH_DISCOVERY = 1  # rmw_dds_common: only the latest ParticipantEntitiesInfo matters

# Nominal rates (Hz).
_RATE_PLANT_HZ = 200.0  # paper Table 2: time unit 5 ms (plant step, IMU, /clock)
_RATE_CONTROL_HZ = 50.0  # paper Table 2: control time unit T = 20 ms (navigation, guidance, control)
_RATE_STATUS_HZ = 1.0  # diagnostic_updater's default period of 1 s

#: Who may publish: the graph's nodes (``borea_msgs_schema.graph``), the runner's recorder, an operator
#: (CLI, any ROS tool) and "all" (every node).
PUBLISHERS = (*NODE_NAMES, "recorder", "user", "all")


@dataclass(frozen=True)
class QosSpec:
    """Middleware-neutral QoS of one topic (history is always keep-last ``depth``).

    Raises
    ------
    ValueError
        Unknown reliability/durability or ``depth < 1``.
    """

    reliability: Literal["reliable", "best_effort"]
    durability: Literal["volatile", "transient_local"]
    depth: int

    def __post_init__(self) -> None:
        if self.reliability not in ("reliable", "best_effort"):
            raise ValueError(f"QoS reliability must be 'reliable' or 'best_effort', got {self.reliability!r}")
        if self.durability not in ("volatile", "transient_local"):
            raise ValueError(
                f"QoS durability must be 'volatile' or 'transient_local', got {self.durability!r}"
            )
        if isinstance(self.depth, bool) or not isinstance(self.depth, int) or self.depth < 1:
            raise ValueError(f"QoS depth must be an integer >= 1, got {self.depth!r}")


QOS_STREAM = QosSpec("reliable", "volatile", _DEPTH_STREAM)
QOS_CLOCK = QosSpec("reliable", "volatile", _DEPTH_CLOCK)
QOS_COMMAND = QosSpec("reliable", "volatile", _DEPTH_COMMAND)
QOS_DISCOVERY = QosSpec("reliable", "transient_local", _DEPTH_DISCOVERY)
#: rclpy's SensorDataQoS (best effort, depth 5): what real sensor drivers publish with. A reliable reader
#: never matches such a writer, so sensor readers take this QoS outside lockstep (``sensor_reader_qos``).
QOS_SENSOR = QosSpec("best_effort", "volatile", 5)
#: navigation's sensor readers outside lockstep: best effort (matches reliable and best-effort writers),
#: the stream depth (0.5 s of 200 Hz IMU waits in the reader while the node is busy).
SENSOR_READER_QOS = QosSpec("best_effort", "volatile", _DEPTH_STREAM)
#: Latched: tf2's ``/tf_static`` and ``/robot_description`` (reliable, transient local, depth 1, as
#: tf2_ros.StaticTransformBroadcaster and robot_state_publisher).
QOS_LATCHED = QosSpec("reliable", "transient_local", 1)
#: What a node accepted of an operator's commands (``/borea/guidance/setpoint``): reliable, volatile, the
#: command depth, as every recorded stream (a transient-local depth-1 writer dropped targets its reader had
#: not acked, and a transient-local depth-10 Fast DDS writer lost samples to the embedded recorder under
#: load, 2026-12-25); the latched view of the target flown is ``/borea/guidance/path``.
QOS_ACCEPTED = QosSpec("reliable", "volatile", _DEPTH_COMMAND)
#: ``/rosout`` as rcl creates it (reliable, transient local, depth 1000; rcl's 10 s lifespan is not set).
QOS_ROSOUT = QosSpec("reliable", "transient_local", 1000)


@dataclass(frozen=True)
class TopicSpec:
    """One topic of the graph.

    Attributes
    ----------
    name : str
        ROS name (``/borea/imu``); DDS-only topics have no leading slash (``ros_discovery_info``).
    ros_type : str
        ``pkg/msg/Name``.
    idl_type : type
        The DDS mirror class (its typename must be the mangled ``ros_type``).
    qos : QosSpec
    rate_hz : float or None
        Nominal publication rate; None for event-driven or configuration-dependent topics.
    publisher : str
        Node that publishes it (one of :data:`PUBLISHERS`; ``"all"`` = every node); alternatives
        joined by ``|`` when the graph decides (``"sensors|mavlink_bridge"``: the sensors node in
        simulation, the MAVLink bridge in hardware mode). :attr:`publishers` splits them.
    description : str
        Content, units and frames.
    recorded : bool
        The runner's bag recorder subscribes to it. False for an operator's command topic, whose only
        subscriber must be the node that takes it: ``ros2 topic pub --once`` publishes as soon as the
        first subscriber matches, and a second one (the recorder) could be that first. What the node
        accepted is recorded from its own topic (``/borea/guidance/setpoint``, ``/borea/status``).

    Raises
    ------
    ValueError
        Malformed name or type, a mirror that does not match ``ros_type``, bad rate or publisher.
    """

    name: str
    ros_type: str
    idl_type: type
    qos: QosSpec
    rate_hz: float | None
    publisher: str
    description: str
    recorded: bool = True

    def __post_init__(self) -> None:
        dds_topic_name(self.name)
        if self.name.startswith("/"):
            check_ros_topic_name(self.name)
        expected = dds_type_name(self.ros_type)
        actual = getattr(self.idl_type, "__idl_typename__", None)
        if actual != expected:
            raise ValueError(f"topic {self.name}: mirror typename {actual!r} does not match {expected!r}")
        if self.rate_hz is not None and not (isinstance(self.rate_hz, float) and self.rate_hz > 0.0):
            raise ValueError(
                f"topic {self.name}: rate_hz must be a positive float or None, got {self.rate_hz!r}"
            )
        if not all(p in PUBLISHERS for p in self.publishers):
            raise ValueError(f"topic {self.name}: publisher {self.publisher!r} not in {PUBLISHERS}")
        if not isinstance(self.qos, QosSpec):
            raise ValueError(f"topic {self.name}: qos must be a QosSpec")

    @property
    def dds_name(self) -> str:
        """DDS topic name: ``"rt" + name`` for ROS topics (``rt/borea/imu``)."""
        return dds_topic_name(self.name)

    @property
    def dds_type_name(self) -> str:
        """DDS type name, ``"pkg::msg::dds_::Name_"``."""
        return dds_type_name(self.ros_type)

    @property
    def publishers(self) -> tuple[str, ...]:
        """The alternative publishers (``publisher`` split on ``|``)."""
        return tuple(self.publisher.split("|"))


def _spec(name: str, ros_type: str, qos: QosSpec, rate_hz: float | None, publisher: str,
          description: str, recorded: bool = True) -> TopicSpec:
    return TopicSpec(name, ros_type, idl_type_for(ros_type), qos, rate_hz, publisher, description, recorded)


_TABLE: tuple[TopicSpec, ...] = (
    _spec("/clock", "rosgraph_msgs/msg/Clock", QOS_CLOCK, _RATE_CONTROL_HZ, "plant_sim",
          "Simulation time, one tick per control tick (use_sim_time); reliable for lockstep."),
    _spec("/borea/truth/odometry", "nav_msgs/msg/Odometry", QOS_STREAM, _RATE_CONTROL_HZ, "plant_sim",
          "True state: pose in 'map' (L, ENU), twist in 'base_link' (B, FLU: body velocity, body rate)."),
    _spec("/borea/imu", "sensor_msgs/msg/Imu", QOS_STREAM, _RATE_PLANT_HZ,
          "sensors|mavlink_bridge|px4_bridge",
          "Specific force (m/s², +g up at rest) and rate (rad/s) in 'base_link'; no orientation "
          "(orientation_covariance[0] = -1)."),
    _spec("/borea/gps/fix", "sensor_msgs/msg/NavSatFix", QOS_STREAM, None, "sensors|mavlink_bridge",
          "GNSS fix stamped at its time of validity; covariance ENU, DIAGONAL_KNOWN (h², h², v²)."),
    _spec("/borea/gps/velocity", "geometry_msgs/msg/TwistWithCovarianceStamped", QOS_STREAM, None,
          "sensors|mavlink_bridge",
          "GNSS (Doppler) velocity in 'map' (L, ENU), stamped at the time of validity of its fix; linear "
          "covariance diag(h², h², v²) (v = inf: no vertical velocity), angular part unmeasured (1e6)."),
    _spec("/borea/range", "sensor_msgs/msg/Range", QOS_STREAM, None, "sensors|mavlink_bridge",
          "Down-looking ultrasound range (m) along +x of 'range_link'; ±inf outside [min, max] (REP-117)."),
    _spec("/borea/mag", "sensor_msgs/msg/MagneticField", QOS_STREAM, None, "sensors|mavlink_bridge",
          "Magnetic field in tesla, 'base_link'."),
    _spec("/borea/nav/odometry", "nav_msgs/msg/Odometry", QOS_STREAM, _RATE_CONTROL_HZ, "navigation",
          "Navigation estimate in the same convention as the truth odometry (pose in 'map', twist in "
          "'base_link')."),
    _spec("/borea/nav/model_error", "geometry_msgs/msg/Vector3Stamped", QOS_STREAM, _RATE_CONTROL_HZ,
          "navigation", "Position model error e = y - r̂ (eq. 23), m, in 'map'."),
    _spec("/borea/nav/state", "borea_msgs/msg/NavState", QOS_STREAM, _RATE_CONTROL_HZ, "navigation",
          "Full EMC predictor output for control (eq. 23-26)."),
    _spec("/borea/guidance/reference", "nav_msgs/msg/Odometry", QOS_STREAM, _RATE_CONTROL_HZ, "guidance",
          "Reference trajectory for viewers: pose in 'map' (yaw-only orientation), twist in 'map' "
          "(child_frame_id = 'map': reference velocity in L)."),
    _spec("/borea/guidance/state", "borea_msgs/msg/GuidanceState", QOS_STREAM, _RATE_CONTROL_HZ, "guidance",
          "Reference state and derivatives for control (eq. 18-22), L."),
    _spec("/borea/setpoint", "geometry_msgs/msg/PointStamped", QOS_COMMAND, None, "user",
          "Target position in 'map' (L, ENU), m; from the CLI or an operator. Guidance is its only "
          "subscriber (`ros2 topic pub --once` waits for exactly that one); not recorded: see "
          "/borea/guidance/setpoint.", recorded=False),
    _spec("/borea/guidance/setpoint", "geometry_msgs/msg/PointStamped", QOS_ACCEPTED, None, "guidance",
          "Each target guidance accepted (operator and scenario setpoints, a re-acquisition hold), in 'map'. "
          "Recorded in place of /borea/setpoint; refusals are WARN on /rosout and /borea/status; the "
          "target flown is also in the latched /borea/guidance/path."),
    _spec("/borea/cmd/rotors", "borea_msgs/msg/RotorCommand", QOS_STREAM, _RATE_CONTROL_HZ, "control",
          "Rotor speeds (rad/s) and ESC commands in [0, 1] (eq. 6), rotor order of eq. (9)."),
    _spec("/borea/control/emc_command", "borea_msgs/msg/EmcCommand", QOS_STREAM, _RATE_CONTROL_HZ, "control",
          "Commands that drive the embedded models (a, u_z, u_tilt, u_yaw) for navigation."),
    _spec("/borea/status", "diagnostic_msgs/msg/DiagnosticArray", QOS_STREAM, _RATE_STATUS_HZ, "all",
          "Each node's health: one DiagnosticStatus named after the node."),
    _spec("/borea/battery", "sensor_msgs/msg/BatteryState", QOS_STREAM, None, "mavlink_bridge",
          "Battery from MAVLink BATTERY_STATUS; NaN for what is not measured."),
    _spec("/borea/board/rotors", "borea_msgs/msg/BoardOutputs", QOS_STREAM, None, "mavlink_bridge|plant_sim",
          "What the flight board applies to the ESCs (ACTUATOR_OUTPUT_STATUS) and whether it flies its own "
          "fallback; the control node drives the embedded models with it while the board does."),
    _spec("/borea/esc", "borea_msgs/msg/EscTelemetry", QOS_STREAM, None, "mavlink_bridge",
          "Per-rotor ESC telemetry from MAVLink ESC_TELEMETRY_1_TO_4."),
    _spec("/borea/cmd/arm", "borea_msgs/msg/ArmCommand", QOS_COMMAND, None, "user",
          "Arm/disarm request to the board (mavlink_bridge or plant_sim); answered in /borea/status and on "
          "/rosout. The board is its only subscriber (not recorded, as /borea/setpoint).", recorded=False),
    _spec("/borea/failsafe", "borea_msgs/msg/Failsafe", QOS_STREAM, None, "mavlink_bridge",
          "Link failsafe (NONE, CUT, DESCEND) for control (CUT) and the supervisor in guidance (land); on "
          "change and with each bridge status."),
    _spec("/borea/sensors/sync", "borea_msgs/msg/LockstepSync", QOS_STREAM, _RATE_CONTROL_HZ,
          "sensors|mavlink_bridge",
          "End-of-tick barrier: all samples up to `step` have been published (cumulative counts)."),
    _spec("/borea/truth/state", "borea_msgs/msg/PlantTruth", QOS_STREAM, _RATE_CONTROL_HZ, "plant_sim",
          "Full true plant state (simulation only) at each control tick: flight log, viewers."),
    _spec("/borea/truth/batch", "borea_msgs/msg/PlantTruthBatch", QOS_STREAM, _RATE_CONTROL_HZ, "plant_sim",
          "Internal (lockstep graph): the PlantTruth of every plant step of one control tick, for the "
          "sensor models."),
    _spec("/diagnostics", "diagnostic_msgs/msg/DiagnosticArray", QOS_STREAM, _RATE_STATUS_HZ, "all",
          "Standard diagnostics (global, not namespaced): each node's /borea/status, named "
          "'<namespace>/<node>', hardware_id set, stamped with the node time (sim time with use_sim_time)."),
    _spec("/rosout", "rcl_interfaces/msg/Log", QOS_ROSOUT, None, "all",
          "Log records of every node (global): rcl's own under rclpy, one writer per node on the embedded "
          "backend."),
    _spec("/tf", "tf2_msgs/msg/TFMessage", QOS_STREAM, _RATE_CONTROL_HZ, "navigation|plant_sim",
          "map -> base_link (navigation estimate) and, in simulation, map -> base_link_truth (plant)."),
    _spec("/tf_static", "tf2_msgs/msg/TFMessage", QOS_LATCHED, None, "navigation",
          "base_link -> imu_link, gps_link, mag_link, range_link, rotor_1..4 (latched, borea_ros/tf.py)."),
    _spec("/robot_description", "std_msgs/msg/String", QOS_LATCHED, None, "navigation",
          "The vehicle's URDF from config/vehicle.yaml (latched, borea_ros/urdf.py)."),
    _spec("/borea/guidance/path", "nav_msgs/msg/Path", QOS_LATCHED, None, "guidance",
          "Reference path in 'map': the reference poses flown so far (every 0.5 s) and the target; "
          "latched, republished every second of sim time."),
    _spec("/borea/recorder/progress", "rosgraph_msgs/msg/Clock", QOS_CLOCK, None, "recorder",
          "Internal (lockstep graph): sim time up to which the runner's recorder has every stream; "
          "plant_sim stays at most recorder_max_lag_ticks ahead of it (no message lost to a slow recorder)."),
)


def _index(table: tuple[TopicSpec, ...]) -> dict[str, TopicSpec]:
    out: dict[str, TopicSpec] = {}
    for spec in table:
        if spec.name in out:
            raise ValueError(f"duplicate topic {spec.name}")
        out[spec.name] = spec
    return out


TOPICS: dict[str, TopicSpec] = _index(_TABLE)
#: What a bag of the graph records (``borea run``'s recorder): every topic but the operators' commands.
RECORDED_TOPICS: tuple[TopicSpec, ...] = tuple(t for t in _TABLE if t.recorded)

DISCOVERY_INFO = TopicSpec(
    "ros_discovery_info", "rmw_dds_common/msg/ParticipantEntitiesInfo",
    IDL_TYPES["rmw_dds_common/msg/ParticipantEntitiesInfo"], QOS_DISCOVERY, None, "all",
    "DDS-only topic (no 'rt' prefix) mapping participants' readers/writers to ROS nodes (ros2 node list).",
)


def topic(name: str) -> TopicSpec:
    """The spec of a topic by ROS name (or ``"ros_discovery_info"``).

    Raises
    ------
    ValueError
        Unknown topic (one line listing the known names).
    """
    if name == DISCOVERY_INFO.name:
        return DISCOVERY_INFO
    try:
        return TOPICS[name]
    except (KeyError, TypeError):
        raise ValueError(f"unknown topic {name!r} (known: {', '.join(TOPICS)})") from None
