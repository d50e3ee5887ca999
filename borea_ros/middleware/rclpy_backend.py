"""A thin :class:`~borea_ros.middleware.base.Backend` on an rclpy node (used when ROS 2 is sourced).

Nodes keep exchanging the cyclonedds ``IdlStruct`` mirrors of ``borea_msgs_schema``; this adapter
converts them to and from the rclpy message classes (resolved with
``rosidl_runtime_py.utilities.get_message(spec.ros_type)``) by a recursive field copy, maps ``QosSpec``
to an rclpy ``QoSProfile`` and runs everything on one ``SingleThreadedExecutor`` in the spinning
thread, so the execution model is the same as the DDS backend's.

rclpy is imported lazily: this module imports (and its conversion functions are tested) without ROS 2.
The DDS-only ``ros_discovery_info`` topic is the RMW's job under rclpy and is refused here.
"""

from __future__ import annotations

import dataclasses
import logging
import math
import re
import time
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np
from cyclonedds.idl import IdlStruct

from borea_msgs_schema.members import members
from borea_ros.middleware.base import Backend, MessageCallback, RawCallback, validate_node_name

if TYPE_CHECKING:
    from borea_msgs_schema.topics import QosSpec, TopicSpec

__all__ = ["RclpyBackend", "idl_to_ros", "qos_policy_names", "ros_field_element_type", "ros_to_idl"]

_log = logging.getLogger(__name__)
#: Longest the spin loop waits in ``executor.spin_once`` before re-checking ``until()``/shutdown (s).
SPIN_POLL_S = 0.05
Resolver = Callable[[str], type]
_BYTE_TYPES = ("octet", "byte")
_SEQ_RE = re.compile(r"^sequence<(.+?)(?:,\s*\d+)?>$")
_ARRAY_RE = re.compile(r"^(.+?)\[(\d*)\]$")
_BOUNDED_RE = re.compile(r"<=\d+$")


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


def qos_policy_names(qos: QosSpec) -> dict[str, Any]:
    """``QoSProfile`` keyword arguments by rclpy enum member name (history is keep-last ``depth``)."""
    return {"history": "KEEP_LAST", "depth": qos.depth, "reliability": qos.reliability.upper(),
            "durability": qos.durability.upper()}


# --- the backend (needs rclpy) ---------------------------------------------------------------------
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


class RclpyBackend(Backend):
    """The rclpy implementation (own rclpy Context, one node, one single-threaded executor).

    Raises
    ------
    ValueError
        rclpy not importable.
    """

    def __init__(self, node_name: str, domain_id: int = 0) -> None:
        try:
            import rclpy
            from rclpy.context import Context
            from rclpy.executors import SingleThreadedExecutor
            from rosidl_runtime_py.utilities import get_message
        except ImportError as exc:
            raise ValueError(f"rclpy backend unavailable: {exc}") from None
        self._rclpy = rclpy
        self.node_name = validate_node_name(node_name)
        self.domain_id = domain_id
        self.logger = logging.getLogger(f"borea.{node_name}")
        self._resolve: Resolver = get_message
        self._context = Context()
        try:  # borea_ros.node.main owns SIGINT/SIGTERM (→ shutdown()); rclpy must not install its own
            from rclpy.signals import SignalHandlerOptions

            rclpy.init(context=self._context, domain_id=domain_id,
                       signal_handler_options=SignalHandlerOptions.NO)
        except ImportError:  # pragma: no cover - rclpy older than Humble
            rclpy.init(context=self._context, domain_id=domain_id)
        self._node = rclpy.create_node(node_name, context=self._context)
        self._executor = SingleThreadedExecutor(context=self._context)
        self._executor.add_node(self._node)
        self._shutdown_requested = False
        self._released = False
        self._spinning = False
        self._ran = False

    def _qos(self, spec: TopicSpec) -> Any:
        from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

        names = qos_policy_names(spec.qos)
        return QoSProfile(history=HistoryPolicy[names["history"]], depth=names["depth"],
                          reliability=ReliabilityPolicy[names["reliability"]],
                          durability=DurabilityPolicy[names["durability"]])

    def _ros_cls(self, spec: TopicSpec) -> type:
        if not spec.name.startswith("/"):
            raise ValueError(f"{spec.name}: DDS-only topic, handled by the RMW under rclpy")
        return self._resolve(spec.ros_type)

    def _wrap(self, fn: Callable[..., None]) -> Callable[..., None]:
        def call(*args: Any) -> None:
            self._ran = True
            fn(*args)

        return call

    def create_publisher(self, spec: TopicSpec) -> _Entity:
        ros_cls = self._ros_cls(spec)
        pub = self._node.create_publisher(ros_cls, spec.name, self._qos(spec))
        return _Entity(spec, pub, self._node, lambda m: idl_to_ros(m, ros_cls, self._resolve))

    def create_subscription(self, spec: TopicSpec, callback: MessageCallback) -> _Entity:
        ros_cls = self._ros_cls(spec)
        sub = self._node.create_subscription(
            ros_cls, spec.name, self._wrap(lambda m: callback(ros_to_idl(m, spec.idl_type))), self._qos(spec))
        return _Entity(spec, sub, self._node, None)

    def create_raw_subscription(self, spec: TopicSpec, callback: RawCallback) -> _Entity:
        ros_cls = self._ros_cls(spec)
        sub = self._node.create_subscription(
            ros_cls, spec.name, self._wrap(lambda b: callback(bytes(b), time.time_ns())), self._qos(spec),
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
        return time.time_ns()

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
        self._executor.shutdown()
        self._node.destroy_node()
        if self._context.ok():
            self._rclpy.shutdown(context=self._context)
