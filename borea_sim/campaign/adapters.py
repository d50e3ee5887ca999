"""Adapters to the controller and sensor-grade interfaces that other branches provide.

A campaign selects a controller (``emc`` | ``pid``) through ``build_controller(kind, cfg)`` and a
sensor grade (``rtk`` | ``gnss`` | ``paper``) through ``load_sim_config(..., sensor_grade=...)``. Where
this code base does not (yet) provide one of them, the combination is *unavailable*: its rows are
written with ``status = unavailable`` and the reason, instead of failing the campaign or silently
flying something else. Today's EMC controller and the RTK sensor profile are always available.
"""

from __future__ import annotations

import inspect
from pathlib import Path
from typing import Any

__all__ = ["CONTROLLERS", "SENSOR_GRADES", "Unavailable", "build_stack_for", "load_grade_config",
           "navigation_starts_from_measurements"]

CONTROLLERS = ("emc", "pid")
SENSOR_GRADES = ("rtk", "gnss", "paper")


class Unavailable(Exception):
    """This controller or sensor grade is not provided by the installed code."""


def _build_controller_fn() -> Any:
    for module in ("borea_sim.control.base", "borea_sim.control", "borea_sim.simulation"):
        try:
            mod = __import__(module, fromlist=["build_controller"])
        except ImportError:
            continue
        fn = getattr(mod, "build_controller", None)
        if fn is not None:
            return fn
    return None


def build_stack_for(controller: str, cfg: Any) -> Any:
    """The GNC units of ``cfg`` with the ``controller`` kind; :class:`Unavailable` if not provided."""
    from borea_sim import simulation as sim

    fn = _build_controller_fn()
    if fn is not None:
        try:
            control = fn(controller, cfg)
        except (ValueError, KeyError) as exc:
            raise Unavailable(f"controller '{controller}': {exc}") from None
    elif controller == "emc":
        control = sim.build_control(cfg)
    else:
        raise Unavailable(f"controller '{controller}' is not available in this build "
                          f"(no build_controller(kind, cfg) yet)")
    return sim.Stack(sim.build_navigation(cfg), sim.build_guidance(cfg), control)


def load_grade_config(grade: str, config_dir: str | Path | None = None) -> Any:
    """The nominal :class:`~borea_sim.simulation.SimConfig` of a sensor grade."""
    from borea_sim.simulation import load_sim_config

    if "sensor_grade" in inspect.signature(load_sim_config).parameters:
        try:
            return load_sim_config(config_dir, sensor_grade=grade)
        except (ValueError, KeyError) as exc:
            raise Unavailable(f"sensor grade '{grade}': {exc}") from None
    if grade == "rtk":
        return load_sim_config(config_dir)
    raise Unavailable(f"sensor grade '{grade}' is not available in this build "
                      f"(load_sim_config has no sensor_grade yet)")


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
