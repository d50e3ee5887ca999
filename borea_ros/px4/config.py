"""Parameters of the PX4 route, loaded strictly from ``config/px4.yaml`` (one-line ConfigError)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from borea_sim.config import load_config, spec

__all__ = ["Px4Params", "load_px4_config"]


@dataclass(frozen=True)
class Px4Params:
    """See config/px4.yaml for each value's source."""

    command_timeout_s: float = spec(gt=0.0, le=2.0)
    namespace: str = spec()
    target_system: int = spec(ge=1, le=255)
    source_system: int = spec(ge=1, le=255)
    source_component: int = spec(ge=0, le=65535)
    motor_of_rotor: tuple[int, int, int, int] = spec(ge=1, le=12)

    def __post_init__(self) -> None:
        if sorted(self.motor_of_rotor) != sorted(set(self.motor_of_rotor)):
            raise ValueError("motor_of_rotor: the four PX4 motor indices must differ, got "
                             f"{list(self.motor_of_rotor)}")
        if self.namespace and not self.namespace.replace("_", "").isalnum():
            raise ValueError(f"namespace: letters, digits and '_' only, got {self.namespace!r}")


def load_px4_config(path: str | Path | None = None) -> Px4Params:
    """Load :class:`Px4Params` from ``path`` (default ``config/px4.yaml``)."""
    return load_config(Px4Params, "px4.yaml", path)
