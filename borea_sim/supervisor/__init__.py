"""The flight supervisor (phases, pre-arm checks, failsafes, landing, land detector): docs/supervisor.md."""

from borea_sim.supervisor.events import ERROR, INFO, WARN, Event
from borea_sim.supervisor.land_detector import LandDetector, LandDetectorParams
from borea_sim.supervisor.landing import LandingDescent
from borea_sim.supervisor.prearm import prearm_failures
from borea_sim.supervisor.supervisor import FailsafeAction, Phase, Supervisor, SupervisorParams

__all__ = ["ERROR", "INFO", "WARN", "Event", "FailsafeAction", "LandDetector", "LandDetectorParams",
           "LandingDescent", "Phase", "Supervisor", "SupervisorParams", "prearm_failures"]
