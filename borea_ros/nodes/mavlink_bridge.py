"""mavlink_bridge node: the flight board over MAVLink in place of plant_sim + sensors (``GncLink``).

Two paths that never wait on each other (issue 10):

* **input** — a ``mavlink`` thread owns the link: it opens it (retrying every ``reconnect_period_s``
  while the device or port is not there yet, so the node starts and stays up whatever the vehicle is
  doing), waits on it (woken by input or by an arm request, at most ``poll_period_s`` idle), polls
  :class:`~borea_ros.mavlink.gnc_link.GncLink` (bounded work per poll) and publishes every sample on the
  simulator's topics (/borea/imu, /borea/mag, /borea/gps/fix, /borea/range) plus /borea/battery,
  /borea/esc and /borea/board/rotors (the board's applied outputs and mode, for control).
  The first IMU sample past each control-grid boundary triggers /borea/sensors/sync
  (cumulative counts, stamp on the grid), as the sensors node does in simulation, so navigation ticks
  with no added delay (a timer keeps the grid going, 1.5 steps late, while the IMU is silent).
* **rotor commands** — /borea/cmd/rotors → ``GncLink.send_rotors`` in the middleware's callback thread:
  one read of the supervisor's last decision and the link's short transmit lock; no lock shared with
  the input path. The process' GIL switch interval is lowered to ``_GIL_SWITCH_S`` so that a flood being
  parsed in the mavlink thread delays this callback by at most that much.

/borea/cmd/arm → ``request_arm`` (an arm before the link is up waits for it, ``arm_link_wait_s``),
answered in /borea/status (``arm_request_id``, ``arm_result``, ``armed``). The link state goes to
/borea/status at once on any change, and the failsafe to /borea/failsafe (mode: config/gnc.yaml
``control.failsafe``, the one key; ``borea_sim.guidance.failsafe.FailsafeMode`` is the one encoding) for
control. ``ArmCommand.force`` is passed on as MAV_CMD 400 param2 = 21196 (disarm in flight). An
unsigned link on a non-loopback address is refused unless ``insecure`` is set (then a warning is
logged).
"""

from __future__ import annotations

import contextlib
import os
import sys
import threading
import time
from collections import deque

from borea_msgs_schema.cdr import header
from borea_msgs_schema.idl.borea_msgs import Failsafe, LockstepSync
from borea_ros import convert
from borea_ros.mavlink.bridge_params import BridgeParams
from borea_ros.mavlink.config import load_mavlink_config
from borea_ros.mavlink.gnc_link import GncLink
from borea_ros.mavlink.link import MavLink
from borea_ros.mavlink.ros_msgs import battery_to_msg, board_outputs_to_msg, esc_to_msg
from borea_ros.mavlink.samples import BatteryStateSample, BoardOutputSample, EscSample
from borea_ros.mavlink.signing import load_signing_key
from borea_ros.mavlink.tlog import TlogWriter
from borea_ros.mavlink.transport import LinkOpenError, wait_readable
from borea_ros.mavlink.url import is_loopback, parse_url
from borea_ros.node import BoreaNode, run_node
from borea_sim.gnc_params import load_gnc
from borea_sim.guidance.failsafe import FailsafeMode
from borea_sim.signals import GpsSample, GpsVelocitySample, ImuSample, MagSample, RangeSample

_CONVERT = {ImuSample: convert.imu_to_msg, MagSample: convert.mag_to_msg, GpsSample: convert.gps_to_msg,
            GpsVelocitySample: convert.gps_velocity_to_msg,
            RangeSample: convert.range_to_msg, BatteryStateSample: battery_to_msg, EscSample: esc_to_msg,
            BoardOutputSample: board_outputs_to_msg}
#: GIL switch interval of the bridge process (CPython default 5 ms): bounds how long the rotor-command
#: callback waits for the interpreter while the mavlink thread is busy parsing input.
_GIL_SWITCH_S = 0.0005
#: Status snapshot refresh period of the mavlink thread (changes of health/arming/failsafe go at once).
_STATUS_REFRESH_S = 0.1
#: How long close() waits for the mavlink thread before it closes the link under it (never: it leaves it).
_JOIN_TIMEOUT_S = 5.0


def check_link_security(url: str, signed: bool, insecure: bool, default_baud: int) -> str | None:
    """Refusal (one line) for an unsigned link on a non-loopback address without ``insecure``; else None."""
    ep = parse_url(url, default_baud)
    if signed or is_loopback(ep) or insecure:
        return None
    return (f"unsigned MAVLink link on non-loopback {ep}: anyone on that network could arm, disarm or "
            f"spoof the vehicle; give a signing key (--signing-key FILE) or accept the risk with --insecure")


class MavlinkBridgeNode(BoreaNode):
    params_type = BridgeParams
    hardware_id = "mavlink"

    def __init__(self, name, backend, params) -> None:
        super().__init__(name, backend, params)
        bridge = params
        gnc = load_gnc(params.config_path() / "gnc.yaml")
        self.watch_deadline(gnc.timing.control_dt_ns)  # realtime: deadline misses
        cfg = load_mavlink_config(bridge.mavlink_config or None)
        key = load_signing_key(bridge.signing_key) if bridge.signing_key else None
        refusal = check_link_security(bridge.mavlink_url, key is not None, bridge.insecure,
                                      cfg.link.serial_default_baud)
        if refusal:
            raise ValueError(refusal)
        if key is None and not is_loopback(parse_url(bridge.mavlink_url, cfg.link.serial_default_baud)):
            self.log.warning("INSECURE: unsigned MAVLink link on %s (--insecure)", bridge.mavlink_url)
        self.cfg = cfg
        self.tlog = TlogWriter(bridge.tlog) if bridge.tlog else None
        link = MavLink.for_gnc(bridge.mavlink_url, cfg, key, tlog=self.tlog)
        link.shed_stale_input(cfg.link.max_input_age_s)   # realtime: old input is shed, not queued
        self.gnc = GncLink(link, cfg, failsafe=gnc.control.failsafe, logger=self.log)  # → /rosout
        self.dt_ns, self.poll_s = gnc.timing.control_dt_ns, bridge.poll_period_s
        self.lock = threading.Lock()     # status snapshot, arm bookkeeping, sync counts: never held long
        topics = {ImuSample: "/borea/imu", MagSample: "/borea/mag", GpsSample: "/borea/gps/fix",
                  GpsVelocitySample: "/borea/gps/velocity",
                  RangeSample: "/borea/range", BatteryStateSample: "/borea/battery", EscSample: "/borea/esc",
                  BoardOutputSample: "/borea/board/rotors"}
        self.pubs = {k: self.pub(t, int(k is ImuSample)) for k, t in topics.items()}
        self.counts = dict.fromkeys(self.pubs, 0)
        self.p_sync, self.p_failsafe = self.pub("/borea/sensors/sync"), self.pub("/borea/failsafe")
        self.sub("/borea/cmd/rotors", self.on_rotors, need=0)
        self.sub("/borea/cmd/arm", self.on_arm, need=0)
        self.arm_ids: deque[int] = deque()
        self.arm_ack: dict[str, str] = {}
        self.values: dict[str, str] = {}
        self.failsafe_mode, self.failsafe_reason = FailsafeMode.NONE, ""
        self.state: tuple | None = None
        self.last_sync = -1
        self._last_refresh = 0.0
        self._last_service: float | None = None
        # longest poll (wall, CPU of the thread) and gap between two polls since the start: a long wall
        # time at a short CPU time is the OS (or the GIL), not the input handling
        self._poll_max_s = self._poll_cpu_max_s = self._gap_max_s = 0.0
        self._stop = threading.Event()
        self._wake_r, self._wake_w = os.pipe()
        os.set_blocking(self._wake_r, False)
        os.set_blocking(self._wake_w, False)
        self.message = f"opening {bridge.mavlink_url}"
        sys.setswitchinterval(_GIL_SWITCH_S)
        backend.create_timer(self.dt_ns * 1e-9, self.publish_sync)
        self.publish_status()  # creates the status writer here: the mavlink thread must create no entity
        self.thread = threading.Thread(target=self.loop, name="mavlink", daemon=True)
        self.thread.start()

    # -- the mavlink thread ------------------------------------------------------------------------
    def _stopping(self) -> bool:
        return self._stop.is_set() or self.backend.is_shutdown

    def _open(self) -> bool:
        """Open the link if it is not; False (and a WARN status) while it cannot be opened."""
        link = self.gnc.link
        if link.is_open:
            return True
        try:
            link.open()
        except LinkOpenError as exc:
            if self.message != f"cannot open the link: {exc}":
                self.log.warning("%s; retrying every %g s", exc, self.cfg.link.reconnect_period_s)
                with self.lock:
                    self.level, self.message = 1, f"cannot open the link: {exc}"
                self.publish_status()
            self._stop.wait(self.cfg.link.reconnect_period_s)
            return False
        self.log.info("MAVLink link %s open (signed: %s)", link.url, str(link.signed).lower())
        return True

    def loop(self) -> None:
        errors = 0
        while not self._stopping():
            try:
                if not self._open():
                    continue
                wait_readable([*self.gnc.link.filenos(), self._wake_r], self.poll_s)
                with contextlib.suppress(BlockingIOError):
                    os.read(self._wake_r, 4096)
                self.service()
                errors = 0
            except Exception as exc:  # the input path must survive anything; report, keep going
                if self._stopping():  # shutdown released the writers under this thread: not an error
                    break
                errors += 1
                if errors <= 3 or errors % 1000 == 0:
                    self.log.error("MAVLink loop error (%d): %s: %s", errors, type(exc).__name__, exc)
                self._stop.wait(self.poll_s)

    def service(self) -> None:
        """Poll the link, publish its samples, answer arm requests; status at once on a change."""
        t0, c0 = time.perf_counter(), time.thread_time()
        res = self.gnc.poll(0.0)
        for s in res.samples:
            kind = type(s)
            self.pubs[kind].publish(_CONVERT[kind](s))
            self.counts[kind] += 1
            if kind is ImuSample:
                self.publish_sync(s.stamp_ns)
        if res.outcomes:
            with self.lock:
                for o in res.outcomes:
                    rid = self.arm_ids.popleft() if self.arm_ids else 0
                    self.arm_ack = {"arm_request_id": str(rid), "arm_result": o.outcome}
        out = res.output
        state = (out.link_healthy, out.failsafe, out.vehicle_armed, self.gnc.supervisor.arm_waiting,
                 tuple(sorted(self.gnc.sensor_health.states().items())))   # a sensor dying: at once
        changed, self.state = state != self.state or bool(res.outcomes), state
        now = time.monotonic()
        t1 = time.perf_counter()
        self._poll_max_s = max(self._poll_max_s, t1 - t0)
        self._poll_cpu_max_s = max(self._poll_cpu_max_s, time.thread_time() - c0)
        if self._last_service is not None:
            self._gap_max_s = max(self._gap_max_s, t0 - self._last_service)
        self._last_service = t1
        if changed or now - self._last_refresh >= _STATUS_REFRESH_S:
            self._refresh_status()
            self._last_refresh = now
        if changed:
            self.publish_status()

    def _refresh_status(self) -> None:
        """Snapshot the link's status for publishing from any thread (taken in the mavlink thread)."""
        st, out = self.gnc.status(), self.gnc.output
        values = {**dict(st.values), "armed": str(out.vehicle_armed).lower(),
                  "poll_max_ms": f"{self._poll_max_s * 1e3:.2f}",
                  "poll_cpu_max_ms": f"{self._poll_cpu_max_s * 1e3:.2f}",
                  "poll_gap_max_ms": f"{self._gap_max_s * 1e3:.2f}"}
        if self.gnc.last_rejection:
            values["last_rejection"] = self.gnc.last_rejection
        with self.lock:
            self.level, self.message = st.level, st.message
            self.values = {**values, **self.arm_ack}
            self.failsafe_mode = out.failsafe
            self.failsafe_reason = st.message if out.failsafe != FailsafeMode.NONE else ""

    # -- middleware callbacks ----------------------------------------------------------------------
    def on_rotors(self, msg) -> None:
        cmd = convert.rotor_from_msg(msg)
        self.gnc.send_rotors(cmd)
        self.tick_served(cmd.stamp_ns)  # the hardware graph's command deadline (ROS-time stamp)

    def on_arm(self, msg) -> None:
        with self.lock:
            self.arm_ids.append(int(msg.request_id))
        self.gnc.request_arm(bool(msg.arm), bool(getattr(msg, "force", False)))
        with contextlib.suppress(BlockingIOError):
            os.write(self._wake_w, b"a")

    def publish_sync(self, now_ns: int | None = None) -> None:
        late = now_ns is None
        now_ns = time.time_ns() - 3 * self.dt_ns // 2 if late else now_ns
        stamp = now_ns // self.dt_ns * self.dt_ns
        with self.lock:
            if stamp <= self.last_sync:
                return
            self.last_sync = stamp
            c = self.counts
            sync = LockstepSync(header=header(stamp, ""), step=stamp // self.dt_ns, imu_count=c[ImuSample],
                                gps_count=c[GpsSample] + c[GpsVelocitySample], range_count=c[RangeSample],
                                mag_count=c[MagSample])
        self.p_sync.publish(sync)

    def publish_status(self, *args, **kwargs) -> None:
        with self.lock:
            mode, reason = self.failsafe_mode, self.failsafe_reason
        self.p_failsafe.publish(Failsafe(header=header(time.time_ns(), ""), mode=int(mode), reason=reason))
        super().publish_status(*args, **kwargs)

    def status_values(self) -> dict[str, str]:
        with self.lock:
            return dict(self.values)

    def close(self) -> None:
        self._stop.set()
        with contextlib.suppress(OSError):
            os.write(self._wake_w, b"q")
        self.thread.join(timeout=_JOIN_TIMEOUT_S)
        if self.thread.is_alive():  # never close the link under a running thread (issue 10's race)
            self.log.error("mavlink thread did not stop within %g s", _JOIN_TIMEOUT_S)
            return
        self.gnc.link.close()
        if self.tlog is not None:
            self.tlog.close()
        for fd in (self._wake_r, self._wake_w):
            with contextlib.suppress(OSError):
                os.close(fd)


def main(argv=None) -> int:
    return run_node(MavlinkBridgeNode, "mavlink_bridge", argv)


if __name__ == "__main__":
    sys.exit(main())
