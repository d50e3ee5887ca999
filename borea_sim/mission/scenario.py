"""Mission scenarios: timed setpoints in L, loaded from ``config/scenarios/*.yaml``."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from borea_sim.config import ConfigError, load_dataclass, load_yaml, spec

__all__ = ["Scenario", "Setpoint", "load_scenario"]


@dataclass(frozen=True)
class Setpoint:
    """A target position (L = ENU, m) that becomes active at ``t_s``."""

    t_s: float = spec(ge=0.0)
    position_m: tuple[float, float, float] = spec()


@dataclass(frozen=True)
class Scenario:
    name: str
    description: str
    duration_s: float = spec(gt=0.0)
    seed: int = spec(ge=0)
    setpoints: tuple[Setpoint, ...] = ()
    initial_position_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    initial_yaw_deg: float = spec(ge=-180.0, le=180.0, default=0.0)
    #: overrides ``wind.mean_L_m_s`` of ``config/environment.yaml`` for the *plant* only (L = ENU, m/s,
    #: the velocity of the air); turbulence and gusts stay as configured. GNC never sees it.
    wind_mean_L_m_s: tuple[float, float, float] | None = spec(ge=-50.0, le=50.0, default=None)

    def __post_init__(self) -> None:
        times = [s.t_s for s in self.setpoints]
        if times != sorted(times):
            raise ConfigError("setpoints must be in time order")
        if self.initial_position_m[2] != 0.0:
            raise ConfigError("initial_position_m: the vehicle starts landed (z = 0)")

    def check_times(self) -> list[tuple[float, Setpoint]]:
        """When each target should have been reached: 0.5 s before the next setpoint (or the end)."""
        out = []
        for k, s in enumerate(self.setpoints):
            end = self.setpoints[k + 1].t_s if k + 1 < len(self.setpoints) else self.duration_s
            out.append((end - 0.5, s))
        return out


def load_scenario(path: str | Path) -> Scenario:
    """Load and validate a scenario file; :class:`ConfigError` on any problem."""
    p = Path(path)
    return load_dataclass(Scenario, load_yaml(p), str(p))
