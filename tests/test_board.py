"""The flight board's rules (borea_sim/board.py), the same through both boards; link faults; command loss.

* one table of arm/disarm cases driven through the pure rule, the simulated board (plant_sim node, fake
  backend) and the MAVLink emulator (real loopback link): all three agree;
* the shared command scaling; stale/reordered #139 dropped by the board;
* the fault channels' statistics (Gilbert–Elliott burst loss, duplication, reordering, outages) and the
  emulator CLI's validation;
* command loss at 15 m through the whole hardware path in one process (``closed_loop``): the board's
  own fallback lands the vehicle softly instead of cutting the motors.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import replace
from types import SimpleNamespace

import numpy as np
import pytest
from conftest import FakeBackend

from borea_ros.mavlink import commands, emulator_cli
from borea_ros.mavlink.config import load_mavlink_config
from borea_ros.mavlink.dialect import mavlink2 as m
from borea_ros.mavlink.emulator import LinkFaults, VehicleEmulator
from borea_ros.mavlink.faults import ChannelFaults, FaultChannel, GilbertElliott, parse_burst, parse_outage
from borea_ros.mavlink.link import MavLink
from borea_sim.board import ArmResult, decide_arm, load_board, rotor_voltages
from borea_sim.guidance.failsafe import FailsafeMode
from borea_sim.signals import Truth
from borea_sim.sim_config import load_sim_config
from borea_sim.stack import build_board

CFG = load_mavlink_config()
SIM = load_sim_config()
SIM_BOARD = load_board()

# (armed, on_ground, arm request, force) -> (result, armed after)
CASES = [
    ((False, True, True, False), (ArmResult.ACCEPTED, True)),      # arm on the ground
    ((False, False, True, False), (ArmResult.DENIED, False)),      # arm in the air: no
    ((True, False, True, False), (ArmResult.ACCEPTED, True)),      # arm while armed in flight: idempotent
    ((True, True, True, False), (ArmResult.ACCEPTED, True)),
    ((True, True, False, False), (ArmResult.ACCEPTED, False)),     # disarm on the ground
    ((True, False, False, False), (ArmResult.DENIED, True)),       # disarm in flight: refused ...
    ((True, False, False, True), (ArmResult.ACCEPTED, False)),     # ... unless forced
    ((False, False, False, False), (ArmResult.ACCEPTED, False)),   # already disarmed
]


@pytest.mark.parametrize("case, expect", CASES)
def test_arming_rule(case, expect):
    armed, on_ground, arm, force = case
    v = decide_arm(arm, armed=armed, on_ground=on_ground, force=force)
    assert (v.result, v.armed) == expect and v.reason
    assert decide_arm(True, armed=False, on_ground=True, commander_present=False).result == \
        ArmResult.TEMPORARILY_REJECTED


def test_arming_waits_for_the_gnc_prearm_checks_with_their_reason():
    """A raw arm request (ArmCommand straight to the board) is refused while the GNC's pre-arm checks
    fail, with their reason; 'ok' or an unknown verdict (no GNC status seen) arms as before; a disarm is
    never blocked by them."""
    why = "navigation not aligned (at-rest gyro-bias / level / heading alignment under way)"
    v = decide_arm(True, armed=False, on_ground=True, prearm=why)
    assert v.result == ArmResult.TEMPORARILY_REJECTED and not v.armed and why in v.reason
    assert decide_arm(True, armed=False, on_ground=True, prearm="ok").accepted
    assert decide_arm(True, armed=False, on_ground=True, prearm=None).accepted
    assert decide_arm(False, armed=True, on_ground=True, prearm=why).accepted


# -- the same table through both boards --------------------------------------------------------------------

class _AirPlant:
    """A plant whose ground contact the test sets (the emulator only needs truth and steps)."""

    def __init__(self) -> None:
        self.dt_ns, self.t, self.on_ground = 5_000_000, 0, True

    def step(self, voltage_V) -> None:
        self.t += self.dt_ns

    def truth(self) -> Truth:
        z = np.zeros(3)
        return Truth(self.t, z, z, np.array([1.0, 0.0, 0.0, 0.0]), z, np.zeros(4), np.zeros(4),
                     np.array([0.0, 0.0, 9.80665]), z, self.on_ground)


class _NoSensors:
    def sample(self, truth):
        return []


def _plant_sim_answer(armed: bool, on_ground: bool, arm: bool, force: bool) -> tuple[bool, bool]:
    from borea_ros.nodes.plant_sim import PlantSimNode
    from borea_ros.params import PlantSimParams, load_node_params

    node = PlantSimNode("plant_sim", FakeBackend(), load_node_params("plant_sim", None, [], PlantSimParams))
    node.board.armed = armed
    if not on_ground:
        airborne = replace(node.plant.truth(), on_ground=False)
        node.plant.truth = lambda: airborne
    node.on_arm(SimpleNamespace(arm=arm, request_id=7, force=force))
    return node.arm_ack["arm_result"] == "acked", node.armed


def test_plant_sim_refuses_a_raw_arm_until_the_gnc_prearm_passes():
    """The simulated board reads the supervisor's ``prearm`` off /borea/status: a raw ArmCommand is
    denied with the reason (status ``arm_reason``, and logged) until it reads 'ok'."""
    from borea_ros.nodes.plant_sim import PlantSimNode
    from borea_ros.params import PlantSimParams, load_node_params

    def status(prearm: str) -> SimpleNamespace:
        kv = [SimpleNamespace(key="prearm", value=prearm)]
        return SimpleNamespace(status=[SimpleNamespace(name="guidance", values=kv)])

    node = PlantSimNode("plant_sim", FakeBackend(), load_node_params("plant_sim", None, [], PlantSimParams))
    node.board.armed = False
    node.on_status(status("navigation not aligned (at-rest alignment under way)"))
    node.on_arm(SimpleNamespace(arm=True, request_id=1, force=False))
    assert not node.armed and node.arm_ack["arm_result"] == "denied"
    assert "pre-arm" in node.arm_ack["arm_reason"] and "not aligned" in node.arm_ack["arm_reason"]
    node.on_status(status("ok"))
    node.on_arm(SimpleNamespace(arm=True, request_id=2, force=False))
    assert node.armed and node.arm_ack["arm_result"] == "acked"


def _emulator_answer(armed: bool, on_ground: bool, arm: bool, force: bool) -> tuple[int, bool]:
    gnc = MavLink.for_gnc("udpin:127.0.0.1:0", CFG).open()
    vl = MavLink.for_vehicle(f"udpout:127.0.0.1:{gnc.local_address[1]}", CFG).open()
    plant = _AirPlant()
    emu = VehicleEmulator(vl, plant, _NoSensors(), CFG, build_board(SIM))
    try:
        emu.step()
        gnc.recv(0.2)                                          # learn the vehicle's address
        gnc.send(commands.gnc_heartbeat())
        emu.step()
        emu.board.armed = armed
        plant.on_ground = on_ground
        emu.truth = plant.truth()
        gnc.send(commands.arm_disarm_command(arm, CFG.vehicle, 0, force))
        acks = []
        for _ in range(5):
            emu.step()
            acks += [x for x in gnc.recv(0.01) if x.get_type() == "COMMAND_ACK"]
        assert len(acks) == 1
        return int(acks[0].result), emu.armed
    finally:
        gnc.close()
        vl.close()


@pytest.mark.parametrize("case, expect", CASES)
def test_simulated_board_and_emulator_agree(case, expect):
    result, armed_after = expect
    assert _plant_sim_answer(*case) == (result == ArmResult.ACCEPTED, armed_after)
    assert _emulator_answer(*case) == (int(result), armed_after)
    assert int(ArmResult.DENIED) == m.MAV_RESULT_DENIED and int(ArmResult.ACCEPTED) == m.MAV_RESULT_ACCEPTED


def test_scaling_and_failsafe_encoding_are_shared():
    from borea_msgs_schema.idl.borea_msgs import Failsafe

    u = np.array([0.1, 0.5, 0.25, 1.0])
    assert np.array_equal(rotor_voltages(u, 11.1), u * 11.1) and not rotor_voltages(u, 11.1, False).any()
    assert [int(x) for x in FailsafeMode] == [Failsafe.MODE_NONE, Failsafe.MODE_CUT, Failsafe.MODE_DESCEND]
    assert SIM.gnc.control.failsafe in (FailsafeMode.CUT, FailsafeMode.DESCEND)
    assert FailsafeMode.from_wire(99) == FailsafeMode.DESCEND
    with pytest.raises(ValueError, match="failsafe mode"):
        FailsafeMode.parse("hover")


def test_board_drops_stale_and_reordered_commands():
    b = build_board(SIM, armed=True)
    assert b.command(np.full(4, 0.5), 0, stamp_ns=100) == "applied"
    assert b.command(np.full(4, 0.9), 1, stamp_ns=100) == "stale"            # duplicate
    assert b.command(np.full(4, 0.9), 2, stamp_ns=60) == "stale"             # reordered (older)
    assert np.allclose(b.voltages(2), 0.5 * b.v_max_V)
    assert b.command(np.full(4, 0.2), 3, stamp_ns=140) == "applied"
    assert b.command(np.full(4, 0.3), 4, stamp_ns=140 - 5 * 10**9) == "applied"  # restarted GNC clock
    assert b.counters["commands_stale"] == 2



def test_board_config_rejects_a_neutral_hold_not_shorter_than_the_timeout(tmp_path):
    from borea_sim.config import ConfigError, config_dir

    text = (config_dir() / "board.yaml").read_text()
    bad = tmp_path / "board.yaml"
    bad.write_text(text.replace("neutral_hold_after_s: 0.03", "neutral_hold_after_s: 0.5"))
    with pytest.raises(ConfigError, match="neutral_hold_after_s") as err:
        load_board(bad)
    assert "\n" not in str(err.value)


def test_a_late_command_is_held_neutral_then_the_fallback_flies():
    """Past ``neutral_hold_after_s`` the last command's mean goes to every rotor (no torque); past
    ``command_timeout_s`` the fallback flies."""
    b = build_board(SIM, armed=True)
    p = b.params
    u = np.array([0.8, 0.4, 0.6, 0.2])
    b.command(u, 0, stamp_ns=0)
    early = round(0.5 * p.neutral_hold_after_s * 1e9)
    late = round(0.5 * (p.neutral_hold_after_s + p.command_timeout_s) * 1e9)
    assert np.allclose(b.voltages(early), u * b.v_max_V)              # as sent
    assert np.allclose(b.voltages(late), np.full(4, u.mean()) * b.v_max_V) and not b.in_fallback
    b.voltages(round(1.01 * p.command_timeout_s * 1e9), 5_000_000)
    assert b.in_fallback and b.counters["command_losses"] == 1


def test_repeated_command_losses_latch_the_fallback_within_the_window():
    """``max_command_losses`` losses within ``loss_window_s``: no more hand-backs, the fallback lands;
    losses further apart than the window never latch."""
    b = build_board(SIM, armed=True)
    p = b.params
    timeout, period = round(p.command_timeout_s * 1e9), 20_000_000
    t = 0

    def lose_then_resume(gap_ns: int) -> str:
        nonlocal t
        b.command(np.full(4, 0.5), t, stamp_ns=t)
        t += timeout + period
        b.voltages(t, period)                                    # the loss
        assert b.in_fallback
        t += gap_ns
        return b.command(np.full(4, 0.5), t, stamp_ns=t)

    spaced = round(p.loss_window_s * 1e9) + period               # further apart than the window
    for _ in range(3 * p.max_command_losses):
        assert lose_then_resume(spaced) == "applied" and not b.in_fallback
    assert not b.latched
    results = [lose_then_resume(period) for _ in range(p.max_command_losses)]
    assert results == ["applied"] * (p.max_command_losses - 1) + ["ignored_latched"]
    assert b.latched and b.in_fallback and b.counters["commands_ignored_latched"] == 1
    assert not np.allclose(b.voltages(t + period, period), 0.5 * b.v_max_V)  # the fallback flies
    b.request_arm(False, on_ground=True)                          # a new flight clears the latch
    assert not b.latched


@pytest.mark.slow
@pytest.mark.parametrize("seed", [1, 2, 3])
def test_flapping_uplink_never_flips_the_vehicle(seed):
    """An uplink that loses bursts of ~20 commands (Gilbert-Elliott p 0.02, r 0.05: bad 29 % of the
    time) while the vehicle takes off to 3 m. Before the neutral hold, the 0.15 s timeout and the latch
    (config/board.yaml) the held commands and the fallback/hand-back sequence flipped it in 9 of 9 such
    flights; now it stays within 41 degrees (measured: 21 before the attitude predictor was slowed for
    its margin, docs/gnc.md 5.1) and the latched fallback lands it."""
    from borea_ros.mavlink.closed_loop import fly_flapping

    o = fly_flapping(GilbertElliott(0.02, 0.05), seed=seed)
    assert o.max_tilt_deg < 60.0, o
    c = o.board_counters
    assert c["command_losses"] >= SIM_BOARD.max_command_losses and c["fallback_landings"] == 1, o
    assert o.final_altitude_m < 0.05, o
    assert not o.touched_down or o.touchdown_speed_m_s < 2.0, o


@pytest.mark.slow
@pytest.mark.parametrize("seed", [1, 2])
def test_flapping_downlink_lands_without_flipping(seed):
    """The same bursts on the vehicle's stream: the GNC loses its IMU for ~0.1 s again and again; its
    link-loss failsafe (`descend`, latched) lands the vehicle or keeps it on the ground (measured: max
    tilt 12.5 degrees in 6 flights)."""
    from borea_ros.mavlink.closed_loop import fly_flapping

    o = fly_flapping(GilbertElliott(0.02, 0.05), downlink=True, seed=seed)
    assert o.max_tilt_deg < 30.0, o
    assert o.final_altitude_m < 0.05, o
    assert not o.touched_down or o.touchdown_speed_m_s < 2.0, o

# -- fault channels ---------------------------------------------------------------------------------------
def test_gilbert_elliott_loss_rate_and_burst_length():
    ge = GilbertElliott(p=0.02, r=0.25)
    ch = FaultChannel[int](ChannelFaults(burst=ge), seed=5)
    n = 200_000
    for k in range(n):
        ch.offer(k, k)
    got = {k for k in ch.due(n)}
    lost = [k not in got for k in range(n)]
    runs, cur = [], 0
    for x in lost:
        if x:
            cur += 1
        elif cur:
            runs.append(cur)
            cur = 0
    assert ge.loss_rate == pytest.approx(0.02 / 0.27)
    assert sum(lost) / n == pytest.approx(ge.loss_rate, rel=0.08)
    assert np.mean(runs) == pytest.approx(ge.mean_burst_frames, rel=0.08)     # bursts, not independent loss
    assert ch.counters["burst_lost"] == sum(lost)


def test_duplication_reordering_delay_and_outage():
    f = ChannelFaults(duplicate_probability=0.1, reorder_probability=0.1, reorder_delay_s=0.01,
                      delay_s=0.002, outages=((1.0, 0.5),))
    ch = FaultChannel[int](f, seed=1)
    out = []
    dt = 5_000_000
    for k in range(400):                                      # 2 s at 200 Hz
        ch.offer(k, k * dt)
        out += ch.due(k * dt)
    out += ch.due(10**12)
    c = ch.counters
    assert c["outage_lost"] == 100 and not any(200 <= k < 300 for k in out)
    assert len(out) == 300 + c["duplicated"] and 15 < c["duplicated"] < 45
    inversions = sum(1 for a, b in itertools.pairwise(out) if b < a)
    assert inversions >= c["reordered"] // 2 > 5                              # later frames overtook
    with pytest.raises(ValueError, match="r"):
        GilbertElliott(0.1, 0.0)
    assert parse_burst("0.01,0.3").p == 0.01 and parse_outage("5:2") == (5.0, 2.0)


def test_uplink_duplicates_and_reorders_are_dropped_by_the_board():
    gnc = MavLink.for_gnc("udpin:127.0.0.1:0", CFG).open()
    vl = MavLink.for_vehicle(f"udpout:127.0.0.1:{gnc.local_address[1]}", CFG).open()
    faults = LinkFaults(uplink=ChannelFaults(duplicate_probability=0.3, reorder_probability=0.3,
                                             reorder_delay_s=0.012))
    emu = VehicleEmulator(vl, _AirPlant(), _NoSensors(), CFG, build_board(SIM, armed=True), faults, seed=2)
    try:
        emu.step()
        gnc.recv(0.2)
        for k in range(200):
            gnc.send(m.MAVLink_set_actuator_control_target_message(k * 5000, 0, 1, 1, [0.5] * 4 + [0] * 4))
            emu.step()
        for _ in range(10):
            emu.step()
        c = emu.counters
        assert c["uplink.duplicated"] > 30 and c["uplink.reordered"] > 30
        assert c["commands_stale"] >= c["uplink.duplicated"]                 # every copy and overtaken frame
        assert c["commands_applied"] + c["commands_stale"] == c["uplink.delivered"]
    finally:
        gnc.close()
        vl.close()


@pytest.mark.parametrize("argv, match", [
    (["--burst", "0.1"], "burst"),
    (["--uplink-burst", "0.1,0"], "r"),
    (["--outage", "3"], "START:DURATION"),
    (["--uplink-outage=-1:2"], "START"),
    (["--uplink-drop", "1.5"], "probability"),
    (["--reorder", "nan"], "finite"),
])
def test_emulator_fault_flags_are_validated(argv, match, capsys):
    assert emulator_cli.main(["--mavlink", "udpout:127.0.0.1:1", *argv]) == 2
    err = capsys.readouterr().err.strip()
    assert match in err and "\n" not in err


def test_emulator_fault_flags_build_both_channels():
    args = emulator_cli.parse_args(["--mavlink", "udpin:127.0.0.1:0", "--burst", "0.01,0.2", "--duplicate",
                                    "0.1", "--uplink-outage", "12:2", "--uplink-reorder", "0.05"])
    f = emulator_cli.faults_from_args(args)
    assert f.downlink.burst == GilbertElliott(0.01, 0.2) and f.downlink.duplicate_probability == 0.1
    assert f.uplink.outages == ((12.0, 2.0),) and f.uplink.reorder_probability == 0.05


# -- command loss at 15 m (the whole hardware path, in one process) ---------------------------------------
@pytest.mark.slow
def test_long_uplink_loss_at_15m_lands_softly_on_the_boards_fallback():
    from borea_ros.mavlink.closed_loop import fly_outage

    o = fly_outage(12.0, 60.0, after_s=0.0)                   # commands never come back
    assert o.touched_down and o.touchdown_speed_m_s < 2.0, o
    assert o.board_counters["command_losses"] == 1 and o.board_counters["fallback_landings"] == 1
    assert o.final_altitude_m < 0.05 and math.isfinite(o.touchdown_speed_m_s)


@pytest.mark.slow
def test_two_second_uplink_outage_at_15m_recovers_or_lands_softly():
    """The board flies its fallback for 2 s and reports it (ACTUATOR_OUTPUT_STATUS bit 31, HEARTBEAT
    custom_mode); the GNC's embedded models follow the applied outputs, so the hand-back recovers."""
    from borea_ros.mavlink.closed_loop import fly_outage

    o = fly_outage(12.0, 2.0, after_s=20.0)
    recovered = not o.touched_down and o.final_error_m < 1.0
    assert recovered or (o.touched_down and o.touchdown_speed_m_s < 2.0), o
    assert o.board_counters["command_losses"] == 1 and o.board_counters["handbacks"] == 1, o
    assert o.reacquisition["restarts"] == 0, o                # the GNC saw everything: no restart


@pytest.mark.slow
def test_two_second_outage_both_ways_at_15m_reacquires_then_recovers_or_lands_softly():
    """Uplink and downlink lost together: the GNC's estimate ran open loop for 2 s. It restarts
    navigation from the new measurements and withholds #139 (the board keeps its fallback) until the
    estimate has been valid for ``link.reacquire_settle_s``; then it takes over from where the vehicle is."""
    from borea_ros.mavlink.closed_loop import fly_outage
    from borea_ros.mavlink.config import load_mavlink_config

    settle_ticks = round(load_mavlink_config().link.reacquire_settle_s / 0.02)
    o = fly_outage(12.0, 2.0, both_ways=True, after_s=40.0)   # long enough for the latched descent to land
    recovered = not o.touched_down and o.final_error_m < 1.0
    assert recovered or (o.touched_down and o.touchdown_speed_m_s < 2.0), o
    assert o.reacquisition["restarts"] == 1 and o.reacquisition["resumes"] == 1, o
    assert o.reacquisition["ticks_withheld"] >= settle_ticks, o
    assert o.board_counters["command_losses"] == 1 and o.board_counters["handbacks"] == 1, o


# -- the board reports what it applies (ACTUATOR_OUTPUT_STATUS #375, HEARTBEAT custom_mode) ---------------
def test_board_reports_applied_outputs_and_its_fallback_to_the_gnc():
    from borea_ros.mavlink.gnc_link import GncLink
    from borea_ros.mavlink.samples import BoardOutputSample

    gl = MavLink.for_gnc("udpin:127.0.0.1:0", CFG).open()
    vl = MavLink.for_vehicle(f"udpout:127.0.0.1:{gl.local_address[1]}", CFG).open()
    emu = VehicleEmulator(vl, _AirPlant(), _NoSensors(), CFG, build_board(SIM, armed=True))
    gnc = GncLink(gl, CFG, monotonic_ns=lambda: emu.t_ns, stamp_clock_ns=lambda: emu.t_ns)
    seen: list[BoardOutputSample] = []

    def run(steps: int, command: bool) -> None:
        for _ in range(steps):
            if command:
                gl.send(m.MAVLink_set_actuator_control_target_message(emu.t_ns // 1000 + 1, 0, 1, 1,
                                                                       [0.4] * 4 + [0] * 4))
            emu.step()
            res = gnc.poll(0.0)
            seen.extend(s for s in res.samples if isinstance(s, BoardOutputSample))
    try:
        emu.step()
        gl.recv(0.2)
        run(40, True)                                            # 0.2 s commanded
        assert seen and not gnc.board_fallback
        assert all(np.allclose(s.normalized, 0.4) and not s.fallback for s in seen[1:])
        n0 = len(seen)
        run(120, False)                                          # commands stop: the fallback
        assert emu.board.in_fallback and gnc.board_fallback
        fb = [s for s in seen[n0:] if s.fallback]
        assert fb and not np.allclose(fb[-1].normalized, 0.4)    # the fallback's own outputs, reported
        assert np.allclose(gnc.board_outputs.normalized, emu.voltage_V / emu.v_max_V, atol=0.05)
        assert dict(gnc.status().values)["board_mode"] == "fallback"
        run(5, True)                                             # commands resume: hand-back, told at once
        assert not emu.board.in_fallback and not gnc.board_fallback
        assert emu.counters["handbacks"] == 1
        hb = commands.vehicle_heartbeat(True, fallback=True)
        assert commands.heartbeat_fallback(hb)
        assert not commands.heartbeat_fallback(commands.vehicle_heartbeat(True))
    finally:
        gl.close()
        vl.close()


def test_applied_outputs_equal_to_the_command_give_back_the_embedded_model_command():
    """``applied_command`` of the EMC's own rotor command reproduces its EmcCommand (thrust and tilt
    channels of eqs. 12-13) and leaves the rotor-speed model where the command put it."""
    from borea_sim.signals import PHASE_HOLD, GuidanceState, NavEstimate
    from borea_sim.stack import build_control

    c = build_control(SIM, "emc")
    z3 = (0.0, 0.0, 0.0)
    nav = NavEstimate(0, (0.0, 0.0, 10.0), z3, z3, (0.0, 0.0), (0.0, 0.0), (0.0, 0.0), 0.0, 0.0, 0.0,
                      (0.999, 0.03, -0.02, 0.01), (0.1, -0.05, 0.02), z3, True)
    target = (0.5, -0.3, 10.5)
    ref = GuidanceState(0, target, z3, z3, z3, z3, 0.0, target, PHASE_HOLD, PHASE_HOLD, 0.0)
    for _ in range(30):
        cmd, emc = c.update(nav, ref)
    omega = c.omega_model.copy()
    got = c.applied_command(nav, cmd.normalized, SIM.environment.gravity_m_s2)
    assert np.allclose(c.omega_model, omega, rtol=1e-12)
    assert got.thrust_accel_m_s2 == pytest.approx(emc.thrust_accel_m_s2, rel=1e-9)
    assert got.u_z_m_s2 == pytest.approx(emc.u_z_m_s2, rel=1e-9)
    assert np.allclose(got.u_tilt_1_s2, emc.u_tilt_1_s2, rtol=1e-9)
    c.applied_command(nav, cmd.normalized, SIM.environment.gravity_m_s2)   # same step, applied again: same
    assert np.allclose(c.omega_model, omega, rtol=1e-12)
    idle = c.applied_command(nav, np.zeros(4), SIM.environment.gravity_m_s2)  # board cut the rotors
    decay = math.exp(-SIM.vehicle.rotor.q_per_s * SIM.gnc.timing.control_dt_s)  # eq. 6 over one step
    assert idle.thrust_accel_m_s2 == pytest.approx(emc.thrust_accel_m_s2 * decay**2, rel=1e-9)
