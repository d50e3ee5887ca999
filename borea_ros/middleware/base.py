"""The middleware interface every Borea node is written against.

A node never imports ``cyclonedds`` or ``rclpy``: it receives a :class:`Backend` and asks it for
publishers, subscriptions and timers keyed by a ``TopicSpec`` (``borea_msgs_schema.topics``). Two
implementations exist: :mod:`borea_ros.middleware.dds` (Eclipse Cyclone DDS with ROS 2 wire
conventions, the default) and :mod:`borea_ros.middleware.rclpy_backend` (a thin adapter on an rclpy
node, used when rclpy is importable).

Execution model (both backends): single-threaded. Callbacks run only in the thread that calls
:meth:`Backend.spin` / :meth:`Backend.spin_once`, one at a time, in arrival order per topic. Timers are
wall-clock (monotonic) timers; nodes that need simulation time subscribe to ``/clock`` themselves
(``use_sim_time`` makes :meth:`Backend.now_ns`, i.e. status and log stamps, follow ``/clock``).
"""

from __future__ import annotations

import abc
import dataclasses
import logging
import os
import re
import time
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Any, Protocol

if TYPE_CHECKING:
    from borea_msgs_schema.topics import TopicSpec

__all__ = [
    "DOMAIN_ENV",
    "MAX_DOMAIN_ID",
    "MIDDLEWARE_ENV",
    "Backend",
    "ParameterInfo",
    "Publisher",
    "Subscription",
    "Timer",
    "make_backend",
    "middleware_map",
    "rclpy_available",
    "rclpy_status",
    "resolve_domain_id",
    "resolve_middleware",
    "ros_started",
    "validate_node_name",
]

MIDDLEWARE_ENV = "BOREA_MIDDLEWARE"
DOMAIN_ENV = "ROS_DOMAIN_ID"
#: Highest DDS domain id whose RTPS ports (7400 + 250·d + …) stay below 65535 (DDSI-RTPS 2.5 §9.6.1.1).
MAX_DOMAIN_ID = 232
_MIDDLEWARES = ("auto", "dds", "rclpy")
_log = logging.getLogger("borea.middleware")
_NODE_NAME_RE = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")

MessageCallback = Callable[[Any], None]
RawCallback = Callable[[bytes, int], None]


class Publisher(Protocol):
    """Writes messages of one topic; ``publish`` takes the topic's IdlStruct instance."""

    spec: TopicSpec

    def publish(self, msg: Any) -> None: ...

    def publish_cdr(self, data: bytes) -> None:
        """Publish the XCDR1 payload ``data`` (4-byte header included) without re-serializing."""
        ...


class Subscription(Protocol):
    """A live subscription; ``close`` stops delivery."""

    spec: TopicSpec

    def close(self) -> None: ...


class Timer(Protocol):
    """A periodic wall-clock timer; ``cancel`` stops it."""

    period_s: float

    def cancel(self) -> None: ...


@dataclasses.dataclass(frozen=True)
class ParameterInfo:
    """One declared parameter: name, value (bool, int, float, str or tuple of str), description and
    whether it may change while the node runs."""

    name: str
    value: Any
    description: str = ""
    read_only: bool = True


class Backend(abc.ABC):
    """One ROS node's connection to the graph.

    Attributes
    ----------
    node_name : str
        The ROS node name (``[A-Za-z_][A-Za-z0-9_]*``).
    domain_id : int
        The DDS domain (``ROS_DOMAIN_ID``).
    logger : logging.Logger
        ``borea.<node_name>``.
    """

    node_name: str
    domain_id: int
    logger: logging.Logger
    #: ROS namespace (``/`` or ``/uav1``) and topic remap rules (:mod:`borea_ros.middleware.names`).
    namespace: str = "/"
    remaps: tuple = ()
    #: Node time follows ``/clock`` (:meth:`now_ns`); set by the ``use_sim_time`` parameter.
    use_sim_time: bool = False

    def resolve(self, spec: TopicSpec) -> str:
        """The fully qualified ROS name of ``spec`` for this node (namespace, then remaps)."""
        from borea_ros.middleware.names import resolve_topic

        return resolve_topic(spec.name, self.namespace, self.remaps, self.node_name)

    def declare_parameters(self, params: list[ParameterInfo],
                           on_set: Callable[[str, Any], str | None] | None = None) -> None:
        """Declare the node's parameters so that other nodes can list, get and set them.

        ``on_set(name, value)`` is called for a change of a parameter that is not ``read_only`` and
        returns None (accepted) or the reason it is refused. The rclpy backend declares them on the rclpy
        node (standard parameter services); the embedded backend only keeps them (:meth:`get_parameter`)
        — it has no ROS services (docs/middleware.md, ROS user guide).
        """
        self._parameters = {p.name: p for p in params}
        self._on_set = on_set

    def get_parameter(self, name: str) -> Any:
        """The current value of a declared parameter. Raises KeyError."""
        return self._parameters[name].value

    @abc.abstractmethod
    def create_publisher(self, spec: TopicSpec) -> Publisher:
        """A publisher for ``spec`` with exactly the QoS of ``spec.qos``."""

    @abc.abstractmethod
    def create_subscription(self, spec: TopicSpec, callback: MessageCallback) -> Subscription:
        """Call ``callback(msg)`` (a ``spec.idl_type`` instance) for each sample, in the spin thread."""

    @abc.abstractmethod
    def create_raw_subscription(self, spec: TopicSpec, callback: RawCallback) -> Subscription:
        """Call ``callback(cdr_bytes, receive_ns)`` with the serialized sample (4-byte header included).

        Used by the bag recorder: the bytes go into the bag unchanged.
        """

    @abc.abstractmethod
    def create_timer(self, period_s: float, callback: Callable[[], None]) -> Timer:
        """Call ``callback()`` every ``period_s`` seconds of wall (monotonic) time, in the spin thread.

        Raises
        ------
        ValueError
            If ``period_s`` is not a positive finite number.
        """

    @abc.abstractmethod
    def now_ns(self) -> int:
        """Node time, integer ns: the wall clock since the Unix epoch (ROS 2 ``RCL_SYSTEM_TIME``), or with
        :attr:`use_sim_time` the latest ``/clock`` (0 before the first one), as ``RCL_ROS_TIME``."""

    @abc.abstractmethod
    def spin(self, until: Callable[[], bool] | None = None) -> None:
        """Dispatch callbacks until :meth:`shutdown` is called or ``until()`` becomes true."""

    @abc.abstractmethod
    def spin_once(self, timeout_s: float) -> bool:
        """Dispatch at most one callback, waiting up to ``timeout_s``; True if one ran."""

    def spin_until(self, done: Callable[[], bool], deadline: float, step_s: float = 0.05) -> bool:
        """Dispatch callbacks until ``done()`` or the ``time.monotonic()`` ``deadline``; return ``done()``.

        For one-shot tools (``borea setpoint``, ``borea arm``) that wait for a match or an answer.
        """
        while not done() and (left := deadline - time.monotonic()) > 0.0:
            self.spin_once(min(step_s, left))
        return done()

    @abc.abstractmethod
    def shutdown(self) -> None:
        """Stop spinning and release the middleware entities; idempotent, safe from a signal handler."""

    @property
    @abc.abstractmethod
    def is_shutdown(self) -> bool:
        """True once :meth:`shutdown` was requested."""

    def __enter__(self) -> Backend:
        return self

    def __exit__(self, *exc: object) -> None:
        self.shutdown()


def validate_node_name(name: str) -> str:
    """Check a ROS node name (letters, digits, underscores; not starting with a digit).

    Raises
    ------
    ValueError
        One line naming the bad value.
    """
    if not isinstance(name, str) or not _NODE_NAME_RE.match(name):
        raise ValueError(f"invalid node name {name!r}: use letters, digits, '_' (not a leading digit)")
    return name


def resolve_domain_id(domain_id: int | None = None) -> int:
    """The DDS domain: ``domain_id`` if given, else ``$ROS_DOMAIN_ID``, else 0.

    Raises
    ------
    ValueError
        If the value is not an integer in ``[0, MAX_DOMAIN_ID]``.
    """
    source = "domain id"
    if domain_id is None:
        text = os.environ.get(DOMAIN_ENV, "").strip()
        if not text:
            return 0
        source = DOMAIN_ENV
        try:
            domain_id = int(text)
        except ValueError:
            raise ValueError(f"{DOMAIN_ENV}={text!r} is not an integer") from None
    if isinstance(domain_id, bool) or not isinstance(domain_id, int):
        raise ValueError(f"{source} must be an integer, got {domain_id!r}")
    if not 0 <= domain_id <= MAX_DOMAIN_ID:
        raise ValueError(f"{source} must be in [0, {MAX_DOMAIN_ID}], got {domain_id}")
    return domain_id


_rclpy_status: tuple[bool, str] | None = None


def rclpy_status() -> tuple[bool, str]:
    """(usable, why): the rclpy backend needs ``rclpy`` *and* the rosidl-built ``borea_msgs`` importable.

    Both are imported (once per process, cached): a found-but-broken rclpy (no RMW library) counts as not
    importable. A shell with a ROS 2 installation sourced but no ``borea_msgs`` built gives False.
    """
    global _rclpy_status
    if _rclpy_status is None:
        try:
            import rclpy  # noqa: F401
        except Exception as exc:  # ImportError, or OSError of a missing RMW library
            _rclpy_status = (False, f"rclpy not importable ({type(exc).__name__}: {exc})")
        else:
            try:
                import borea_msgs.msg  # noqa: F401
            except Exception as exc:
                _rclpy_status = (False, f"rclpy importable but borea_msgs not ({type(exc).__name__}: "
                                        f"{exc}; build it with `make ros`)")
            else:
                _rclpy_status = (True, "rclpy and borea_msgs importable")
    return _rclpy_status


def rclpy_available() -> bool:
    """True when the rclpy backend can run here (:func:`rclpy_status`)."""
    return rclpy_status()[0]


def ros_started(argv: Sequence[str]) -> str | None:
    """Why a node process counts as started by ROS (``ros2 launch`` / ``ros2 run``), or None.

    ``ros2 launch`` (launch_ros) always passes ``--ros-args`` (node name, params files); ``ros2 run`` finds
    the executable through ``AMENT_PREFIX_PATH``, which every ROS 2 environment sets (``source
    /opt/ros/jazzy/setup.bash``, a colcon workspace's ``install/setup.bash``). ``borea run`` sets
    ``$BOREA_MIDDLEWARE`` for each node it starts, so its graph keeps the embedded default.
    """
    if "--ros-args" in argv:
        return "started with --ros-args (ros2 launch / ros2 run)"
    if os.environ.get("AMENT_PREFIX_PATH", "").strip():
        return "started in a ROS 2 environment (AMENT_PREFIX_PATH set)"
    return None


def resolve_middleware(middleware: str | None = None, *, ros_env: str | None = None) -> str:
    """``"dds"`` or ``"rclpy"`` from the argument or ``$BOREA_MIDDLEWARE`` (default ``dds``).

    ``dds`` is the embedded Cyclone DDS backend (no ROS needed); ``auto`` picks rclpy only when rclpy
    and ``borea_msgs`` are importable, else dds, and says which and why in one INFO line. ``ros_env``
    (:func:`ros_started`: the process was started by ROS) makes the default ``auto`` instead of ``dds``:
    under ``ros2 launch``/``ros2 run`` every node is an rclpy node when rclpy and ``borea_msgs`` import
    (else embedded, with one WARNING naming why).

    Raises
    ------
    ValueError
        Unknown middleware name, or ``rclpy`` requested but not usable (one line naming why).
    """
    source = "middleware"
    if middleware is None:
        middleware = os.environ.get(MIDDLEWARE_ENV, "").strip()
        source = MIDDLEWARE_ENV
        if not middleware and ros_env:
            ok, why = rclpy_status()
            what = "rclpy (Fast DDS)" if ok else "dds (embedded Cyclone DDS)"
            (_log.info if ok else _log.warning)("middleware %s (%s; %s unset: %s)", what, ros_env,
                                                MIDDLEWARE_ENV, why)
            return "rclpy" if ok else "dds"
        middleware = middleware or "dds"
    choice = middleware.strip().lower()
    if choice not in _MIDDLEWARES:
        raise ValueError(f"{source}={middleware!r} is unknown (choose one of {', '.join(_MIDDLEWARES)})")
    if choice == "auto":
        ok, why = rclpy_status()
        choice = "rclpy" if ok else "dds"
        _log.info("middleware %s (%s=auto: %s)", "rclpy (Fast DDS)" if ok else "dds (embedded Cyclone DDS)",
                  source, why)
        return choice
    if choice == "rclpy":
        ok, why = rclpy_status()
        if not ok:
            raise ValueError(f"{source}=rclpy but {why}")
    return choice


def middleware_map(spec: str | None, names: tuple[str, ...] | list[str]) -> dict[str, str]:
    """The middleware of each of ``names`` from ``--middleware SPEC`` (``dds``/``rclpy`` per node).

    ``SPEC`` is comma-separated: ``name=middleware`` sets one node, a bare ``middleware`` the default of
    the others (else ``$BOREA_MIDDLEWARE``, else ``dds``). ``"navigation=rclpy,control=rclpy"``: those
    two on rclpy, the rest embedded; ``"rclpy"``: all on rclpy. Each distinct value is resolved once
    (so ``auto`` logs its one INFO line once).

    Raises
    ------
    ValueError
        Malformed item, unknown node or middleware, or rclpy requested but not usable (one line).
    """
    default: str | None = None
    per_node: dict[str, str] = {}
    for item in (spec or "").split(","):
        item = item.strip()
        if not item:
            continue
        name, sep, value = item.partition("=")
        if not sep:
            if default is not None:
                raise ValueError(f"--middleware {spec!r}: two defaults ({default!r}, {item!r})")
            default = item
            continue
        name, value = name.strip(), value.strip()
        if name not in names:
            raise ValueError(f"--middleware {spec!r}: unknown node {name!r} (nodes: {', '.join(names)})")
        per_node[name] = value
    resolved: dict[str | None, str] = {}

    def resolve(value: str | None) -> str:
        if value not in resolved:
            resolved[value] = resolve_middleware(value)
        return resolved[value]

    return {n: resolve(per_node.get(n, default)) for n in names}


def make_backend(node_name: str, domain_id: int | None = None, middleware: str | None = None, *,
                 namespace: str | None = None, remaps: tuple | list = (),
                 use_sim_time: bool = False, ros_env: str | None = None) -> Backend:
    """Create the backend of one node.

    Parameters
    ----------
    node_name : str
        ROS node name.
    domain_id : int, optional
        DDS domain; overrides ``$ROS_DOMAIN_ID`` (default 0).
    middleware : {"auto", "dds", "rclpy"}, optional
        Overrides ``$BOREA_MIDDLEWARE`` (default ``dds``; ``auto``: rclpy if usable, else dds).
    namespace : str, optional
        ROS namespace (``uav1`` or ``/uav1``; default ``/``): every graph topic is resolved in it.
    remaps : sequence of Remap or str
        Topic remap rules (``"/borea/imu:=/x"``, :func:`borea_ros.middleware.names.parse_remap`).
    use_sim_time : bool
        Node time (:meth:`Backend.now_ns`) follows ``/clock`` instead of the wall clock.
    ros_env : str, optional
        The process was started by ROS (:func:`ros_started`): default middleware ``auto``, not ``dds``.

    Raises
    ------
    ValueError
        Bad node name, domain id or middleware (one-line message).
    """
    from borea_ros.middleware.names import normalize_namespace, parse_remap

    validate_node_name(node_name)
    domain = resolve_domain_id(domain_id)
    ns = normalize_namespace(namespace)
    rules = tuple(parse_remap(r) if isinstance(r, str) else r for r in remaps)
    choice = resolve_middleware(middleware, ros_env=ros_env)
    if choice == "rclpy":
        from borea_ros.middleware.rclpy_backend import RclpyBackend

        return RclpyBackend(node_name, domain, namespace=ns, remaps=rules, use_sim_time=use_sim_time)
    from borea_ros.middleware.dds import DdsBackend

    return DdsBackend(node_name, domain, namespace=ns, remaps=rules, use_sim_time=use_sim_time)
