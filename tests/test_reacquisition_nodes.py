"""Re-acquisition after link loss in the node graph, without DDS (FakeBackend): the navigation node
restarts after a long measurement gap and publishes ``valid = false`` until settled; the control node
publishes no rotor command meanwhile; the guidance node holds where the vehicle is afterwards."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from conftest import FakeBackend

from borea_ros import convert
from borea_ros.node import OK, WARN
from borea_ros.nodes.control import ControlNode, ControlNodeParams
from borea_ros.nodes.guidance import GuidanceNode
from borea_ros.nodes.navigation import NavigationNode
from borea_ros.params import load_node_params
from borea_sim.signals import PHASE_HOLD, GuidanceState, ImuSample, NavEstimate

DT = 20_000_000
IMU_DT = 5_000_000
T0 = 1_800_000_000 * 10**9


class _AlwaysValid:
    """Stands in for Navigation: valid estimates, except for 0.5 s after a restart."""

    def __init__(self, nav) -> None:
        self.nav, self.restarts, self.valid_from = nav, 0, 0

    def __getattr__(self, name):
        return getattr(self.nav, name)

    def restart(self) -> None:
        self.restarts += 1
        self.valid_from = None

    def ingest(self, s) -> None:
        if self.valid_from is None:
            self.valid_from = s.stamp_ns + 500_000_000   # the first GNSS fix 0.5 s after the gap
        self.nav.ingest(s)

    def update(self, stamp):
        return replace(self.nav.update(stamp), valid=self.valid_from is not None and stamp >= self.valid_from)


def _imu(t: int) -> bytes:
    return convert.imu_to_cdr(ImuSample(t, np.array([0.0, 0.0, 9.81]), np.zeros(3)))


def _nav(stamp: int, valid: bool, pos=(1.0, 2.0, 10.0)) -> NavEstimate:
    z3, z2 = (0.0, 0.0, 0.0), (0.0, 0.0)
    return NavEstimate(stamp, pos, z3, z3, z2, z2, z2, 0.0, 0.0, 0.0, (1.0, 0.0, 0.0, 0.0), z3, z3, valid,
                       True)


def _ref(stamp: int) -> GuidanceState:
    z, p = (0.0, 0.0, 0.0), (0.0, 0.0, 10.0)
    return GuidanceState(stamp, p, z, z, z, z, 0.0, p, PHASE_HOLD, PHASE_HOLD, 0.0)


def test_navigation_node_restarts_after_a_long_gap_and_reports_reacquiring():
    params = replace(load_node_params("navigation"), realtime=True)
    be = FakeBackend(T0)
    node = NavigationNode("navigation", be, params)
    node.nav = _AlwaysValid(node.nav)
    published = []

    def tick(k: int) -> None:
        t = T0 + k * DT
        for i in range(4):
            be.deliver("/borea/imu", _imu(t + i * IMU_DT))
        be.deliver("/borea/sensors/sync", convert.sync_to_cdr(t, k, 0, 0, 0, 0))
        published.append(convert.nav_from_cdr(be.out["/borea/nav/state"][-1]))

    for k in range(50):                       # 1 s of measurements
        tick(k)
    assert all(e.valid for e in published) and node.nav.restarts == 0
    for k in range(150, 400):                 # 2 s silent, then 5 s of measurements again
        tick(k)
    assert node.nav.restarts == 1
    after = published[50:]
    valid = [e.stamp_ns for e in after if e.valid]
    # invalid until the restarted estimate (valid 0.5 s after the gap) has been valid for 2 s
    assert valid[0] - after[0].stamp_ns == 2_500_000_000
    assert all(e.valid for e in after if e.stamp_ns >= valid[0])
    st = node.status_values()
    assert st["reacquisition"] == "tracking" and st["reacquisition.resumes"] == "1"
    assert node.level == OK


def test_navigation_node_says_reacquiring_on_status_while_it_withholds():
    params = replace(load_node_params("navigation"), realtime=True)
    node = NavigationNode("navigation", FakeBackend(T0), params)
    node.nav = _AlwaysValid(node.nav)
    node.gate.measured(T0)
    node.gate.measured(T0 + 3_000_000_000)    # 3 s gap
    est = node.reacquire(_nav(T0 + 3_000_000_000, True))
    assert not est.valid and node.level == WARN
    assert node.message.startswith("re-acquiring after link loss (3.0 s without measurements)")


def test_control_node_withholds_rotor_commands_while_navigation_reacquires():
    params = replace(load_node_params("control", params_type=ControlNodeParams), realtime=True)
    be = FakeBackend(T0)
    node = ControlNode("control", be, params)

    def tick(k: int, valid: bool) -> tuple[int, int]:
        t = T0 + k * DT
        be.deliver("/borea/nav/state", convert.nav_to_cdr(_nav(t, valid)))
        be.deliver("/borea/guidance/state", convert.guidance_to_cdr(_ref(t)))
        return len(be.out.get("/borea/cmd/rotors", [])), len(be.out.get("/borea/control/emc_command", []))

    assert tick(0, False) == (1, 1)           # power-up: not valid yet, commanded (idle) as before
    assert tick(1, True) == (2, 2)
    assert tick(2, False) == (2, 3)           # re-acquiring: no rotor command, the EmcCommand still
    assert tick(3, False) == (2, 4)
    assert node.status_values()["commands"] == "withheld (re-acquiring)"
    assert tick(4, True) == (3, 5)            # settled: commands resume
    assert node.status_values()["withheld_ticks"] == "2"


def test_lockstep_control_never_withholds():
    params = replace(load_node_params("control", params_type=ControlNodeParams), realtime=False)
    be = FakeBackend(T0)
    ControlNode("control", be, params)
    for k, valid in enumerate((True, False, True)):
        t = T0 + k * DT
        be.deliver("/borea/nav/state", convert.nav_to_cdr(_nav(t, valid)))
        be.deliver("/borea/guidance/state", convert.guidance_to_cdr(_ref(t)))
    assert len(be.out["/borea/cmd/rotors"]) == 3


def _guidance_reacquiring_at(pos: tuple[float, float, float]) -> GuidanceNode:
    """A realtime guidance node flying to 15 m whose navigation goes invalid for two ticks (a link loss),
    then comes back valid with the estimate at ``pos``."""
    params = replace(load_node_params("guidance"), realtime=True)
    be = FakeBackend(T0)
    node = GuidanceNode("guidance", be, params)
    node.set_target((0.0, 0.0, 15.0))
    for k, valid in enumerate((True, True, False, False)):
        be.deliver("/borea/nav/state", convert.nav_to_cdr(_nav(T0 + k * DT, valid)))
    assert node.guidance.target == (0.0, 0.0, 15.0)
    be.deliver("/borea/nav/state", convert.nav_to_cdr(_nav(T0 + 4 * DT, True, pos=pos)))
    return node


def test_guidance_node_holds_at_the_estimate_after_reacquisition():
    node = _guidance_reacquiring_at((6.0, -3.0, 9.0))
    assert tuple(node.guidance.target) == (6.0, -3.0, 9.0)


def test_guidance_node_holds_inside_the_envelope_when_the_estimate_is_below_ground():
    """Re-acquired on the ground after the board's fallback landed the vehicle: the estimate is a few cm
    below 0 m. The hold is the nearest envelope point (z = min_altitude_m), not a rejection that would
    keep the pre-gap 15 m target (seen in a `borea run hw` flight with a 3 s both-way outage)."""
    node = _guidance_reacquiring_at((2.0, 1.0, -0.14))
    gp = node.guidance.params
    assert tuple(node.guidance.target) == (2.0, 1.0, gp.min_altitude_m)
    assert node.guidance.rejections == 0


def test_clamp_to_envelope_projects_onto_the_geofence_and_altitude_band():
    from borea_sim.guidance.planner import clamp_to_envelope, validate_setpoint
    from borea_sim.sim_config import load_sim_config

    gp = load_sim_config().gnc.guidance
    r = gp.geofence_radius_m
    x, y, z = clamp_to_envelope((3.0 * r, 4.0 * r, gp.max_altitude_m + 7.0), gp)
    assert abs(x - 0.6 * r) < 1e-9 and abs(y - 0.8 * r) < 1e-9 and z == gp.max_altitude_m
    validate_setpoint((x, y, z), gp)                                 # on the boundary: a valid target
    assert clamp_to_envelope((1.0, 2.0, 3.0), gp) == (1.0, 2.0, 3.0)  # inside: unchanged
