"""``borea run sim``: start every node as its own process, record the bag, rebuild the flight log.

The runner is itself a small participant ("recorder"): it subscribes raw to every topic of the graph
(the DDS bytes go unchanged into a rosbag2/MCAP bag), decodes the four streams of the flight log
(truth at each control tick, GuidanceState, NavState, RotorCommand) and writes the same ``log.csv``,
``summary.json`` and figures as ``borea sim``. plant_sim is told to wait for the recorder too, so no
message of the run is missed. A node that dies is named, the others are stopped, the exit code is 1.
Children get ``PR_SET_PDEATHSIG`` so that even a killed runner leaves no orphans.

Lockstep: the nodes run at ``SCHED_BATCH``, pinned by :func:`lockstep_cpu_layout`; the recorder at
``SCHED_IDLE`` reports its progress on ``/borea/recorder/progress`` and plant_sim stays at most
``recorder_max_lag_ticks`` ahead of it; at the end the recorder drains what is still in flight.
"""

from __future__ import annotations

import contextlib
import ctypes
import json
import logging
import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path

from borea_msgs_schema import cdr
from borea_msgs_schema.cdr import header
from borea_msgs_schema.graph import LOCKSTEP_CHAIN, NODES, graph_nodes, node_spec
from borea_msgs_schema.idl.diagnostic_msgs import DiagnosticArray, DiagnosticStatus, KeyValue
from borea_msgs_schema.topics import RECORDED_TOPICS, TOPICS, TopicSpec
from borea_ros import convert
from borea_ros.middleware.base import MIDDLEWARE_ENV, make_backend, middleware_map, resolve_domain_id
from borea_ros.middleware.names import normalize_namespace
from borea_ros.params import PlantSimParams, load_node_params, params_files
from borea_ros.procs import stop_processes
from borea_ros.runner_config import load_runner_config
from borea_sim.config import ConfigError, config_file
from borea_sim.control.base import control_law_names
from borea_sim.mission.flight_log import FlightLog
from borea_sim.mission.scenario import Scenario, load_scenario
from borea_sim.sensors.grades import DEFAULT_GRADE
from borea_sim.sim_config import load_sim_config

__all__ = ["GraphRun", "RunOptions", "lockstep_cpu_layout", "node_command", "run_graph"]

_log = logging.getLogger(__name__)
RECORDER = "recorder"
_PR_SET_PDEATHSIG = 1
#: Status values kept in summary.json ``deadline`` beside the deadline figures (scheduling, and the
#: simulated board's command-loss counters: did starvation send it into its fallback?)
_BOARD_KEYS = ("sched", "board_mode", "command_losses", "handbacks", "commands_stale")


@dataclass
class RunOptions:
    out_dir: Path | None
    scenario: str | None = None
    duration_s: float | None = None
    seed: int | None = None
    realtime: bool = False
    ideal_sensors: bool = False
    #: ``--sensors``: the sensor grade (config/sensor_grades.yaml) every node loads; None = rtk
    sensor_grade: str | None = None
    #: ``--controller``: the control law, passed to the nodes whose params-files declare ``controller``;
    #: None = config/gnc.yaml ``control.law``
    controller: str | None = None
    domain_id: int | None = None
    config_dir: str | None = None
    show: bool = True
    record_bag: bool = True
    figures: bool = True
    extra_params: dict[str, list[str]] = field(default_factory=dict)
    #: ``--middleware``: ``dds``/``rclpy``/``auto`` for all, or per node (``navigation=rclpy,...``; the
    #: runner's recorder is ``recorder``); None: ``$BOREA_MIDDLEWARE``, else dds.
    middleware: str | None = None
    #: ROS namespace of this vehicle's graph (``uav1``): every node and the recorder run in it, so two
    #: vehicles share a DDS domain; None/"" = ``/``.
    namespace: str | None = None
    #: Per node, a command prefix (ROS launch's ``prefix=``): e.g. ``["ip", "netns", "exec", "ground"]``
    #: to start it on another (network-namespace) host, ``["env", "CYCLONEDDS_URI=..."]`` for its own DDS
    #: configuration; the prefix must exec the node (signals and PR_SET_PDEATHSIG reach it).
    launch_prefix: dict[str, list[str]] = field(default_factory=dict)
    #: ``--gcs-link tls/ADDR:PORT``: also start the ``gcs_bridge`` node (the authenticated ground-station
    #: link, borea_ros/gcs) listening there, with the certificates of ``gcs_certs`` (None: its params-file's)
    gcs_link: str | None = None
    gcs_certs: str | None = None


def _pdeathsig() -> None:  # runs in the child between fork and exec
    with contextlib.suppress(OSError):
        ctypes.CDLL("libc.so.6", use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGTERM)


def lockstep_cpu_layout(cpus: Iterable[int]) -> dict[str, int]:
    """The CPU each node is pinned to in lockstep: neighbours on the chain on different CPUs.

    Each node of :data:`LOCKSTEP_CHAIN` wakes the next with its critical write and then still writes its
    viewer topics; on another CPU the next node starts at once instead of waiting, and every node keeps
    its caches warm on one CPU. The chain is a cycle (control wakes the plant): with fewer CPUs than
    chain nodes it alternates over two. A node off the chain with ``pin_beside`` (guidance: it runs while
    the sensors do, and is done before navigation starts) gets a CPU left over, else its partner's. The
    chain and the partners are the registry's (``borea_msgs_schema.graph``). With one CPU, nothing is
    pinned (empty layout).
    """
    cpus = sorted(cpus)
    if len(cpus) < 2:
        return {}
    used = len(LOCKSTEP_CHAIN) if len(cpus) >= len(LOCKSTEP_CHAIN) else 2
    layout = {name: cpus[k % used] for k, name in enumerate(LOCKSTEP_CHAIN)}
    spare = iter(cpus[used:])
    for n in NODES:
        if n.lockstep_stage is None and n.pin_beside in layout:
            layout[n.name] = next(spare, layout[n.pin_beside])
    return layout


def _lockstep_child(cpu: int | None) -> Callable[[], None]:
    """The ``preexec_fn`` of a lockstep node: ``_pdeathsig``, ``SCHED_BATCH`` and the CPU of its layout.

    Policy and affinity are inherited by every thread the node then creates (Cyclone's receive threads
    included). ``SCHED_BATCH`` removes wake-up preemption only: a node that wakes the next one finishes its
    tick and blocks before the woken threads take its CPU (2 cores, ~6 runnable threads per write); CPU
    shares are unchanged. Measured on the paper mission (docs/node_graph.md, round 4): 21x -> 23x real time
    with ``SCHED_BATCH``, -> 27-28x with the pinning of :func:`lockstep_cpu_layout`. Not used with
    ``--realtime``, where a node must run as soon as its input arrives.
    """

    def setup() -> None:
        _pdeathsig()
        with contextlib.suppress(OSError, AttributeError):
            os.sched_setscheduler(0, os.SCHED_BATCH, os.sched_param(0))
        if cpu is not None:
            with contextlib.suppress(OSError, AttributeError):
                os.sched_setaffinity(0, {cpu})

    return setup


def _realtime_child(sched) -> Callable[[], None]:
    """The ``preexec_fn`` of a realtime node (``--realtime``, ``run hw``): ``_pdeathsig`` and the elevated
    scheduling of config/realtime.yaml (``borea_ros.realtime.elevate``: SCHED_RR as root, else a better
    nice level). Under load a node at normal priority competes with every busy loop for its CPU share;
    the control chain then misses its 20 ms ticks and, three busy loops on 2 cores, the vehicle fell
    (issue 10)."""
    from borea_ros.realtime import elevate

    def setup() -> None:
        _pdeathsig()
        elevate(sched)

    return setup


def node_command(name: str, domain_id: int, overrides: list[str], namespace: str = "/") -> list[str]:
    """The command line of one node process (its node name is on it, visible in ``ps``)."""
    cmd = [sys.executable, "-m", node_spec(name).module, "--node-name", name, "--domain-id", str(domain_id)]
    if namespace != "/":
        cmd += ["--namespace", namespace]
    for f in params_files(name):
        cmd += ["--params", str(f)]
    for o in overrides:
        cmd += ["-p", o]
    return cmd


def _idle_priority() -> dict[int, int]:
    """Move every thread of this process (recorder, Cyclone's receive threads) to SCHED_IDLE.

    The recorder is not on the control-tick chain (plant → sensors → navigation → control),
    but on 2 cores its wake-ups (one per message) took CPU from the next node of the chain: 16.5x → 20x
    real time in lockstep (docs/node_graph.md). With SCHED_IDLE it runs only on a core the nodes leave idle
    (they are separate processes with their own policy, ``_lockstep_child``). It may then fall behind: the
    plant's flow control (``/borea/recorder/progress``) bounds the lag below the writers' histories, so
    nothing is lost. Returns the previous policies for :func:`_restore_priority`; no effect where the
    policy cannot be set.
    """
    policy = getattr(os, "SCHED_IDLE", None)
    old: dict[int, int] = {}
    if policy is None:
        return old
    for tid in (int(t) for t in os.listdir("/proc/self/task")):
        try:
            prev = os.sched_getscheduler(tid)
            os.sched_setscheduler(tid, policy, os.sched_param(0))
            old[tid] = prev
        except (OSError, ValueError):
            _log.debug("SCHED_IDLE not set for thread %s", tid)
    return old


def _restore_priority(old: dict[int, int]) -> None:
    """Undo :func:`_idle_priority` (the runner may live in a longer process, e.g. a test)."""
    for tid, policy in old.items():
        with contextlib.suppress(OSError, ValueError):
            os.sched_setscheduler(tid, policy, os.sched_param(0))


class _Bag:
    """rosbag2 (MCAP): ``borea_ros.middleware.bag.BagRecorder`` (topics registered up front)."""

    def __init__(self, path: Path, specs: list[TopicSpec]) -> None:
        from borea_ros.middleware.bag import BagRecorder

        self._rec = BagRecorder(path)
        for spec in specs:
            self._rec.add_topic(spec)

    def write(self, spec: TopicSpec, t_ns: int, data: bytes) -> None:
        self._rec.write(spec, t_ns, data)

    def close(self) -> None:
        self._rec.close()


class GraphRun:
    """One run of the simulation graph (see the module docstring)."""

    #: The graph of the registry it runs (``borea_ros.hw_runner.HwRun`` runs ``"hw"``).
    graph = "sim"

    def __init__(self, opts: RunOptions) -> None:
        self.opts = opts
        nodes = graph_nodes(self.graph, include=("gcs_bridge",) if opts.gcs_link else ())
        self.node_names = tuple(n.name for n in nodes)  # start order
        #: The node that starts the clock (lockstep flow control talks to it); None in hardware mode.
        self.clock_node = next((n.name for n in nodes if n.start == "last"), None)
        self.cfg = load_sim_config(opts.config_dir, sensor_grade=opts.sensor_grade or DEFAULT_GRADE)
        #: config/runner.yaml ``runner``: waits, timeouts and the lockstep recorder's batching
        self.waits = load_runner_config(config_file("runner.yaml", opts.config_dir)).runner
        if opts.controller is not None and opts.controller not in control_law_names():
            known = ", ".join(control_law_names())
            raise ConfigError(f"unknown control law {opts.controller!r} (known: {known})")
        self.scenario = load_scenario(opts.scenario) if opts.scenario else None
        sc = self.scenario
        self.duration = opts.duration_s if opts.duration_s is not None else (sc.duration_s if sc else 0.0)
        self.seed = opts.seed if opts.seed is not None else (sc.seed if sc else 1)
        self.domain = resolve_domain_id(opts.domain_id)
        self.namespace = normalize_namespace(opts.namespace)
        self.middleware = middleware_map(opts.middleware, (*self.node_names, RECORDER))
        if opts.gcs_link:  # a bad endpoint or certificate: one line before any node starts
            from borea_ros.gcs.bridge_check import check_vehicle_link

            check_vehicle_link(opts.gcs_link, opts.gcs_certs, opts.config_dir)
        self.dt_ns = self.cfg.gnc.timing.control_dt_ns
        self.n_steps = self.cfg.gnc.timing.control_steps(self.duration) if self.duration > 0 else None
        self.log = FlightLog((self.n_steps or 3000) + 1)
        self.rows: dict[str, dict[int, object]] = {k: {} for k in ("truth", "ref", "nav", "cmd")}
        self.next_tick = 0
        self._status: dict[str, DiagnosticStatus] = {}
        self._status_raw: list[bytes] = []  # /borea/status samples not decoded yet (see ``status``)
        self._own_status: bytes | None = None  # the recorder's serialized status (stamp patched per send)
        self.procs: dict[str, subprocess.Popen] = {}
        self.scheduling: dict[str, str] = {}  # realtime: each node's policy (borea_ros.realtime)
        self.failed: str | None = None
        self.stop_requested = False
        self.recorder_ready = False
        self.bag: _Bag | None = None
        self.t_start = self.t_first = self.t_end = None
        self.cpu_s: dict[str, float] = {}
        self.last_progress = self.last_data = time.monotonic()
        self.received: dict[str, int] = {}  # samples per topic (loss accounting, borea_tools.bench.graph)
        self.last_sync: tuple[int, tuple[int, int, int, int]] | None = None
        # lockstep flow control (plant_sim holds the graph while the recorder lags): the tick last
        # reported on /borea/recorder/progress, and the report period (4 reports per allowed lag)
        self.progress_pub = None
        self.progress_tick = -1
        if not opts.realtime and self.clock_node is not None:
            lag = load_node_params(self.clock_node, None, opts.extra_params.get(self.clock_node, []),
                                   PlantSimParams).recorder_max_lag_ticks
            self.progress_every = max(1, lag // 4)

    # --- graph messages ------------------------------------------------------------------------------
    def _on_raw(self, spec: TopicSpec, data: bytes, recv_ns: int) -> None:
        # Raw recorder: the bytes go to the bag unchanged; only the four flight-log streams are decoded
        # (fast paths of borea_ros.convert, truth only at control ticks) and the low-rate status.
        if self.bag is not None:
            self.bag.write(spec, recv_ns, data)
        name = spec.name
        self.received[name] = self.received.get(name, 0) + 1
        if name != "/borea/status":
            self.last_data = time.monotonic()
        if name == "/borea/truth/state":
            t = convert.stamp_from_cdr(data)
            if t % self.dt_ns == 0:
                self._put("truth", t, convert.truth_from_cdr(data))
        elif name == "/borea/nav/state":
            v = convert.nav_from_cdr(data)
            self._put("nav", v.stamp_ns, v)
        elif name == "/borea/guidance/state":
            v = convert.guidance_from_cdr(data)
            self._put("ref", v.stamp_ns, v)
        elif name == "/borea/cmd/rotors":
            v = convert.rotor_from_cdr(data)
            self._put("cmd", v.stamp_ns, v)
        elif name == "/borea/sensors/sync":
            self.last_sync = convert.sync_from_cdr(data)
        elif name == "/borea/status":
            self._status_raw.append(data)

    @property
    def status(self) -> dict[str, DiagnosticStatus]:
        """The newest status of each node (``/borea/status``), decoded when asked for: a full Python
        decode of every sample cost the recorder more than all the flight-log streams together."""
        if self._status_raw:
            raw, self._status_raw = self._status_raw, []
            for data in raw:
                for st in DiagnosticArray.deserialize(data).status:
                    self._status[st.name] = st
        return self._status

    def _put(self, kind: str, stamp: int, value: object) -> None:
        self.rows[kind][stamp] = value
        if self.t_first is None:
            self.t_first = time.perf_counter()
        while True:
            s = self.next_tick * self.dt_ns
            if not all(s in r for r in self.rows.values()):
                # realtime: a tick whose partner was dropped never completes; skip it once later ones do
                if self.opts.realtime and all(any(k > s for k in r) for r in self.rows.values()):
                    for r in self.rows.values():
                        r.pop(s, None)
                    self.next_tick += 1
                    continue
                return
            tr, ref, nav, cmd = (self.rows[k].pop(s) for k in ("truth", "ref", "nav", "cmd"))
            self.log.record(tr, ref, nav, cmd)
            if self.progress_pub is not None and self.next_tick - self.progress_tick >= self.progress_every:
                self.progress_tick = self.next_tick
                self.progress_pub.publish_cdr(convert.clock_cdr(s))
            self.next_tick += 1
            self.last_progress = time.monotonic()

    @property
    def done(self) -> bool:
        if self.n_steps is None:
            return False
        if self.opts.realtime:
            st = self.status.get("plant_sim")
            return st is not None and any(kv.key == "finished" and kv.value == "true" for kv in st.values)
        return self.log.n >= self.n_steps + 1

    def _drain(self) -> None:
        """After the last logged tick: take what is still in flight (the viewer topics that follow the
        flight-log streams of the final ticks) before the nodes are stopped, so the bag is complete."""
        start = time.monotonic()
        w = self.waits
        while (time.monotonic() - self.last_data < w.drain_quiet_s
               and time.monotonic() - start < w.drain_max_s and not self.failed):
            self.backend.spin_once(w.drain_quiet_s / 4)

    # --- lifecycle -----------------------------------------------------------------------------------
    def _overrides(self, name: str) -> list[str]:
        o = self.opts
        # use_sim_time: where a node of the graph publishes /clock (the simulator), every node's time (status
        # and log stamps) is sim time; the hardware graph has no clock node and runs on the wall clock
        sim_time = str(self.clock_node is not None).lower()
        out = ["recorder:=true", f"use_sim_time:={sim_time}", f"seed:={self.seed}",
               f"duration_s:={float(self.duration)}",
               f"ideal_sensors:={str(o.ideal_sensors).lower()}", f"realtime:={str(o.realtime).lower()}"]
        if o.scenario:
            out.append(f"scenario:={Path(o.scenario).resolve()}")
        if o.config_dir:
            out.append(f"config_dir:={Path(o.config_dir).resolve()}")
        out.append(f"sensor_grade:={self.cfg.sensor_grade}")
        if o.controller and "controller" in load_node_params(name, params_type=None):
            out.append(f"controller:={o.controller}")  # the nodes whose params-files declare the law
        if name == "gcs_bridge":
            out.append(f"listen:={json.dumps(o.gcs_link)}")
            if o.gcs_certs:
                out.append(f"certs_dir:={json.dumps(str(Path(o.gcs_certs).resolve()))}")
        if node_spec(name).start == "last":  # it starts the clock: once every other node is ready
            others = [n for n in self.node_names if n != name] + [RECORDER]
            out.append("wait_for:=[" + ",".join(others) + "]")
        return out + o.extra_params.get(name, [])

    def _start_nodes(self) -> None:
        env = dict(os.environ, PYTHONUNBUFFERED="1")
        if "rclpy" in self.middleware.values():  # every rclpy node on the same Fast DDS profile
            from borea_ros.middleware.rclpy_backend import ensure_fastdds_profile

            ensure_fastdds_profile()
            env = dict(os.environ, PYTHONUNBUFFERED="1")
        layout = {} if self.opts.realtime else lockstep_cpu_layout(os.sched_getaffinity(0))
        sched = None
        if self.opts.realtime:
            from borea_ros.realtime import describe_policy, load_realtime

            d = self.opts.config_dir
            sched = load_realtime(Path(d) / "realtime.yaml" if d else None).scheduling
        for name in self.node_names:
            cmd = node_command(name, self.domain, self._overrides(name), self.namespace)
            cmd = [*self.opts.launch_prefix.get(name, []), *cmd]
            setup = (_realtime_child(sched.for_node(name)) if sched is not None
                     else _lockstep_child(layout.get(name)))
            self.procs[name] = subprocess.Popen(cmd, env={**env, MIDDLEWARE_ENV: self.middleware[name]},
                                                preexec_fn=setup, stdin=subprocess.DEVNULL)
            if sched is not None:
                self.scheduling[name] = describe_policy(self.procs[name].pid)
                _log.info("node %s runs at %s", name, self.scheduling[name])

    def _check_recorder(self, subs) -> None:
        if not self.recorder_ready and all(s.matched_count >= 1 for s in subs):
            self.recorder_ready = True
        if self.recorder_ready:
            if self._own_status is None:  # serialized once; only the header stamp changes
                st = DiagnosticStatus(level=0, name=RECORDER, message="recording", hardware_id="borea_runner",
                                      values=[KeyValue("ready", "true")])
                self._own_status = cdr.serialize(DiagnosticArray(header=header(0, ""), status=[st]))
            self.status_pub.publish_cdr(convert.with_stamp(self._own_status, time.time_ns()))

    def _poll_children(self) -> None:
        for name, p in self.procs.items():
            rc = p.poll()
            if rc is not None and not self.stop_requested and self.failed is None:
                self.failed = f"node {name} (pid {p.pid}) died with exit code {rc}"
                _log.error(self.failed)

    def cpu_seconds(self) -> dict[str, float]:
        """CPU time (user + system, s) of each live node process and of this runner, from /proc."""
        out = {}
        tck = os.sysconf("SC_CLK_TCK")
        for name, p in [*self.procs.items(), (RECORDER, None)]:
            try:
                stat = Path(f"/proc/{p.pid if p else os.getpid()}/stat").read_text()
                fields = stat.rsplit(")", 1)[1].split()
                out[name] = (int(fields[11]) + int(fields[12])) / tck
            except (OSError, IndexError, ValueError):
                continue
        return out

    def stop_nodes(self) -> None:
        self.cpu_s = self.cpu_seconds()
        stop_processes(list(self.procs.values()), self.waits.stop_grace_s)

    def run(self) -> int:
        """Run to the end (duration, Ctrl-C/SIGTERM or a dead node); write outputs; return the exit code."""
        o = self.opts
        if o.out_dir is not None:
            Path(o.out_dir).mkdir(parents=True, exist_ok=True)
        specs = list(RECORDED_TOPICS)  # not the operators' command topics (TopicSpec.recorded)
        backend = self.backend = make_backend("borea_runner", self.domain, self.middleware[RECORDER],
                                              namespace=self.namespace)
        self.status_pub = backend.create_publisher(TOPICS["/borea/status"])
        if not o.realtime and self.clock_node is not None:
            self.progress_pub = backend.create_publisher(TOPICS["/borea/recorder/progress"])
        if o.record_bag and o.out_dir is not None:
            bag_path = Path(o.out_dir) / "bag"
            if bag_path.exists():
                raise ValueError(f"{bag_path} already exists (choose another --out)")
            self.bag = _Bag(bag_path, specs)
        subs = []
        for spec in specs:
            sub = backend.create_raw_subscription(spec, lambda d, t, s=spec: self._on_raw(s, d, t))
            if not set(self.node_names).isdisjoint(spec.publishers):  # a writer of this graph
                subs.append(sub)
        old = {s: signal.signal(s, self._on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
        display = _Display(o.show)
        code = 0
        priorities: dict[int, int] = {}
        try:
            self._start_nodes()
            if not o.realtime:
                priorities = _idle_priority()
            self.t_start = time.perf_counter()
            launched = time.monotonic()
            last_poll = 0.0
            coalesce = not o.realtime and self.clock_node is not None
            w = self.waits
            while not (self.stop_requested or self.failed or self.done):
                if backend.spin_once(0.05) and coalesce:
                    for _ in range(w.recorder_batch):
                        if self.done or not backend.spin_once(0.0):
                            break
                    time.sleep(w.recorder_coalesce_s)
                now = time.monotonic()
                if now - last_poll > 0.2:
                    last_poll = now
                    self._poll_children()
                    self._check_recorder(subs)
                    display.update(self)
                    if not o.realtime and self.log.n and now - self.last_progress > w.stall_timeout_s:
                        self.failed = f"lockstep stalled at t = {self.next_tick * self.dt_ns * 1e-9:.2f} s"
                    if not o.realtime and not self.log.n and now - launched > w.startup_timeout_s:
                        self.failed = (f"the graph did not start within {w.startup_timeout_s:g} s "
                                       f"(recorder ready: {str(self.recorder_ready).lower()})")
            self.t_end = time.perf_counter()
            if self.done:
                self._drain()
        finally:
            _restore_priority(priorities)
            self.stop_requested = True
            self.stop_nodes()
            backend.shutdown()
            if self.bag is not None:
                self.bag.close()
            for s, h in old.items():
                signal.signal(s, h)
            display.close()
        if self.failed:
            print(f"borea run: {self.failed}; stopped the other nodes", file=sys.stderr)
            code = 1
        if o.out_dir is not None and self.log.n:
            self.summary = self.write_outputs()
        return code

    def deadline_report(self) -> dict[str, dict[str, str]]:
        """Each realtime node's last control-deadline figures from /borea/status (``deadline_*``)."""
        out = {}
        for name, st in self.status.items():
            vals = {kv.key: kv.value for kv in st.values
                    if kv.key.startswith("deadline_") or kv.key in _BOARD_KEYS}
            if vals:
                out[name] = vals
        return out

    def _on_signal(self, signum, frame) -> None:
        self.stop_requested = True

    @property
    def wall_s(self) -> float:
        if self.t_first is None or self.t_end is None:
            return 0.0
        return self.t_end - self.t_first

    def write_outputs(self) -> dict:
        from borea_sim.mission.report import write_outputs

        flown = (self.log.n - 1) * self.dt_ns * 1e-9
        sc = self.scenario or Scenario("live", "setpoints from /borea/setpoint", max(flown, 1e-3), self.seed)
        return write_outputs(self.opts.out_dir, self.log, sc, seed=self.seed, duration_s=max(flown, 1e-3),
                             timing=self.cfg.gnc.timing, wall_s=self.wall_s, figures=self.opts.figures,
                             extra={"ideal_sensors": self.opts.ideal_sensors,
                                    "sensor_grade": self.cfg.sensor_grade,
                                    "controller": self.opts.controller or self.cfg.gnc.control.law,
                                    "mode": "graph-realtime" if self.opts.realtime else "graph-lockstep",
                                    "domain_id": self.domain, "failed": self.failed,
                                    "scheduling": self.scheduling, "deadline": self.deadline_report()})


class _Display:
    """One line per node from /borea/status, redrawn in place on a terminal."""

    def __init__(self, enabled: bool) -> None:
        self.enabled = enabled and sys.stderr.isatty()
        self.lines = 0

    def update(self, run: GraphRun) -> None:
        if not self.enabled:
            return
        out = []
        for name in run.node_names:
            st = run.status.get(name)
            if st is None:
                out.append(f"{name:11s} --    (no status yet)")
                continue
            lvl = ("OK", "WARN", "ERROR", "STALE")[min(int(st.level), 3)]
            kv = " ".join(f"{k.key}={k.value}" for k in st.values if k.key != "ready")
            out.append(f"{name:11s} {lvl:5s} {st.message[:40]:40s} {kv}"[:160])
        out.append(f"log rows {run.log.n}" + (f"/{run.n_steps + 1}" if run.n_steps else ""))
        sys.stderr.write(("\x1b[F" * self.lines) + "".join(f"\x1b[2K{line}\n" for line in out))
        sys.stderr.flush()
        self.lines = len(out)

    def close(self) -> None:
        pass


def run_graph(opts: RunOptions) -> tuple[int, GraphRun]:
    """Run the graph; returns (exit code, the run: ``.log``, ``.wall_s``, ``.summary`` if written)."""
    run = GraphRun(opts)
    return run.run(), run
