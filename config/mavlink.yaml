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
  heartbeat_timeout_s: 2.5      # 2.5 heartbeat periods: one lost heartbeat (5 % frame loss: about one a
                                # 20 s flight) is not a link loss; QGC waits 3.5 s, MAVROS 10 s. Fast loss
                                # detection is the IMU's job (imu_stale_timeout_s, 0.1 s), as PX4's
                                # offboard loss COM_OF_LOSS_T = 1 s watches the setpoint stream, not heartbeats
  imu_stale_timeout_s: 0.1      # 20 missed samples of the 200 Hz IMU (Table 2: 5 ms time unit)
  ack_timeout_s: 0.5            # COMMAND_LONG resend timeout; > loopback RTT by >1000x, < human patience
  ack_retries: 3                # resends after the first try (confirmation 0,1,2,3), MAVLink command protocol
  control_rate_hz: 50.0         # Table 2: control time unit 20 ms
  blind_descent_max_s: 1.0      # descend failsafe with the IMU silent: control flies its predictors open loop
                                # at most this long, then stops commanding and the board's own fallback
                                # (config/board.yaml, from the board's IMU) takes over after its command
                                # timeout. 1 s: the predictors' open-loop drift with a 0.2 m/s^2 accel
                                # error is 0.1 m (1/2 a t^2) -- trusted; 10 s would be 10 m
  reconnect_period_s: 1.0       # TCP client reconnect attempts at most this often
  open_timeout_s: 5.0           # bound on a blocking open() (TCP connect)
  max_messages_per_recv: 2000   # bound on one recv() drain: 10 s of the 200 Hz IMU
  max_udp_peers: 4              # udpin replies to at most this many authenticated peers (bounded memory)
  serial_default_baud: 115200   # pymavlink mavlink_connection() default when the URL has no ",BAUD"

streams:                  # MAV_CMD_SET_MESSAGE_INTERVAL (511) requests sent on first contact
  highres_imu_s: 0.005          # 200 Hz: IMU at the plant rate (Table 2 time unit 5 ms); mag rides along
  gps_raw_int_s: 0.1            # 10 Hz: u-blox ZED-F9P RTK navigation rate used by the sensor model
  distance_sensor_s: 0.1        # 10 Hz: MaxBotix MB1242 ranging rate (~10 Hz, datasheet)
  battery_status_s: 1.0         # 1 Hz: slow-changing, as PX4/ArduPilot stream it by default
  esc_telemetry_s: 0.1          # 10 Hz: ArduPilot streams ESC_TELEMETRY_1_TO_4 at up to 10 Hz

signing:
  gnc_link_id: 1                # our outgoing signature link id (MAVLink 2 signing spec)
  vehicle_link_id: 2            # the emulator's outgoing link id (distinct: separate replay streams)
  timestamp_policy: wall_clock  # wall_clock: max(last+1, 10 us units since 2015-01-01); increment: +1/frame
  new_stream_window_s: 60.0     # accept a new (link,sys,comp) stream up to 1 min behind (signing spec)

time_sync:
  policy: first_sample_offset   # first_sample_offset | passthrough (docs/mavlink.md "Timestamps")
  resync_threshold_s: 0.5       # re-derive the offset if a sample disagrees by more (vehicle reboot, clock jump)

emulator:                 # the vehicle side (borea vehicle-emulator); plant step: config/gnc.yaml timing;
                          # the board's rules (command timeout, fallback): config/board.yaml
  heartbeat_period_s: 1.0       # 1 Hz vehicle heartbeat
  battery_period_s: 1.0         # BATTERY_STATUS at 1 Hz
  esc_period_s: 0.1             # ESC_TELEMETRY_1_TO_4 at 10 Hz
  battery_cells: 3              # 3S LiPo (the plant's V_max, docs/plant.md)
  esc_temperature_C: 25.0       # reported ESC temperature: ISA sea-level 15 C + 10 C self-heating (assumed)
  gnc_heartbeat_timeout_s: 2.5  # arming denied unless the GNC heartbeat is fresher than this (one lost
                                # 1 Hz heartbeat tolerated, as link.heartbeat_timeout_s)
  realtime_max_lag_s: 0.5       # run(realtime): if the loop falls this far behind, re-anchor the wall clock

hw:                       # `borea run hw`
  home: first_fix               # first_fix: origin O = first good GNSS fix (PX4's home on first fix); site: pin
                                # O to config/site.yaml
