"""Strict YAML → frozen-dataclass loading.

Every number of the product lives in ``config/*.yaml`` with its source in a comment. This module turns
those mappings into frozen parameter dataclasses and refuses anything a typo could produce: unknown
keys, missing keys, wrong types, NaN/inf, and values outside the range a field declares through
:func:`spec`. Errors are :class:`ConfigError` (a ``ValueError``) whose message is one line naming
the file and the dotted key, so the CLI can print it and exit 2 without a traceback.
"""

from __future__ import annotations

import dataclasses
import enum
import math
import types
import typing
from collections.abc import Mapping
from pathlib import Path
from typing import Any, TypeVar

import yaml

__all__ = ["ConfigError", "config_dir", "config_file", "load_dataclass", "load_yaml", "spec"]

T = TypeVar("T")


class ConfigError(ValueError):
    """A configuration file or value is unusable; the message is one line."""


#: Where an installed copy keeps the config folder, under its prefix (a venv for ``pip install .``,
#: ``install/borea_ros`` for ``colcon build``): the ament share folder of the ``borea_ros`` package.
INSTALLED_CONFIG = Path("share") / "borea_ros" / "config"


def config_dir() -> Path:
    """The ``config/`` folder, the default home of every YAML file.

    A source checkout (or an editable install) uses the repository's ``config/``. A non-editable install
    (``pip install .``, ``colcon build``) ships the same files as data under its prefix,
    ``<prefix>/share/borea_ros/config`` (:data:`INSTALLED_CONFIG`), found from this module's location
    (``<prefix>/lib/python3.X/site-packages/borea_sim/config.py``), else from ``sys.prefix``.
    """
    import sys

    here = Path(__file__).resolve().parent
    repo = here.parent / "config"
    if (repo / "vehicle.yaml").is_file():
        return repo
    for prefix in (here.parents[3] if len(here.parents) > 3 else here, Path(sys.prefix)):
        installed = prefix / INSTALLED_CONFIG
        if (installed / "vehicle.yaml").is_file():
            return installed
    return repo  # nothing installed: the loaders name the missing file


def config_file(name: str, directory: str | Path | None) -> Path | None:
    """The file ``name`` of a ``--config`` directory, or None for the default (:func:`config_dir`)."""
    return Path(directory) / name if directory is not None else None


def spec(*, ge: float | None = None, gt: float | None = None, le: float | None = None,
         lt: float | None = None, default: Any = dataclasses.MISSING) -> Any:
    """A dataclass field with a range checked at load time (and by :func:`check_ranges`)."""
    meta = {"ge": ge, "gt": gt, "le": le, "lt": lt}
    if default is dataclasses.MISSING:
        return dataclasses.field(metadata=meta)
    if isinstance(default, list | dict):
        raise TypeError("mutable default")
    return dataclasses.field(default=default, metadata=meta)


#: libyaml's parser when PyYAML has it: ~10× faster (config loading was ~5 % of a campaign run and of
#: ``borea sim``'s start-up); the constructor is the same ``SafeConstructor``, so the data are the same
#: (``tests/test_fast_paths.py`` checks every file of ``config/``).
_FAST_LOADER = getattr(yaml, "CSafeLoader", None)


def _parse_yaml(text: str, loader: type | None = None) -> Any:
    """``yaml.safe_load(text)``, parsed by libyaml if available. Malformed input is parsed again by the
    pure-Python parser, so the error (and its line/column) is the one ``safe_load`` reports. ``loader``:
    a ``yaml.SafeLoader`` subclass instead (e.g. ``borea_ros.params.RosParamsLoader``)."""
    if loader is not None:
        return yaml.load(text, Loader=loader)
    if _FAST_LOADER is not None:
        try:
            return yaml.load(text, Loader=_FAST_LOADER)  # a safe loader (SafeConstructor)
        except yaml.YAMLError:
            pass
    return yaml.safe_load(text)


def load_yaml(path: str | Path, loader: type | None = None) -> dict[str, Any]:
    """Read one YAML mapping, raising :class:`ConfigError` with a one-line reason (``loader``: a
    ``yaml.SafeLoader`` subclass to parse with, default ``safe_load``'s)."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ConfigError(f"{p}: file not found") from None
    except OSError as exc:
        raise ConfigError(f"{p}: cannot read ({exc.strerror})") from None
    try:
        data = _parse_yaml(text, loader)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        problem = getattr(exc, "problem", None) or "invalid YAML"
        raise ConfigError(f"{p}: malformed YAML{where}: {problem}") from None
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError(f"{p}: expected a mapping at top level, got {type(data).__name__}")
    return data


def _check_number(value: float, f: dataclasses.Field, where: str) -> None:
    if not math.isfinite(value):
        raise ConfigError(f"{where}: must be a finite number, got {value!r}")
    m = f.metadata
    if m.get("ge") is not None and not value >= m["ge"]:
        raise ConfigError(f"{where}: must be >= {m['ge']}, got {value!r}")
    if m.get("gt") is not None and not value > m["gt"]:
        raise ConfigError(f"{where}: must be > {m['gt']}, got {value!r}")
    if m.get("le") is not None and not value <= m["le"]:
        raise ConfigError(f"{where}: must be <= {m['le']}, got {value!r}")
    if m.get("lt") is not None and not value < m["lt"]:
        raise ConfigError(f"{where}: must be < {m['lt']}, got {value!r}")


def _convert(tp: Any, value: Any, f: dataclasses.Field | None, where: str) -> Any:
    origin = typing.get_origin(tp)
    if origin in (typing.Union, types.UnionType):
        args = typing.get_args(tp)
        if value is None and type(None) in args:
            return None
        errors = []
        for a in args:
            if a is type(None):
                continue
            try:
                return _convert(a, value, f, where)
            except ConfigError as exc:
                errors.append(str(exc))
        raise ConfigError(errors[0] if errors else f"{where}: unexpected value {value!r}")
    if typing.get_origin(tp) is typing.Literal:
        allowed = typing.get_args(tp)
        if value not in allowed:
            raise ConfigError(f"{where}: must be one of {list(allowed)}, got {value!r}")
        return value
    if isinstance(tp, type) and issubclass(tp, enum.Enum):  # spelled as the lower-case member name
        names = [m.name.lower() for m in tp]
        if not isinstance(value, str) or value.lower() not in names:
            raise ConfigError(f"{where}: must be one of {names}, got {value!r}")
        return tp[value.upper()]
    if dataclasses.is_dataclass(tp):
        if not isinstance(value, Mapping):
            raise ConfigError(f"{where}: expected a mapping, got {type(value).__name__}")
        return load_dataclass(tp, value, where)
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ConfigError(f"{where}: expected a number, got {value!r}")
        value = float(value)
        if f is not None:
            _check_number(value, f, where)
        return value
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{where}: expected an integer, got {value!r}")
        if f is not None:
            _check_number(float(value), f, where)
        return value
    if tp is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{where}: expected true/false, got {value!r}")
        return value
    if tp is str:
        if not isinstance(value, str):
            raise ConfigError(f"{where}: expected a string, got {value!r}")
        return value
    if origin is tuple:
        args = typing.get_args(tp)
        if not isinstance(value, list | tuple):
            raise ConfigError(f"{where}: expected a list, got {type(value).__name__}")
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_convert(args[0], v, f, f"{where}[{i}]") for i, v in enumerate(value))
        if len(value) != len(args):
            raise ConfigError(f"{where}: expected {len(args)} items, got {len(value)}")
        return tuple(_convert(a, v, f, f"{where}[{i}]") for i, (a, v) in enumerate(zip(args, value)))
    if origin is dict or tp is dict:
        if not isinstance(value, Mapping):
            raise ConfigError(f"{where}: expected a mapping, got {type(value).__name__}")
        return dict(value)
    if tp is Any:
        return value
    raise ConfigError(f"{where}: unsupported field type {tp!r}")


def load_dataclass(cls: type[T], data: Mapping[str, Any], where: str = "") -> T:
    """Build ``cls`` from ``data``; unknown keys, missing keys and bad values raise ConfigError.

    Parameters
    ----------
    cls : dataclass type
        Target parameter class; nested dataclass fields are built recursively.
    data : mapping
        Usually one section of a YAML file.
    where : str
        Prefix for error messages, e.g. ``"config/vehicle.yaml: rotor"``.

    Raises
    ------
    ConfigError
        One line naming the key and the expected vs actual value.
    """
    if not isinstance(data, Mapping):
        raise ConfigError(f"{where}: expected a mapping, got {type(data).__name__}")
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}  # type: ignore[arg-type]
    unknown = sorted(set(data) - set(fields))
    if unknown:
        raise ConfigError(f"{where}: unknown key '{unknown[0]}' (allowed: {', '.join(sorted(fields))})")
    kwargs: dict[str, Any] = {}
    for name, f in fields.items():
        key_where = f"{where}.{name}" if where else name
        if name not in data:
            if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
                raise ConfigError(f"{key_where}: missing required key")
            continue
        kwargs[name] = _convert(hints[name], data[name], f, key_where)
    try:
        return cls(**kwargs)
    except ConfigError:
        raise
    except (ValueError, TypeError) as exc:
        raise ConfigError(f"{where}: {exc}") from None


def load_config(cls: type[T], file_name: str, path: str | Path | None = None) -> T:
    """Load ``cls`` from the YAML file ``path`` (default: ``file_name`` in :func:`config_dir`).

    The one typed loader of the ``config/*.yaml`` files (gnc, board, environment, vehicle, sensors,
    site, realtime, mavlink); a bad file raises a one-line :class:`ConfigError` naming file and key.
    """
    p = Path(path) if path is not None else config_dir() / file_name
    return load_dataclass(cls, load_yaml(p), str(p))
