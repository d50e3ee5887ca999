"""Eclipse Cyclone DDS backend with ROS 2 wire conventions (the default middleware).

One ``DomainParticipant`` per node. A ROS topic ``/borea/imu`` of type ``sensor_msgs/msg/Imu`` is the DDS
topic ``rt/borea/imu`` of type ``sensor_msgs::msg::dds_::Imu_``; payloads are plain CDR (XCDR1) with
the 4-byte encapsulation header, exactly what an rmw_cyclonedds / rmw_fastrtps ROS 2 node exchanges.
QoS (reliability, durability, keep-last depth, data representation) is set explicitly on both the
writer and the reader from the topic's ``QosSpec``.

Threading: none of our own. :meth:`DdsBackend.spin` blocks in a Cyclone ``WaitSet`` (no GIL held while
waiting) in the calling thread, which learns from the wait which readers have data, takes their raw
serialized samples (all of them, one C call per reader) and dispatches them: user callbacks never run
concurrently and run in arrival order per topic. There is no reader thread and no queue hand-off, so a
sample costs one thread wake-up, not two plus a GIL hand-over (that hand-off was the largest per-message
cost and the cause of the latency tail). Timers share the same loop (monotonic clock); the wait times
out when the next timer is due, so an idle node uses no CPU.

Raw sample access uses the binding's C layer (``cyclonedds._clayer.ddspy_take``), the same call
``DataReader.take`` makes before deserializing; it gives the bag recorder the DDS bytes unchanged.
"""

from __future__ import annotations

import ctypes
import dataclasses
import heapq
import itertools
import logging
import math
import os
import struct
import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from cyclonedds.__library__ import library_path as _library_path
from cyclonedds.core import (
    DDSException,
    GuardCondition,
    InstanceState,
    ReadCondition,
    SampleState,
    ViewState,
    WaitSet,
)
from cyclonedds.domain import DomainParticipant
from cyclonedds.pub import DataWriter
from cyclonedds.qos import Policy, Qos
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from cyclonedds.util import duration

from borea_msgs_schema.idl.rmw_dds_common import Gid, NodeEntitiesInfo, ParticipantEntitiesInfo
from borea_msgs_schema.naming import dds_topic_name, ros_type_name
from borea_msgs_schema.topics import DISCOVERY_INFO, TOPICS, QosSpec
from borea_ros.middleware.base import Backend, MessageCallback, RawCallback, validate_node_name

try:  # the binding's C layer: raw (serialized) take and write
    from cyclonedds._clayer import ddspy_take as _ddspy_take
    from cyclonedds._clayer import ddspy_write as _ddspy_write
except ImportError:  # pragma: no cover - other binding versions
    _ddspy_take = _ddspy_write = None

# Our own handle on libddsc (separate ctypes function objects: the binding's argtypes stay untouched) for
# the two calls whose Python wrappers hide what we need: the attach value of each condition and the list
# of triggered attach values returned by the wait.
_ddsc = ctypes.CDLL(str(_library_path))
_waitset_attach = _ddsc.dds_waitset_attach
_waitset_attach.argtypes = [ctypes.c_int32, ctypes.c_int32, ctypes.c_ssize_t]
_waitset_attach.restype = ctypes.c_int32
_waitset_detach = _ddsc.dds_waitset_detach
_waitset_detach.argtypes = [ctypes.c_int32, ctypes.c_int32]
_waitset_detach.restype = ctypes.c_int32
_waitset_wait = _ddsc.dds_waitset_wait
_waitset_wait.argtypes = [ctypes.c_int32, ctypes.POINTER(ctypes.c_ssize_t), ctypes.c_size_t, ctypes.c_int64]
_waitset_wait.restype = ctypes.c_int32
# Write batching (Cyclone: a writer's ``whc_batch`` flag is fixed when it is created, from its QoS or the
# domain-wide setting that ``dds_write_set_batch`` toggles; a batching writer packs its samples into one
# RTPS message per destination until ``dds_write_flush``).
_write_set_batch = _ddsc.dds_write_set_batch
_write_set_batch.argtypes = [ctypes.c_bool]
_write_set_batch.restype = None
_write_flush = _ddsc.dds_write_flush
_write_flush.argtypes = [ctypes.c_int32]
_write_flush.restype = ctypes.c_int32

if TYPE_CHECKING:
    from borea_msgs_schema.topics import TopicSpec

__all__ = [
    "CONFIG_PATH",
    "DISCOVERY_READER",
    "URI_ENV",
    "DdsBackend",
    "dds_qos",
    "ensure_cyclonedds_uri",
    "reader_qos",
    "ros_name_from_dds",
    "ros_type_from_dds",
]

_log = logging.getLogger(__name__)

#: The shipped Cyclone configuration (loopback unicast discovery), used unless ``$CYCLONEDDS_URI`` is set.
CONFIG_PATH = Path(__file__).with_name("cyclonedds.xml")
URI_ENV = "CYCLONEDDS_URI"
#: Reliable writer's max blocking time when its history is full: 100 ms, the DDS 1.4 §2.2.3 default
#: (also rmw_cyclonedds' value).
RELIABLE_MAX_BLOCKING_NS = duration(milliseconds=100)
#: Longest the spin loop blocks without re-checking ``until()`` / shutdown (s). Not a busy-wait: the
#: loop is woken at once by data, timers and shutdown() from another thread; this bounds the ``until``
#: latency and the reaction to a signal (a Python signal handler runs only once the wait returns).
SPIN_POLL_S = 0.05
#: Longest wait without ``until`` (s): bounds the reaction to SIGINT/SIGTERM (10 idle wake-ups/s).
SIGNAL_POLL_S = 0.1
#: Samples taken per ``take`` call.
_TAKE_BATCH = 256
_ANY_STATE = SampleState.Any | ViewState.Any | InstanceState.Any
_GUARD_KEY = 0
_MAX_ATTACHED = 1024
#: ``ros_discovery_info`` as a *reader* should subscribe: the topic is keyless, so one keep-last-1
#: history would let the participants' latched samples overwrite each other on arrival; a deeper
#: reader history (history is not a request-offered policy) keeps one sample per participant.
DISCOVERY_READER = dataclasses.replace(DISCOVERY_INFO, qos=QosSpec("reliable", "transient_local", 256))


def ensure_cyclonedds_uri() -> str:
    """Point ``$CYCLONEDDS_URI`` at the shipped config unless the user set it; return the URI in force.

    Must run before the process creates its first DomainParticipant (Cyclone reads the variable when a
    domain is first created).
    """
    uri = os.environ.get(URI_ENV, "").strip()
    if not uri:
        uri = CONFIG_PATH.resolve().as_uri()
        os.environ[URI_ENV] = uri
    return uri


def dds_qos(qos: QosSpec) -> Qos:
    """The Cyclone QoS of a ``QosSpec``: reliability, durability, keep-last depth, XCDR1 payloads.

    Raises
    ------
    ValueError
        Unknown reliability/durability or non-positive depth.
    """
    if qos.reliability == "reliable":
        reliability = Policy.Reliability.Reliable(max_blocking_time=RELIABLE_MAX_BLOCKING_NS)
    elif qos.reliability == "best_effort":
        reliability = Policy.Reliability.BestEffort
    else:
        raise ValueError(f"unknown reliability {qos.reliability!r} (reliable | best_effort)")
    if qos.durability == "volatile":
        durability = Policy.Durability.Volatile
    elif qos.durability == "transient_local":
        durability = Policy.Durability.TransientLocal
    else:
        raise ValueError(f"unknown durability {qos.durability!r} (volatile | transient_local)")
    if isinstance(qos.depth, bool) or not isinstance(qos.depth, int) or qos.depth < 1:
        raise ValueError(f"QoS depth must be a positive integer, got {qos.depth!r}")
    return Qos(reliability, durability, Policy.History.KeepLast(depth=qos.depth),
               Policy.DataRepresentation(use_cdrv0_representation=True))


def reader_qos(qos: QosSpec) -> Qos:
    """The reader side of ``qos``: same reliability/durability, **keep-all** history when reliable.

    History is not a request-offered policy, so a keep-all reader matches a keep-last writer. Samples
    wait in the reader history until the spin loop takes them; with keep-last a node busy (or
    descheduled) for ``depth`` samples would silently lose the oldest, which the lockstep graph cannot
    tolerate (at 50x real time a 200 Hz topic fills a depth-100 history in 10 ms of wall time).
    Best-effort readers keep ``depth`` (latest values only).
    """
    base = dds_qos(qos)
    if qos.reliability != "reliable":
        return base
    return Qos(*[p for p in base if not isinstance(p, Policy.History.KeepLast)], Policy.History.KeepAll)


def ros_name_from_dds(dds_name: str) -> str | None:
    """``rt/borea/imu`` → ``/borea/imu``; None for non-ROS-topic DDS names."""
    if dds_name.startswith("rt/"):
        return dds_name[2:]
    return None


def ros_type_from_dds(dds_type: str) -> str:
    """``sensor_msgs::msg::dds_::Imu_`` → ``sensor_msgs/msg/Imu`` (non-ROS names returned unchanged)."""
    try:
        return ros_type_name(dds_type)
    except ValueError:
        return dds_type


def _gid(entity: Any) -> Gid:
    """The rmw GID of a Cyclone entity: its 16-byte DDS GUID (what rmw_cyclonedds puts there)."""
    return Gid(data=entity.guid.bytes)


# --- /rosout ------------------------------------------------------------------------------------------
def rosout_logger_name(namespace: str, node_name: str) -> str:
    """rcl's logger name of a node: the namespace's segments and the node name joined by dots
    (``/uav7`` + ``guidance`` → ``uav7.guidance``)."""
    return ".".join([*(p for p in namespace.split("/") if p), node_name])


#: Python level → rcl_interfaces/Log level (DEBUG 10, INFO 20, WARN 30, ERROR 40, FATAL 50).
_LOG_LEVELS = ((logging.CRITICAL, 50), (logging.ERROR, 40), (logging.WARNING, 30), (logging.INFO, 20))


class _RosoutHandler(logging.Handler):
    """Writes the node's Python log records to ``rt/rosout`` as rcl_interfaces/Log, the way rcl does
    for an rclpy node: logger name ``<ns>.<node>``, wall-clock stamp of the record (rcutils' time),
    INFO and above (rcl's default severity), file/function/line of the call."""

    def __init__(self, writer: DataWriter, name: str) -> None:
        super().__init__(logging.INFO)
        from borea_msgs_schema.idl.rcl_interfaces import Log

        self._writer, self._name, self._log_type = writer, name, Log
        self._closed = False

    def close(self) -> None:
        self._closed = True
        super().close()

    def emit(self, record: logging.LogRecord) -> None:
        if self._closed:
            return
        try:
            from borea_msgs_schema.cdr import ros_time

            level = next((v for py, v in _LOG_LEVELS if record.levelno >= py), 10)
            self._writer.write(self._log_type(
                stamp=ros_time(int(record.created * 1e9)), level=level, name=self._name,
                msg=record.getMessage(), file=record.pathname, function=record.funcName,
                line=max(0, int(record.lineno))))
        except Exception:  # a log call must never break the node
            self.handleError(record)


# --- entities handed to nodes ------------------------------------------------------------------------
class DdsPublisher:
    """Writes ``spec.idl_type`` instances (``publish``) or ready CDR bytes (``publish_raw``)."""

    def __init__(self, spec: TopicSpec, writer: DataWriter, batch: bool = False) -> None:
        self.spec = spec
        self._writer = writer
        self._type = spec.idl_type
        #: Samples wait in the writer until :meth:`flush` (one network message per destination).
        self.batch = batch

    def publish(self, msg: Any) -> None:
        """Serialize (XCDR1) and write one sample.

        Raises
        ------
        TypeError
            ``msg`` is not a ``spec.idl_type`` instance.
        """
        if type(msg) is not self._type:
            raise TypeError(f"{self.spec.name}: expected {self._type.__name__}, got {type(msg).__name__}")
        self._writer.write(msg)

    def publish_cdr(self, data: bytes) -> None:
        """Write one sample given as XCDR1 bytes with the 4-byte header (e.g. ``convert.*_cdr``).

        The bytes must be a valid ``spec.idl_type`` payload; they are padded to a multiple of 4 as the
        binding's own ``write`` does. No Python serializer runs.

        Raises
        ------
        ValueError
            Not little/big-endian plain CDR; or the DDS write failed.
        """
        if data[:2] not in (b"\x00\x01", b"\x00\x00"):
            raise ValueError(f"{self.spec.name}: payload is not plain CDR (XCDR1)")
        if _ddspy_write is None:  # pragma: no cover - other binding versions
            self._writer.write(self._type.deserialize(data))
            return
        pad = -len(data) % 4
        ret = _ddspy_write(self._writer._ref, data + b"\0" * pad if pad else data)
        if ret < 0:
            raise ValueError(f"{self.spec.name}: DDS write failed (return code {ret})")

    def flush(self) -> None:
        """Send what a batching writer (``create_publisher(spec, batch=True)``) holds; no-op otherwise.

        Raises
        ------
        ValueError
            The flush failed.
        """
        if self.batch:
            ret = _write_flush(self._writer._ref)
            if ret < 0:
                raise ValueError(f"{self.spec.name}: DDS write flush failed (return code {ret})")

    @property
    def matched_count(self) -> int:
        """Number of matched readers (QoS-compatible subscriptions) right now.

        Read from the PUBLICATION_MATCHED status in one call. ``get_matched_subscriptions``
        asks Cyclone twice (count, then handles) and raises ``IndexError`` when a reader
        matches between the two calls (seen in CI while the bridge's nodes were starting).
        """
        return int(self._writer.get_publication_matched_status().current_count)


@dataclass(eq=False)
class DdsSubscription:
    """A reader feeding the backend's queue; ``close`` stops delivery."""

    spec: Any
    reader: DataReader
    condition: ReadCondition
    callback: Callable[..., None]
    raw: bool
    backend: DdsBackend
    key: int = 0
    closed: bool = False

    def close(self) -> None:
        """Stop delivery (queued samples of this subscription are dropped)."""
        self.backend._remove_subscription(self)

    @property
    def matched_count(self) -> int:
        """Number of matched writers right now (SUBSCRIPTION_MATCHED status, one call;
        see :attr:`DdsPublisher.matched_count` for why not the handle list)."""
        return int(self.reader.get_subscription_matched_status().current_count)


@dataclass(eq=False)
class DdsTimer:
    """A periodic timer run by the spin loop."""

    period_s: float
    callback: Callable[[], None]
    period_ns: int
    due_ns: int
    cancelled: bool = False

    def cancel(self) -> None:
        """Stop the timer (idempotent)."""
        self.cancelled = True


class DdsBackend(Backend):
    """The Cyclone DDS implementation of :class:`~borea_ros.middleware.base.Backend`.

    Parameters
    ----------
    node_name : str
        ROS node name, also the participant's EntityName.
    domain_id : int
        DDS domain (already resolved, see :func:`~borea_ros.middleware.base.resolve_domain_id`).
    namespace : str
        ROS namespace advertised in ``ros_discovery_info`` (default ``/``).
    publish_discovery_info : bool
        Advertise the node on ``ros_discovery_info`` so ``ros2 node list`` shows it.

    Raises
    ------
    ValueError
        The participant cannot be created (bad ``$CYCLONEDDS_URI`` file, no free participant index).
    """

    #: ``create_publisher(spec, batch=True)`` is available (see :meth:`create_publisher`).
    supports_write_batching = True

    def __init__(self, node_name: str, domain_id: int = 0, namespace: str = "/",
                 publish_discovery_info: bool = True, remaps: tuple = (), use_sim_time: bool = False,
                 rosout: bool = True) -> None:
        self.node_name = validate_node_name(node_name)
        self.domain_id = domain_id
        self.namespace = namespace
        self.remaps = tuple(remaps)
        self.logger = logging.getLogger(f"borea.{node_name}")
        self.uri = ensure_cyclonedds_uri()
        try:
            self.participant = DomainParticipant(
                domain_id, qos=Qos(Policy.Userdata(data=b"enclave=/;"), Policy.EntityName(name=node_name)))
        except DDSException:
            raise ValueError(f"cannot create a DDS participant on domain {domain_id}: check {URI_ENV}="
                             f"{self.uri} (or no free participant index)") from None
        self._topics: dict[str, Topic] = {}
        self._writers: list[DataWriter] = []
        self._subs: list[DdsSubscription] = []
        self._by_key: dict[int, DdsSubscription] = {}
        self._keys = itertools.count(1)
        self._subs_lock = threading.Lock()
        self._pending: deque[tuple[DdsSubscription, bytes, int, int]] = deque()
        #: DDS source timestamp (writer's wall clock, ns) of the sample being dispatched.
        self.current_source_ns = 0
        self._triggered = (ctypes.c_ssize_t * _MAX_ATTACHED)()
        self._timers: list[tuple[int, int, DdsTimer]] = []
        self._timer_seq = itertools.count()
        self._timer_lock = threading.Lock()
        self._shutdown_requested = False
        self._released = False
        self._spinning = False
        self._waitset = WaitSet(self.participant)
        self._guard = GuardCondition(self.participant)
        self._attach(self._guard, _GUARD_KEY)
        self._rosout: _RosoutHandler | None = None
        #: the node's ``/rosout`` writer (listed in ros_discovery_info, as rcl's rosout publisher is)
        self.rosout_writer: DataWriter | None = None
        if rosout:  # before the node is advertised: it is complete when tools first see it
            self._start_rosout()
        self._discovery_writer: DataWriter | None = None
        if publish_discovery_info:
            self._start_discovery_info()
        self.use_sim_time = False
        self._clock_reader: DataReader | None = None
        self._sim_ns = 0
        if use_sim_time:
            self.set_use_sim_time(True)
        self.logger.debug("participant on domain %d (%s)", domain_id, self.uri)

    # --- Backend API ---------------------------------------------------------------------------------
    def create_publisher(self, spec: TopicSpec, batch: bool = False) -> DdsPublisher:
        """A writer on ``spec.dds_name`` with ``spec.qos`` (see :func:`dds_qos`).

        ``batch=True``: a batching writer; its samples are sent (one network message per reader for
        all of them) only by :meth:`DdsPublisher.flush` — for a burst of samples that the readers
        use together (e.g. the IMU samples of one lockstep tick).
        """
        self._check_open()
        topic = self._topic(spec)
        qos = dds_qos(spec.qos)
        if batch:
            _write_set_batch(True)
            try:
                writer = DataWriter(self.participant, topic, qos=qos)
            finally:
                _write_set_batch(False)
        else:
            writer = DataWriter(self.participant, topic, qos=qos)
        self._writers.append(writer)
        self._publish_discovery_info()
        return DdsPublisher(spec, writer, batch)

    def create_subscription(self, spec: TopicSpec, callback: MessageCallback) -> DdsSubscription:
        """A reader on ``spec.dds_name`` with ``spec.qos``; ``callback(msg)`` runs in the spin thread."""
        return self._add_subscription(spec, callback, raw=False)

    def create_raw_subscription(self, spec: TopicSpec, callback: RawCallback) -> DdsSubscription:
        """Like :meth:`create_subscription` but ``callback(cdr_bytes, receive_ns)`` gets the DDS bytes."""
        return self._add_subscription(spec, callback, raw=True)

    def create_timer(self, period_s: float, callback: Callable[[], None]) -> DdsTimer:
        """A periodic timer on the monotonic clock; first call one period from now."""
        self._check_open()
        if isinstance(period_s, bool) or not isinstance(period_s, int | float) or not (
                math.isfinite(period_s) and period_s > 0):
            raise ValueError(f"timer period must be a positive number of seconds, got {period_s!r}")
        period_ns = max(1, round(period_s * 1e9))
        timer = DdsTimer(float(period_s), callback, period_ns, time.monotonic_ns() + period_ns)
        with self._timer_lock:
            heapq.heappush(self._timers, (timer.due_ns, next(self._timer_seq), timer))
        self._wake()  # re-evaluate the wait if another thread is spinning
        return timer

    def now_ns(self) -> int:
        """Wall-clock ns since the Unix epoch; with ``use_sim_time`` the newest ``/clock`` (0 before one)."""
        if self._clock_reader is None:
            return time.time_ns()
        if _ddspy_take is not None:  # polled, not dispatched: sim time costs no wake-up per tick
            ret = _ddspy_take(self._clock_reader._ref, _ANY_STATE, _TAKE_BATCH)
            for data, info in ret if not isinstance(ret, int) else ():
                if info.valid_data and len(data) >= 12:
                    sec, nsec = struct.unpack_from("<iI" if data[1] == 1 else ">iI", data, 4)
                    self._sim_ns = max(self._sim_ns, sec * 1_000_000_000 + nsec)
        return self._sim_ns

    def set_use_sim_time(self, on: bool) -> None:
        """Node time follows ``/clock`` (``True``) or the wall clock: a best-effort depth-1 reader of the
        resolved ``/clock`` that :meth:`now_ns` polls (not attached to the wait set, so no callback)."""
        from borea_msgs_schema.topics import QOS_SENSOR, topic

        self.use_sim_time = bool(on)
        if on and self._clock_reader is None:
            spec = dataclasses.replace(topic("/clock"), qos=QOS_SENSOR)
            self._clock_reader = DataReader(self.participant, self._topic(spec), qos=dds_qos(
                dataclasses.replace(QOS_SENSOR, depth=1)))
        elif not on and self._clock_reader is not None:
            self._clock_reader.__del__()
            self._clock_reader = None

    def spin(self, until: Callable[[], bool] | None = None) -> None:
        """Dispatch callbacks and timers until :meth:`shutdown` or ``until()``; releases on shutdown."""
        self._spinning = True
        try:
            if until is None:  # a node's main loop: every sample taken by a wake-up in one go
                while not self._shutdown_requested:
                    self._step_all(SIGNAL_POLL_S)
                return
            while not self._shutdown_requested:
                if until():
                    return
                self._step(SPIN_POLL_S)
        finally:
            self._spinning = False
            if self._shutdown_requested:
                self._release()

    def spin_once(self, timeout_s: float) -> bool:
        """Dispatch at most one message or timer, waiting up to ``timeout_s``; True if one ran."""
        deadline = time.monotonic_ns() + max(0, round(timeout_s * 1e9))
        self._spinning = True
        try:
            while not self._shutdown_requested:
                remaining = (deadline - time.monotonic_ns()) / 1e9
                if self._step(max(0.0, remaining)):
                    return True
                if remaining <= 0:
                    return False
            return False
        finally:
            self._spinning = False
            if self._shutdown_requested:
                self._release()

    def shutdown(self) -> None:
        """Request shutdown (signal-safe); entities are released now, or when the spin loop returns."""
        self._shutdown_requested = True
        self._wake()
        if not self._spinning:
            self._release()

    @property
    def is_shutdown(self) -> bool:
        return self._shutdown_requested

    # --- spin loop -----------------------------------------------------------------------------------
    def _step(self, max_wait_s: float) -> bool:
        """Run one due timer or one taken sample, else wait ≤ ``max_wait_s`` (or until a timer is due)."""
        if self._run_due_timer():
            return True
        if not self._pending:
            wait_s = max_wait_s
            with self._timer_lock:
                if self._timers:
                    wait_s = min(wait_s, max(0.0, (self._timers[0][0] - time.monotonic_ns()) / 1e9))
            self._wait_and_take(round(wait_s * 1e9))
            if not self._pending:
                return self._run_due_timer()
        sub, data, recv_ns, self.current_source_ns = self._pending.popleft()
        if sub.closed:
            return False
        if sub.raw:
            sub.callback(data, recv_ns)
        else:
            sub.callback(sub.spec.idl_type.deserialize(data))
        return True

    def _step_all(self, max_wait_s: float) -> None:
        """Like :meth:`_step`, but dispatch every sample taken by one wake-up before the timers are looked
        at again (``spin`` without ``until``): per sample, no timer-heap check and no extra call."""
        if self._step(max_wait_s):
            pending = self._pending
            while pending and not self._shutdown_requested:
                sub, data, recv_ns, self.current_source_ns = pending.popleft()
                if sub.closed:
                    continue
                if sub.raw:
                    sub.callback(data, recv_ns)
                else:
                    sub.callback(sub.spec.idl_type.deserialize(data))

    def _wait_and_take(self, timeout_ns: int) -> None:
        """Block in the WaitSet (GIL released), then take every sample of each triggered reader."""
        if self._shutdown_requested:
            return
        n = _waitset_wait(self._waitset._ref, self._triggered, _MAX_ATTACHED, max(0, timeout_ns))
        if n < 0:
            if self._shutdown_requested:
                return
            raise RuntimeError(f"{self.node_name}: DDS wait failed (return code {n})")
        for i in range(min(n, _MAX_ATTACHED)):
            key = self._triggered[i]
            if key == _GUARD_KEY:
                self._guard.set(False)
                continue
            sub = self._by_key.get(key)
            if sub is not None and not sub.closed:
                self._take(sub)

    def _wake(self) -> None:
        if not self._released:
            self._guard.set(True)

    def _run_due_timer(self) -> bool:
        if not self._timers:
            return False
        now = time.monotonic_ns()
        with self._timer_lock:
            while self._timers and self._timers[0][2].cancelled:
                heapq.heappop(self._timers)
            if not self._timers or self._timers[0][0] > now:
                return False
            _, _, timer = heapq.heappop(self._timers)
            # Fixed-rate schedule; periods missed while busy are skipped, not bunched.
            missed = (now - timer.due_ns) // timer.period_ns
            timer.due_ns += (missed + 1) * timer.period_ns
            heapq.heappush(self._timers, (timer.due_ns, next(self._timer_seq), timer))
        timer.callback()
        return True

    # --- readers -------------------------------------------------------------------------------------
    def _attach(self, entity: Any, key: int) -> None:
        ret = _waitset_attach(self._waitset._ref, entity._ref, key)
        if ret < 0:
            raise RuntimeError(f"{self.node_name}: cannot attach to the DDS wait set (return code {ret})")

    def _add_subscription(self, spec: TopicSpec, callback: Callable[..., None], raw: bool) -> DdsSubscription:
        self._check_open()
        with self._subs_lock:
            if len(self._subs) >= _MAX_ATTACHED - 1:
                raise ValueError(f"{self.node_name}: more than {_MAX_ATTACHED - 1} subscriptions")
        reader = DataReader(self.participant, self._topic(spec), qos=reader_qos(spec.qos))
        condition = ReadCondition(reader, SampleState.NotRead | ViewState.Any | InstanceState.Any)
        sub = DdsSubscription(spec, reader, condition, callback, raw, self, key=next(self._keys))
        with self._subs_lock:
            self._subs = [*self._subs, sub]
            self._by_key[sub.key] = sub
        self._attach(condition, sub.key)
        self._guard.set(True)
        self._publish_discovery_info()
        return sub

    def _remove_subscription(self, sub: DdsSubscription) -> None:
        if sub.closed:
            return
        sub.closed = True
        with self._subs_lock:
            self._subs = [s for s in self._subs if s is not sub]
            self._by_key.pop(sub.key, None)
        if not self._released:
            _waitset_detach(self._waitset._ref, sub.condition._ref)
            self._guard.set(True)
            self._publish_discovery_info()

    def _take(self, sub: DdsSubscription) -> None:
        pending = self._pending
        while True:
            if _ddspy_take is not None:
                ret = _ddspy_take(sub.reader._ref, _ANY_STATE, _TAKE_BATCH)
                if isinstance(ret, int):
                    raise RuntimeError(f"take on {sub.spec.dds_name} failed (DDS return code {ret})")
                recv_ns = time.time_ns()
                for data, info in ret:
                    if info.valid_data:
                        pending.append((sub, data, recv_ns, info.source_timestamp))
            else:  # pragma: no cover - fallback: typed take, then re-serialize
                ret = sub.reader.take(_TAKE_BATCH)
                recv_ns = time.time_ns()
                for smp in ret:
                    if smp.sample_info.valid_data:
                        pending.append((sub, smp.serialize(use_version_2=False), recv_ns,
                                        smp.sample_info.source_timestamp))
            if len(ret) < _TAKE_BATCH:
                return

    # --- helpers -------------------------------------------------------------------------------------
    def dds_name(self, spec: TopicSpec) -> str:
        """The DDS topic of ``spec`` for this node: ``rt`` + the resolved ROS name (namespace, remaps)."""
        return dds_topic_name(self.resolve(spec)) if spec.name.startswith("/") else spec.dds_name

    def _topic(self, spec: TopicSpec) -> Topic:
        dds_name = self.dds_name(spec)
        topic = self._topics.get(dds_name)
        if topic is not None:
            if topic.data_type is not spec.idl_type:
                raise ValueError(f"{spec.name}: topic already created with type {topic.data_type.__name__}")
            return topic
        typename = getattr(spec.idl_type, "__idl_typename__", None)
        if typename is not None and typename != spec.dds_type_name:
            raise ValueError(f"{spec.name}: IDL type name {typename!r} != ROS-mangled {spec.dds_type_name!r}")
        topic = Topic(self.participant, dds_name, spec.idl_type)
        self._topics[dds_name] = topic
        return topic

    def _check_open(self) -> None:
        if self._shutdown_requested:
            raise RuntimeError(f"{self.node_name}: backend is shut down")

    def _start_rosout(self) -> None:
        """The node's log records on ``/rosout`` as rcl publishes them (rcl_interfaces/Log, rcl's QoS)."""
        spec = TOPICS["/rosout"]
        writer = DataWriter(self.participant, self._topic(spec), qos=dds_qos(spec.qos))
        self._writers.append(writer)
        self.rosout_writer = writer
        self._rosout = _RosoutHandler(writer, rosout_logger_name(self.namespace, self.node_name))
        self.logger.addHandler(self._rosout)

    def _start_discovery_info(self) -> None:
        try:
            self._discovery_writer = DataWriter(self.participant, self._topic(DISCOVERY_INFO),
                                                qos=dds_qos(DISCOVERY_INFO.qos))
            self._publish_discovery_info()
        except Exception as exc:  # nice-to-have only
            self.logger.warning("ros_discovery_info not published: %s", exc)
            self._discovery_writer = None

    def discovery_info(self) -> ParticipantEntitiesInfo:
        """This node's ``ros_discovery_info`` sample (participant, reader and writer GUIDs)."""
        node = NodeEntitiesInfo(
            node_namespace=self.namespace, node_name=self.node_name,
            reader_gid_seq=[_gid(s.reader) for s in self._subs],
            writer_gid_seq=[_gid(w) for w in self._writers])
        return ParticipantEntitiesInfo(gid=_gid(self.participant), node_entities_info_seq=[node])

    def _publish_discovery_info(self) -> None:
        if self._discovery_writer is not None:
            self._discovery_writer.write(self.discovery_info())

    def _release(self) -> None:
        """Stop the reader thread, then delete every entity (children first, participant last)."""
        if self._released:
            return
        self._released = True
        if self._rosout is not None:
            self.logger.removeHandler(self._rosout)
            self._rosout.close()
        with self._subs_lock:
            subs, self._subs = self._subs, []
            self._by_key.clear()
        self._pending.clear()
        entities: list[Any] = [self._waitset, self._guard]
        for sub in subs:
            sub.closed = True
            entities += [sub.condition, sub.reader]
        entities += self._writers
        if self._clock_reader is not None:
            entities.append(self._clock_reader)
            self._clock_reader = None
        if self._discovery_writer is not None:
            entities.append(self._discovery_writer)
        entities += list(self._topics.values())
        entities.append(self.participant)
        for entity in entities:
            # Entity.__del__ is the binding's only delete: it unregisters the handle and calls
            # dds_delete, so the later garbage collection of the Python object is a no-op.
            entity.__del__()
        self._writers.clear()
        self._topics.clear()
        self._discovery_writer = None
        self.logger.debug("participant deleted")
