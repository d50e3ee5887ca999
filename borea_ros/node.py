"""The one node base and process entry point of every Borea node (middleware-neutral).

A node is one importable class built on a :class:`~borea_ros.middleware.base.Backend`: publishers,
subscriptions and timers are made in ``__init__``, callbacks are methods (the ros2/examples pattern).

:class:`BoreaNode` gives name, backend, (typed) parameters, logger, publishers/subscriptions by topic
name with a *readiness* count (``pub(name, need)`` / ``sub(name, cb, need)``: the node reports
``ready=true`` in its status once every such endpoint is matched, the lockstep start barrier), the
periodic ``/borea/status`` (one DiagnosticStatus named after the node) and :meth:`publish_status`.

:func:`main` is the whole process life: parse ``--node-name``, ``--domain-id``, ``--params`` (ROS 2
params files, repeatable), ``-p key:=value``, ``--log-level`` and the ROS form ``--ros-args
--params-file F -p k:=v -r __node:=name`` (what ``ros2 run`` / ``ros2 launch`` pass), build the backend
and the node, spin, and exit 0 on SIGINT/SIGTERM with no traceback. Bad input (arguments, params file,
a node's ConfigError/ValueError) → one line on stderr, exit 2; an unexpected exception → logged, 1.

The runner starts ``python -m borea_ros.nodes.<name> --node-name <name> ...`` so each process shows its
node name on its command line.
"""

from __future__ import annotations

import argparse
import dataclasses
import gc
import logging
import os
import signal
import sys
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from types import MappingProxyType
from typing import Any

from borea_ros.middleware.base import Backend, make_backend, ros_started, validate_node_name
from borea_ros.params import NodeParams

__all__ = ["DIAGNOSTIC_LEVELS", "ERROR", "OK", "WARN", "BoreaNode", "SimNode", "event_level", "main",
           "parse_args", "run_node"]

#: diagnostic_msgs/DiagnosticStatus levels (OK, WARN, ERROR, STALE).
DIAGNOSTIC_LEVELS = {"ok": 0, "warn": 1, "error": 2, "stale": 3}
OK, WARN, ERROR = 0, 1, 2
_LOG_FORMAT = "%(asctime)s [%(name)s] %(levelname)s: %(message)s"


_EVENT_LEVELS = {"debug": logging.DEBUG, "info": logging.INFO, "ok": logging.INFO, "warn": logging.WARNING,
                 "warning": logging.WARNING, "error": logging.ERROR, "fatal": logging.CRITICAL,
                 "critical": logging.CRITICAL, "stale": logging.WARNING}
_DIAGNOSTIC_TO_LOG = (logging.INFO, logging.WARNING, logging.ERROR, logging.WARNING)


def event_level(level: int | str) -> int:
    """The ``logging`` level of an event level (see :meth:`BoreaNode.log_event`). Raises ValueError."""
    if isinstance(level, str):
        try:
            return _EVENT_LEVELS[level.strip().lower()]
        except KeyError:
            raise ValueError(f"unknown event level {level!r} (info, warn, error)") from None
    if isinstance(level, bool) or not isinstance(level, int) or level < 0:
        raise ValueError(f"event level must be a name, a logging level or 0..3, got {level!r}")
    return _DIAGNOSTIC_TO_LOG[level] if level < len(_DIAGNOSTIC_TO_LOG) else level


class BoreaNode:
    """Base of every node: name, backend, parameters, logger, readiness and ``/borea/status``.

    Parameters
    ----------
    name : str
        ROS node name.
    backend : Backend
        The middleware connection (from :func:`~borea_ros.middleware.base.make_backend`).
    params : dataclass instance or mapping, optional
        This node's parameters: an instance of :attr:`params_type` (graph nodes: ``NodeParams``) or,
        for an untyped node, the ``ros__parameters`` mapping (kept as a read-only view). A typed
        params object with ``status_period_s`` / ``ready_poll_s`` starts the periodic status and the
        readiness check; ``recorder=True`` counts one more reader per ``pub(..., need)``.

    Attributes
    ----------
    level, message : int, str
        Current status level and message (published by :meth:`publish_status`).
    ready : bool
        Every endpoint registered with a ``need`` is matched (no ``need`` at all: ready at once).
    """

    #: Parameter dataclass :func:`main` loads the params files into (None: a plain mapping).
    params_type: type | None = None
    #: DiagnosticStatus.hardware_id of this node's status.
    hardware_id = ""
    #: Parameters that may change while the node runs (all others are declared read-only): the status
    #: period only; everything else shapes the node's endpoints, models or the lockstep protocol.
    live_parameters: tuple[str, ...] = ("status_period_s",)

    def __init__(self, name: str, backend: Backend, params: Any = None) -> None:
        self.name = validate_node_name(name)
        self.backend = backend
        typed = dataclasses.is_dataclass(params)
        self.params: Any = params if typed else MappingProxyType(dict(params or {}))
        self.logger = self.log = backend.logger
        self.level = OK
        self.message = "starting"
        self.ready = False
        self._needs: list[tuple[Any, int]] = []
        self._batched: list[Any] = []
        self._status_pub: Any = None
        self._ready_timer: Any = None
        self._diag_pub: Any = None
        self._status_timer: Any = None
        self.deadline: Any = None  # DeadlineMonitor of a realtime node (watch_deadline)
        self._deadline_level = 0
        period = getattr(params, "status_period_s", None)
        if period:
            self._status_timer = backend.create_timer(period, self.publish_status)
        if typed:
            self._declare_parameters(params)
        poll = getattr(params, "ready_poll_s", None)
        if poll:
            self._ready_timer = backend.create_timer(poll, self._check_ready)
        else:
            self.ready = True

    # --- parameters ---------------------------------------------------------------------------------
    def _declare_parameters(self, params: Any) -> None:
        from borea_ros.middleware.base import ParameterInfo
        from borea_ros.params import parameter_descriptions

        docs = parameter_descriptions(type(params))
        infos = []
        for f in dataclasses.fields(params):
            live = f.name in self.live_parameters
            value = getattr(params, f.name)
            infos.append(ParameterInfo(f.name, value, docs.get(f.name, ""), read_only=not live))
        self.backend.declare_parameters(infos, self.on_parameter)

    def on_parameter(self, name: str, value: Any) -> str | None:
        """A live parameter changed (see :attr:`live_parameters`): apply it, or return why not."""
        if name == "status_period_s":
            if isinstance(value, bool) or not isinstance(value, int | float) or not 0.0 < value <= 3600.0:
                return f"must be a number of seconds in (0, 3600], got {value!r}"
            if self._status_timer is not None:
                self._status_timer.cancel()
            self._status_timer = self.backend.create_timer(float(value), self.publish_status)
            self.params = dataclasses.replace(self.params, status_period_s=float(value))
            self.log.info("status period now %g s", float(value))
            return None
        return "read-only while the node runs"

    # --- endpoints with a readiness count ----------------------------------------------------------
    def pub(self, name: str, need: int = 0, batch: bool = False) -> Any:
        """Publisher on topic ``name``; ``need`` = downstream readers (plus the recorder's) to match.

        ``batch=True`` (Cyclone backend): samples are held until :meth:`flush` and then go out in one
        network message per reader; other backends publish at once.
        """
        from borea_msgs_schema.topics import topic

        if batch and getattr(self.backend, "supports_write_batching", False):
            p = self.backend.create_publisher(topic(name), batch=True)
            self._batched.append(p)
        else:
            p = self.backend.create_publisher(topic(name))
        if need:
            self._needs.append((p, need + int(bool(getattr(self.params, "recorder", False)))))
        return p

    def sub(self, name: str, callback: Callable[[Any], None], need: int = 1) -> Any:
        """Subscription (``callback(msg)``); ``need`` = writers to match before ready (0: optional)."""
        from borea_msgs_schema.topics import topic

        s = self.backend.create_subscription(topic(name), callback)
        if need:
            self._needs.append((s, need))
        return s

    def sub_cdr(self, name: str, callback: Callable[[bytes], None], need: int = 1, qos: Any = None) -> Any:
        """Like :meth:`sub` but ``callback(cdr_bytes)`` gets the payload (decode with ``convert.*_cdr``).

        ``qos`` (a ``QosSpec``) replaces the table's on this reader only, e.g. a best-effort reader that
        also matches a best-effort (SensorDataQoS) writer.
        """
        from borea_msgs_schema.topics import topic

        spec = topic(name) if qos is None else dataclasses.replace(topic(name), qos=qos)
        s = self.backend.create_raw_subscription(spec, lambda data, _t: callback(data))
        if need:
            self._needs.append((s, need))
        return s

    def flush(self) -> None:
        """Send what the batching publishers (``pub(..., batch=True)``) hold, in creation order."""
        for p in self._batched:
            p.flush()

    def _check_ready(self) -> None:
        if all(getattr(p, "matched_count", n) >= n for p, n in self._needs):
            self._ready_timer.cancel()
            self.ready = True
            if self.message == "starting":
                self.message = "ready"
            self.on_ready()
            self.publish_status()

    def on_ready(self) -> None:
        """Called once, when every endpoint registered with a ``need`` is matched."""

    # --- control deadlines (realtime graphs) -------------------------------------------------------
    def watch_deadline(self, period_ns: int) -> None:
        """Count this node's control-deadline misses (``borea_ros.realtime.DeadlineMonitor``) when the
        node runs on the wall clock (``realtime`` parameter); no effect in lockstep."""
        if not getattr(self.params, "realtime", False):
            return
        from borea_ros.realtime import DeadlineMonitor, load_realtime

        cfg_dir = self.params.config_path() if hasattr(self.params, "config_path") else None
        path = cfg_dir / "realtime.yaml" if cfg_dir is not None else None
        self.deadline = DeadlineMonitor(load_realtime(path).deadline, period_ns)

    def tick_served(self, stamp_ns: int) -> None:
        """This node served the control tick ``stamp_ns`` now (its output is published)."""
        d = self.deadline
        if d is None:
            return
        import time

        now = time.monotonic_ns()
        d.tick(stamp_ns, now)
        level = d.level(now)
        if level != self._deadline_level:
            self._deadline_level = level
            if level:
                self.log.warning("control deadline %s: %d of %d ticks missed (worst %.1f ms late)",
                                 "starved" if level == ERROR else "missed", d.misses, d.ticks,
                                 d.late_max_ns / 1e6)
            self.publish_status()

    def status_values(self) -> dict[str, str]:
        """Key/values added to every status (override)."""
        return {}

    def publish_status(self, level: int | str | None = None, message: str | None = None,
                       values: Mapping[str, Any] | None = None, hardware_id: str | None = None) -> None:
        """Publish one DiagnosticStatus named after the node on ``/borea/status`` and ``/diagnostics``.

        ``/borea/status`` is the graph's own (the runner, the CLI tools and plant_sim's start barrier
        read it: status name = node name). ``/diagnostics`` is the standard topic that diagnostic
        monitors (rqt_robot_monitor, diagnostic_aggregator, Foxglove) read: the same status, named
        ``<namespace>/<node>`` without the leading slash, hardware_id always set; both stamped with
        the node time (simulation time with ``use_sim_time``).

        Parameters
        ----------
        level : int or {"ok", "warn", "error", "stale"}, optional
            DiagnosticStatus level (0-3); default :attr:`level`.
        message : str, optional
            Human-readable summary; default :attr:`message`.
        values : mapping, optional
            Extra key/values (values converted with ``str``) after ``ready`` and :meth:`status_values`.
        hardware_id : str, optional
            DiagnosticStatus.hardware_id; default :attr:`hardware_id`.

        Raises
        ------
        ValueError
            Unknown level.
        """
        from borea_msgs_schema.cdr import header
        from borea_msgs_schema.idl.diagnostic_msgs import DiagnosticArray, DiagnosticStatus, KeyValue

        default_level = level is None
        level = self.level if level is None else level
        if isinstance(level, str):
            if level.lower() not in DIAGNOSTIC_LEVELS:
                raise ValueError(f"unknown diagnostic level {level!r} (ok, warn, error, stale)")
            level = DIAGNOSTIC_LEVELS[level.lower()]
        if isinstance(level, bool) or level not in DIAGNOSTIC_LEVELS.values():
            raise ValueError(f"diagnostic level must be 0..3, got {level!r}")
        if self._status_pub is None:
            from borea_msgs_schema.topics import topic

            self._status_pub = self.backend.create_publisher(topic("/borea/status"))
        items = {"ready": str(self.ready).lower(), **self.status_values(), **(values or {})}
        if self.deadline is not None:
            import time

            from borea_ros.realtime import describe_policy

            dl = self.deadline.level(time.monotonic_ns())
            items.update(self.deadline.values(), sched=describe_policy(), deadline_level=str(dl))
            if default_level and dl > level:
                level = dl
                what = "starved" if dl == ERROR else "missed"
                message = f"{self.message if message is None else message}; control deadline {what} " \
                          f"({self.deadline.misses} misses)"
        kv = [KeyValue(key=str(k), value=str(v)) for k, v in items.items()]
        text = self.message if message is None else message
        hw = (self.hardware_id if hardware_id is None else hardware_id) or "borea"
        stamp = header(self.backend.now_ns(), "")
        status = DiagnosticStatus(level=level, name=self.name, message=text, hardware_id=hw, values=kv)
        self._status_pub.publish(DiagnosticArray(header=stamp, status=[status]))
        if self._diag_pub is None:
            from borea_msgs_schema.topics import topic

            self._diag_pub = self.backend.create_publisher(topic("/diagnostics"))
        ns = getattr(self.backend, "namespace", "/").strip("/")
        diag = DiagnosticStatus(level=level, name=f"{ns}/{self.name}" if ns else self.name, message=text,
                                hardware_id=hw, values=kv)
        self._diag_pub.publish(DiagnosticArray(header=stamp, status=[diag]))

    # --- operator events -----------------------------------------------------------------------------
    def log_event(self, level: int | str, text: str, *, _depth: int = 0) -> None:
        """One event an operator follows (arming, a setpoint accepted or refused and why, take-off, phase
        changes, failsafes, landing, disarm) as one line of this node's log: stderr and ``/rosout``
        (rcl_interfaces/Log) on both backends — rcl's own under rclpy, the node's Log writer on the
        embedded one. ``level``: ``"info" | "warn" | "error"``, a ``logging`` level, or a
        DiagnosticStatus level (0 OK → INFO, 1 WARN, 2 ERROR, 3 STALE → WARN)."""
        self.log.log(event_level(level), "%s", text, stacklevel=2 + _depth)

    def log_events(self, events: Any) -> None:
        """:meth:`log_event` for each event: objects with ``level`` and ``text`` (the flight supervisor's,
        ``borea_sim.supervisor.events.Event``) or ``(level, text)`` pairs, in order."""
        for e in events:
            level, text = (e.level, e.text) if hasattr(e, "text") else e
            self.log_event(level, text, _depth=1)

    def close(self) -> None:
        """Release node resources before the backend shuts down (override as needed)."""


class SimNode(BoreaNode):
    """A graph node built on the simulator's configuration: ``self.cfg`` is
    ``borea_sim.sim_config.load_sim_config(params.config_path(), sensor_grade=params.sensor_grade)``
    (vehicle, sensors, site, GNC, timing). Every simulation node works once per control tick, so each
    counts its control-deadline misses when it runs on the wall clock (:meth:`BoreaNode.watch_deadline`
    with the control period)."""

    params_type: type | None = NodeParams
    hardware_id = "borea_sim"

    def __init__(self, name: str, backend: Backend, params: NodeParams) -> None:
        from borea_sim.sim_config import load_sim_config

        super().__init__(name, backend, params)
        self.cfg = load_sim_config(params.config_path(), sensor_grade=params.sensor_grade)
        self.watch_deadline(self.cfg.gnc.timing.control_dt_ns)  # realtime: deadline misses
        timing = self.cfg.gnc.timing
        rate = float(getattr(params, "viewer_rate_hz", 0.0))
        self._viewer_dt_ns = timing.control_dt_ns
        #: Control ticks between two samples of the viewer-only topics (``viewer_rate_hz``, lockstep only).
        self.viewer_every = (1 if params.realtime or rate <= 0
                             else max(1, round(1.0 / (rate * timing.control_dt_s))))

    def viewer_due(self, stamp_ns: int) -> bool:
        """Publish the viewer-only topics (``/tf``, odometry, ...) of the control tick ``stamp_ns``?"""
        return self.viewer_every == 1 or stamp_ns // self._viewer_dt_ns % self.viewer_every == 0


def _split_ros_args(argv: list[str]) -> list[str]:
    """Translate ``--ros-args ... [--]`` (``ros2 run``/``launch``) into our own options."""
    out: list[str] = []
    i = 0
    while i < len(argv):
        if argv[i] != "--ros-args":
            out.append(argv[i])
            i += 1
            continue
        i += 1
        while i < len(argv) and argv[i] != "--":
            a = argv[i]
            nxt = argv[i + 1] if i + 1 < len(argv) else None
            if a == "--params-file" and nxt is not None:
                out += ["--params", nxt]
                i += 2
            elif a in ("-p", "--param") and nxt is not None:
                out += ["-p", nxt]
                i += 2
            elif a in ("-r", "--remap") and nxt is not None:
                if nxt.startswith("__node:=") or ":__node:=" in nxt:
                    out += ["--node-name", nxt.rsplit(":=", 1)[1]]
                elif nxt.startswith("__ns:=") or ":__ns:=" in nxt:
                    out += ["--namespace", nxt.rsplit(":=", 1)[1]]
                else:
                    out += ["--remap", nxt]
                i += 2
            elif a == "--log-level" and nxt is not None:
                level = nxt.rsplit(":=", 1)[-1].lower()  # ROS: debug, info, warn, error, fatal
                out += ["--log-level", {"warn": "warning", "fatal": "error"}.get(level, level)]
                i += 2
            else:
                i += 1
        i += 1
    return out


def parse_args(argv: Sequence[str] | None, default_name: str) -> argparse.Namespace:
    """The common node command line (see the module docstring)."""
    ap = argparse.ArgumentParser(prog=f"borea node {default_name}", allow_abbrev=False)
    ap.add_argument("--node-name", default=default_name, help=f"ROS node name (default {default_name})")
    ap.add_argument("--domain-id", type=int, default=None, help="DDS domain (default $ROS_DOMAIN_ID or 0)")
    ap.add_argument("--namespace", default="/", help="ROS namespace (ROS form: -r __ns:=/uav1)")
    ap.add_argument("--remap", action="append", default=[], metavar="FROM:=TO",
                    help="topic remap, e.g. /borea/imu:=/x (ROS form: -r FROM:=TO); repeatable")
    ap.add_argument("--params", type=Path, action="append", default=None,
                    help="ROS 2 params file (node: ros__parameters:); repeatable, later files win")
    ap.add_argument("-p", "--param", action="append", default=[], metavar="KEY:=VALUE",
                    help="parameter override (value parsed as YAML)")
    ap.add_argument("--log-level", default="info", choices=("debug", "info", "warning", "error"))
    ap.add_argument("-v", "--verbose", action="store_true", help="same as --log-level debug")
    args = ap.parse_args(_split_ros_args(list(sys.argv[1:] if argv is None else argv)))
    if args.verbose:
        args.log_level = "debug"
    return args


def load_node_parameters(node_cls: type[BoreaNode], args: argparse.Namespace, default_name: str) -> Any:
    """The node's parameters: ``--params`` files (default: its shipped ones) and ``-p`` overrides, typed by
    ``node_cls.params_type`` (:func:`borea_ros.params.load_node_params`, the one params loader).

    Raises
    ------
    ConfigError
        Bad file, unknown key or bad value (one line).
    """
    from borea_ros.params import load_node_params, parse_override

    files = list(args.params or []) or None
    if files is None and node_cls.params_type is None:  # an untyped node (tests, tools): only -p values
        return dict(parse_override(text) for text in args.param)
    return load_node_params(args.node_name, files, args.param, node_cls.params_type,
                            shipped_as=default_name, namespace=args.namespace)


def main(node_cls: type[BoreaNode], argv: Sequence[str] | None = None,
         default_name: str | None = None) -> int:
    """Run one node process; returns the exit code (0 clean stop, 2 bad input, 1 internal error).

    ``node_cls(name, backend, params)`` is built with this node's parameters, then the backend spins
    until SIGINT/SIGTERM (or the node calls ``backend.shutdown()``).
    """
    default_name = default_name or getattr(node_cls, "default_name", None) or _snake(node_cls.__name__)
    raw_argv = list(sys.argv[1:] if argv is None else argv)
    try:
        args = parse_args(raw_argv, default_name)
    except SystemExit as exc:  # argparse already printed its one-line usage error
        return 0 if exc.code == 0 else 2
    logging.basicConfig(level=args.log_level.upper(), format=_LOG_FORMAT, stream=sys.stderr)
    # the nodes' loggers (borea.<node>) at the chosen level even if something configured logging before
    logging.getLogger("borea").setLevel(args.log_level.upper())
    name = args.node_name
    try:
        validate_node_name(name)
        params = load_node_parameters(node_cls, args, default_name)
        sim_time = bool(getattr(params, "use_sim_time", False) if dataclasses.is_dataclass(params)
                        else params.get("use_sim_time", False))
        backend = make_backend(name, args.domain_id, namespace=args.namespace, remaps=args.remap,
                               use_sim_time=sim_time, ros_env=ros_started(raw_argv))
    except ValueError as exc:  # ConfigError is a ValueError
        print(f"{name}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:  # Ctrl-C while the middleware starts (before the handlers are installed)
        return 0
    node: BoreaNode | None = None
    code = 0
    try:
        node = node_cls(name, backend, params)
        # Everything built so far (modules, numba, configs) lives as long as the process: move it out of
        # the collector's reach so that a full collection never walks it (multi-ms pauses otherwise).
        gc.collect()
        gc.freeze()
        stop = (signal.SIGINT, signal.SIGTERM)
        previous = {s: signal.signal(s, lambda *_: backend.shutdown()) for s in stop}
        try:
            _spin(backend, name)
        finally:
            for s, handler in previous.items():
                signal.signal(s, handler)
    except ValueError as exc:
        print(f"{name}: error: {exc}", file=sys.stderr)
        code = 2
    except KeyboardInterrupt:  # Ctrl-C before the handlers were installed
        code = 0
    except Exception:
        logging.getLogger(f"borea.{name}").exception("node failed")
        code = 1
    finally:
        if node is not None:
            node.close()
        backend.shutdown()
    return code


#: Environment switch: a directory; each node process writes ``<dir>/<node>.prof`` (cProfile of its spin).
PROFILE_ENV = "BOREA_PROFILE"


def _spin(backend: Backend, name: str) -> None:
    out = os.environ.get(PROFILE_ENV, "").strip()
    if not out:
        backend.spin()
        return
    import cProfile

    prof = cProfile.Profile()
    try:
        prof.runcall(backend.spin)
    finally:
        Path(out).mkdir(parents=True, exist_ok=True)
        prof.dump_stats(str(Path(out) / f"{name}.prof"))


def run_node(node_cls: type[BoreaNode], default_name: str, argv: Sequence[str] | None = None) -> int:
    """``main(node_cls, argv, default_name)`` (the graph nodes' entry point)."""
    return main(node_cls, argv, default_name)


def _snake(name: str) -> str:
    out = "".join(f"_{c.lower()}" if c.isupper() else c for c in name).lstrip("_")
    return out.removesuffix("_node") or "node"


if __name__ == "__main__":  # `python -m borea_ros.node --node-name x`: an idle node (graph tests)
    sys.exit(main(BoreaNode, default_name="idle"))
