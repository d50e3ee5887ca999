"""Lockstep graph plumbing without DDS: recorder flow control in plant_sim, guidance served on /clock,
the recorder's lag bound against the writers' histories, the CPU layout, tail-loss accounting."""

from __future__ import annotations

from dataclasses import replace

from test_nav_node_realtime import FakeBackend

from borea_msgs_schema.graph import LOCKSTEP_CHAIN
from borea_msgs_schema.topics import TOPICS
from borea_ros import convert
from borea_ros.nodes.guidance import GuidanceNode
from borea_ros.nodes.plant_sim import PlantSimNode
from borea_ros.params import PlantSimParams, load_node_params
from borea_ros.runner import lockstep_cpu_layout
from borea_sim.config import config_dir
from borea_sim.gnc_params import load_gnc
from borea_sim.mission.scenario import load_scenario
from borea_sim.signals import NavEstimate, RotorCommand
from borea_sim.sim_config import load_sim_config
from borea_sim.stack import build_guidance
from borea_tools.bench.graph import lost_messages

TIMING = load_gnc().timing
DT = TIMING.control_dt_ns
PAPER = str(config_dir() / "scenarios" / "paper.yaml")


def _plant(lag: int, recorder: bool = True) -> tuple[PlantSimNode, FakeBackend]:
    params = replace(load_node_params("plant_sim", params_type=PlantSimParams), recorder=recorder,
                     realtime=False, wait_for=(), recorder_max_lag_ticks=lag, scenario=PAPER)
    be = FakeBackend()
    node = PlantSimNode("plant_sim", be, params)
    node.ready = True  # the fake endpoints do not count the recorder's extra reader
    node._maybe_start()
    return node, be


def _cmd(tick: int) -> bytes:
    return convert.rotor_to_cdr(RotorCommand(tick * DT, (0.0,) * 4, (0.3,) * 4, True))


def test_plant_holds_the_graph_for_a_lagging_recorder():
    node, be = _plant(lag=2)
    batches = be.out["/borea/truth/batch"]
    assert len(batches) == 1                                       # the truth after reset
    for tick in range(2):                                          # ticks 0, 1: within 2 of "nothing yet"
        be.deliver("/borea/cmd/rotors", _cmd(tick))
    assert len(batches) == 3 and node.recorder_waits == 0
    be.deliver("/borea/cmd/rotors", _cmd(2))                       # 2 - (-1) > 2: held
    assert len(batches) == 3 and node.recorder_waits == 1
    be.deliver("/borea/recorder/progress", convert.clock_cdr(0))  # recorder has tick 0: 2 - 0 <= 2
    assert len(batches) == 4
    last = convert.truth_batch_from_cdr(batches[-1])
    assert [t.stamp_ns for t in last] == [2 * DT + k * TIMING.plant_dt_ns for k in range(1, 5)]
    assert last[-1].rotor_speed[0] > 0                      # stepped with the held command's voltage
    be.deliver("/borea/recorder/progress", convert.clock_cdr(DT))  # no command due: nothing happens
    assert len(batches) == 4


def test_no_flow_control_without_a_recorder():
    node, be = _plant(lag=1, recorder=False)
    assert "/borea/recorder/progress" not in be.raw
    for tick in range(10):
        be.deliver("/borea/cmd/rotors", _cmd(tick))
    assert len(be.out["/borea/truth/batch"]) == 11 and node.recorder_waits == 0


def test_recorder_lag_bound_fits_every_writer_history():
    """A reliable keep-last writer drops its oldest unacknowledged sample once ``depth`` are waiting: the
    recorder's allowed lag plus its report period must stay below every lockstep topic's depth in ticks."""
    lag = load_node_params("plant_sim", params_type=PlantSimParams).recorder_max_lag_ticks
    worst_ticks = lag + max(1, lag // 4) + 1
    control_hz = 1e9 / DT
    for spec in TOPICS.values():
        if spec.rate_hz is None or spec.name == "/borea/status":
            continue
        per_tick = max(1.0, spec.rate_hz / control_hz)
        assert spec.qos.depth / per_tick > worst_ticks, spec.name


def test_cpu_layout_puts_chain_neighbours_apart():
    assert lockstep_cpu_layout([0]) == {}
    for cpus in ([0, 1], [2, 5], [0, 1, 2], list(range(8))):
        layout = lockstep_cpu_layout(cpus)
        assert set(layout.values()) <= set(cpus)
        for a, b in zip(LOCKSTEP_CHAIN, LOCKSTEP_CHAIN[1:] + LOCKSTEP_CHAIN[:1], strict=True):
            assert layout[a] != layout[b], (cpus, a, b)
        assert layout["guidance"] != layout["sensors"]  # they run at the same time


def test_tail_loss_is_counted_in_a_completed_run():
    received = {"/clock": 3, "/borea/cmd/rotors": 5}
    last = {"/clock": 2 * DT, "/borea/cmd/rotors": 4 * DT}
    assert lost_messages(received, last, None, DT, TIMING.plant_dt_ns) == {}
    lost = lost_messages(received, last, None, DT, TIMING.plant_dt_ns, final_stamp_ns=4 * DT)
    assert lost["/clock"] == 2 and "/borea/cmd/rotors" not in lost


def _nav(stamp: int, z: float) -> NavEstimate:
    z3 = (0.0, 0.0, 0.0)
    return NavEstimate(stamp, (0.0, 0.0, z), z3, z3, (0.0, 0.0), (0.0, 0.0), (0.0, 0.0), 0.0, 0.0, 0.0,
                       (1.0, 0.0, 0.0, 0.0), z3, z3, True, True)


def test_guidance_node_serves_ticks_on_the_clock_in_order():
    """Lockstep: a tick that does not read the estimate is published on its /clock; the outputs equal a
    plain ``Guidance`` fed every estimate, whatever the arrival order."""
    params = replace(load_node_params("guidance"), realtime=False, scenario=PAPER)
    be = FakeBackend()
    GuidanceNode("guidance", be, params)
    ref = build_guidance(load_sim_config(None))
    setpoints = list(load_scenario(PAPER).setpoints)
    out = be.out["/borea/guidance/state"]
    expected = []
    early = 0
    for i in range(60):
        stamp = i * DT
        nav = _nav(stamp, 0.01 * i)
        while setpoints and round(setpoints[0].t_s * 1e9) <= stamp:
            ref.set_target(setpoints.pop(0).position_m)
        needs = ref.needs_estimate(stamp)
        early += not needs
        expected.append(ref.update(stamp, nav))
        before = len(out)
        be.deliver("/clock", convert.clock_cdr(stamp))
        assert len(out) == before + (not needs), i                # served on the clock iff no estimate needed
        be.deliver("/borea/nav/state", convert.nav_to_cdr(nav))
        assert len(out) == before + 1, i                          # exactly once per tick
    assert [convert.guidance_from_cdr(d) for d in out] == expected
    assert early > 50                                             # in flight from the first tick on
