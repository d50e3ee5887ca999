"""A thin :class:`~borea_ros.middleware.base.Backend` on an rclpy node (used when ROS 2 is sourced).

Nodes keep exchanging the cyclonedds ``IdlStruct`` mirrors of ``borea_msgs_schema``; this adapter
converts them to and from the rclpy message classes (resolved by :func:`get_message`) by a recursive
field copy, maps ``QosSpec``
to an rclpy ``QoSProfile`` and runs everything on one ``SingleThreadedExecutor`` in the spinning
thread, so the execution model is the same as the DDS backend's.

rclpy is imported lazily: this module imports (and its conversion functions are tested) without ROS 2.
The DDS-only ``ros_discovery_info`` topic is the RMW's job under rclpy and is refused here.
"""

from __future__ import annotations

import dataclasses
import importlib
import logging
import math
import os
import re
import time
from collections.abc import Callable
from functools import cache
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from cyclonedds.idl import IdlStruct

from borea_msgs_schema.members import members
from borea_ros.middleware.base import Backend, MessageCallback, RawCallback, validate_node_name

if TYPE_CHECKING:
    from borea_msgs_schema.topics import QosSpec, TopicSpec

__all__ = ["FASTDDS_PROFILE", "RclpyBackend", "ensure_fastdds_profile", "get_message", "idl_to_ros",
           "qos_policy_names", "ros_field_element_type", "ros_to_idl"]

_log = logging.getLogger(__name__)
#: Longest the spin loop waits in ``executor.spin_once`` before re-checking ``until()``/shutdown (s).
SPIN_POLL_S = 0.05
Resolver = Callable[[str], type]
_BYTE_TYPES = ("octet", "byte")
_SEQ_RE = re.compile(r"^sequence<(.+?)(?:,\s*\d+)?>$")
_ARRAY_RE = re.compile(r"^(.+?)\[(\d*)\]$")
_BOUNDED_RE = re.compile(r"<=\d+$")
#: The shipped Fast DDS profile (loopback UDP, unicast discovery), used unless the user names one.
FASTDDS_PROFILE = Path(__file__).with_name("fastdds.xml")
_PROFILE_ENVS = ("FASTRTPS_DEFAULT_PROFILES_FILE", "FASTDDS_DEFAULT_PROFILES_FILE")


def ensure_fastdds_profile() -> str:
    """Point ``$FASTRTPS_DEFAULT_PROFILES_FILE`` at ``fastdds.xml`` unless a profile file is set already.

    Fast DDS reads the variable when the process creates its first participant (``rclpy.init`` +
    node), so this must run before; child processes inherit it. Returns the file in force.
    """
    for var in _PROFILE_ENVS:
        if os.environ.get(var, "").strip():
            return os.environ[var]
    os.environ[_PROFILE_ENVS[0]] = str(FASTDDS_PROFILE)
    return str(FASTDDS_PROFILE)


# --- conversion (pure, testable without ROS 2) -----------------------------------------------------
def ros_field_element_type(type_str: str) -> tuple[str, bool]:
    """Element type of an rclpy field type string and whether it is a container.

    ``'sequence<geometry_msgs/Point>'`` → ``('geometry_msgs/msg/Point', True)``; ``'double[9]'`` →
    ``('double', True)``; ``'std_msgs/Header'`` → ``('std_msgs/msg/Header', False)``. Message types are
    returned in ``pkg/msg/Name`` form (what ``get_message`` takes).
    """
    container = False
    m = _SEQ_RE.match(type_str) or _ARRAY_RE.match(type_str)
    if m:
        type_str, container = m.group(1), True
    type_str = _BOUNDED_RE.sub("", type_str)
    parts = type_str.split("/")
    if len(parts) == 2:
        type_str = f"{parts[0]}/msg/{parts[1]}"
    return type_str, container


def _plain_scalar(value: Any) -> Any:
    return value.item() if isinstance(value, np.generic) else value


def idl_to_ros(msg: IdlStruct, ros_cls: type, resolve: Resolver) -> Any:
    """A new ``ros_cls`` message holding the values of the IdlStruct ``msg`` (recursive field copy).

    Parameters
    ----------
    msg : IdlStruct
        A ``borea_msgs_schema`` mirror instance.
    ros_cls : type
        The rclpy message class (``get_fields_and_field_types()`` names its fields).
    resolve : callable
        ``"pkg/msg/Name"`` → rclpy class, for nested messages.

    Raises
    ------
    ValueError
        A field of the mirror missing in the ROS class.
    """
    out = ros_cls()
    ros_fields = ros_cls.get_fields_and_field_types()
    for f in dataclasses.fields(msg):
        if f.name not in ros_fields:
            raise ValueError(f"{ros_cls.__name__}: no field {f.name!r} (mirror {type(msg).__name__})")
        elem, container = ros_field_element_type(ros_fields[f.name])
        value = getattr(msg, f.name)
        if "/" in elem:
            nested = resolve(elem)
            value = ([idl_to_ros(v, nested, resolve) for v in value] if container
                     else idl_to_ros(value, nested, resolve))
        elif elem in _BYTE_TYPES:
            value = ([bytes([v]) if isinstance(v, int) else v for v in value] if container
                     else bytes([value]) if isinstance(value, int) else value)
        elif container:
            value = list(value)
        setattr(out, f.name, value)
    return out


def ros_to_idl(ros_msg: Any, idl_type: type) -> Any:
    """A new ``idl_type`` mirror holding the values of the rclpy message ``ros_msg``.

    numpy arrays / ``array.array`` become lists of Python scalars, ROS ``byte`` (1-byte ``bytes``)
    becomes an int, ``uint8``/``byte`` arrays become ``bytes`` (as cyclonedds deserializes them).
    """
    kwargs: dict[str, Any] = {}
    for name, m in members(idl_type):
        elem = m.element if m.is_container else m
        value = getattr(ros_msg, name)
        if elem.kind == "struct":
            value = ([ros_to_idl(v, elem.struct) for v in value] if m.is_container
                     else ros_to_idl(value, elem.struct))
        elif m.is_container and elem.is_octet:
            value = b"".join(v if isinstance(v, bytes) else bytes([int(v)]) for v in value)
        elif m.is_container:
            value = [_plain_scalar(v) for v in value]
        elif elem.is_octet and isinstance(value, bytes | bytearray):
            value = value[0]
        else:
            value = _plain_scalar(value)
        kwargs[name] = value
    return idl_type(**kwargs)


def qos_policy_names(qos: QosSpec, reader: bool = False) -> dict[str, Any]:
    """``QoSProfile`` keyword arguments by rclpy enum member name (history is keep-last ``depth``).

    ``reader=True``: a reliable reader keeps **all** samples (history is not a request-offered policy,
    so it still matches keep-last writers), as the Cyclone backend's ``reader_qos``: samples wait in the
    reader history until the executor takes them, and a node descheduled for ``depth`` samples loses
    none in lockstep.
    """
    history = "KEEP_ALL" if reader and qos.reliability == "reliable" else "KEEP_LAST"
    return {"history": history, "depth": qos.depth, "reliability": qos.reliability.upper(),
            "durability": qos.durability.upper()}


@cache
def get_message(ros_type: str) -> type:
    """The rclpy message class of ``"pkg/msg/Name"`` (``rosidl_runtime_py.utilities.get_message``, which
    is not among the PyPI wheels: the generated module ``pkg.msg`` holds the class).

    Raises
    ------
    ValueError
        Malformed name, or the interface package is not importable (one line).
    """
    parts = ros_type.split("/")
    if len(parts) != 3 or not all(parts):
        raise ValueError(f"{ros_type!r} is not a ROS interface name (pkg/msg/Name)")
    pkg, kind, name = parts
    try:
        return getattr(importlib.import_module(f"{pkg}.{kind}"), name)
    except (ImportError, AttributeError) as exc:
        raise ValueError(f"message type {ros_type} not importable ({exc})") from None


# --- the backend (needs rclpy) ---------------------------------------------------------------------
def _parameter_type(value: Any) -> Any:
    """rclpy ``Parameter.Type`` of a declared value (an empty tuple is a string array: ``wait_for``)."""
    from rclpy.parameter import Parameter

    T = Parameter.Type
    if isinstance(value, bool):
        return T.BOOL
    if isinstance(value, int):
        return T.INTEGER
    if isinstance(value, float):
        return T.DOUBLE
    if isinstance(value, str):
        return T.STRING
    if isinstance(value, tuple | list) and all(isinstance(v, str) for v in value):
        return T.STRING_ARRAY
    raise ValueError(f"parameter value {value!r}: no ROS parameter type")


class _RosoutHandler(logging.Handler):
    """Forwards the node's Python log records to its rclpy logger: rcl publishes them on ``/rosout``
    (rcl_interfaces/Log, node name, stamp on the node clock); rcutils' console output is disabled."""

    def __init__(self, ros_logger: Any) -> None:
        super().__init__()
        self._ros = ros_logger

    def emit(self, record: logging.LogRecord) -> None:
        try:
            text = record.getMessage()
            if record.levelno >= logging.CRITICAL:
                self._ros.fatal(text)
            elif record.levelno >= logging.ERROR:
                self._ros.error(text)
            elif record.levelno >= logging.WARNING:
                self._ros.warning(text)
            elif record.levelno >= logging.INFO:
                self._ros.info(text)
            else:
                self._ros.debug(text)
        except Exception:  # a log call must never break the node
            self.handleError(record)


class _Entity:
    """Publisher/subscription wrapper with the Backend protocol's names."""

    def __init__(self, spec: TopicSpec, handle: Any, node: Any, convert: Callable[[Any], Any] | None) -> None:
        self.spec = spec
        self._handle = handle
        self._node = node
        self._convert = convert

    def publish(self, msg: Any) -> None:
        self._handle.publish(self._convert(msg) if self._convert else msg)

    def publish_cdr(self, data: bytes) -> None:
        """Publish a serialized (XCDR1) message: rclpy's ``Publisher.publish`` accepts ``bytes``."""
        self._handle.publish(bytes(data))

    @property
    def matched_count(self) -> int:
        """Matched subscriptions (of a publisher) or publishers (of a subscription)."""
        h = self._handle
        if hasattr(h, "get_subscription_count"):
            return h.get_subscription_count()
        if hasattr(h, "get_publisher_count"):  # rclpy >= Iron
            return h.get_publisher_count()
        return self._node.count_publishers(self.spec.name)

    def close(self) -> None:
        if self._handle is not None:
            if hasattr(self._handle, "publish"):
                self._node.destroy_publisher(self._handle)
            else:
                self._node.destroy_subscription(self._handle)
            self._handle = None


class _RclTimer:
    def __init__(self, period_s: float, handle: Any) -> None:
        self.period_s = period_s
        self._handle = handle

    def cancel(self) -> None:
        self._handle.cancel()


#: ``$BOREA_RCLPY_EXECUTOR``: ``events`` (default where rclpy has it) or ``single``.
EXECUTOR_ENV = "BOREA_RCLPY_EXECUTOR"


def _make_executor(context: Any, single: type) -> Any:
    """rclpy's C++ ``EventsExecutor`` (Jazzy: ``rclpy.experimental``) where available, else ``single``.

    Both run callbacks one at a time in the spinning thread. Measured here (loopback, two processes,
    raw ``publish_cdr`` echo): round trip 1.45 ms with the Python ``SingleThreadedExecutor``, whose
    every ``spin_once`` rebuilds a wait set in Python; see docs/middleware.md for the events figure.
    """
    choice = os.environ.get(EXECUTOR_ENV, "events").strip().lower()
    if choice not in ("events", "single"):
        raise ValueError(f"{EXECUTOR_ENV}={choice!r} is unknown (events | single)")
    if choice == "events":
        try:
            from rclpy.experimental import EventsExecutor
        except ImportError:
            _log.debug("rclpy has no EventsExecutor; using SingleThreadedExecutor")
        else:
            return EventsExecutor(context=context)
    return single(context=context)


class RclpyBackend(Backend):
    """The rclpy implementation (own rclpy Context, one node, one single-threaded executor).

    Raises
    ------
    ValueError
        rclpy not importable.
    """

    def __init__(self, node_name: str, domain_id: int = 0, namespace: str = "/", remaps: tuple = (),
                 use_sim_time: bool = False) -> None:
        ensure_fastdds_profile()
        try:
            import rclpy
            from rclpy.context import Context
            from rclpy.executors import SingleThreadedExecutor
            from rclpy.parameter import Parameter
        except ImportError as exc:
            raise ValueError(f"rclpy backend unavailable: {exc}") from None
        from borea_ros.middleware.names import resolve_topic

        self._rclpy = rclpy
        self.node_name = validate_node_name(node_name)
        self.domain_id = domain_id
        self.namespace = namespace
        self.remaps = tuple(remaps)
        self.logger = logging.getLogger(f"borea.{node_name}")
        self._resolve: Resolver = get_message
        self._context = Context()
        try:  # borea_ros.node.main owns SIGINT/SIGTERM (→ shutdown()); rclpy must not install its own
            from rclpy.signals import SignalHandlerOptions

            # our command line is ours (borea_ros.node.parse_args), not rcl's; rcutils' console output is
            # off: the Python logging handler already prints each record (it is also sent to /rosout)
            rclpy.init(args=["--ros-args", "--disable-stdout-logs"], context=self._context,
                       domain_id=domain_id, signal_handler_options=SignalHandlerOptions.NO)
        except ImportError:  # pragma: no cover - rclpy older than Humble
            rclpy.init(args=[], context=self._context, domain_id=domain_id)
        # Names: rcl resolves the graph's relative names in the namespace and applies the remap rules
        # (borea_ros.middleware.names); the sim clock follows the namespaced /clock of this vehicle.
        rules = [f"{r.node + ':' if r.node else ''}{r.source}:={r.target}" for r in self.remaps]
        clock = resolve_topic("/clock", namespace, self.remaps, node_name)
        if clock != "/clock":
            rules.append(f"/clock:={clock}")
        cli = ["--ros-args", *(a for r in rules for a in ("-r", r))] if rules else None
        self._node = rclpy.create_node(
            node_name, namespace=namespace, context=self._context, cli_args=cli,
            parameter_overrides=[Parameter("use_sim_time", Parameter.Type.BOOL, bool(use_sim_time))])
        self._executor = _make_executor(self._context, SingleThreadedExecutor)
        self._executor.add_node(self._node)
        self._shutdown_requested = False
        self._released = False
        self._spinning = False
        self._ran = False
        self._on_set: Callable[[str, Any], str | None] | None = None
        self._parameters: dict[str, Any] = {}
        self._log_handler = _RosoutHandler(self._node.get_logger())
        self.logger.addHandler(self._log_handler)

    @property
    def use_sim_time(self) -> bool:  # type: ignore[override]
        return bool(self._node.get_parameter("use_sim_time").value)

    @property
    def node(self) -> Any:
        """The rclpy node (its parameters, clock and logger are the standard ROS ones)."""
        return self._node

    def declare_parameters(self, params: list,
                           on_set: Callable[[str, Any], str | None] | None = None) -> None:
        """Declare every parameter on the rclpy node with a descriptor (type, description, ``read_only``),
        so the standard services (``list_parameters``, ``get_parameters``, ``set_parameters``,
        ``describe_parameters``) serve them. A set of a read-only one is refused by rclpy
        (``successful=False``, reason "Trying to set a read-only parameter"); a live one is passed to
        ``on_set``, whose non-None answer refuses it with that reason."""
        from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
        from rclpy.parameter import Parameter

        self._parameters = {p.name: p for p in params}
        self._on_set = on_set
        for p in params:
            if self._node.has_parameter(p.name):  # use_sim_time: rclpy's own, set at creation
                continue
            ptype = _parameter_type(p.value)
            value = list(p.value) if isinstance(p.value, tuple | list) else p.value
            if value == []:
                # rclpy infers the type from the value and reads [] as a byte array; a parameter declared by
                # its type alone stays unset (get_parameters then answers nothing). So: declare it typed and
                # writable, set [], and let on_set_parameters refuse later changes (read_only=False in its
                # descriptor is the one difference)
                desc = ParameterDescriptor(name=p.name, description=p.description)
                self._node.declare_parameter(p.name, ptype, desc)
                self._node.set_parameters([Parameter(p.name, ptype, [])])
                continue
            desc = ParameterDescriptor(name=p.name, description=p.description, read_only=p.read_only)
            self._node.declare_parameter(p.name, value, desc)

        def on_set_parameters(changes: list) -> Any:
            for change in changes:
                known = self._parameters.get(change.name)
                if known is None:  # rclpy's own (use_sim_time, ...)
                    continue
                reason = self._on_set(change.name, change.value) if self._on_set else "not settable"
                if reason is not None:
                    return SetParametersResult(successful=False, reason=f"{change.name}: {reason}")
            return SetParametersResult(successful=True)

        self._node.add_on_set_parameters_callback(on_set_parameters)

    def get_parameter(self, name: str) -> Any:
        value = self._node.get_parameter(name).value
        return tuple(value) if isinstance(value, list) else value
        #: DDS source timestamp of the sample being handled: not available here (0; see on_raw).
        self.current_source_ns = 0

    def _qos(self, spec: TopicSpec, reader: bool = False) -> Any:
        from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

        names = qos_policy_names(spec.qos, reader)
        return QoSProfile(history=HistoryPolicy[names["history"]], depth=names["depth"],
                          reliability=ReliabilityPolicy[names["reliability"]],
                          durability=DurabilityPolicy[names["durability"]])

    def _ros_cls(self, spec: TopicSpec) -> type:
        if not spec.name.startswith("/"):
            raise ValueError(f"{spec.name}: DDS-only topic, handled by the RMW under rclpy")
        return self._resolve(spec.ros_type)

    @staticmethod
    def _name(spec: TopicSpec) -> str:
        """The name handed to rcl: relative (rcl expands it in the namespace, then remaps it)."""
        from borea_ros.middleware.names import table_name

        return table_name(spec.name)

    def _wrap(self, fn: Callable[..., None]) -> Callable[..., None]:
        def call(*args: Any) -> None:
            self._ran = True
            fn(*args)

        return call

    def create_publisher(self, spec: TopicSpec) -> _Entity:
        ros_cls = self._ros_cls(spec)
        pub = self._node.create_publisher(ros_cls, self._name(spec), self._qos(spec))
        return _Entity(spec, pub, self._node, lambda m: idl_to_ros(m, ros_cls, self._resolve))

    def create_subscription(self, spec: TopicSpec, callback: MessageCallback) -> _Entity:
        ros_cls = self._ros_cls(spec)
        sub = self._node.create_subscription(
            ros_cls, self._name(spec), self._wrap(lambda m: callback(ros_to_idl(m, spec.idl_type))),
            self._qos(spec, reader=True))
        return _Entity(spec, sub, self._node, None)

    def create_raw_subscription(self, spec: TopicSpec, callback: RawCallback) -> _Entity:
        ros_cls = self._ros_cls(spec)

        def on_raw(data: Any) -> None:  # one argument: Jazzy's EventsExecutor fails on (msg, info) callbacks
            self._ran = True
            callback(bytes(data), time.time_ns())

        sub = self._node.create_subscription(ros_cls, self._name(spec), on_raw, self._qos(spec, reader=True),
                                             raw=True)
        return _Entity(spec, sub, self._node, None)

    def create_timer(self, period_s: float, callback: Callable[[], None]) -> _RclTimer:
        from rclpy.clock import Clock, ClockType

        if isinstance(period_s, bool) or not isinstance(period_s, int | float) or not (
                math.isfinite(period_s) and period_s > 0):
            raise ValueError(f"timer period must be a positive number of seconds, got {period_s!r}")
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        handle = self._node.create_timer(period_s, self._wrap(callback), clock=steady)
        return _RclTimer(float(period_s), handle)

    def now_ns(self) -> int:
        """The rclpy node clock (ROS time: ``/clock`` with ``use_sim_time``, else the system clock)."""
        return self._node.get_clock().now().nanoseconds

    def spin(self, until: Callable[[], bool] | None = None) -> None:
        self._spinning = True
        try:
            while not self._shutdown_requested and self._context.ok():
                if until is not None and until():
                    return
                self._executor.spin_once(timeout_sec=SPIN_POLL_S)
        finally:
            self._spinning = False
            if self._shutdown_requested:
                self._release()

    def spin_once(self, timeout_s: float) -> bool:
        self._ran = False
        self._spinning = True
        try:
            self._executor.spin_once(timeout_sec=timeout_s)
        finally:
            self._spinning = False
            if self._shutdown_requested:
                self._release()
        return self._ran

    def shutdown(self) -> None:
        self._shutdown_requested = True
        if not self._spinning:
            self._release()

    @property
    def is_shutdown(self) -> bool:
        return self._shutdown_requested

    def _release(self) -> None:
        if self._released:
            return
        self._released = True
        self.logger.removeHandler(self._log_handler)
        self._executor.shutdown()
        self._node.destroy_node()
        if self._context.ok():
            self._rclpy.shutdown(context=self._context)
