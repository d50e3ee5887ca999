"""hardware/ardupilot/scripts/borea_board.lua against a stand-in of ArduPilot's scripting bindings.

The script is run by a real Lua interpreter (PyPI ``lupa``) on a fake clock, with the bindings it uses
(``millis``, ``mavlink``, ``SRV_Channels``, ``arming``, ``vehicle``, ``param``, ``MotorsMatrix``, ``gcs``)
played by a small Lua prelude that records what the script does; #139 and HEARTBEAT frames are packed
by pymavlink and handed over in ArduPilot's ``mavlink_message_t`` layout. This checks the script's
logic (the contract's rules); what only ArduPilot can show (its scheduler, its LAND, its outputs) is
the SITL test's (tests/test_sitl_ardupilot.py) and docs/mavlink.md's. Skipped if lupa is missing.
"""

from __future__ import annotations

import struct
from pathlib import Path

import pytest

from borea_ros.mavlink.dialect import mavlink2 as m

lupa = pytest.importorskip("lupa", reason="lupa (PyPI) not installed: no Lua interpreter for the script")

SCRIPT = Path(__file__).resolve().parents[1] / "hardware" / "ardupilot" / "scripts" / "borea_board.lua"
LOOP_MS = 5

PRELUDE = r"""
T = {now = 0, armed = false, mode = 4, auth = nil, auth_msg = nil, rx = {}, out = {}, texts = {},
     matrix = {}, modes = {}}
local U = {}
U.__index = U
U.__sub = function(a, b) return setmetatable({v = a.v - (type(b) == "table" and b.v or b)}, U) end
function U:toint() return self.v end
function millis() return setmetatable({v = T.now}, U) end
local P = {MOT_PWM_MIN = 1000, MOT_PWM_MAX = 2000, SYSID_THISMAV = 1}
param = {}
function param:add_table() return true end
function param:add_param(_, _, name, default) P["BOREA_" .. name] = default; return true end
function param:get(name) return P[name] end
function Parameter(name) return {get = function() return P[name] end} end
T.P = P
MotorsMatrix = {}
function MotorsMatrix:add_motor_raw(k, r, p, y, o) T.matrix[#T.matrix + 1] = {k, r, p, y, o} end
function MotorsMatrix:init(n) return n == 4 end
motors = {set_frame_string = function() end}
arming = {}
function arming:get_aux_auth_id() return 1 end
function arming:set_aux_auth_passed() T.auth = true end
function arming:set_aux_auth_failed(_, msg) T.auth, T.auth_msg = false, msg end
function arming:is_armed() return T.armed end
mavlink = {init = function() end, register_rx_msgid = function() return true end}
function mavlink:receive_chan()
  if #T.rx == 0 then return nil end
  return table.remove(T.rx, 1), 0, millis()
end
SRV_Channels = {}
function SRV_Channels:set_output_pwm_chan_timeout(chan, pwm, timeout)
  T.out[chan] = {pwm = pwm, untl = T.now + timeout}
end
vehicle = {}
function vehicle:get_mode() return T.mode end
function vehicle:set_mode(mode) T.mode = mode; T.modes[#T.modes + 1] = mode; return true end
function vehicle:set_target_velocity_NED() T.vel_targets = (T.vel_targets or 0) + 1; return true end
function vehicle:start_takeoff(alt) T.takeoff = alt; return T.mode == 4 end
T.down = 0.0
ahrs = {get_velocity_NED = function() return {} end,
        get_relative_position_D_home = function() return T.down end}
gcs = {}
function gcs:send_text(sev, text) T.texts[#T.texts + 1] = text end
-- the script may define no global and read no undefined one (a misspelt local is a bug on the board)
setmetatable(_G, {__newindex = function(_, k) error("global assigned: " .. tostring(k), 2) end,
                  __index = function(_, k) error("undefined global: " .. tostring(k), 2) end})
"""


def frame(msg, src=(1, 191)) -> bytes:
    """A pymavlink frame as ArduPilot hands it to a script: mavlink_message_t (checksum first)."""
    mav = m.MAVLink(None, srcSystem=src[0], srcComponent=src[1])
    raw = msg.pack(mav)
    crc = raw[10 + raw[1]: 12 + raw[1]]
    return crc + raw[:10] + raw[10:10 + raw[1]]


def cmd139(u, t_us=0, group=0):
    return m.MAVLink_set_actuator_control_target_message(t_us, group, 1, 1, [*u, 0.0, 0.0, 0.0, 0.0])


def gnc_heartbeat():
    return m.MAVLink_heartbeat_message(m.MAV_TYPE_ONBOARD_CONTROLLER, m.MAV_AUTOPILOT_INVALID, 0, 0, 4, 3)


class Board:
    def __init__(self) -> None:
        from lupa import LuaRuntime

        self.lua = LuaRuntime()
        self.lua.execute(PRELUDE)
        self.T = self.lua.globals().T
        ret = self.lua.execute(SCRIPT.read_text())
        self.fn = ret[0]
        self._push = self.lua.eval("function(s) T.rx[#T.rx + 1] = s end")   # bytes stay Lua bytes

    def push(self, msg, src=(1, 191)) -> None:
        self._push(frame(msg, src))

    def step(self, n: int = 1) -> None:
        for _ in range(n):
            self.T.now += LOOP_MS
            self.fn, _delay = self.fn()
            errors = [t for t in self.texts() if "script error" in t]
            assert not errors, errors                     # the script's pcall would hide it on a board

    def outputs(self) -> list[int | None]:
        """What ArduPilot would drive on servo 1..4 now (None: the override lapsed, its own mixer)."""
        out = []
        for ch in range(4):
            o = self.T.out[ch]
            out.append(int(o.pwm) if o is not None and self.T.now < o.untl else None)
        return out

    def texts(self) -> list[str]:
        return [self.T.texts[i] for i in range(1, len(self.T.texts) + 1)]


def armed_and_commanded(b: Board) -> None:
    b.push(gnc_heartbeat())
    b.step()
    b.T.armed = True


def test_pwm_is_exact_in_every_frame_and_the_motor_matrix_is_borea_plus():
    b = Board()
    armed_and_commanded(b)
    u = (0.11, 0.12, 0.13, 0.14)
    for _ in range(100):                                  # 2 s at 50 Hz, a loop of 5 ms
        b.push(cmd139(u))
        b.step()
        assert b.outputs() == [1110, 1120, 1130, 1140]
        b.step(3)
        assert b.outputs() == [1110, 1120, 1130, 1140]
    # motor k-1 = Borea rotor k: front, left, back, right; roll +1 = left, pitch +1 = front, yaw +1 = CCW
    # (docs/mavlink.md section 1: s = (-1, +1, -1, +1), s = -1 spins counter-clockwise seen from above)
    rows = {int(r[1]): (int(r[2]), int(r[3]), int(r[4])) for r in b.T.matrix.values()}
    assert rows == {0: (0, 1, 1), 1: (1, 0, -1), 2: (0, -1, 1), 3: (-1, 0, -1)}


def test_command_loss_releases_the_outputs_and_lands_then_fresh_commands_hand_back():
    b = Board()
    armed_and_commanded(b)
    for _ in range(20):
        b.push(cmd139((0.5, 0.6, 0.5, 0.6)))
        b.step(4)
    t_last = b.T.now - 3 * LOOP_MS                        # the last command was applied 3 loops ago
    b.step(4)                                             # 35 ms late: held neutral (mean, no torque)
    assert b.outputs() == [1550] * 4
    released = landed = None
    while b.T.now < t_last + 400:
        b.step()
        if released is None and b.outputs() == [None] * 4:
            released = b.T.now - t_last
        if landed is None and b.T.mode == 9:
            landed = b.T.now - t_last
    assert released is not None and released <= 150 + 2 * LOOP_MS          # the override timeout
    assert landed is not None and landed <= 150 + 2 * LOOP_MS               # LAND, ArduPilot's own
    assert any("LAND" in t for t in b.texts())
    b.push(cmd139((0.4, 0.4, 0.4, 0.4)))                  # fresh command: hand-back to the mode before
    b.step()
    assert b.T.mode == 4 and b.outputs() == [1400] * 4
    assert any("hand-back" in t for t in b.texts())


def test_the_third_loss_within_30s_latches_land():
    b = Board()
    armed_and_commanded(b)
    for loss in range(3):
        for _ in range(10):
            b.push(cmd139((0.5,) * 4))
            b.step(4)
        b.step(40)                                        # 200 ms silent: a loss
        assert b.T.mode == 9, loss
    b.push(cmd139((0.5,) * 4))
    b.step()
    assert b.T.mode == 9 and b.outputs() == [None] * 4    # latched: no hand-back, ArduPilot lands
    b.T.armed = False                                     # LAND disarmed at touchdown: all reset
    b.step()
    assert any("disarmed" in t for t in b.texts())


def test_ordering_stale_dropped_zero_not_set_restart_after_one_second():
    b = Board()
    armed_and_commanded(b)
    t0 = 10_000_000_000                                   # 10 000 s of vehicle time, µs
    b.push(cmd139((0.2,) * 4, t0))
    b.step()
    b.push(cmd139((0.9,) * 4, t0 - 20_000))               # reordered: older, dropped
    b.step()
    assert b.outputs() == [1200] * 4
    b.push(cmd139((0.9,) * 4, t0))                        # duplicate: dropped
    b.step()
    assert b.outputs() == [1200] * 4
    b.push(cmd139((0.3,) * 4, 0))                         # 0 = not set: applied
    b.step()
    assert b.outputs() == [1300] * 4
    b.push(cmd139((0.35,) * 4, t0 - 5_000_000))           # 5 s older: a restarted GNC, a new stream
    b.step()
    assert b.outputs() == [1350] * 4
    b.push(cmd139((0.4,) * 4, t0 - 5_000_000 + 20_000))   # and it continues
    b.step()
    assert b.outputs() == [1400] * 4


def test_junk_and_strangers_never_move_the_motors_and_arming_needs_the_gnc_heartbeat():
    b = Board()
    b.step()
    assert b.T.auth is False and "GNC heartbeat" in b.T.auth_msg
    b.push(gnc_heartbeat(), src=(255, 190))               # a ground station is not the GNC
    b.step()
    assert b.T.auth is False
    b.push(gnc_heartbeat())
    b.step()
    assert b.T.auth is True
    b.T.now += 2600                                        # heartbeat older than 2.5 s: not armable
    b.step()
    assert b.T.auth is False
    armed_and_commanded(b)
    b.push(cmd139((0.7,) * 4), src=(1, 1))                # not from the GNC
    b.push(cmd139((0.7,) * 4, group=1))                   # another group
    b.push(cmd139((float("nan"), 0.7, 0.7, 0.7)))         # NaN
    b.step()
    assert b.outputs() == [None] * 4
    b.push(cmd139((1.7, -0.5, 0.5, 0.5)))                 # clipped to [0, 1]
    b.step()
    assert b.outputs() == [2000, 1000, 1500, 1500]
    b._push(struct.pack("<H", 0) + bytes([0xFD, 3, 0, 0, 0, 1, 191, 139, 0, 0]) + b"\x01")
    b.step()                                   # MAVLink 2 trims trailing zeros: a 1-byte #139 is u = 0
    assert b.outputs() == [1000] * 4 and not any("script error" in t for t in b.texts())


def test_lift_off_declares_an_ardupilot_take_off_then_its_targets_follow_the_vehicle():
    """ArduCopter's GUIDED stays "landed" until a take-off: without one, its LAND after a loss would
    start at ground idle. The script declares one at lift-off, then lets its velocity target follow."""
    b = Board()
    armed_and_commanded(b)
    for _ in range(20):                                   # on the ground: nothing declared
        b.push(cmd139((0.3,) * 4))
        b.step(4)
    assert b.T.takeoff is None and not b.T.vel_targets
    b.T.down = -0.5                                       # 0.5 m up in ArduPilot's estimate
    b.push(cmd139((0.6,) * 4))
    b.step()
    assert b.T.takeoff == pytest.approx(1.5) and any("lift-off" in t for t in b.texts())
    for _ in range(150):                                  # 3 s: spool-up time, then follow
        b.push(cmd139((0.6,) * 4))
        b.step(4)
    assert b.T.vel_targets and b.T.vel_targets > 100
    b.T.armed = False                                     # disarmed: the next flight declares again
    b.step()
    b.T.armed, b.T.takeoff = True, None
    b.push(cmd139((0.6,) * 4))
    b.step()
    assert b.T.takeoff == pytest.approx(1.5)
