"""The control-law interface and the registry that selects a law by name.

A control law is anything with the :class:`Controller` shape: once per control step it maps the
navigation estimate and the guidance reference to the rotor command (to the ESCs) and to the
:class:`~borea_sim.signals.EmcCommand` (to navigation, whose embedded models (15)–(17) are driven by
the commanded thrust acceleration ``a``, the vertical command ``u_z``, the tilt accelerations ``q̈`` and
the spin acceleration — whatever the law, it reports what it commands in those terms).

Select a law by configuration, never in a node: ``config/gnc.yaml`` ``control.law``, ``borea sim
--controller``, the control node's ``controller`` parameter. Adding a law = one module with a class of
this shape + one row in :data:`CONTROL_LAWS` (``docs/gnc.md`` §7).
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Protocol, runtime_checkable

from borea_sim.config import ConfigError
from borea_sim.signals import EmcCommand, GuidanceState, NavEstimate, RotorCommand

if TYPE_CHECKING:
    from borea_sim.sim_config import SimConfig

__all__ = ["CONTROL_LAWS", "Controller", "build_controller", "control_law_names"]


@runtime_checkable
class Controller(Protocol):
    """One vehicle's control unit (EMC, the cascaded-PID baseline, ...)."""

    def update(self, nav: NavEstimate, ref: GuidanceState, armed: bool = True
               ) -> tuple[RotorCommand, EmcCommand]:
        """One control step at ``nav.stamp_ns`` (a multiple of the control period).

        ``ref.phase_vertical == PHASE_IDLE`` or ``armed=False`` → rotors idle and an all-zero
        ``EmcCommand`` (``a = 0`` tells navigation the vehicle rests on the ground).
        """
        ...

    def reset(self) -> None:
        """Forget all internal state (integrators, rotor-speed model, counters): a new flight."""
        ...

    @property
    def saturation_fraction(self) -> float:
        """Fraction of control steps whose dispatch saturated (diagnostics)."""
        ...


#: law name → ``"module:Class"``; the class is built as ``Class(cfg)`` via its ``from_config``.
CONTROL_LAWS: dict[str, str] = {
    "emc": "borea_sim.control.emc:EmcController",
    "pid": "borea_sim.control.pid:PidController",
}


def control_law_names() -> tuple[str, ...]:
    """The registered law names, e.g. for a command-line ``choices``."""
    return tuple(CONTROL_LAWS)


def build_controller(kind: str, cfg: SimConfig) -> Controller:
    """The control unit ``kind`` (``"emc"`` | ``"pid"``) for the configuration ``cfg``.

    Raises
    ------
    ConfigError
        Unknown law name (one line listing the known ones).
    """
    try:
        target = CONTROL_LAWS[kind]
    except KeyError:
        raise ConfigError(f"unknown control law {kind!r} (known: {', '.join(CONTROL_LAWS)})") from None
    module, _, cls = target.partition(":")
    return getattr(importlib.import_module(module), cls).from_config(cfg)
