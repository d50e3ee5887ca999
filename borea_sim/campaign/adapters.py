"""The controller and sensor-grade names a campaign selects, and how a run builds them.

A campaign selects a controller (``emc`` | ``pid``, :data:`borea_sim.control.base.CONTROL_LAWS`) through
``build_stack(cfg, controller)`` and a sensor grade (``rtk`` | ``gnss`` | ``paper``,
``config/sensor_grades.yaml``) through ``load_sim_config(..., sensor_grade=...)``. A name neither knows is
*unavailable*: its rows are written with ``status = unavailable`` and the reason, instead of failing the
campaign or silently flying something else. Any other configuration error is a run error.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from borea_sim.control.base import CONTROL_LAWS
from borea_sim.sensors.grades import SENSOR_GRADES

__all__ = ["CONTROLLERS", "SENSOR_GRADES", "Unavailable", "build_stack_for", "load_grade_config",
           "navigation_starts_from_measurements"]

CONTROLLERS = tuple(CONTROL_LAWS)


class Unavailable(Exception):
    """This controller or sensor grade name is not one the code base provides."""


def build_stack_for(controller: str, cfg: Any) -> Any:
    """The GNC units of ``cfg`` with the ``controller`` law; :class:`Unavailable` for an unknown name."""
    from borea_sim.simulation import build_stack

    if controller not in CONTROL_LAWS:
        raise Unavailable(f"controller '{controller}' is not available (known: {', '.join(CONTROL_LAWS)})")
    return build_stack(cfg, controller)


def load_grade_config(grade: str, config_dir: str | Path | None = None) -> Any:
    """The nominal :class:`~borea_sim.simulation.SimConfig` of a sensor grade."""
    from borea_sim.simulation import load_sim_config

    if grade not in SENSOR_GRADES:
        raise Unavailable(f"sensor grade '{grade}' is not available (known: {', '.join(SENSOR_GRADES)})")
    return load_sim_config(config_dir, sensor_grade=grade)


_START_PROBE: dict[Any, bool] = {}


def navigation_starts_from_measurements(cfg: Any, key: Any) -> bool:
    """Whether navigation initialises its position from the first measurements (a behavioural probe).

    Today's predictors start at the origin O (prior knowledge), so a start elsewhere is flown with a
    wrong initial estimate: campaigns then keep the nominal start and say so in the row. The probe
    flies 0.3 s landed at (4, -3) with ideal sensors and checks the estimate; once navigation starts
    from the first fix, starts are dispersed with no change here. Cached per ``key`` (grade, config).
    """
    if key not in _START_PROBE:
        from borea_sim.mission.scenario import Scenario
        from borea_sim.simulation import run_batch

        probe = Scenario(name="probe", description="start probe", duration_s=0.3, seed=0, setpoints=(),
                         initial_position_m=(4.0, -3.0, 0.0))
        log = run_batch(cfg, probe, ideal_sensors=True).log
        ok = abs(log.column("x_est")[-1] - 4.0) < 0.5 and abs(log.column("y_est")[-1] + 3.0) < 0.5
        _START_PROBE[key] = bool(ok)
    return _START_PROBE[key]
