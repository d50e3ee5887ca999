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
from borea_sim.layout import Layout
from borea_sim.maths.arrays import Vec
from borea_sim.signals import EmcCommand, GuidanceState, NavEstimate, RotorCommand

if TYPE_CHECKING:
    from borea_sim.sim_config import SimConfig

__all__ = ["COMMAND", "CONTROL_LAWS", "ESTIMATE", "REFERENCE", "Controller", "build_controller",
           "control_law_names", "emc_command", "pack_estimate", "pack_reference"]

#: What a law reads of :class:`~borea_sim.signals.NavEstimate` (L frame; tilt, tilt rate and tilt
#: disturbance on the paper axes of eq. 11; attitude quaternion ``q_LB`` as ``w, x, y, z``; body rate).
ESTIMATE = Layout("ControlEstimate", position=3, velocity=3, accel_disturbance=3, tilt=2, tilt_rate=2,
                  tilt_disturbance=2, yaw=1, yaw_rate=1, yaw_disturbance=1, quat=4, omega=3)
#: What a law reads of :class:`~borea_sim.signals.GuidanceState` (L frame; jerk and snap horizontal).
REFERENCE = Layout("ControlReference", position=3, velocity=3, acceleration=3, jerk_xy=2, snap_xy=2, yaw=1)
#: What a law's kernel writes for :class:`~borea_sim.signals.EmcCommand` (:func:`emc_command`): thrust
#: acceleration ``a``, vertical command ``u_z``, tilt accelerations ``q̈``, spin acceleration ``ψ̈``, and
#: whether the horizontal demand was bounded (EMC only; 0 or 1).
COMMAND = Layout("ControlCommand", a=1, u_z=1, tilt_accel=2, spin_accel=1, tilt_limited=1)


def pack_estimate(nav: NavEstimate, out: Vec) -> Vec:
    """``nav`` into ``out`` in :data:`ESTIMATE` order (one list assignment per step: ~0.6 µs, the fastest
    of the forms measured)."""
    out[:] = [*nav.position_m, *nav.velocity_m_s, *nav.accel_disturbance_m_s2, *nav.tilt, *nav.tilt_rate_1_s,
              *nav.tilt_disturbance_1_s2, nav.yaw_rad, nav.yaw_rate_rad_s, nav.yaw_disturbance_rad_s2,
              *nav.orientation_wxyz, *nav.angular_velocity_rad_s]
    return out


def pack_reference(ref: GuidanceState, out: Vec) -> Vec:
    """``ref`` into ``out`` in :data:`REFERENCE` order (one assignment per step)."""
    j, s = ref.jerk_m_s3, ref.snap_m_s4
    out[:] = [*ref.position_m, *ref.velocity_m_s, *ref.acceleration_m_s2, j[0], j[1], s[0], s[1], ref.yaw_rad]
    return out


def emc_command(stamp_ns: int, out: Vec) -> EmcCommand:
    """The :class:`~borea_sim.signals.EmcCommand` a kernel wrote into ``out`` (:data:`COMMAND`)."""
    c, q = out.tolist(), COMMAND.tilt_accel
    return EmcCommand(stamp_ns, c[COMMAND.a], c[COMMAND.u_z], (c[q], c[q + 1]), c[COMMAND.spin_accel])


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
