"""Every parameter set a flight needs, loaded once: :class:`SimConfig` (vehicle, environment, sensors, site,
GNC), and the plant's environment of a scenario."""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

from borea_sim.config import ConfigError, config_file
from borea_sim.gnc_params import GncParams, load_gnc
from borea_sim.mission.scenario import Scenario
from borea_sim.plant.vehicle import VehicleParams, load_vehicle
from borea_sim.plant.wind import EnvironmentParams, load_environment
from borea_sim.sensors.grades import DEFAULT_GRADE, load_graded_sensors
from borea_sim.sensors.suite import SensorParams, SiteParams, load_site

__all__ = ["SimConfig", "load_sim_config", "plant_environment"]


@dataclass(frozen=True)
class SimConfig:
    """Every parameter set a flight needs (each loaded from its own config file)."""

    vehicle: VehicleParams
    environment: EnvironmentParams
    sensors: SensorParams
    site: SiteParams
    gnc: GncParams
    #: the sensor grade ``sensors`` was loaded with (``config/sensor_grades.yaml``)
    sensor_grade: str = DEFAULT_GRADE


def load_sim_config(config_dir: str | Path | None = None, *, sensor_grade: str = DEFAULT_GRADE) -> SimConfig:
    """Load vehicle, environment, sensors, site and GNC parameters from ``config_dir`` (default config/).

    ``sensor_grade`` (``rtk`` | ``gnss`` | ``paper``, ``config/sensor_grades.yaml``) overrides keys of
    ``sensors.yaml``; the plant's sensors and the navigation's knowledge of them (the reported fix σ,
    the fix period) both follow it. ``rtk`` is ``sensors.yaml`` as is.

    Raises
    ------
    ConfigError
        Unknown grade, any file error, or a grade whose GNSS period is not the navigation's
        ``position_measurement_period_s`` (the predictor gains are designed for that period).
    """
    d = config_dir
    env = load_environment(config_file("environment.yaml", d))
    sensors = load_graded_sensors(sensor_grade, config_file("sensors.yaml", d),
                                  config_file("sensor_grades.yaml", d))
    gnc = load_gnc(config_file("gnc.yaml", d))
    period = gnc.navigation.position_measurement_period_s
    if abs(period * sensors.gps.rate_hz - 1.0) > 1e-9:
        raise ConfigError(f"sensor grade '{sensor_grade}': gps.rate_hz {sensors.gps.rate_hz:g} Hz does not "
                          f"match gnc navigation.position_measurement_period_s {period:g} s")
    return SimConfig(
        vehicle=load_vehicle(config_file("vehicle.yaml", d), env),
        environment=env,
        sensors=sensors,
        site=load_site(config_file("site.yaml", d)),
        gnc=gnc,
        sensor_grade=sensor_grade,
    )


def plant_environment(environment: EnvironmentParams, scenario: Scenario) -> EnvironmentParams:
    """The plant's environment: ``environment`` with the scenario's mean-wind override, if any.

    Only the plant is built from this; navigation, guidance and control keep ``cfg.environment``
    (they never know the wind). With the wind switched off in the environment file, the override
    still blows, without turbulence and gusts.
    """
    mean = scenario.wind_mean_L_m_s
    if mean is None:
        return environment
    wind = environment.wind
    if not wind.enabled:
        wind = replace(wind, enabled=True, turbulence=replace(wind.turbulence, enabled=False), gusts=())
    return replace(environment, wind=replace(wind, mean_L_m_s=tuple(float(v) for v in mean)))
