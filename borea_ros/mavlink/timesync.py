"""Vehicle time (``time_usec`` / ``time_boot_ms`` since the flight board booted) → our ``stamp_ns``.

Policy ``first_sample_offset`` (default): the first timestamped message fixes
``offset = local_rx_ns - vehicle_ns``; afterwards ``stamp = vehicle_ns + offset``, so samples keep the
vehicle's exact spacing (no receive jitter) and live on the local clock the graph uses. A sample that
would be stamped after its own arrival lowers the offset to it (a minimum filter: the offset converges
to the smallest transport latency seen, and stamps never lie in the future). The offset is
re-derived (and ``resyncs`` counted) when a sample disagrees with the local receive time by more than
``resync_threshold`` — in the past (vehicle reboot, its clock restarted) or in the future (impossible
for a delivered sample). Messages without a vehicle time (BATTERY_STATUS, ESC telemetry) are stamped
with the local receive time.

Policy ``passthrough``: ``stamp = vehicle_ns`` unchanged (the emulator's vehicle time *is* simulation
time, so a lockstep graph sees the same stamps as the batch simulator); messages without a vehicle time
get ``local_rx_ns - offset`` (the local time mapped onto the vehicle clock; ``local_rx_ns`` before the
first timestamped sample).

Drift both ways: the minimum filter alone only ever *lowers* the offset, so a vehicle clock running
slower than ours would drift until a re-sync step. With ``max_drift_ppm`` the offset may also rise by
at most that rate (``offset += max_drift · elapsed`` before the minimum is taken), so both a faster and a
slower vehicle clock are followed continuously.

:class:`TimesyncEstimator` (TIMESYNC #111 round trips) gives the offset between the vehicle clock and
ours from two-way exchanges: ``offset = tc1 − (ts1 + t_rx) / 2`` per round trip no longer than
``max_rtt``, fitted as ``offset(t) = a + b·t`` over the last ``window`` round trips (least squares:
``b`` is the relative drift, of either sign). Once it has ``MIN_SAMPLES`` round trips it is what stamps
incoming samples (never later than their arrival) and what #139 ``time_usec`` is written in: the
vehicle's own time base.

Pure: the caller passes the local clock reading (``local_ns``), so this is testable without time.
"""

from __future__ import annotations

from collections import deque
from typing import Literal

import numpy as np

__all__ = ["MIN_SAMPLES", "TimeSync", "TimesyncEstimator"]

#: Round trips before the TIMESYNC estimate is used.
MIN_SAMPLES = 3
PPM = 1e-6


class TimeSync:
    """Map vehicle times onto our stamps (see module docstring).

    Parameters
    ----------
    policy : {"first_sample_offset", "passthrough"}
    resync_threshold_ns : int
        Disagreement between ``vehicle_ns + offset`` and ``local_ns`` that triggers a re-sync.
    """

    def __init__(self, policy: Literal["first_sample_offset", "passthrough"],
                 resync_threshold_ns: int, max_drift_ppm: float = 0.0) -> None:
        if policy not in ("first_sample_offset", "passthrough"):
            raise ValueError(f"unknown time sync policy '{policy}'")
        if resync_threshold_ns <= 0:
            raise ValueError(f"resync_threshold_ns must be > 0, got {resync_threshold_ns}")
        self.policy = policy
        self._threshold = int(resync_threshold_ns)
        self.offset_ns: int | None = None
        self.resyncs = 0
        self._drift = float(max_drift_ppm) * PPM
        self._last_local: int | None = None
        self.timesync: TimesyncEstimator | None = None

    def _update_offset(self, vehicle_ns: int, local_ns: int) -> None:
        est = self.timesync
        if est is not None and est.ready:          # two-way estimate: local = vehicle - (vehicle - local)
            self.offset_ns = min(-est.offset_ns(local_ns), local_ns - vehicle_ns)
            return
        if self.offset_ns is None:
            self.offset_ns = local_ns - vehicle_ns
            self._last_local = local_ns
            return
        if self._drift and self._last_local is not None:   # let the offset rise at the drift bound
            self.offset_ns += int(self._drift * max(0, local_ns - self._last_local))
        self._last_local = local_ns
        error = vehicle_ns + self.offset_ns - local_ns  # > 0: sample "from the future"; < 0: late
        if abs(error) > self._threshold:
            self.offset_ns = local_ns - vehicle_ns
            self.resyncs += 1
        elif error > 0:  # this sample travelled faster than the first one: tighten the offset
            self.offset_ns -= error

    def stamp(self, vehicle_ns: int, local_ns: int) -> int:
        """Stamp of a message carrying vehicle time ``vehicle_ns``, received at ``local_ns``."""
        self._update_offset(int(vehicle_ns), int(local_ns))
        if self.policy == "passthrough":
            return int(vehicle_ns)
        assert self.offset_ns is not None
        return int(vehicle_ns) + self.offset_ns

    def stamp_untimed(self, local_ns: int) -> int:
        """Stamp of a message without vehicle time, received at ``local_ns``."""
        if self.policy == "passthrough" and self.offset_ns is not None:
            return int(local_ns) - self.offset_ns
        return int(local_ns)


class TimesyncEstimator:
    """Vehicle-minus-local clock offset from TIMESYNC round trips, with drift (see module docstring).

    Parameters
    ----------
    max_rtt_ns : int
        Round trips longer than this are discarded (``rejected``).
    window : int
        Round trips the offset/drift line is fitted over.
    """

    def __init__(self, max_rtt_ns: int, window: int) -> None:
        self._max_rtt = int(max_rtt_ns)
        self._samples: deque[tuple[int, int]] = deque(maxlen=int(window))   # (local mid time, offset)
        self._fit: tuple[float, float, int] = (0.0, 0.0, 0)                  # a, b, t0
        self.accepted = 0
        self.rejected = 0
        self.rtt_ns: int | None = None

    @property
    def ready(self) -> bool:
        return len(self._samples) >= MIN_SAMPLES

    def observe(self, ts1_ns: int, tc1_ns: int, local_rx_ns: int) -> bool:
        """One reply: our request time ``ts1``, the vehicle's time ``tc1``, our receive time."""
        rtt = local_rx_ns - ts1_ns
        if rtt < 0 or rtt > self._max_rtt:
            self.rejected += 1
            return False
        mid = ts1_ns + rtt // 2
        if self._samples and abs((tc1_ns - mid) - self.offset_ns(mid)) > 10 * self._max_rtt + 1_000_000_000:
            self._samples.clear()                   # the vehicle rebooted or its clock jumped: start over
        self._samples.append((mid, tc1_ns - mid))
        self.accepted += 1
        self.rtt_ns = rtt
        t0 = self._samples[0][0]
        t = np.array([s[0] - t0 for s in self._samples], dtype=float)
        y = np.array([s[1] for s in self._samples], dtype=float)
        if len(self._samples) >= MIN_SAMPLES and np.ptp(t) > 0:
            b, a = np.polyfit(t, y - y[0], 1)
            self._fit = (float(a + y[0]), float(b), t0)
        else:
            self._fit = (float(np.mean(y)), 0.0, t0)
        return True

    def offset_ns(self, local_ns: int) -> int:
        """Vehicle time minus local time at local time ``local_ns``."""
        a, b, t0 = self._fit
        return round(a + b * (local_ns - t0))

    @property
    def drift_ppm(self) -> float:
        return self._fit[1] / PPM

    def to_vehicle_ns(self, local_ns: int) -> int:
        """Our time ``local_ns`` on the vehicle's clock."""
        return int(local_ns) + self.offset_ns(local_ns)
