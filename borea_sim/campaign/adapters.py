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

__all__ = ["CONTROLLERS", "SENSOR_GRADES", "Unavailable", "build_stack_for", "load_grade_config"]

CONTROLLERS = tuple(CONTROL_LAWS)


class Unavailable(Exception):
    """This controller or sensor grade name is not one the code base provides."""


def build_stack_for(controller: str, cfg: Any) -> Any:
    """The GNC units of ``cfg`` with the ``controller`` law; :class:`Unavailable` for an unknown name."""
    from borea_sim.stack import build_stack

    if controller not in CONTROL_LAWS:
        raise Unavailable(f"controller '{controller}' is not available (known: {', '.join(CONTROL_LAWS)})")
    return build_stack(cfg, controller)


#: per worker process: (grade, config dir) -> (the config files' stat signature, the loaded SimConfig)
_LOADED: dict[tuple[str, str], tuple[tuple[tuple[str, int, int], ...], Any]] = {}


def _signature(config_dir: str | Path | None) -> tuple[tuple[str, int, int], ...]:
    """Name, mtime and size of every YAML file a :func:`load_sim_config` reads (changes → reload)."""
    from borea_sim.config import config_dir as default_dir

    d = Path(config_dir) if config_dir is not None else default_dir()
    sig = []
    for name in ("environment.yaml", "sensors.yaml", "sensor_grades.yaml", "gnc.yaml", "vehicle.yaml",
                 "site.yaml"):
        try:
            st = (d / name).stat()
            sig.append((name, st.st_mtime_ns, st.st_size))
        except OSError:
            sig.append((name, -1, -1))
    return tuple(sig)


def load_grade_config(grade: str, config_dir: str | Path | None = None) -> Any:
    """The nominal :class:`~borea_sim.sim_config.SimConfig` of a sensor grade.

    Loaded once per worker process and grade (a campaign run used to spend ~5 % of its time parsing
    the same YAML files again); reloaded when a file's mtime or size changes. The config is frozen and
    every run derives its dispersed copy with ``dataclasses.replace``, so sharing it is safe.
    """
    from borea_sim.sim_config import load_sim_config

    if grade not in SENSOR_GRADES:
        raise Unavailable(f"sensor grade '{grade}' is not available (known: {', '.join(SENSOR_GRADES)})")
    key = (grade, str(config_dir))
    sig = _signature(config_dir)
    hit = _LOADED.get(key)
    if hit is not None and hit[0] == sig:
        return hit[1]
    cfg = load_sim_config(config_dir, sensor_grade=grade)
    _LOADED[key] = (sig, cfg)
    return cfg
