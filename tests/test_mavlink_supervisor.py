"""Supervisor: a pure state machine driven with explicit times (no sockets, no clock)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from borea_ros.mavlink.config import load_mavlink_config
from borea_ros.mavlink.dialect import mavlink2 as m
from borea_ros.mavlink.supervisor import (
    ERROR,
    OK,
    WARN,
    AckSeen,
    ArmOutcome,
    ArmRequest,
    HeartbeatSeen,
    ImuSeen,
    SendArmCommand,
    SendHeartbeat,
    SendMessageInterval,
    Supervisor,
)
from borea_sim.guidance.failsafe import FailsafeMode

CFG = load_mavlink_config()
ARM = m.MAV_CMD_COMPONENT_ARM_DISARM


def make(failsafe: FailsafeMode = FailsafeMode.CUT, **link_overrides) -> Supervisor:
    return Supervisor(dataclasses.replace(CFG.link, **link_overrides), CFG.streams, failsafe)


def of(out, kind):
    return [a for a in out.actions if isinstance(a, kind)]


def healthy(sup: Supervisor, t: float, armed: bool = False):
    return sup.update(t, [HeartbeatSeen(armed), ImuSeen()])


def test_heartbeat_pacing_at_1hz():
    sup = make()
    sent = [t / 100 for t in range(0, 1001) if of(sup.update(t / 100), SendHeartbeat)]
    assert sent == pytest.approx([float(k) for k in range(11)])


def test_health_from_heartbeat_timeout_and_stale_imu():
    sup = make()
    assert not sup.update(0.0).link_healthy
    out = healthy(sup, 0.0)
    assert out.link_healthy
    assert [a.message_name for a in of(out, SendMessageInterval)] == list(CFG.streams.by_message_name())
    assert of(out, SendHeartbeat)                               # we answer a new vehicle at once
    assert of(out, SendMessageInterval)[0].interval_s == CFG.streams.highres_imu_s
    # IMU alone going stale (heartbeat fine) makes the link unhealthy after 100 ms
    sup.update(0.09, [ImuSeen()])
    assert sup.update(0.19).link_healthy
    assert not sup.update(0.1901).link_healthy
    sup.update(0.2, [ImuSeen()])
    hb_timeout = CFG.link.heartbeat_timeout_s
    for t in np.arange(0.25, hb_timeout, 0.05):                   # IMU fresh, heartbeat ageing: still OK
        sup.update(float(t), [ImuSeen()])
    assert sup.update(hb_timeout, [ImuSeen()]).link_healthy      # heartbeat exactly at the timeout: OK
    assert not sup.update(hb_timeout + 1e-4, [ImuSeen()]).link_healthy  # heartbeat timeout
    assert sup.counts["link_lost"] == 2
    # contact regained → streams requested again
    assert len(of(sup.update(hb_timeout + 0.5, [HeartbeatSeen(False), ImuSeen()]), SendMessageInterval)) == 5


def test_arm_acked():
    sup = make()
    healthy(sup, 0.0)
    out = sup.update(0.01, [ArmRequest(True)])
    assert of(out, SendArmCommand) == [SendArmCommand(True, 0)]
    out = sup.update(0.02, [AckSeen(ARM, m.MAV_RESULT_ACCEPTED), ImuSeen()])
    assert of(out, ArmOutcome) == [ArmOutcome(True, "acked", 1, 0)]
    assert out.vehicle_armed and out.rotors_allowed and sup.status().level == OK


def test_arm_timeout_with_retries_and_incrementing_confirmation():
    sup = make(ack_timeout_s=0.5, ack_retries=3)
    sent, outcomes = [], []
    t = 0.0
    for k in range(400):                                        # 4 s at 100 Hz, vehicle never answers
        t = k * 0.01
        ev = [HeartbeatSeen(False), ImuSeen()] if k % 10 == 0 else [ImuSeen()]
        if k == 1:
            ev.append(ArmRequest(True))
        out = sup.update(t, ev)
        sent += [(round(t, 2), a.confirmation) for a in of(out, SendArmCommand)]
        outcomes += of(out, ArmOutcome)
    assert sent == [(0.01, 0), (0.51, 1), (1.01, 2), (1.51, 3)]
    assert outcomes == [ArmOutcome(True, "timeout", 4)]
    assert sup.counts["timeouts"] == 1 and not sup.vehicle_armed
    assert sup.status().level == WARN and "arm timeout" in sup.status().message


def test_denied_in_progress_and_temporarily_rejected():
    sup = make(ack_timeout_s=0.5, ack_retries=1)
    healthy(sup, 0.0)
    sup.update(0.0, [ArmRequest(True)])
    out = sup.update(0.1, [AckSeen(ARM, m.MAV_RESULT_DENIED), ImuSeen()])
    assert of(out, ArmOutcome) == [ArmOutcome(True, "denied", 1, m.MAV_RESULT_DENIED)]
    # IN_PROGRESS extends the wait without a resend
    sup.update(0.1, [ArmRequest(True)])
    sup.update(0.5, [AckSeen(ARM, m.MAV_RESULT_IN_PROGRESS), ImuSeen()])
    assert not of(sup.update(0.61, [ImuSeen()]), SendArmCommand)
    out = sup.update(0.7, [AckSeen(ARM, m.MAV_RESULT_ACCEPTED), ImuSeen()])
    assert of(out, ArmOutcome)[0].outcome == "acked"
    # TEMPORARILY_REJECTED is retried, then reported as denied
    sup.update(0.8, [ImuSeen(), HeartbeatSeen(False)])
    sup.update(0.8, [ArmRequest(True)])
    sup.update(0.85, [AckSeen(ARM, m.MAV_RESULT_TEMPORARILY_REJECTED), ImuSeen()])
    out = sup.update(1.3, [ImuSeen()])
    assert of(out, SendArmCommand) == [SendArmCommand(True, 1)]
    out = sup.update(1.35, [AckSeen(ARM, m.MAV_RESULT_TEMPORARILY_REJECTED), ImuSeen()])  # no retry left
    assert of(out, ArmOutcome) == [ArmOutcome(True, "denied", 2, m.MAV_RESULT_TEMPORARILY_REJECTED)]
    # rejected every time and then silent: denied (not timeout) once the retries are used up
    sup2 = make(ack_timeout_s=0.5, ack_retries=1)
    healthy(sup2, 0.0)
    sup2.update(0.0, [ArmRequest(True)])
    sup2.update(0.05, [AckSeen(ARM, m.MAV_RESULT_TEMPORARILY_REJECTED), ImuSeen()])
    sup2.update(0.5, [ImuSeen()])                               # resend, then no answer at all
    out = sup2.update(1.0, [ImuSeen(), HeartbeatSeen(False)])
    assert of(out, ArmOutcome) == [ArmOutcome(True, "denied", 2, m.MAV_RESULT_TEMPORARILY_REJECTED)]


def test_arming_refused_while_unhealthy_but_disarm_always_sent():
    sup = make()
    out = sup.update(0.0, [ArmRequest(True)])
    assert of(out, ArmOutcome) == [ArmOutcome(True, "refused", 0)] and not of(out, SendArmCommand)
    sup.update(0.1, [HeartbeatSeen(True)])                     # heartbeat but no IMU yet: still unhealthy
    out = sup.update(0.2, [ArmRequest(True)])
    assert of(out, ArmOutcome)[0].outcome == "refused"
    out = sup.update(0.3, [ArmRequest(False)])
    assert of(out, SendArmCommand) == [SendArmCommand(False, 0)]


def test_superseded_request_and_stray_ack():
    sup = make()
    healthy(sup, 0.0)
    sup.update(0.0, [ArmRequest(True)])
    out = sup.update(0.1, [ArmRequest(False), ImuSeen()])
    assert of(out, ArmOutcome) == [ArmOutcome(True, "superseded", 1)]
    assert of(out, SendArmCommand) == [SendArmCommand(False, 0)]
    sup.update(0.15, [AckSeen(ARM, m.MAV_RESULT_ACCEPTED), ImuSeen()])
    sup.update(0.2, [AckSeen(ARM, m.MAV_RESULT_ACCEPTED), ImuSeen()])
    assert sup.counts["stray_acks"] == 1


@pytest.mark.parametrize("mode", [FailsafeMode.CUT, FailsafeMode.DESCEND])
def test_failsafe_on_link_loss_while_armed(mode):
    sup = make(failsafe=mode)
    out = healthy(sup, 0.0, armed=True)
    assert out.rotors_allowed and out.failsafe == FailsafeMode.NONE
    out = sup.update(0.2)                                      # IMU stale
    assert out.failsafe == mode and not out.link_healthy
    assert out.rotors_allowed == (mode == FailsafeMode.DESCEND)  # cut: zeros; descend: control keeps flying
    st = sup.status()
    assert st.level == ERROR and mode.label in st.message
    out = healthy(sup, 0.3, armed=True)                        # link back: failsafe stays latched
    assert out.failsafe == mode
    assert of(sup.update(0.31, [ArmRequest(True)]), ArmOutcome)[0].outcome == "refused"
    out = healthy(sup, 0.4, armed=False)                       # vehicle reports disarmed: cleared
    assert out.failsafe == FailsafeMode.NONE and not out.rotors_allowed and sup.counts["failsafes"] == 1


def test_no_failsafe_when_disarmed_and_status_values():
    sup = make()
    healthy(sup, 0.0)
    out = sup.update(5.0)
    assert out.failsafe == FailsafeMode.NONE and sup.counts["link_lost"] == 1
    st = sup.status({"link.bad_data": 3})
    assert st.level == WARN and st.message == "vehicle heartbeat lost"
    values = dict(st.values)
    assert values["link.bad_data"] == "3" and values["heartbeats"] == "1"
    assert values["link_healthy"] == "false"
    assert make().status().message == "waiting for vehicle heartbeat"


def test_descend_stops_commanding_after_the_blind_flight_bound():
    """IMU silent under DESCEND: control flies its predictors at most blind_descent_max_s, then the rotor
    commands stop so that the board's own fallback (from its IMU) flies; commands resume with the IMU."""
    sup = make(FailsafeMode.DESCEND)
    healthy(sup, 0.0, armed=True)
    bound = CFG.link.blind_descent_max_s
    out = sup.update(0.5)                                       # IMU stale: descend, still commanding
    assert out.failsafe == FailsafeMode.DESCEND and out.rotors_allowed
    out = sup.update(bound + 0.01)
    assert not out.rotors_allowed and sup.counts["blind_handovers"] == 1
    st = sup.status()
    assert st.level == ERROR and "fallback" in st.message and dict(st.values)["blind"] == "true"
    out = sup.update(bound + 0.1, [HeartbeatSeen(True), ImuSeen()])  # IMU back: commanding again, latched
    assert out.rotors_allowed and out.failsafe == FailsafeMode.DESCEND
    assert FailsafeMode.CUT.label == "cut" and FailsafeMode.parse("descend") == FailsafeMode.DESCEND


def test_forced_disarm_is_sent_with_the_force_flag():
    sup = make()
    healthy(sup, 0.0, armed=True)
    out = sup.update(0.01, [ArmRequest(False, force=True)])
    assert of(out, SendArmCommand) == [SendArmCommand(False, 0, True)]
    out = sup.update(0.6)                                       # lost ACK: the resend keeps the flag
    assert of(out, SendArmCommand) == [SendArmCommand(False, 1, True)]
