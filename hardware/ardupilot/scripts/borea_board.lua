--[[
Borea board on stock ArduPilot Copter: the vehicle side of the Borea MAVLink contract (docs/mavlink.md
sections 1 and 1b), written for this project.

What it does, every loop:
  * takes SET_ACTUATOR_CONTROL_TARGET (#139, group 0) from the Borea GNC (system BOREA_GNC_SYS,
    component BOREA_GNC_COMP): controls[1..4] = Borea rotors 1..4 (front, left, back, right), 0..1;
    a stamp not newer than the newest applied is dropped (reordered/duplicated), one older by more
    than 1 s starts a new stream (a restarted GNC), time_usec = 0 is "not set";
  * drives Motor k = SERVO k with PWM = MOT_PWM_MIN + (MOT_PWM_MAX - MOT_PWM_MIN) * u_k as an override
    that lapses by itself after BOREA_CMD_TMO ms (SRV_Channels:set_output_pwm_chan_timeout), so a dead
    script or a dead uplink cannot hold a motor command;
  * a command older than BOREA_NEUTRAL ms is held neutral (its mean on every rotor: thrust, no torque);
  * command loss (armed, commanded, nothing fresh for BOREA_CMD_TMO ms): ArduPilot's own LAND, which
    disarms at touchdown; a fresh command hands control back (the mode before the loss) unless this was
    the BOREA_MAX_LOSS-th loss within BOREA_LOSS_WIN s: then LAND is latched until disarmed;
  * arming only with a live GNC heartbeat (younger than BOREA_HB_TMO ms): ArduPilot's auxiliary arming
    authority (arming:get_aux_auth_id / set_aux_auth_passed / set_aux_auth_failed);
  * the scripted motor matrix (FRAME_CLASS 15): Borea's "+" geometry and spin directions (front and
    back counter-clockwise, left and right clockwise seen from above, eq. 9), so ArduPilot's own LAND
    flies the same airframe with the same motor numbering;
  * while commanded in GUIDED: ArduPilot's velocity target follows the measured velocity, so its
    controllers (running but overridden) do not wind up before a fallback starts from them.

The applied outputs are ArduPilot's SERVO_OUTPUT_RAW (stream rate SRn_RC_CHAN in borea.parm; the GNC
reads it as its applied-outputs report, config/mavlink.yaml servo_outputs); the fallback is told by the
heartbeat's custom_mode (LAND = 9). The sensor streams are ArduPilot's own, requested by the GNC with
SET_MESSAGE_INTERVAL.

What Lua cannot guarantee (README.md): the loop period (the scripting thread is a low-priority
thread with an instruction budget; LOOP_MS is a request, not a deadline), the heap (SCR_HEAP_SIZE;
out of memory stops the script: the overrides then lapse within BOREA_CMD_TMO and ArduPilot's
mode flies), and nothing here is faster than the override timeout.
--]]

local MAV_HEARTBEAT = 0
local MAV_SET_ACTUATOR_CONTROL_TARGET = 139
local MODE_GUIDED = 4
local MODE_LAND = 9                 -- ArduCopter mode numbers (ArduCopter/mode.h)
local LOOP_MS = 5                   -- requested loop period: the 200 Hz plant step (Table 2)
local RX_PER_LOOP = 16              -- messages drained per loop (50 Hz #139 + 1 Hz heartbeat: plenty)
local STALE_WINDOW_US16 = 15        -- "older by more than 1 s": 15 x 65.536 ms (upper 16-bit word units)
local SEV_CRITICAL, SEV_WARNING, SEV_INFO = 2, 4, 6

-- parameters (BOREA_*): defaults are the contract's (config/board.yaml, docs/mavlink.md 1b)
local PARAM_KEY = 73
assert(param:add_table(PARAM_KEY, "BOREA_", 8), "Borea: could not add the BOREA_ parameter table")
local function add(n, name, default)
  assert(param:add_param(PARAM_KEY, n, name, default), "Borea: could not add BOREA_" .. name)
  return Parameter("BOREA_" .. name)
end
local P_CMD_TMO = add(1, "CMD_TMO", 150)     -- ms: command timeout = override timeout (board.yaml 0.15 s)
local P_NEUTRAL = add(2, "NEUTRAL", 30)      -- ms: late command held neutral (board.yaml 0.03 s)
local P_HB_TMO = add(3, "HB_TMO", 2500)      -- ms: GNC heartbeat freshness for arming (mavlink.yaml 2.5 s)
local P_MAX_LOSS = add(4, "MAX_LOSS", 3)     -- the 3rd command loss ...
local P_LOSS_WIN = add(5, "LOSS_WIN", 30)    -- ... within 30 s latches LAND (board.yaml)
local P_GNC_SYS = add(6, "GNC_SYS", 1)       -- the GNC's ids (config/mavlink.yaml gnc)
local P_GNC_COMP = add(7, "GNC_COMP", 191)

-- the Borea "+" motor matrix: motor k-1 = Borea rotor k. ArduPilot's factors: roll +1 = left motor,
-- pitch +1 = front motor, yaw +1 = counter-clockwise spin (its reaction turns the body clockwise)
MotorsMatrix:add_motor_raw(0,  0,  1,  1, 1)   -- rotor 1 front, CCW
MotorsMatrix:add_motor_raw(1,  1,  0, -1, 4)   -- rotor 2 left,  CW
MotorsMatrix:add_motor_raw(2,  0, -1,  1, 3)   -- rotor 3 back,  CCW
MotorsMatrix:add_motor_raw(3, -1,  0, -1, 2)   -- rotor 4 right, CW
assert(MotorsMatrix:init(4), "Borea: MotorsMatrix init failed (FRAME_CLASS must be 15, scripting matrix)")
motors:set_frame_string("Borea plus")

local aux_id = arming:get_aux_auth_id()
assert(aux_id, "Borea: no auxiliary arming authority id free")
mavlink:init(2, 20)
mavlink:register_rx_msgid(MAV_HEARTBEAT)
mavlink:register_rx_msgid(MAV_SET_ACTUATOR_CONTROL_TARGET)

-- looked up once: param:get by name searches ArduPilot's whole parameter table, too slow for every #139
local MY_SYSID = param:get("SYSID_THISMAV") or param:get("MAV_SYSID") or 1   -- renamed in newer releases
local pwm_min = param:get("MOT_PWM_MIN")
local pwm_max = param:get("MOT_PWM_MAX")
assert(pwm_min and pwm_max and pwm_max > pwm_min, "Borea: MOT_PWM_MIN/MOT_PWM_MAX not set (borea.parm)")

-- state
local last_hb_ms = nil          -- last GNC heartbeat (uint32 ms)
local auth_passed = nil         -- what ArduPilot's auxiliary arming authority was last told
local cmd = nil                 -- newest fresh command {u = {4}, rx_ms}, not applied yet
local last_cmd = nil            -- the command applied last (its mean is the neutral hold)
local applied_ms = nil          -- when the newest command was applied
local neutral = false           -- the held command was made neutral
local commanded = false         -- armed and commanded since arming
local fallback = false          -- flying ArduPilot's LAND after a command loss
local latched = false           -- no more hand-backs until disarmed
local mode_before = MODE_GUIDED
local losses = {}               -- times (ms) of recent command losses
local newest_stamp = nil        -- newest applied stamp, four 16-bit words (high first)
local takeoff_ms = nil          -- when ArduPilot was told of the lift-off (GUIDED take-off)
local counts = {applied = 0, stale = 0, rejected = 0, losses = 0, handbacks = 0}

local function age_ms(t)
  return (millis() - t):toint()
end

-- #139 payload (MAVLink 2, fields by size): time_usec u64, controls f32[8], group_mlx, target sys/comp.
-- MAVLink 2 trims trailing zero bytes: pad before unpacking. Lua here has 32-bit integers and floats,
-- so the 64-bit stamp is kept as four 16-bit words.
local function decode_139(payload)
  payload = payload .. string.rep("\0", 43)
  local w0, w1, w2, w3, off = string.unpack("<I2I2I2I2", payload)
  local u = {}
  for k = 1, 8 do
    u[k], off = string.unpack("<f", payload, off)
  end
  local group, tsys, tcomp = string.unpack("<BBB", payload, off)
  return {w3, w2, w1, w0}, u, group, tsys, tcomp
end

-- -1 older, 0 same, 1 newer (lexicographic on the 16-bit words, high first)
local function compare(a, b)
  for i = 1, 4 do
    if a[i] ~= b[i] then
      return a[i] > b[i] and 1 or -1
    end
  end
  return 0
end

local function much_older(stamp, newest)
  if stamp[1] ~= newest[1] or stamp[2] ~= newest[2] then
    return true
  end
  return newest[3] - stamp[3] > STALE_WINDOW_US16
end

local function fresh_stamp(stamp)
  if stamp[1] == 0 and stamp[2] == 0 and stamp[3] == 0 and stamp[4] == 0 then
    return true                                   -- 0 = not set: no ordering check
  end
  if newest_stamp == nil or compare(stamp, newest_stamp) > 0 or much_older(stamp, newest_stamp) then
    newest_stamp = stamp
    return true
  end
  return false
end

local function on_message(msg)
  -- mavlink_message_t as the script receives it: checksum(2) magic len incompat compat seq sysid compid
  -- msgid(3), then the payload
  local _, len, _, _, _, sysid, compid, msgid = string.unpack("<BBBBBBBI3", msg, 3)
  if sysid ~= P_GNC_SYS:get() or compid ~= P_GNC_COMP:get() then
    return
  end
  if msgid == MAV_HEARTBEAT then
    last_hb_ms = millis()
    return
  end
  if msgid ~= MAV_SET_ACTUATOR_CONTROL_TARGET then
    return
  end
  local stamp, u, group, tsys, tcomp = decode_139(string.sub(msg, 13, 12 + len))
  if group ~= 0 or (tsys ~= 0 and tsys ~= MY_SYSID) or (tcomp ~= 0 and tcomp ~= 1) then
    counts.rejected = counts.rejected + 1
    return
  end
  for k = 1, 4 do
    if u[k] ~= u[k] then                          -- NaN: never flown on
      counts.rejected = counts.rejected + 1
      return
    end
    u[k] = math.max(0.0, math.min(1.0, u[k]))
  end
  if not fresh_stamp(stamp) then
    counts.stale = counts.stale + 1
    return
  end
  cmd = {u = u, rx_ms = millis()}
end

local function set_outputs(u, timeout_ms)
  local span = pwm_max - pwm_min
  for k = 1, 4 do
    SRV_Channels:set_output_pwm_chan_timeout(k - 1, math.floor(pwm_min + span * u[k] + 0.5), timeout_ms)
  end
end

local function reset()
  cmd, last_cmd, applied_ms, neutral, newest_stamp = nil, nil, nil, false, nil
  commanded, fallback, latched, losses, takeoff_ms = false, false, false, {}, nil
end

local function command_loss()
  local now = millis()
  local window = P_LOSS_WIN:get() * 1000
  local recent = {}
  for _, t in ipairs(losses) do
    if (now - t):toint() <= window then
      recent[#recent + 1] = t
    end
  end
  recent[#recent + 1] = now
  losses = recent
  counts.losses = counts.losses + 1
  latched = #losses >= P_MAX_LOSS:get()
  mode_before = vehicle:get_mode()
  fallback = true
  vehicle:set_mode(MODE_LAND)
  gcs:send_text(SEV_CRITICAL, string.format("Borea: GNC commands lost (%d in %d s)%s: LAND", #losses,
    P_LOSS_WIN:get(), latched and ", latched" or ""))
end

-- ArduPilot must know it flies, or its LAND after a loss would start "landed" (motors at ground idle,
-- then disarm: ArduCopter's GUIDED stays land_complete until a take-off). When the GNC lifts the
-- vehicle off, ArduPilot is told with a GUIDED take-off; once its motors are at full range
-- (TAKEOFF_SPOOL_MS later) its velocity target follows the measured velocity, so its overridden
-- controllers hold what the vehicle does instead of winding up.
local TAKEOFF_ABOVE_M = 0.3       -- lift-off: 0.3 m above home in ArduPilot's own estimate
local TAKEOFF_SPOOL_MS = 2000     -- ArduPilot's spool-up to full range (MOT_SPOOL_TIME 0.5 s) with margin
local function guided_follow()
  local d = ahrs:get_relative_position_D_home()
  if takeoff_ms == nil then
    if d ~= nil and -d > TAKEOFF_ABOVE_M and vehicle:start_takeoff(-d + 1.0) then
      takeoff_ms = millis()
      gcs:send_text(SEV_INFO, "Borea: lift-off, ArduPilot take-off declared")
    end
    return
  end
  if age_ms(takeoff_ms) < TAKEOFF_SPOOL_MS then
    return
  end
  local v = ahrs:get_velocity_NED()
  if v then
    vehicle:set_target_velocity_NED(v)
  end
end

local function update()
  for _ = 1, RX_PER_LOOP do
    local msg = mavlink:receive_chan()
    if msg == nil then
      break
    end
    on_message(msg)
  end
  local gnc_present = last_hb_ms ~= nil and age_ms(last_hb_ms) <= P_HB_TMO:get()
  if gnc_present ~= auth_passed then               -- tell ArduPilot's arming checks on a change only
    auth_passed = gnc_present
    if gnc_present then
      arming:set_aux_auth_passed(aux_id)
    else
      arming:set_aux_auth_failed(aux_id, "Borea: no GNC heartbeat")
    end
  end
  if not arming:is_armed() then
    if commanded or fallback then
      gcs:send_text(SEV_INFO, string.format("Borea: disarmed (applied %d, stale %d, losses %d, hand-backs %d)",
        counts.applied, counts.stale, counts.losses, counts.handbacks))
    end
    reset()
    return
  end
  local timeout = P_CMD_TMO:get()
  if cmd ~= nil then                              -- a fresh command this loop
    if fallback and latched then
      cmd = nil                                   -- LAND latched: the GNC does not get it back
    else
      if fallback then
        fallback = false
        counts.handbacks = counts.handbacks + 1
        vehicle:set_mode(mode_before)
        gcs:send_text(SEV_WARNING, "Borea: GNC commands again: hand-back")
      end
      set_outputs(cmd.u, timeout)
      applied_ms, neutral, commanded = cmd.rx_ms, false, true
      counts.applied = counts.applied + 1
      cmd.mean = (cmd.u[1] + cmd.u[2] + cmd.u[3] + cmd.u[4]) / 4
      last_cmd, cmd = cmd, nil
    end
  end
  if commanded and not fallback and applied_ms ~= nil then
    local age = age_ms(applied_ms)
    if age > timeout then
      command_loss()
    elseif age > P_NEUTRAL:get() and not neutral and last_cmd ~= nil then
      local m = last_cmd.mean
      set_outputs({m, m, m, m}, timeout - age)   -- the same deadline: the loss is not postponed
      neutral = true
    end
    if vehicle:get_mode() == MODE_GUIDED then
      guided_follow()
    end
  end
end

-- a Lua error must not end the board silently: report it, and restart the loop after one second
-- (the overrides lapse meanwhile: ArduPilot's mode flies)
local function protected()
  local ok, err = pcall(update)
  if not ok then
    gcs:send_text(0, "Borea: script error: " .. tostring(err))
    return protected, 1000
  end
  return protected, LOOP_MS
end

gcs:send_text(SEV_INFO, string.format("Borea board: #139 -> motors 1-4, PWM %d-%d, timeout %d ms",
  pwm_min, pwm_max, P_CMD_TMO:get()))
return protected, LOOP_MS
