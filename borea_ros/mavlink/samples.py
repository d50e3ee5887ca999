"""Vehicle telemetry samples that only the MAVLink path produces (battery, ESCs).

They mirror ``sensor_msgs/msg/BatteryState`` and ``borea_msgs/msg/EscTelemetry`` field for field (SI
units, NaN = not reported), like the sensor samples of :mod:`borea_sim.signals` mirror theirs.
"""

from __future__ import annotations

from dataclasses import dataclass

from borea_sim.maths.arrays import Vec

__all__ = ["BatteryStateSample", "BoardOutputSample", "EscSample"]


@dataclass(frozen=True, slots=True)
class BatteryStateSample:
    """Battery state at ``stamp_ns``.

    Attributes
    ----------
    voltage_V : pack voltage (sum of the reported cells), V.
    current_A : discharge current, A (positive discharging); NaN if not measured.
    charge_consumed_Ah : charge drawn since boot, Ah; NaN if not estimated.
    percentage : remaining fraction 0..1 (sensor_msgs/BatteryState convention); NaN if unknown.
    temperature_C : °C; NaN if unknown.
    cell_voltage_V : per-cell voltages, V (empty if only the pack voltage is known).
    """

    stamp_ns: int
    voltage_V: float
    current_A: float
    charge_consumed_Ah: float
    percentage: float
    temperature_C: float
    cell_voltage_V: tuple[float, ...]


@dataclass(frozen=True, slots=True)
class EscSample:
    """Telemetry of the four ESCs at ``stamp_ns``, index k-1 = Borea rotor k.

    Attributes
    ----------
    rpm : (4,) mechanical rotor speed, rev/min (rad/s = rpm · 2π/60).
    voltage_V, current_A, temperature_C : (4,) per ESC.
    count : telemetry packets received by the flight board from ESC 1 (wraps at 65535).
    """

    stamp_ns: int
    rpm: Vec
    voltage_V: Vec
    current_A: Vec
    temperature_C: Vec
    count: int


@dataclass(frozen=True, slots=True)
class BoardOutputSample:
    """What the flight board applies to the ESCs at ``stamp_ns`` (ACTUATOR_OUTPUT_STATUS #375).

    Attributes
    ----------
    normalized : (4,) applied ESC commands V_k / V_max in [0, 1], index k-1 = Borea rotor k (eq. 6).
    fallback : the board flies its own fallback (command loss): these are not the GNC's commands.
    """

    stamp_ns: int
    normalized: Vec
    fallback: bool
