"""sensors node: IMU, GNSS, ultrasound and magnetometer models (``borea_sim.sensors.suite.SensorSuite``).

On each ``/borea/truth/batch`` (the truths of one control tick, internal): for every truth in step
order ``SensorSuite.sample(truth)`` → one message per sample on ``/borea/imu``, ``/borea/gps/fix``
(home from config/site.yaml), ``/borea/gps/velocity``, ``/borea/range``, ``/borea/mag``; after the
control-tick step the ``/borea/sensors/sync`` barrier with the cumulative counts (once per control tick;
its GNSS count is fixes plus velocities, both on the GNSS reader side of navigation).
"""

from __future__ import annotations

import sys

from borea_ros import convert
from borea_ros.node import SimNode, run_node
from borea_sim.sensors.suite import SensorSuite
from borea_sim.signals import GpsSample, GpsVelocitySample, ImuSample, MagSample, RangeSample


class SensorsNode(SimNode):
    def __init__(self, name, backend, params) -> None:
        super().__init__(name, backend, params)
        cfg = self.cfg
        self.timing = cfg.gnc.timing
        self.suite = SensorSuite(cfg.sensors, cfg.site, self.timing.plant_dt_ns, params.seed,
                                 ideal=params.ideal_sensors)
        cov = cfg.sensors.covariances()
        self.accel_var, self.gyro_var = cov.accel_B, cov.gyro_B
        # IMU: one sample per plant step, all of a tick used together by navigation -> a batching
        # writer, flushed before each sync (one network message per reader instead of one per sample)
        self.pubs = {ImuSample: self.pub("/borea/imu", 1, batch=True),
                     GpsSample: self.pub("/borea/gps/fix", 1),
                     GpsVelocitySample: self.pub("/borea/gps/velocity", 1),
                     RangeSample: self.pub("/borea/range", 1),
                     MagSample: self.pub("/borea/mag", 1)}
        self.counts = dict.fromkeys(self.pubs, 0)
        self.p_sync = self.pub("/borea/sensors/sync", 1)
        self.sub_cdr("/borea/truth/batch", self.on_batch)
        self.last_stamp = -1

    def on_batch(self, data: bytes) -> None:
        for truth in convert.truth_batch_from_cdr(data):
            self.on_truth(truth)
        self.flush()

    def on_truth(self, truth) -> None:
        for s in self.suite.sample(truth):
            kind = type(s)
            if kind is ImuSample:
                out = convert.imu_to_cdr(s, self.accel_var, self.gyro_var)
            else:
                out = convert.sample_to_cdr(s)
            self.pubs[kind].publish_cdr(out)
            self.counts[kind] += 1
        self.last_stamp = truth.stamp_ns
        step = truth.stamp_ns // self.timing.plant_dt_ns
        if step % self.timing.steps_per_control == 0:
            self.flush()  # every counted sample is on its way before the barrier
            c = self.counts
            self.p_sync.publish_cdr(convert.sync_to_cdr(truth.stamp_ns, step, c[ImuSample],
                                                        c[GpsSample] + c[GpsVelocitySample],
                                                        c[RangeSample], c[MagSample]))
            self.tick_served(truth.stamp_ns)

    def status_values(self) -> dict[str, str]:
        return {"sim_time_s": f"{max(self.last_stamp, 0) * 1e-9:.3f}",
                **{k.__name__: str(v) for k, v in self.counts.items()}}


def main(argv=None) -> int:
    return run_node(SensorsNode, "sensors", argv)


if __name__ == "__main__":
    sys.exit(main())
