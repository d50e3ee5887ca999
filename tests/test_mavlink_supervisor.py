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
    assert [a.message_name for a in of(out, SendMessageInterval)] == ["HIGHRES_IMU"]  # one in flight
    assert of(out, SendHeartbeat)                               # we answer a new vehicle at once
    assert of(out, SendMessageInterval)[0].interval_s == CFG.streams.imu_s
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
    again = of(sup.update(hb_timeout + 0.5, [HeartbeatSeen(False), ImuSeen()]), SendMessageInterval)
    assert [a.message_name for a in again] == ["HIGHRES_IMU"]   # the first of the five, asked again


def test_time_we_did_not_watch_does_not_age_the_vehicle():
    """A stall of our own (OwnStall: the whole machine froze 150 ms, the vehicle stub with it) is no
    evidence of a silent vehicle; a vehicle that stays silent while we poll is still lost after 0.1 s."""
    from borea_ros.mavlink.supervisor import OwnStall

    sup = make()
    healthy(sup, 0.0)
    sup.update(0.05, [ImuSeen()])
    assert sup.update(0.2, [OwnStall(0.15)]).link_healthy       # 150 ms frozen: not counted
    assert sup.update(0.25).link_healthy                        # 50 ms of watched silence
    assert not sup.update(0.3001).link_healthy                  # 100 ms of watched silence: lost
    assert sup.counts["own_stalls"] == 1 and sup.counts["link_lost"] == 1


def test_own_stall_is_sent_by_the_link_only_after_a_gap_between_polls():
    from borea_ros.mavlink.gnc_link import GncLink
    from borea_ros.mavlink.link import MavLink

    t = {"ns": 0}
    gl = MavLink.for_gnc("udpin:127.0.0.1:0", CFG).open()
    try:
        gnc = GncLink(gl, CFG, monotonic_ns=lambda: t["ns"], stamp_clock_ns=lambda: t["ns"])
        for k in range(10):                                     # polled every 20 ms: no stall
            t["ns"] = k * 20_000_000
            gnc.poll(0.0)
        assert gnc.supervisor.counts["own_stalls"] == 0
        t["ns"] += round((CFG.link.own_stall_s + 0.01) * 1e9)
        gnc.poll(0.0)
        assert gnc.supervisor.counts["own_stalls"] == 1
    finally:
        gl.close()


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
    sup = make(arm_link_wait_s=0.0)
    out = sup.update(0.0, [ArmRequest(True)])
    assert of(out, ArmOutcome) == [ArmOutcome(True, "refused", 0)] and not of(out, SendArmCommand)
    sup.update(0.1, [HeartbeatSeen(True)])                     # heartbeat but no IMU yet: still unhealthy
    out = sup.update(0.2, [ArmRequest(True)])
    assert of(out, ArmOutcome)[0].outcome == "refused"
    out = sup.update(0.3, [ArmRequest(False)])
    assert of(out, SendArmCommand) == [SendArmCommand(False, 0)]


def test_arm_before_the_link_is_up_waits_for_it_bounded():
    sup = make(arm_link_wait_s=2.0)
    out = sup.update(0.0, [ArmRequest(True)])
    assert not of(out, ArmOutcome) and not of(out, SendArmCommand) and sup.arm_waiting
    assert "arm waits for the link" in sup.status().message
    out = healthy(sup, 1.5)                                     # the vehicle appears: the arm goes out
    assert of(out, SendArmCommand) == [SendArmCommand(True, 0)] and not sup.arm_waiting
    out = sup.update(1.6, [AckSeen(ARM, m.MAV_RESULT_ACCEPTED), ImuSeen()])
    assert of(out, ArmOutcome)[0].outcome == "acked"
    late = make(arm_link_wait_s=2.0)
    late.update(0.0, [ArmRequest(True)])
    assert not of(late.update(1.9), ArmOutcome)
    assert of(late.update(2.0), ArmOutcome) == [ArmOutcome(True, "refused", 0)]   # never came: refused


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
    out = healthy(sup, 0.4, armed=False)                       # a "disarmed" heartbeat never clears it
    assert out.failsafe == mode and sup.counts["failsafes"] == 1
    out = sup.update(0.41, [ArmRequest(True), ImuSeen()])      # the operator does: `borea arm`
    assert out.failsafe == FailsafeMode.NONE and of(out, SendArmCommand) == [SendArmCommand(True, 0)]
    assert sup.counts["failsafes_cleared"] == 1


def test_failsafe_cleared_by_an_accepted_operator_disarm_and_battery_request():
    from borea_ros.mavlink.supervisor import FailsafeRequest

    sup = make(FailsafeMode.CUT)
    healthy(sup, 0.0, armed=True)
    out = sup.update(0.01, [FailsafeRequest(FailsafeMode.DESCEND, "battery low"), ImuSeen()])
    assert out.failsafe == FailsafeMode.DESCEND and out.rotors_allowed
    assert "battery low" in sup.status().message
    sup.update(0.02, [ArmRequest(False), ImuSeen()])
    out = sup.update(0.03, [AckSeen(ARM, m.MAV_RESULT_ACCEPTED), ImuSeen()])
    assert out.failsafe == FailsafeMode.NONE and not out.vehicle_armed


def _answer_streams(sup, t, result=m.MAV_RESULT_ACCEPTED, seen=frozenset(), steps=20):
    """Let the supervisor request every stream; ACK each with ``result``; ``seen`` streams arrive."""
    from borea_ros.mavlink.supervisor import MessagesSeen

    asked, acks = [], []
    for _ in range(steps):
        t += 0.01
        out = sup.update(t, [HeartbeatSeen(False), ImuSeen(), MessagesSeen(frozenset(seen)), *acks])
        acks = [AckSeen(m.MAV_CMD_SET_MESSAGE_INTERVAL, result) for _ in of(out, SendMessageInterval)]
        asked += [a.message_name for a in of(out, SendMessageInterval)]
    return asked, t


def test_streams_requested_one_at_a_time_until_acked_and_seen():
    sup = make()
    names = list(CFG.streams.by_message_name())
    asked, _ = _answer_streams(sup, 0.0, seen=frozenset(names))
    assert asked == names                                       # each once, in order, one in flight
    assert all(v == "ok" for k, v in sup.status().values if k.startswith("stream."))
    assert sup.status().level == OK


def test_lost_ack_is_retried_and_missing_stream_is_an_error_naming_it():
    from borea_ros.mavlink.supervisor import MessagesSeen

    sup = make(stream_retry_s=0.2, stream_retries=2)
    names = list(CFG.streams.by_message_name())
    seen = frozenset(n for n in names if n != "GPS_RAW_INT")   # the vehicle never sends GPS
    t, requests, acks = 0.0, [], []
    for _ in range(400):
        t += 0.01
        out = sup.update(t, [HeartbeatSeen(False), ImuSeen(), MessagesSeen(seen), *acks])
        asked = [a.message_name for a in of(out, SendMessageInterval)]
        requests += asked
        acks = [AckSeen(m.MAV_CMD_SET_MESSAGE_INTERVAL, m.MAV_RESULT_ACCEPTED)] * len(asked)
        if requests == ["HIGHRES_IMU"]:                         # the very first ACK is lost
            acks = []
    assert requests.count("HIGHRES_IMU") == 2                   # lost ACK: asked again
    assert requests.count("GPS_RAW_INT") == 3                   # 1 + stream_retries, then given up
    st = sup.status()
    assert st.level == ERROR and "GPS_RAW_INT missing" in st.message
    values = dict(st.values)
    assert values["stream.GPS_RAW_INT"] == "missing" and values["stream.HIGHRES_IMU"] == "ok"
    sup.update(t + 0.01, [HeartbeatSeen(False), ImuSeen(), MessagesSeen(frozenset({"GPS_RAW_INT"}))])
    assert sup.status().level == OK                             # it showed up after all


def test_denied_stream_is_an_error_naming_it():
    sup = make()
    asked, _ = _answer_streams(sup, 0.0, result=m.MAV_RESULT_DENIED)
    st = sup.status()
    assert asked[:2] == list(CFG.streams.imu_messages)          # the IMU's alternative asked in its place
    assert st.level == ERROR and "stream SCALED_IMU denied" in st.message and "HIGHRES_IMU" not in st.message
    assert "stream GPS_RAW_INT denied" in st.message


def test_denied_highres_imu_falls_back_to_scaled_imu_once():
    """A stock ArduPilot of 2024 denies HIGHRES_IMU ("No ap_message for mavlink id (105)"): the IMU
    stream becomes SCALED_IMU (config imu_messages), OK once it flows, with one note; no ERROR."""
    from borea_ros.mavlink.supervisor import MessagesSeen

    sup = make()
    t, requests, acks = 0.0, [], []
    for _ in range(300):
        t += 0.01
        seen = frozenset(n for n in (*CFG.streams.by_message_name(), "SCALED_IMU") if n != "HIGHRES_IMU")
        out = sup.update(t, [HeartbeatSeen(False), ImuSeen(), MessagesSeen(seen), *acks])
        asked = [a.message_name for a in of(out, SendMessageInterval)]
        requests += asked
        acks = [AckSeen(m.MAV_CMD_SET_MESSAGE_INTERVAL, m.MAV_RESULT_DENIED if a == "HIGHRES_IMU"
                        else m.MAV_RESULT_ACCEPTED) for a in asked]
    assert requests[:2] == ["HIGHRES_IMU", "SCALED_IMU"] and requests.count("HIGHRES_IMU") == 1
    values = dict(sup.status().values)
    assert values["stream.SCALED_IMU"] == "ok" and "stream.HIGHRES_IMU" not in values
    assert sup.status().level == OK
    assert [n for n in sup.notes if "HIGHRES_IMU" in n] == [
        "stream HIGHRES_IMU denied by the vehicle (MAV_RESULT 2): asking for SCALED_IMU instead"]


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
