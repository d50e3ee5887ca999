# MAVLink layer of Borea GNC: ids, link supervision, stream intervals, signing, time sync, emulator.
# Loaded strictly by borea_ros.mavlink.config.load_mavlink_config (unknown keys rejected, ranges checked).
# The contract these numbers implement is written down in docs/mavlink.md.

gnc:                      # us: the Borea GNC computer (mavlink_bridge side)
  system_id: 1            # same system as the vehicle, as a companion computer is (MAVLink microservices guide)
  component_id: 191       # MAV_COMP_ID_ONBOARD_COMPUTER (common.xml MAV_COMPONENT)
vehicle:                  # the Borea flight board (the only peer whose frames we accept)
  system_id: 1            # default autopilot system id (common.xml / PX4 MAV_SYS_ID, ArduPilot SYSID_THISMAV)
  component_id: 1         # MAV_COMP_ID_AUTOPILOT1

link:
  heartbeat_period_s: 1.0       # 1 Hz: MAVLink heartbeat microservice, "typically 1 Hz"
  heartbeat_timeout_s: 3.5      # QGroundControl's 3.5 s (MAVROS 10 s): two lost heartbeats in a row are not
                                # a link loss. At 5 % i.i.d. frame loss two in a row happen at 0.25 % per
                                # heartbeat, in ~5 % of 20 s flights: 2.5 s failed them (and ~half the 5 %
                                # flights while the emulator ran 15 % slow); three in a row: 0.2 % of flights.
                                # Fast loss detection is the IMU's job (imu_stale_timeout_s, 0.1 s), as PX4's
                                # offboard loss COM_OF_LOSS_T = 1 s watches the setpoint stream, not heartbeats
  imu_stale_timeout_s: 0.1      # 20 missed samples of the 200 Hz IMU (Table 2: 5 ms time unit)
  own_stall_s: 0.05             # two polls further apart than this: the bridge itself was not running (the
                                # idle loop polls every 20 ms, config/ros/mavlink_bridge.yaml); that time is
                                # no evidence of a silent vehicle and does not count toward the timeouts.
                                # Measured: this VM stalls even SCHED_RR threads ~100 ms (docs/mavlink.md 12)
  ack_timeout_s: 0.5            # COMMAND_LONG resend timeout; > loopback RTT by >1000x, < human patience
  ack_retries: 3                # resends after the first try (confirmation 0,1,2,3), MAVLink command protocol
  control_rate_hz: 50.0         # Table 2: control time unit 20 ms
  blind_descent_max_s: 1.0      # descend failsafe with the IMU silent: control flies its predictors open loop
                                # at most this long, then stops commanding and the board's own fallback
                                # (config/board.yaml, from the board's IMU) takes over after its command
                                # timeout. 1 s: the predictors' open-loop drift with a 0.2 m/s^2 accel
                                # error is 0.1 m (1/2 a t^2) -- trusted; 10 s would be 10 m
  reacquire_gap_s: 1.0          # re-acquisition gate (docs/mavlink.md 1b, borea_sim/navigation/reacquisition.py):
                                # measurements silent longer than this -> the estimate ran open loop and is
                                # not trusted: navigation restarts from the new measurements and #139 is
                                # withheld (the board keeps its fallback). 1.0 s = blind_descent_max_s, the
                                # open-loop time trusted above; also longer than the 0.5 s IMU reader depth
                                # (borea_msgs_schema SENSOR_READER_QOS), so a stall of our own navigation node
                                # that drops samples is not mistaken for a link loss
  reacquire_settle_s: 2.0       # ... until the restarted estimate has been valid this long: the position
                                # predictors' slowest pole (2 rad/s, config/gnc.yaml) decays to exp(-4) = 2 %
  reconnect_period_s: 1.0       # TCP client reconnect attempts at most this often
  open_timeout_s: 5.0           # bound on a blocking open() (TCP connect)
  max_messages_per_recv: 2000   # bound on one recv() drain: 10 s of the 200 Hz IMU
  max_rx_bytes_per_poll: 65536  # bound on the bytes one recv() reads (the rest waits in the kernel): at the
                                # framer's worst junk rate (~40 MB/s, docs/mavlink.md) about 2 ms of work,
                                # so the bridge publishes at least every few ms under any flood
  max_datagram_bytes: 4096      # larger UDP datagrams are dropped unparsed: MAVProxy sends one frame per
                                # datagram and mavlink-router packs frames up to the 1500 B Ethernet MTU
  max_frames_per_datagram: 128  # 1500 B MTU / 13 B (smallest MAVLink 2 frame) = 115, rounded up
  max_input_age_s: 0.2          # a UDP datagram that waited longer in the kernel is dropped unparsed (load
                                # shedding, `stale_input`): twice the IMU stale timeout, 10 control periods
                                # (Table 2) old, useless for control; a shorter stall (a busy CPU) loses
                                # nothing, a flood the bridge cannot keep up with costs bounded latency
  serial_default_baud: 921600   # when the URL has no ",BAUD": a 200 Hz HIGHRES_IMU (75 B frames, 10 bits
                                # a byte on the wire) alone needs 150 kbit/s, more than 115200 carries;
                                # 921600 is PX4's TELEM/companion default (MAV_x_RATE, ser_baud) and FTDI-safe
  arm_link_wait_s: 10.0         # an arm request while the link is down waits this long for it, then `refused`:
                                # a board that boots while the operator types needs its boot time plus the
                                # heartbeat handshake (up to 2 heartbeat periods each way)
  stream_retry_s: 1.0           # SET_MESSAGE_INTERVAL resent if not ACKed (or the stream not seen) this long
  stream_retries: 5             # resends per stream before it is reported missing (ERROR on /borea/status)

streams:                  # MAV_CMD_SET_MESSAGE_INTERVAL (511) requests sent on first contact
  imu_s: 0.005                  # 200 Hz: IMU at the plant rate (Table 2 time unit 5 ms); mag rides along
  imu_messages: [HIGHRES_IMU, SCALED_IMU]  # asked in this order, the next when one is denied: SI floats
                                # first; a stock ArduPilot of 2024 has no HIGHRES_IMU stream ("No ap_message
                                # for mavlink id (105)") and streams SCALED_IMU (1 mG, 1 mrad/s steps)
  gps_raw_int_s: 0.1            # 10 Hz: u-blox ZED-F9P RTK navigation rate used by the sensor model
  distance_sensor_s: 0.1        # 10 Hz: MaxBotix MB1242 ranging rate (~10 Hz, datasheet)
  battery_status_s: 1.0         # 1 Hz: slow-changing, as PX4/ArduPilot stream it by default
  esc_telemetry_s: 0.1          # 10 Hz: ArduPilot streams ESC_TELEMETRY_1_TO_4 at up to 10 Hz

plausibility:             # a frame reporting more than a sensor can measure is rejected (counted `implausible`)
  accel_max_m_s2: 157.0         # ±16 g full scale (InvenSense ICM-42688-P, ICM-20602 datasheets): 16 x 9.80665
  gyro_max_rad_s: 34.91         # ±2000 deg/s full scale (same datasheets)
  mag_max_gauss: 16.0           # ±16 gauss full scale (ST LIS3MDL datasheet); Earth's field is < 0.7 gauss
  altitude_min_m: -500.0        # ellipsoid/MSL altitude: Dead Sea shore -430 m MSL; geoid-ellipsoid separation
                                # is within -106..+85 m (EGM96), so -500 m is below any place on land
  altitude_max_m: 10000.0       # far above the Borea's ceiling (a quadrotor of eq. 1; no oxygen for its pilot)
  battery_voltage_max_V: 60.0   # a 14S LiPo full is 58.8 V (4.2 V/cell); above that no pack we fly exists
  gnss_speed_max_m_s: 515.0     # GNSS Doppler speed: receivers stop reporting above the CoCom 1,000 kn limit
  dead_stream_warn_s: 0.5       # a sensor whose every sample was rejected this long: WARN on /borea/status
                                # and the node log (issue 19 target: within 1 s; 100 IMU or 5 GNSS samples)
  dead_stream_error_s: 2.0      # ... and this long: ERROR (target: within 3 s; 2 s leaves the 0.1 s status
                                # refresh and a loaded machine's scheduling gaps inside the 3 s)

inputs:                   # what the GNC flies on
  imu_id: 0                     # HIGHRES_IMU.id of the IMU to use (other instances are ignored, counted)
  distance_sensor_id: 0         # DISTANCE_SENSOR.id of the down-looking ultrasound
  battery_id: 0                 # BATTERY_STATUS.id of the flight pack
  gps_uere_m: 5.0               # fallback 1-σ = DOP x UERE when GPS_RAW_INT has no h_acc/v_acc (eph/epv are
                                # DOP x 100, common.xml): ~5 m 1-σ user-equivalent range error of standalone
                                # single-frequency GPS (Misra & Enge, "Global Positioning System", ch. 7)

battery:                  # BATTERY_STATUS → battery failsafe: land (the `descend` failsafe), latched
  land_cell_voltage_V: 3.5      # LiPo under load: PX4 BAT1_V_EMPTY 3.6 V/cell at rest; 3.5 V/cell loaded is
                                # where the discharge curve turns steep (ASSUMPTION for the Borea pack)
  land_remaining: 0.15          # PX4 BAT_LOW_THR 15 % (its BAT_CRIT_THR 7 %): land while there is margin
  debounce_s: 2.0               # below a threshold this long (a climb's voltage sag is shorter)

signing:
  gnc_link_id: 1                # our outgoing signature link id (MAVLink 2 signing spec)
  vehicle_link_id: 2            # the emulator's outgoing link id (distinct: separate replay streams)
  timestamp_policy: wall_clock  # wall_clock: max(last+1, 10 us units since 2015-01-01); increment: +1/frame
  new_stream_window_s: 60.0     # accept a new (link,sys,comp) stream up to 1 min behind (signing spec)

time_sync:
  policy: first_sample_offset   # first_sample_offset | passthrough (docs/mavlink.md "Timestamps")
  resync_threshold_s: 0.5       # re-derive the offset if a sample disagrees by more (vehicle reboot, clock jump)
  timesync_period_s: 1.0        # TIMESYNC (#111) request period (PX4 answers every request; MAVROS asks at 10 Hz)
  timesync_max_rtt_s: 0.01      # a TIMESYNC round trip longer than this is discarded (queueing, not the clock)
  timesync_window: 16           # offset + drift fitted over the last 16 good round trips (16 s at 1 Hz)
  max_drift_ppm: 200.0          # without TIMESYNC the receive-time offset may grow this fast (a crystal is
                                # within ±100 ppm, x2 margin): a vehicle clock slower than ours is tracked
  epoch_min_s: 1000000000.0     # a time_usec above this (2001-09-09) is UNIX epoch time, not boot time
                                # (common.xml time_usec: "the receiving end can infer the format by its
                                # magnitude"; ArduPilot's GPS_RAW_INT carries GNSS epoch time once it has
                                # one): it gets its own offset, so it never re-syncs the boot clock

servo_outputs:            # SERVO_OUTPUT_RAW (#36) = the applied outputs of a stock ArduPilot board
  pwm_min_us: 1000              # u = 0: MOT_PWM_MIN of hardware/ardupilot/borea.parm (the Lua board writes
                                # PWM = min + (max - min) u); 1000-2000 us is the standard RC/ESC range
  pwm_max_us: 2000              # u = 1: MOT_PWM_MAX of the same file
  first_channel: 1              # Borea rotor k on SERVO(first_channel + k - 1): SERVOk_FUNCTION = Motor k there
  ardupilot_fallback_mode: 9    # ArduCopter mode number of LAND (ArduCopter/mode.h): the Lua board's
                                # command-loss fallback, so an ArduPilot heartbeat in it = board fallback

emulator:                 # the vehicle side (borea vehicle-emulator); plant step: config/gnc.yaml timing;
                          # the board's rules (command timeout, fallback): config/board.yaml
  heartbeat_period_s: 1.0       # 1 Hz vehicle heartbeat
  battery_period_s: 1.0         # BATTERY_STATUS at 1 Hz
  esc_period_s: 0.1             # ESC_TELEMETRY_1_TO_4 at 10 Hz
  actuator_output_period_s: 0.02  # ACTUATOR_OUTPUT_STATUS (applied outputs + fallback bit) at the 50 Hz
                                # control rate: the GNC models what was applied while the board flies
                                # its fallback (docs/mavlink.md section 1b)
  battery_cells: 3              # 3S LiPo (the plant's V_max, docs/plant.md)
  esc_temperature_C: 25.0       # reported ESC temperature: ISA sea-level 15 C + 10 C self-heating (assumed)
  gnc_heartbeat_timeout_s: 2.5  # arming denied unless the GNC heartbeat is fresher than this (one lost
                                # 1 Hz heartbeat tolerated, as link.heartbeat_timeout_s)
  realtime_max_lag_s: 0.5       # run(realtime): if the loop falls this far behind, re-anchor the wall clock

hw:                       # `borea run hw`
  home: first_fix               # first_fix: origin O = first good GNSS fix (PX4's home on first fix); site: pin
                                # O to config/site.yaml
