"""Monte Carlo dispersions: a YAML of distributions, a reproducible sampler, and the dispersed plant.

``config/dispersions/*.yaml`` lists, under ``parameters:``, the quantities to disperse, each with a
distribution and the ``source`` of its range (required). Parameters not listed keep their nominal
value. Every component is drawn by inverse transform of one uniform variate from its own stream,
``SeedSequence(campaign_seed, spawn_key=(run_index, crc32(name), component))``: a draw depends only on
the campaign seed, the run index and the parameter, so adding a parameter to the file leaves the
others' draws unchanged, and every controller and sensor grade of one run index flies the same drawn
plant, noise and wind (paired comparison). A ``grid:`` section (``config/dispersions/wind_grid.yaml``)
sets some parameters to the points of a full-factorial grid instead: run ``i`` flies point ``i``.

:func:`apply_draw` turns a draw into the *plant-side* configuration (vehicle, environment, sensors)
and the dispersed start; the GNC keeps the nominal configuration (``run_batch(cfg, ..., plant_cfg=)``).
"""

from __future__ import annotations

import dataclasses
import math
import zlib
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from borea_sim.config import ConfigError, load_yaml
from borea_sim.mission.scenario import Scenario

__all__ = ["DISTRIBUTIONS", "PARAMETERS", "START_POSITION_COLUMNS", "Dispersions", "Distribution", "ParamDef",
           "apply_draw", "load_dispersions", "parse_dispersions"]


# ------------------------------------------------------------------------------------- distributions
#: uniform variates are clipped to [U_MIN, 1 - U_MIN] so that no inverse CDF returns an infinity
U_MIN = 2.0**-53
_Z_MIN = -8.2095  # scipy.stats.norm.ppf(2**-53)

@dataclass(frozen=True)
class Distribution:
    """One distribution: ``kind`` and its arguments; :meth:`ppf` maps uniform variates to values."""

    kind: str
    args: tuple[tuple[str, Any], ...]

    def arg(self, name: str) -> Any:
        return dict(self.args)[name]

    def support(self) -> tuple[float, float]:
        """Smallest interval holding every value the distribution can produce."""
        a = dict(self.args)
        k = self.kind
        if k in ("uniform", "truncnormal", "randint"):
            return float(a["low"]), float(a["high"])
        if k == "normal":  # the sampler's u never leaves [U_MIN, 1 - U_MIN]: about mean +- 8.2 std
            return a["mean"] + _Z_MIN * a["std"], a["mean"] - _Z_MIN * a["std"]
        if k == "rayleigh":
            return 0.0, float(a.get("high", a["scale"] * math.sqrt(-2.0 * math.log(U_MIN))))
        if k == "choice":
            return float(min(a["values"])), float(max(a["values"]))
        return float(a["value"]), float(a["value"])  # constant

    def ppf(self, u: np.ndarray) -> np.ndarray:
        """Inverse CDF at ``u`` in [0, 1)."""
        a = dict(self.args)
        k = self.kind
        if k == "uniform":
            return a["low"] + (a["high"] - a["low"]) * u
        if k == "normal":
            from scipy.stats import norm
            return norm.ppf(u, loc=a["mean"], scale=a["std"])
        if k == "truncnormal":
            from scipy.stats import truncnorm
            lo, hi = (a["low"] - a["mean"]) / a["std"], (a["high"] - a["mean"]) / a["std"]
            return truncnorm.ppf(u, lo, hi, loc=a["mean"], scale=a["std"])
        if k == "rayleigh":
            s = a["scale"]
            hi = a.get("high", math.inf)
            f_hi = 1.0 if math.isinf(hi) else 1.0 - math.exp(-0.5 * (hi / s) ** 2)
            return s * np.sqrt(-2.0 * np.log1p(-u * f_hi))
        if k == "randint":
            return np.floor(a["low"] + (a["high"] - a["low"] + 1) * u)
        if k == "choice":
            vals = np.asarray(a["values"], dtype=float)
            return vals[np.minimum((u * len(vals)).astype(int), len(vals) - 1)]
        return np.full_like(u, float(a["value"]))  # constant

    def mean(self) -> float:
        """Exact mean (the sampler test compares sample means with it)."""
        a = dict(self.args)
        k = self.kind
        if k == "uniform":
            return 0.5 * (a["low"] + a["high"])
        if k == "normal":
            return float(a["mean"])
        if k == "truncnormal":
            from scipy.stats import truncnorm
            lo, hi = (a["low"] - a["mean"]) / a["std"], (a["high"] - a["mean"]) / a["std"]
            return float(truncnorm.mean(lo, hi, loc=a["mean"], scale=a["std"]))
        if k == "rayleigh":  # numerically, as the truncated law has no closed form in scipy
            s, hi = a["scale"], a.get("high", math.inf)
            x = np.linspace(0.0, min(hi, 12 * s), 20001)
            pdf = x / s**2 * np.exp(-0.5 * (x / s) ** 2)
            return float(np.trapezoid(x * pdf, x) / np.trapezoid(pdf, x))
        if k == "randint":
            return 0.5 * (a["low"] + a["high"])
        if k == "choice":
            return float(np.mean(a["values"]))
        return float(a["value"])


#: distribution kind -> required arguments (and optional ones after ``|``)
DISTRIBUTIONS: dict[str, tuple[tuple[str, ...], tuple[str, ...]]] = {
    "uniform": (("low", "high"), ()),
    "normal": (("mean", "std"), ()),
    "truncnormal": (("mean", "std", "low", "high"), ()),
    "rayleigh": (("scale",), ("high",)),
    "randint": (("low", "high"), ()),
    "choice": (("values",), ()),
    "constant": (("value",), ()),
}


# ------------------------------------------------------------------------------------- parameters
@dataclass(frozen=True)
class ParamDef:
    """A dispersible quantity: its components, the physical range the support must stay in, its unit."""

    labels: tuple[str, ...]
    gt: float = -math.inf
    lt: float = math.inf
    unit: str = ""
    what: str = ""

    def columns(self, name: str) -> list[str]:
        return [name] if self.labels == ("",) else [f"{name}_{lab}" for lab in self.labels]


_XYZ = ("x", "y", "z")
#: Every parameter :func:`apply_draw` knows, in table order.
PARAMETERS: dict[str, ParamDef] = {
    "mass_kg": ParamDef(("",), gt=0.0, lt=100.0, unit="kg", what="vehicle mass"),
    "inertia_scale": ParamDef(_XYZ, gt=0.0, lt=10.0, what="factor on each principal inertia"),
    "rotor_time_constant_scale": ParamDef(("",), gt=0.0, lt=20.0, what="factor on 1/q of (6)"),
    "thrust_coefficient_scale": ParamDef(("",), gt=0.0, lt=2.0, what="factor on c_f (all rotors)"),
    "torque_coefficient_scale": ParamDef(("",), gt=0.0, lt=2.0, what="factor on c_m (all rotors)"),
    "weak_rotor": ParamDef(("",), gt=0.5, lt=4.5, what="which rotor is weak (1-4)"),
    "weak_rotor_thrust_scale": ParamDef(("",), gt=0.0, lt=1.5, what="thrust factor of the weak rotor"),
    "rotor_misalignment_rad": ParamDef(tuple(f"{k}_{a}" for k in range(1, 5) for a in ("phi", "theta")),
                                       gt=-0.1, lt=0.1, unit="rad", what="thrust-axis misalignment of (2)"),
    "com_offset_m": ParamDef(_XYZ, gt=-0.2, lt=0.2, unit="m", what="CoM offset from the hub centre, B"),
    "wind_speed_m_s": ParamDef(("",), gt=-1e-9, lt=50.0, unit="m/s", what="mean wind speed (horizontal)"),
    "wind_from_deg": ParamDef(("",), gt=-360.0, lt=720.0, unit="deg",
                              what="direction the mean wind blows from, clockwise from north"),
    "turbulence_w20_m_s": ParamDef(("",), gt=-1e-9, lt=40.0, unit="m/s", what="MIL-F-8785C W20"),
    "turbulence_w20_per_wind_speed": ParamDef(("",), gt=-1e-9, lt=5.0,
                                              what="MIL-F-8785C W20 (20 ft wind) / drawn mean wind"),
    "gust_amplitude_m_s": ParamDef(("",), gt=-50.0, lt=50.0, unit="m/s", what="1-cos gust peak"),
    "gust_from_deg": ParamDef(("",), gt=-360.0, lt=720.0, unit="deg", what="gust direction (from)"),
    "gust_start_s": ParamDef(("",), gt=-1e-9, lt=1e6, unit="s", what="gust start time"),
    "gust_duration_s": ParamDef(("",), gt=0.0, lt=1e3, unit="s", what="gust length"),
    "noise_seed": ParamDef(("",), gt=-1.0, lt=2.0**63, what="seed of sensor noise and turbulence"),
    "accel_bias_m_s2": ParamDef(_XYZ, gt=-10.0, lt=10.0, unit="m/s^2", what="accelerometer turn-on bias"),
    "gyro_bias_rad_s": ParamDef(_XYZ, gt=-1.0, lt=1.0, unit="rad/s", what="gyro turn-on bias"),
    "initial_position_m": ParamDef(("x", "y"), gt=-100.0, lt=100.0, unit="m", what="start in L (landed)"),
    "initial_yaw_deg": ParamDef(("",), gt=-180.000001, lt=180.000001, unit="deg", what="start heading"),
    # the drag model (rotor drag k and body C_d A, config/vehicle.yaml aerodynamics): the plant's only
    "rotor_drag_rate_scale": ParamDef(("",), gt=0.0, lt=5.0, what="factor on the rotor drag c_w (k)"),
    "parasitic_drag_area_scale": ParamDef(("",), gt=0.0, lt=5.0, what="factor on the body C_d A (3 axes)"),
    "motor_gain_scale": ParamDef(("",), gt=0.0, lt=2.0, what="factor on the motor gain b of (6)"),
    "battery_open_circuit_V": ParamDef(("",), gt=0.0, lt=100.0, unit="V",
                                       what="pack open-circuit voltage (the ESC's full-duty voltage)"),
    "battery_internal_resistance_ohm": ParamDef(("",), gt=-1e-12, lt=1.0, unit="ohm",
                                                what="pack internal resistance (sag under load)"),
    "gnss_accuracy_scale": ParamDef(("",), gt=0.0, lt=20.0,
                                    what="factor on the receiver's CEP (its reported accuracy follows)"),
    "gnss_correlation_time_scale": ParamDef(("",), gt=0.0, lt=20.0,
                                            what="factor on the GNSS error correlation time"),
}
_INTEGER = {"weak_rotor", "noise_seed"}
#: the columns of the dispersed start position (applied only where navigation starts from a fix)
START_POSITION_COLUMNS = ("initial_position_m_x", "initial_position_m_y")


@dataclass(frozen=True)
class Dispersions:
    """The parsed dispersion file: parameter name -> (distribution, source), in file order, and the
    optional full-factorial ``grid`` (name -> values; run ``i`` flies grid point ``i``, the last name
    varying fastest, with the ``parameters`` drawn as usual)."""

    path: str
    items: tuple[tuple[str, Distribution, str], ...]
    grid: tuple[tuple[str, tuple[float, ...]], ...] = ()

    @property
    def grid_size(self) -> int:
        """Points of the grid (0 without one)."""
        return math.prod(len(v) for _, v in self.grid) if self.grid else 0

    def columns(self) -> list[str]:
        """Table columns of the drawn values, in :data:`PARAMETERS` order."""
        names = {n for n, _, _ in self.items} | {n for n, _ in self.grid}
        return [c for n, d in PARAMETERS.items() if n in names for c in d.columns(n)]

    def sample(self, campaign_seed: int, run_index: int) -> dict[str, float]:
        """The draw of one run: ``{column: value}`` (a pure function of seed, index and the file)."""
        out: dict[str, float] = {}
        by_name = {n: dist for n, dist, _ in self.items}
        point: dict[str, float] = {}
        rest = run_index
        for name, values in reversed(self.grid):
            point[name] = values[rest % len(values)]
            rest //= len(values)
        for name, pdef in PARAMETERS.items():
            if name in point:
                out[name] = int(point[name]) if name in _INTEGER else float(point[name])
                continue
            if name not in by_name:
                continue
            cols = pdef.columns(name)
            u = np.empty(len(cols))
            for j in range(len(cols)):
                key = (run_index, zlib.crc32(name.encode()), j)
                ss = np.random.SeedSequence(campaign_seed, spawn_key=key)
                u[j] = min(max(np.random.default_rng(ss).random(), U_MIN), 1.0 - U_MIN)
            vals = by_name[name].ppf(u)
            for c, v in zip(cols, vals):
                out[c] = int(v) if name in _INTEGER else float(v)
        return out


def _number(v: Any, where: str) -> float:
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
        raise ConfigError(f"{where}: expected a finite number, got {v!r}")
    return float(v)


def _parse_distribution(name: str, entry: Any, where: str) -> tuple[Distribution, str]:
    if not isinstance(entry, Mapping):
        raise ConfigError(f"{where}: expected a mapping with 'dist', its arguments and 'source'")
    kind = entry.get("dist")
    if kind not in DISTRIBUTIONS:
        raise ConfigError(f"{where}.dist: unknown distribution {kind!r} "
                          f"(choose from {', '.join(DISTRIBUTIONS)})")
    required, optional = DISTRIBUTIONS[kind]
    allowed = {"dist", "source", *required, *optional}
    unknown = sorted(set(entry) - allowed)
    if unknown:
        raise ConfigError(f"{where}: unknown key '{unknown[0]}' for a {kind} distribution "
                          f"(allowed: {', '.join(sorted(allowed))})")
    source = entry.get("source")
    if not isinstance(source, str) or not source.strip():
        raise ConfigError(f"{where}.source: every range must name its source (a non-empty string)")
    args: dict[str, Any] = {}
    for key in (*required, *optional):
        if key not in entry:
            if key in required:
                raise ConfigError(f"{where}: missing '{key}' for a {kind} distribution")
            continue
        if key == "values":
            vals = entry[key]
            if not isinstance(vals, list) or not vals:
                raise ConfigError(f"{where}.values: expected a non-empty list")
            args[key] = tuple(_number(v, f"{where}.values") for v in vals)
        else:
            args[key] = _number(entry[key], f"{where}.{key}")
    if "low" in args and "high" in args and not args["low"] <= args["high"]:
        raise ConfigError(f"{where}: low must be <= high, got {args['low']} > {args['high']}")
    for key in ("std", "scale"):
        if key in args and not args[key] > 0.0:
            raise ConfigError(f"{where}.{key}: must be > 0, got {args[key]}")
    if kind == "randint" and not (args["low"].is_integer() and args["high"].is_integer()):
        raise ConfigError(f"{where}: randint bounds must be integers")
    dist = Distribution(kind, tuple(args.items()))
    pdef = PARAMETERS[name]
    lo, hi = dist.support()
    if not (lo > pdef.gt and hi < pdef.lt):
        span = f"[{lo:g}, {hi:g}]"
        bound = f"({pdef.gt:g}, {pdef.lt:g})"
        raise ConfigError(f"{where}: a {kind} distribution spans {span}, outside the range {bound} of "
                          f"{pdef.what or name}{' (' + pdef.unit + ')' if pdef.unit else ''}")
    if name in _INTEGER and kind not in ("randint", "choice", "constant"):
        raise ConfigError(f"{where}: {name} is an integer: use randint, choice or constant")
    return dist, source


def _parse_grid(grid: Any, params: Mapping[str, Any], path: str) -> tuple[tuple[str, tuple[float, ...]], ...]:
    if not isinstance(grid, Mapping) or not grid:
        raise ConfigError(f"{path}: grid: expected a mapping of parameter name -> list of values")
    out = []
    for name, values in grid.items():
        where = f"{path}: grid.{name}"
        if name not in PARAMETERS or PARAMETERS[name].labels != ("",):
            scalar = [n for n, d in PARAMETERS.items() if d.labels == ("",)]
            raise ConfigError(f"{where}: not a one-value parameter (known: {', '.join(scalar)})")
        if name in params:
            raise ConfigError(f"{where}: also under parameters: keep one")
        if not isinstance(values, list) or not values:
            raise ConfigError(f"{where}: expected a non-empty list of values")
        vals = tuple(_number(v, where) for v in values)
        pdef = PARAMETERS[name]
        bad = [v for v in vals if not pdef.gt < v < pdef.lt or (name in _INTEGER and not v.is_integer())]
        if bad:
            raise ConfigError(f"{where}: {bad[0]:g} is outside the range ({pdef.gt:g}, {pdef.lt:g}) of "
                              f"{pdef.what or name}" + (" or not an integer" if name in _INTEGER else ""))
        out.append((name, vals))
    return tuple(out)


def parse_dispersions(data: Mapping[str, Any], path: str = "<dispersions>") -> Dispersions:
    """Validate a dispersion mapping (the YAML document); :class:`ConfigError` with one line on error."""
    unknown = sorted(set(data) - {"parameters", "grid"})
    if unknown:
        raise ConfigError(f"{path}: unknown key '{unknown[0]}' (allowed: parameters, grid)")
    params = data.get("parameters", {} if "grid" in data else None)
    if not isinstance(params, Mapping):
        raise ConfigError(f"{path}: expected a 'parameters:' mapping of name -> distribution")
    items = []
    for name, entry in params.items():
        if name not in PARAMETERS:
            raise ConfigError(f"{path}: parameters: unknown parameter '{name}' "
                              f"(known: {', '.join(PARAMETERS)})")
        dist, source = _parse_distribution(name, entry, f"{path}: parameters.{name}")
        items.append((name, dist, source))
    if "turbulence_w20_m_s" in params and "turbulence_w20_per_wind_speed" in params:
        raise ConfigError(f"{path}: parameters: turbulence_w20_m_s and turbulence_w20_per_wind_speed both "
                          "set the turbulence intensity: keep one")
    grid = _parse_grid(data["grid"], params, path) if "grid" in data else ()
    return Dispersions(path, tuple(items), grid)


def load_dispersions(path: str | Path) -> Dispersions:
    """Load and validate ``path``; :class:`ConfigError` (one line) on any problem."""
    return parse_dispersions(load_yaml(path), str(path))


# ------------------------------------------------------------------------------------- application
def _wind_vector(speed: float, from_deg: float) -> tuple[float, float, float]:
    """Meteorological convention: blowing *from* ``from_deg`` clockwise from north → velocity in ENU."""
    a = math.radians(from_deg)
    return (-speed * math.sin(a), -speed * math.cos(a), 0.0)


def apply_draw(draw: Mapping[str, float], cfg: Any, scenario: Scenario) -> tuple[Any, Scenario, int | None]:
    """The plant-side configuration, the scenario with the dispersed start, and the noise seed.

    ``cfg`` is the nominal :class:`~borea_sim.sim_config.SimConfig`; the returned copy differs only
    in ``vehicle``, ``environment`` and ``sensors`` (what the plant and the sensors are). Returns
    ``noise_seed = None`` when the draw does not set one (the scenario's seed is then used).
    """
    rep = dataclasses.replace
    d = dict(draw)
    veh = cfg.vehicle
    rotor = veh.rotor
    # --- vehicle
    vkw: dict[str, Any] = {}
    if "mass_kg" in d:
        vkw["mass_kg"] = d["mass_kg"]
    if "inertia_scale_x" in d:
        vkw["inertia_kg_m2"] = tuple(j * d[f"inertia_scale_{a}"] for j, a in zip(veh.inertia_kg_m2, _XYZ))
    rkw: dict[str, Any] = {}
    c_f, c_m = rotor.c_f, rotor.c_m
    if "thrust_coefficient_scale" in d:
        c_f = rotor.c_f * d["thrust_coefficient_scale"]
    if "torque_coefficient_scale" in d:
        c_m = rotor.c_m * d["torque_coefficient_scale"]
    if c_f != rotor.c_f or c_m != rotor.c_m:
        rkw.update(c_f=c_f, c_m=c_m, kappa_m=c_m / c_f)
    if "rotor_time_constant_scale" in d:
        rkw["q_per_s"] = rotor.q_per_s / d["rotor_time_constant_scale"]
    if "rotor_drag_rate_scale" in d:
        rkw["drag_coeff"] = rotor.drag_coeff * d["rotor_drag_rate_scale"]
    b, v_max = rotor.b_rad_per_s_per_V, rotor.v_max_V
    if "motor_gain_scale" in d:
        b = rotor.b_rad_per_s_per_V * d["motor_gain_scale"]
    if "battery_open_circuit_V" in d:  # the ESC's full duty connects the motor to the pack
        v_max = d["battery_open_circuit_V"]
    if b != rotor.b_rad_per_s_per_V or v_max != rotor.v_max_V:
        rkw.update(b_rad_per_s_per_V=b, v_max_V=v_max, omega_max_rad_s=b * v_max)
    if "battery_internal_resistance_ohm" in d:
        vkw["battery_resistance_ohm"] = d["battery_internal_resistance_ohm"]
    if "parasitic_drag_area_scale" in d:
        vkw["parasitic_drag_area_m2"] = tuple(a * d["parasitic_drag_area_scale"]
                                              for a in veh.parasitic_drag_area_m2)
    if rkw:
        vkw["rotor"] = rep(rotor, **rkw)
    if "weak_rotor" in d or "weak_rotor_thrust_scale" in d:
        k = int(d.get("weak_rotor", 1)) - 1
        scale = [1.0, 1.0, 1.0, 1.0]
        scale[k] = d.get("weak_rotor_thrust_scale", 1.0)
        vkw["rotor_thrust_scale"] = tuple(scale)
    if "rotor_misalignment_rad_1_phi" in d:
        vkw["rotor_misalignment_rad"] = tuple(
            (d[f"rotor_misalignment_rad_{k}_phi"], d[f"rotor_misalignment_rad_{k}_theta"])
            for k in range(1, 5))
    if "com_offset_m_x" in d:
        vkw["com_offset_B_m"] = tuple(d[f"com_offset_m_{a}"] for a in _XYZ)
    vehicle = rep(veh, **vkw) if vkw else veh
    # --- environment
    env = cfg.environment
    wind = env.wind
    wkw: dict[str, Any] = {}
    if "wind_speed_m_s" in d or "wind_from_deg" in d:
        mean = _wind_vector(d.get("wind_speed_m_s", math.hypot(*wind.mean_L_m_s[:2])),
                            d.get("wind_from_deg", 0.0))
        wkw.update(enabled=True, mean_L_m_s=mean)
    w20 = d.get("turbulence_w20_m_s")
    if "turbulence_w20_per_wind_speed" in d:  # W20 is the wind at 20 ft: tied to the drawn mean wind
        w20 = d["turbulence_w20_per_wind_speed"] * d.get("wind_speed_m_s", math.hypot(*wind.mean_L_m_s[:2]))
    if w20 is not None:
        turb = rep(wind.turbulence, enabled=True, w20_m_s=min(w20, 40.0))
        wkw.update(enabled=True, turbulence=turb)
    gust_keys = ("gust_amplitude_m_s", "gust_from_deg", "gust_start_s", "gust_duration_s")
    if any(k in d for k in gust_keys):  # one gust replaces the nominal ones; unset keys from the first
        from borea_sim.plant.wind import GustParams

        g0 = wind.gusts[0] if wind.gusts else GustParams(start_s=0.0, duration_s=1.0,
                                                           amplitude_L_m_s=(0.0, 0.0, 0.0))
        amp = d.get("gust_amplitude_m_s", math.hypot(*g0.amplitude_L_m_s[:2]))
        gust = GustParams(start_s=d.get("gust_start_s", g0.start_s),
                          duration_s=d.get("gust_duration_s", g0.duration_s),
                          amplitude_L_m_s=_wind_vector(amp, d.get("gust_from_deg", 0.0)))
        wkw.update(enabled=True, gusts=(gust,))
    environment = rep(env, wind=rep(wind, **wkw)) if wkw else env
    # --- sensors
    sensors = cfg.sensors
    ikw: dict[str, Any] = {}
    imu = sensors.imu
    if "accel_bias_m_s2_x" in d:
        ikw["accel"] = rep(imu.accel, turn_on_bias=tuple(d[f"accel_bias_m_s2_{a}"] for a in _XYZ))
    if "gyro_bias_rad_s_x" in d:
        ikw["gyro"] = rep(imu.gyro, turn_on_bias=tuple(d[f"gyro_bias_rad_s_{a}"] for a in _XYZ))
    if ikw:
        sensors = rep(sensors, imu=rep(sensors.imu, **ikw))
    gps = sensors.gps
    gkw: dict[str, Any] = {}
    if "gnss_accuracy_scale" in d:  # the whole error budget scales: CEP, its ppm term, the white part
        k = d["gnss_accuracy_scale"]
        gkw.update(horizontal_cep_m=gps.horizontal_cep_m * k, horizontal_cep_ppm=gps.horizontal_cep_ppm * k,
                   white_std_m=gps.white_std_m * k)
    if "gnss_correlation_time_scale" in d:
        gkw["correlation_time_s"] = gps.correlation_time_s * d["gnss_correlation_time_scale"]
    if gkw:
        sensors = rep(sensors, gps=rep(gps, **gkw))
    plant_cfg = rep(cfg, vehicle=vehicle, environment=environment, sensors=sensors)
    # --- start (landed) and the scenario's own wind override, if the scenario has that key
    skw: dict[str, Any] = {}
    if "initial_position_m_x" in d:
        skw["initial_position_m"] = (d["initial_position_m_x"], d["initial_position_m_y"], 0.0)
    if "initial_yaw_deg" in d:
        skw["initial_yaw_deg"] = d["initial_yaw_deg"]
    names = {f.name for f in dataclasses.fields(scenario)}
    if "wind_mean_L_m_s" in names and "mean_L_m_s" in wkw:
        skw["wind_mean_L_m_s"] = wkw["mean_L_m_s"]
    scen = rep(scenario, **skw) if skw else scenario
    seed = int(d["noise_seed"]) if "noise_seed" in d else None
    return plant_cfg, scen, seed
