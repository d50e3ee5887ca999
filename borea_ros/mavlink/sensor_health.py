"""Dead sensor streams: a stream that flows but whose every sample is rejected.

Plausibility (:mod:`.plausibility`) and decoding reject single frames. A firmware bug can make a whole
stream garbage — one ArduPilot release reported the HIGHRES_IMU magnetometer 10⁶ too large, and all
3,297 mag samples of a flight were rejected while /borea/status said OK. The operator must see that:
a sensor whose samples have all been rejected for ``warn_s`` is a WARN, for ``error_s`` an ERROR, naming
the sensor and the last reason. One accepted sample clears it; a stream that stops (no rejections for
``warn_s``) is no longer "flowing garbage" and is left to the stream and IMU supervision.

Pure: the caller passes the time (monotonic seconds).
"""

from __future__ import annotations

from dataclasses import dataclass

from borea_sim.signals import GpsSample, GpsVelocitySample, ImuSample, MagSample, RangeSample

from .samples import BatteryStateSample, BoardOutputSample, EscSample

__all__ = ["DeadStream", "SensorHealth", "sensor_name"]

OK, WARN, ERROR = 0, 1, 2

_NAMES = {ImuSample: "IMU (HIGHRES_IMU accel/gyro)", MagSample: "magnetometer (HIGHRES_IMU mag)",
          GpsSample: "GNSS", GpsVelocitySample: "GNSS velocity (Doppler)",
          RangeSample: "ultrasound range (DISTANCE_SENSOR)",
          BatteryStateSample: "battery (BATTERY_STATUS)", EscSample: "ESC telemetry",
          BoardOutputSample: "board outputs"}


def sensor_name(sample_or_message: object) -> str:
    """The operator's name of the sensor behind a sample, or of a message type (a decode failure)."""
    if isinstance(sample_or_message, str):
        return sample_or_message
    return _NAMES.get(type(sample_or_message), type(sample_or_message).__name__)


@dataclass
class DeadStream:
    """Rejections of one sensor since its last accepted sample."""

    since_s: float            # first rejection after the last accepted sample
    last_s: float             # latest rejection
    rejected: int
    reason: str
    level: int = OK


class SensorHealth:
    """Per-sensor tracking of "every sample rejected" (see module docstring)."""

    def __init__(self, warn_s: float, error_s: float) -> None:
        if not 0.0 < warn_s < error_s:
            raise ValueError(f"need 0 < warn_s < error_s, got {warn_s}, {error_s}")
        self.warn_s, self.error_s = float(warn_s), float(error_s)
        self._dead: dict[str, DeadStream] = {}

    def accepted(self, name: str) -> None:
        """A good sample of ``name``: the stream lives."""
        self._dead.pop(name, None)

    def rejected(self, name: str, reason: str, now_s: float) -> None:
        """A rejected sample of ``name`` at ``now_s`` and why (one line)."""
        d = self._dead.get(name)
        if d is None:
            self._dead[name] = DeadStream(now_s, now_s, 1, reason)
        else:
            d.last_s, d.rejected, d.reason = now_s, d.rejected + 1, reason

    def update(self, now_s: float) -> list[tuple[str, DeadStream, int]]:
        """Re-grade every stream at ``now_s``; the ``(name, stream, old level)`` whose level changed."""
        changes = []
        for name, d in list(self._dead.items()):
            if now_s - d.last_s > self.warn_s:          # it stopped: not flowing garbage any more
                del self._dead[name]
                if d.level != OK:
                    old, d.level = d.level, OK
                    changes.append((name, d, old))
                continue
            age = now_s - d.since_s
            level = ERROR if age >= self.error_s else WARN if age >= self.warn_s else OK
            if level != d.level:
                old, d.level = d.level, level
                changes.append((name, d, old))
        return changes

    def problems(self) -> list[tuple[int, str]]:
        """``(level, one line)`` per dead stream at WARN or ERROR."""
        return [(d.level, describe(name, d)) for name, d in self._dead.items() if d.level != OK]

    def states(self) -> dict[str, str]:
        """``{name: "warn"|"error"}`` of the dead streams (for /borea/status values)."""
        return {name: ("error" if d.level == ERROR else "warn") for name, d in self._dead.items()
                if d.level != OK}


def describe(name: str, d: DeadStream) -> str:
    """One line for the operator: which sensor, for how long, how many, why."""
    return (f"{name}: every sample rejected for {d.last_s - d.since_s:.1f} s ({d.rejected} samples), "
            f"the sensor is dead to the GNC: {d.reason}")
