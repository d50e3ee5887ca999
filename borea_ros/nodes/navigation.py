"""navigation node: EMC state predictors + AHRS (``borea_sim.navigation.fusion.Navigation``).

Samples are ingested as they arrive. A control tick ``i`` is estimated when its ``/borea/sensors/sync``
has arrived, every sample it counts has been received and (lockstep, ``i > 0``) the EmcCommand of tick
``i - 1`` is in: ``nav.update(stamp)`` → ``/borea/nav/state``, ``/borea/nav/odometry``,
``/borea/nav/model_error`` and the ``map → base_link`` transform on ``/tf``; ``/tf_static`` (sensor and
rotor frames) and ``/robot_description`` (URDF) are published once, latched. In realtime the latest
EmcCommand is used without waiting, and a tick is also ready once an IMU sample stamped at or after it
has arrived (the IMU topic is delivered in order, so the tick's own IMU samples are in; GNSS and
ultrasound are applied at their own stamps whenever they come), or, IMU silent, once the sync of
``_STALE_TICKS`` ticks later is in (``ticks_forced``).
Counts alone cannot serve a late joiner: the bridge streams from boot, its counts include samples
published before our readers matched, and waiting for them put every estimate seconds late (the
hardware graph's crash, docs/mavlink.md section 12). IMU samples older than the last estimated tick
are counted in ``imu_late``.

Re-acquisition (realtime and hardware graphs, ``borea_sim.navigation.reacquisition``): when the
measurements were silent longer than config/mavlink.yaml ``link.reacquire_gap_s`` (a link loss), the
estimate ran open loop and is not trusted: navigation restarts from the new measurements
(``Navigation.restart``) and the published estimate says ``valid = false`` until the restarted one has
been valid for ``link.reacquire_settle_s``. Control withholds its rotor commands meanwhile (the board
keeps its fallback) and guidance starts again from the estimate (docs/mavlink.md section 1b).
/borea/status says "re-acquiring after link loss ..." (WARN). Lockstep runs have no gate.

Home (origin O of L): config/site.yaml, unless the node parameter ``home`` is ``first_fix`` (hardware
mode, as PX4 does): then O is the first good GNSS fix (status >= 0, finite coordinates).
"""

from __future__ import annotations

import dataclasses
import math
import sys
from collections import deque

from borea_msgs_schema.topics import SENSOR_READER_QOS
from borea_ros import convert
from borea_ros.node import OK, WARN, SimNode, run_node
from borea_ros.tf import static_tf_message, tf_cdr
from borea_ros.urdf import urdf_from_config
from borea_sim.design.odometry import predictor_covariance
from borea_sim.navigation.reacquisition import ReacquisitionGate
from borea_sim.stack import build_navigation

#: Realtime, IMU silent: how many newer ticks may be queued before a tick stops waiting for its samples
#: (one tick of DDS/scheduling slack; see the module docstring).
_STALE_TICKS = 2


class NavigationNode(SimNode):
    def __init__(self, name, backend, params) -> None:
        super().__init__(name, backend, params)
        cfg = self.cfg
        self.nav = build_navigation(cfg)
        self.odom_cov = predictor_covariance(cfg)  # steady-state predictor error covariance (docs/gnc.md)
        self.dt_ns = cfg.gnc.timing.control_dt_ns
        self.received = {"imu": 0, "gps": 0, "range": 0, "mag": 0}
        self.imu_stamp = -1  # newest IMU stamp received
        self.health = {"ticks_forced": 0, "imu_late": 0}
        self.syncs: deque = deque()
        self.emc_stamp = -1
        self.last = None
        self.p_state = self.pub("/borea/nav/state", 2)
        self.p_odom = self.pub("/borea/nav/odometry")
        self.p_err = self.pub("/borea/nav/model_error")
        self.p_tf = self.pub("/tf")
        self.publish_static(params)
        self.home_from_fix = params.home == "first_fix"
        self.gate: ReacquisitionGate | None = None
        if params.realtime:
            from borea_ros.mavlink.config import load_mavlink_config

            lk = load_mavlink_config(params.config_path() / "mavlink.yaml").link
            self.gate = ReacquisitionGate(lk.reacquire_gap_s, lk.reacquire_settle_s)
        # Sensor readers: reliable (lossless, the table QoS) in lockstep; best-effort in realtime/hardware,
        # which matches both a reliable writer (the graph's) and a driver's best-effort SensorDataQoS writer
        # (a reliable reader never matches a best-effort writer). Depth: the table's stream depth.
        qos = None if not params.realtime else SENSOR_READER_QOS
        self.sub_cdr("/borea/imu", lambda b: self.ingest("imu", convert.imu_from_cdr(b)), qos=qos)
        self.sub_cdr("/borea/gps/fix", lambda b: self.ingest_gps(convert.gps_from_cdr(b)), qos=qos)
        # the velocity of a fix counts with the fixes (the sensors' sync adds both)
        self.sub_cdr("/borea/gps/velocity", lambda b: self.ingest("gps", convert.gps_velocity_from_cdr(b)),
                     qos=qos)
        self.sub_cdr("/borea/range", lambda b: self.ingest("range", convert.range_from_cdr(b)), qos=qos)
        self.sub_cdr("/borea/mag", lambda b: self.ingest("mag", convert.mag_from_cdr(b)), qos=qos)
        self.sub_cdr("/borea/sensors/sync", self.on_sync)
        self.sub_cdr("/borea/control/emc_command", self.on_emc)

    def ingest(self, kind: str, sample) -> None:
        if kind == "imu":
            self.health["imu_late"] += self.last is not None and sample.stamp_ns <= self.last.stamp_ns
            self.imu_stamp = max(self.imu_stamp, sample.stamp_ns)
        if self.gate is not None and self.gate.measured(sample.stamp_ns):
            self.nav.restart()  # a long measurement gap ends: the open-loop estimate is stale
            self.log.warning("measurements back after a gap > %g s: navigation restarts from them; rotor "
                             "commands withheld until it has settled", self.gate.gap_limit_ns * 1e-9)
        self.nav.ingest(sample)
        self.received[kind] += 1
        self.try_update()

    def ingest_gps(self, s) -> None:
        if self.home_from_fix and s.status >= 0 and all(map(math.isfinite, (s.latitude_deg, s.longitude_deg,
                                                                         s.altitude_m))):
            self.home_from_fix = False
            self.nav.home = (s.latitude_deg, s.longitude_deg, s.altitude_m)
            self.log.info("home set from the first good fix: %.7f, %.7f, %.2f m", *self.nav.home)
        self.ingest("gps", s)

    def on_sync(self, data: bytes) -> None:
        self.syncs.append(convert.sync_from_cdr(data))
        self.try_update()

    def on_emc(self, data: bytes) -> None:
        cmd = convert.emc_from_cdr(data)
        self.nav.set_command(cmd)
        self.emc_stamp = cmd.stamp_ns
        self.try_update()

    def try_update(self) -> None:
        while self.syncs:
            stamp, counts = self.syncs[0]
            r = self.received
            got = (r["imu"], r["gps"], r["range"], r["mag"])
            if not all(a >= b for a, b in zip(got, counts, strict=True)):
                if not self.params.realtime:
                    return
                if self.imu_stamp < stamp:
                    if self.syncs[-1][0] - stamp < _STALE_TICKS * self.dt_ns:
                        return
                    self.health["ticks_forced"] += 1
            if not self.params.realtime and stamp > 0 and self.emc_stamp != stamp - self.dt_ns:
                return
            self.syncs.popleft()
            est = self.nav.update(stamp)
            if self.gate is not None:
                est = self.reacquire(est)
            self.last = est
            self.p_state.publish_cdr(convert.nav_to_cdr(est))
            if self.viewer_due(stamp):  # viewer-only topics (viewer_rate_hz)
                self.p_odom.publish_cdr(convert.nav_odometry_cdr(est, self.odom_cov))
                self.p_err.publish_cdr(convert.model_error_cdr(est))
                self.p_tf.publish_cdr(tf_cdr(est.stamp_ns, est.position_m, est.orientation_wxyz))
            self.tick_served(stamp)

    def reacquire(self, est):
        """The re-acquisition gate's verdict on this tick's estimate: not valid while re-acquiring."""
        g = self.gate.step(est.stamp_ns, est.valid)
        if g.withhold:
            first = self.level != WARN or not self.message.startswith("re-acquiring")
            self.level, self.message = WARN, g.message
            if first:
                self.publish_status()
            return dataclasses.replace(est, valid=False)
        if g.resumed:
            self.level, self.message = OK, "running"
            self.log.info("navigation re-acquired after link loss: estimate valid again")
            self.publish_status()
        return est

    def publish_static(self, params) -> None:
        """Latched ``/tf_static`` (sensor and rotor frames) and ``/robot_description`` (the URDF)."""
        from borea_msgs_schema.idl.std_msgs import String

        d = self.cfg.vehicle.frame_diameter_m
        self.pub("/tf_static").publish(static_tf_message(d))
        self.pub("/robot_description").publish(String(data=urdf_from_config(params.config_path())))

    def status_values(self) -> dict[str, str]:
        e = self.last
        if e is None:
            return {"valid": "false"}
        h = self.nav.home
        return {"sim_time_s": f"{e.stamp_ns * 1e-9:.3f}", "valid": str(e.valid).lower(),
                "model_error_m": f"{math.sqrt(sum(v * v for v in e.model_error_m)):.3f}",
                "home": f"{h[0]:.7f},{h[1]:.7f},{h[2]:.2f}", **{k: str(v) for k, v in self.health.items()},
                **{f"nav.{k}": str(v) for k, v in self.nav.counters.items()},
                **({} if self.gate is None else {"reacquisition": self.gate.state,
                                                 **{f"reacquisition.{k}": str(v)
                                                    for k, v in self.gate.counters.items()}})}


def main(argv=None) -> int:
    return run_node(NavigationNode, "navigation", argv)


if __name__ == "__main__":
    sys.exit(main())
