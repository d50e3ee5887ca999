"""navigation node without DDS: realtime tick readiness (late joiner, silent IMU) and home = first fix."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from conftest import FakeBackend

from borea_ros import convert
from borea_ros.nodes.navigation import NavigationNode
from borea_ros.params import load_node_params
from borea_sim.config import ConfigError
from borea_sim.signals import EmcCommand, GpsSample, ImuSample

DT = 20_000_000          # control step (config/gnc.yaml timing.control_dt_s)
IMU_DT = 5_000_000       # IMU period (config/sensors.yaml imu.rate_hz)
T0 = 1_800_000_000 * 10**9  # a wall-clock-like stamp, on the control grid


def make_node(realtime: bool, home: str = "site") -> tuple[NavigationNode, FakeBackend]:
    params = replace(load_node_params("navigation"), realtime=realtime, home=home)
    be = FakeBackend(T0)
    return NavigationNode("navigation", be, params), be


def imu(k: int) -> bytes:
    """k-th IMU sample at rest (FLU: +g up), stamped 1.7 ms past the grid like the bridge's."""
    return convert.imu_to_cdr(ImuSample(T0 + k * IMU_DT + 1_700_000, np.array([0.0, 0.0, 9.81]), np.zeros(3)))


def sync(tick: int, imu_count: int) -> bytes:
    return convert.sync_to_cdr(T0 + tick * DT, tick, imu_count, 0, 0, 0)


def estimates(be: FakeBackend) -> list[int]:
    return [convert.nav_from_cdr(d).stamp_ns for d in be.out["/borea/nav/state"]]


def test_late_joiner_ticks_on_its_own_imu_in_realtime():
    # the bridge counted 1000 IMU samples before our reader matched: counts are never met
    node, be = make_node(realtime=True)
    be.deliver("/borea/imu", imu(0))
    be.deliver("/borea/sensors/sync", sync(0, 1000))
    assert estimates(be) == [T0]                                   # tick 0's IMU (stamp >= tick) is in
    be.deliver("/borea/sensors/sync", sync(1, 1004))               # sync before its IMU: wait for it
    assert estimates(be) == [T0]
    for k in range(1, 5):
        be.deliver("/borea/imu", imu(k))
    assert estimates(be) == [T0, T0 + DT]                          # no lag builds up
    assert node.status_values()["ticks_forced"] == "0"


def test_lockstep_still_waits_for_every_counted_sample():
    _, be = make_node(realtime=False)
    previous = EmcCommand(T0 - DT, 9.81, 0.0, (0.0, 0.0), 0.0)  # lockstep: tick i waits for command i-1
    be.deliver("/borea/control/emc_command", convert.emc_to_cdr(previous))
    for k in range(4):
        be.deliver("/borea/imu", imu(k))
    be.deliver("/borea/sensors/sync", sync(0, 5))
    assert "/borea/nav/state" not in be.out or estimates(be) == []
    be.deliver("/borea/imu", imu(4))
    assert estimates(be) == [T0]


def test_silent_imu_ticks_are_forced_two_steps_late():
    node, be = make_node(realtime=True)
    be.deliver("/borea/imu", imu(0))
    be.deliver("/borea/sensors/sync", sync(0, 1))
    be.deliver("/borea/sensors/sync", sync(1, 9))                  # counted IMU samples never come
    be.deliver("/borea/sensors/sync", sync(2, 9))
    assert estimates(be) == [T0]
    be.deliver("/borea/sensors/sync", sync(3, 9))                  # tick 1 now two steps behind
    assert estimates(be) == [T0, T0 + DT]
    assert node.status_values()["ticks_forced"] == "1"


@pytest.mark.parametrize("home", ["site", "first_fix"])
def test_home_from_the_first_good_fix(home):
    node, be = make_node(realtime=True, home=home)
    site = node.nav.home
    bad = GpsSample(T0, 45.1, 7.7, 300.0, -1, 0.01, 0.02)          # no fix: never the home
    good = GpsSample(T0 + IMU_DT, 45.0626, 7.6623, 290.0, 0, 0.01, 0.02)
    later = GpsSample(T0 + 2 * IMU_DT, 45.0630, 7.6630, 295.0, 0, 0.01, 0.02)
    for s in (bad, good, later):
        be.deliver("/borea/gps/fix", convert.gps_to_cdr(s))
    want = (45.0626, 7.6623, 290.0) if home == "first_fix" else site
    assert node.nav.home == pytest.approx(want, abs=1e-9)


def test_home_parameter_is_checked():
    with pytest.raises(ConfigError, match="home"):
        load_node_params("navigation", None, ["home:=launch_pad"])
