"""Bridge samples → ROS messages: ``sensor_msgs/BatteryState``, ``borea_msgs/EscTelemetry`` and
``borea_msgs/BoardOutputs``.

The sensor samples (Imu, NavSatFix, Range, MagneticField) go through :mod:`borea_ros.convert`, like
the simulator's; only the hardware-only samples of :mod:`.samples` are converted here.
"""

from __future__ import annotations

import math

from borea_msgs_schema.cdr import header
from borea_msgs_schema.idl.borea_msgs import BoardOutputs, EscTelemetry
from borea_msgs_schema.idl.sensor_msgs import BatteryState
from borea_msgs_schema.topics import FRAME_BODY

from .samples import BatteryStateSample, BoardOutputSample, EscSample

__all__ = ["battery_to_msg", "board_outputs_to_msg", "esc_to_msg"]

_NAN = math.nan


def battery_to_msg(s: BatteryStateSample) -> BatteryState:
    """BatteryStateSample → BatteryState (REP: current negative while discharging; NaN = unknown).

    ``charge_consumed_Ah`` has no BatteryState field (``charge`` is the *remaining* charge), so
    ``charge``/``capacity`` are NaN; ``present`` is true since the board reports the pack.
    """
    return BatteryState(
        header=header(s.stamp_ns, FRAME_BODY), voltage=s.voltage_V, temperature=s.temperature_C,
        current=-s.current_A, charge=_NAN, capacity=_NAN, design_capacity=_NAN, percentage=s.percentage,
        power_supply_status=BatteryState.POWER_SUPPLY_STATUS_UNKNOWN,
        power_supply_health=BatteryState.POWER_SUPPLY_HEALTH_UNKNOWN,
        power_supply_technology=BatteryState.POWER_SUPPLY_TECHNOLOGY_UNKNOWN, present=True,
        cell_voltage=[float(v) for v in s.cell_voltage_V], cell_temperature=[])


def esc_to_msg(s: EscSample) -> EscTelemetry:
    """EscSample → EscTelemetry (rpm, V, A, °C per rotor, rotor 1 first; the telemetry counter)."""
    return EscTelemetry(header=header(s.stamp_ns, FRAME_BODY), rpm=[float(v) for v in s.rpm],
                        voltage_v=[float(v) for v in s.voltage_V], current_a=[float(v) for v in s.current_A],
                        temperature_c=[float(v) for v in s.temperature_C], count=int(s.count) % 2**32)


def board_outputs_to_msg(s: BoardOutputSample) -> BoardOutputs:
    """BoardOutputSample → BoardOutputs (applied V/V_max per rotor, rotor 1 first; the board's mode)."""
    mode = BoardOutputs.MODE_FALLBACK if s.fallback else BoardOutputs.MODE_COMMANDED
    return BoardOutputs(header=header(s.stamp_ns, FRAME_BODY), normalized=[float(v) for v in s.normalized],
                        mode=mode)
