"""Sensor grades: named overrides of ``config/sensors.yaml`` (``config/sensor_grades.yaml``).

A grade is a mapping ``section -> {key: value}`` applied on top of ``sensors.yaml`` before the
sensor parameters are built. ``rtk`` is the empty override (``sensors.yaml`` as is), ``gnss`` a
standard single-frequency receiver, ``paper`` the paper's section-7 assumptions (docs/sensors.md,
"Sensor grades"). Loaded strictly: an unknown grade, section or key is a one-line
:class:`~borea_sim.config.ConfigError`.
"""

from __future__ import annotations

import dataclasses
import typing
from pathlib import Path
from typing import Any

from borea_sim.config import ConfigError, config_dir, load_dataclass, load_yaml

__all__ = ["DEFAULT_GRADE", "SENSOR_GRADES", "apply_grade", "grade_names", "load_graded_sensors"]

#: The grades every installation provides (``config/sensor_grades.yaml`` must define exactly these).
SENSOR_GRADES = ("rtk", "gnss", "paper")
DEFAULT_GRADE = "rtk"


def _grades(path: Path) -> dict[str, Any]:
    data = load_yaml(path)
    names = tuple(data)
    if set(names) != set(SENSOR_GRADES):
        extra = sorted(set(names) - set(SENSOR_GRADES))
        missing = sorted(set(SENSOR_GRADES) - set(names))
        what = f"unknown grade '{extra[0]}'" if extra else f"missing grade '{missing[0]}'"
        raise ConfigError(f"{path}: {what} (grades: {', '.join(SENSOR_GRADES)})")
    return data


def grade_names() -> tuple[str, ...]:
    """The sensor grade names, in their canonical order."""
    return SENSOR_GRADES


def apply_grade(sensors: dict[str, Any], overrides: Any, where: str) -> dict[str, Any]:
    """``sensors`` (the sensors.yaml mapping) with ``overrides`` applied; strict on sections and keys."""
    from borea_sim.sensors.suite import SensorParams

    if overrides is None:
        overrides = {}
    if not isinstance(overrides, dict):
        raise ConfigError(f"{where}: expected a mapping of sensor sections, got {type(overrides).__name__}")
    sections = typing.get_type_hints(SensorParams)
    out = {k: dict(v) if isinstance(v, dict) else v for k, v in sensors.items()}
    for section, keys in overrides.items():
        if section not in sections:
            raise ConfigError(f"{where}: unknown section '{section}' (allowed: {', '.join(sections)})")
        if not isinstance(keys, dict):
            raise ConfigError(f"{where}.{section}: expected a mapping, got {type(keys).__name__}")
        out[section] = _merge(out.get(section, {}), keys, sections[section], f"{where}.{section}")
    return out


def _merge(base: dict[str, Any], keys: dict[str, Any], cls: type, where: str) -> dict[str, Any]:
    """``base`` with the keys of ``keys`` replaced; a mapping for a nested parameter class (the IMU's
    ``accel`` / ``gyro``) overrides key by key too. Strict: every key must be a field of ``cls``."""
    hints = typing.get_type_hints(cls)
    out = dict(base)
    for key, value in keys.items():
        if key not in {f.name for f in dataclasses.fields(cls)}:
            raise ConfigError(f"{where}: unknown key '{key}'")
        sub = hints[key]
        if dataclasses.is_dataclass(sub) and isinstance(value, dict) and isinstance(base.get(key), dict):
            value = _merge(base[key], value, sub, f"{where}.{key}")
        out[key] = value
    return out


def load_graded_sensors(grade: str = DEFAULT_GRADE, sensors_path: str | Path | None = None,
                        grades_path: str | Path | None = None) -> Any:
    """:class:`~borea_sim.sensors.suite.SensorParams` of ``grade``.

    ``sensors_path`` defaults to ``config/sensors.yaml``, ``grades_path`` to ``config/sensor_grades.yaml``.

    Raises
    ------
    ConfigError
        Unknown grade (one line naming the grades), or any error of either file.
    """
    from borea_sim.sensors.suite import SensorParams

    if grade not in SENSOR_GRADES:
        raise ConfigError(f"unknown sensor grade '{grade}' (grades: {', '.join(SENSOR_GRADES)})")
    sp = Path(sensors_path) if sensors_path is not None else config_dir() / "sensors.yaml"
    gp = Path(grades_path) if grades_path is not None else config_dir() / "sensor_grades.yaml"
    overrides = _grades(gp)[grade]
    data = apply_grade(load_yaml(sp), overrides, f"{gp}: {grade}")
    where = str(sp) if not overrides else f"{sp} + {gp}: {grade}"
    return load_dataclass(SensorParams, data, where)
