"""mavlink_bridge node: the flight board over MAVLink in place of plant_sim + sensors (``GncLink``).

A MAVLink thread waits on the link (woken by input, at most ``poll_period_s`` idle), polls
:class:`~borea_ros.mavlink.gnc_link.GncLink` and publishes every sample on the simulator's topics
(/borea/imu, /borea/mag, /borea/gps/fix, /borea/range) plus /borea/battery and /borea/esc. The first
IMU sample past each control-grid boundary triggers /borea/sensors/sync (cumulative counts, stamp on
the grid), as the sensors node does in simulation, so navigation ticks with no added delay (a timer
keeps the grid going, 1.5 steps late, while the IMU is silent). /borea/cmd/rotors → ``send_rotors``
(#139 only while armed); /borea/cmd/arm → ``request_arm``, answered in /borea/status
(``arm_request_id``, ``arm_result``, ``armed``). The link state goes to /borea/status at once on any
change, and the failsafe to /borea/failsafe (mode: config/gnc.yaml ``control.failsafe``, the one key;
``borea_sim.guidance.failsafe.FailsafeMode`` is the one encoding) for control. ``ArmCommand.force`` is passed
on as MAV_CMD 400 param2 = 21196 (disarm in flight).
"""

from __future__ import annotations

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
from borea_ros.mavlink.ros_msgs import battery_to_msg, esc_to_msg
from borea_ros.mavlink.samples import BatteryStateSample, EscSample
from borea_ros.mavlink.signing import load_signing_key
from borea_ros.mavlink.transport import wait_readable
from borea_ros.node import BoreaNode, run_node
from borea_sim.gnc_params import load_gnc
from borea_sim.guidance.failsafe import FailsafeMode
from borea_sim.signals import GpsSample, ImuSample, MagSample, RangeSample

_CONVERT = {ImuSample: convert.imu_to_msg, MagSample: convert.mag_to_msg, GpsSample: convert.gps_to_msg,
            RangeSample: convert.range_to_msg, BatteryStateSample: battery_to_msg, EscSample: esc_to_msg}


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
        self.lock = threading.RLock()
        self.gnc = GncLink(MavLink.for_gnc(bridge.mavlink_url, cfg, key).open(), cfg,
                           failsafe=gnc.control.failsafe)
        self.dt_ns, self.poll_s = gnc.timing.control_dt_ns, bridge.poll_period_s
        topics = {ImuSample: "/borea/imu", MagSample: "/borea/mag", GpsSample: "/borea/gps/fix",
                  RangeSample: "/borea/range", BatteryStateSample: "/borea/battery", EscSample: "/borea/esc"}
        self.pubs = {k: self.pub(t, int(k is ImuSample)) for k, t in topics.items()}
        self.counts = dict.fromkeys(self.pubs, 0)
        self.p_sync, self.p_failsafe = self.pub("/borea/sensors/sync"), self.pub("/borea/failsafe")
        self.sub("/borea/cmd/rotors", self.on_rotors, need=0)
        self.sub("/borea/cmd/arm", self.on_arm, need=0)
        self.arm_ids: deque[int] = deque()
        self.arm_ack: dict[str, str] = {}
        self.values: dict[str, str] = {}
        self.state: tuple | None = None
        self.last_sync = -1
        backend.create_timer(self.dt_ns * 1e-9, self.publish_sync)
        self.thread = threading.Thread(target=self.loop, name="mavlink", daemon=True)
        self.thread.start()

    def loop(self) -> None:
        while not self.backend.is_shutdown:
            try:
                wait_readable(self.gnc.link.filenos(), self.poll_s)
                self.service()
            except OSError as exc:  # the device went away: report, keep trying (supervision times out)
                self.log.error("MAVLink link error: %s", exc)
                time.sleep(self.poll_s)

    def service(self) -> None:
        """Poll the link, publish its samples, answer arm requests; status at once on a change."""
        with self.lock:
            res = self.gnc.poll(0.0)
            for s in res.samples:
                kind = type(s)
                self.pubs[kind].publish(_CONVERT[kind](s))
                self.counts[kind] += 1
                if kind is ImuSample:
                    self.publish_sync(s.stamp_ns)
            for o in res.outcomes:
                rid = self.arm_ids.popleft() if self.arm_ids else 0
                self.arm_ack = {"arm_request_id": str(rid), "arm_result": o.outcome}
            out = res.output
            state = (out.link_healthy, out.failsafe, out.vehicle_armed)
            changed, self.state = state != self.state or bool(res.outcomes), state
        if changed:
            self.publish_status()

    def on_rotors(self, msg) -> None:
        cmd = convert.rotor_from_msg(msg)
        with self.lock:
            self.gnc.send_rotors(cmd)
        self.tick_served(cmd.stamp_ns)  # the hardware graph's command deadline (ROS-time stamp)

    def on_arm(self, msg) -> None:
        with self.lock:
            self.arm_ids.append(int(msg.request_id))
            self.gnc.request_arm(bool(msg.arm), bool(getattr(msg, "force", False)))
        self.service()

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
                                gps_count=c[GpsSample], range_count=c[RangeSample], mag_count=c[MagSample])
        self.p_sync.publish(sync)

    def publish_status(self, *args, **kwargs) -> None:
        with self.lock:
            st, fs = self.gnc.status(), self.gnc.output.failsafe
            armed = self.gnc.output.vehicle_armed
            self.level, self.message = st.level, st.message
            self.values = {**dict(st.values), "armed": str(armed).lower(), **self.arm_ack}
        self.p_failsafe.publish(Failsafe(header=header(time.time_ns(), ""), mode=int(fs),
                                         reason=st.message if fs != FailsafeMode.NONE else ""))
        super().publish_status(*args, **kwargs)

    def status_values(self) -> dict[str, str]:
        return self.values

    def close(self) -> None:
        self.thread.join(timeout=1.0)
        with self.lock:
            self.gnc.link.close()


def main(argv=None) -> int:
    return run_node(MavlinkBridgeNode, "mavlink_bridge", argv)


if __name__ == "__main__":
    sys.exit(main())
