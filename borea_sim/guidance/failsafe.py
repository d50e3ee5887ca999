"""Link-loss failsafe mode (hardware mode): what the GNC does when the MAVLink link is lost while armed.

``descend`` (config/gnc.yaml ``control.failsafe``) is the supervisor's landing where the vehicle is
(:meth:`borea_sim.supervisor.Supervisor.request_failsafe` with ``FailsafeAction.LAND``: the landing
descent, motors idle on *detected* touchdown, docs/supervisor.md); ``cut`` zeroes the rotors (the control
side applies it at once, the supervisor disarms).

:class:`FailsafeMode` is the one encoding of the mode: its values are the ``borea_msgs/Failsafe``
``MODE_*`` constants (the wire), its lower-case names the config value (config/gnc.yaml
``control.failsafe``, the one key) and the status text.
"""

from __future__ import annotations

import enum

__all__ = ["FailsafeMode"]


class FailsafeMode(enum.IntEnum):
    """What the GNC does when the link to the board is lost while armed (docs/mavlink.md "Failsafe").

    Values = ``borea_msgs/msg/Failsafe`` ``MODE_NONE/MODE_CUT/MODE_DESCEND``; ``label`` = the config
    and status spelling (``none``, ``cut``, ``descend``).
    """

    NONE = 0
    CUT = 1
    DESCEND = 2

    @property
    def label(self) -> str:
        return self.name.lower()

    @classmethod
    def parse(cls, text: str) -> FailsafeMode:
        """``"descend"`` → ``DESCEND``; raises a one-line ``ValueError`` for anything else."""
        try:
            return cls[str(text).upper()]
        except KeyError:
            raise ValueError(f"failsafe mode must be one of {[m.label for m in cls]}, got {text!r}") from None

    @classmethod
    def from_wire(cls, code: int) -> FailsafeMode:
        """A ``borea_msgs/Failsafe.mode`` byte; an unknown code is read as DESCEND (the safe side)."""
        try:
            return cls(int(code))
        except ValueError:
            return cls.DESCEND
