"""The factories of one vehicle's units from a :class:`~borea_sim.sim_config.SimConfig`: plant, flight board,
navigation, guidance, supervisor, control, and the GNC :class:`Stack` (what the batch loop and each graph node
build)."""

from __future__ import annotations

import math
from dataclasses import dataclass

from borea_sim.board import BoardParams, FlightBoard, load_board
from borea_sim.config import ConfigError
from borea_sim.control.base import Controller, build_controller
from borea_sim.control.emc import thrust_envelope
from borea_sim.guidance.planner import Guidance
from borea_sim.mission.scenario import Scenario
from borea_sim.navigation.fusion import Navigation
from borea_sim.plant.dynamics import Plant
from borea_sim.sim_config import SimConfig, plant_environment
from borea_sim.supervisor import Supervisor

__all__ = ["Stack", "build_board", "build_control", "build_guidance", "build_navigation", "build_plant",
           "build_stack", "build_supervisor"]


@dataclass
class Stack:
    """The GNC units of one vehicle (what the navigation, guidance and control nodes each hold; the
    guidance node holds the supervisor around its guidance)."""

    navigation: Navigation
    guidance: Guidance
    control: Controller
    supervisor: Supervisor


def build_navigation(cfg: SimConfig) -> Navigation:
    """The navigation unit, with the home and magnetic declination of ``config/site.yaml``."""
    site = cfg.site
    return Navigation(cfg.gnc.navigation, cfg.gnc.timing, cfg.environment.gravity_m_s2,
                      (site.home_latitude_deg, site.home_longitude_deg, site.home_altitude_m),
                      math.radians(site.magnetic_declination_deg))


def build_guidance(cfg: SimConfig) -> Guidance:
    """The guidance unit, planning within control's thrust envelope."""
    _, a_max = thrust_envelope(cfg.gnc.control, cfg.vehicle)
    return Guidance(cfg.gnc.guidance, cfg.environment.gravity_m_s2, cfg.gnc.timing.control_dt_s, a_max,
                    cfg.gnc.control.max_tilt_deg)


def build_supervisor(cfg: SimConfig, guidance: Guidance) -> Supervisor:
    """The flight supervisor around ``guidance`` (config/gnc.yaml ``supervisor``)."""
    params = cfg.gnc.supervisor
    if params is None:
        raise ConfigError("config/gnc.yaml: the supervisor section is missing")
    return Supervisor(params, guidance, cfg.environment.gravity_m_s2, cfg.gnc.timing.control_dt_s,
                      cfg.gnc.guidance.vertical.max_accel_m_s2)


def build_control(cfg: SimConfig, law: str | None = None) -> Controller:
    """The control unit: law ``law`` (``"emc"`` | ``"pid"``), default ``config/gnc.yaml`` ``control.law``."""
    return build_controller(cfg.gnc.control.law if law is None else law, cfg)


def build_stack(cfg: SimConfig, law: str | None = None) -> Stack:
    """All three GNC units of one vehicle (the batch simulator; each graph node builds only its own)."""
    guidance = build_guidance(cfg)
    return Stack(build_navigation(cfg), guidance, build_control(cfg, law), build_supervisor(cfg, guidance))


def build_board(cfg: SimConfig, params: BoardParams | None = None, armed: bool = False) -> FlightBoard:
    """The flight board's rules (config/board.yaml unless ``params``), with the vehicle and the GNC's
    attitude-filter gains for its fallback."""
    return FlightBoard(params or load_board(), cfg.vehicle, cfg.gnc.navigation.ahrs,
                       cfg.environment.gravity_m_s2, armed)


def build_plant(cfg: SimConfig, scenario: Scenario, seed: int) -> Plant:
    plant = Plant(cfg.vehicle, plant_environment(cfg.environment, scenario), cfg.gnc.timing.plant_dt_s, seed)
    plant.reset(scenario.initial_position_m, math.radians(scenario.initial_yaw_deg))
    return plant
