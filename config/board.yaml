# The Borea flight board's own rules (borea_sim/board.py), the one place shared by the simulated board
# (plant_sim) and the MAVLink vehicle emulator (the reference implementation of docs/mavlink.md,
# "The board's side of the contract"). Loaded strictly (unknown keys rejected, ranges checked).

command_timeout_s: 0.15         # no fresh rotor command for 7.5 control periods (Table 2: 20 ms) -> command loss:
                                # the board flies its own fallback (below). Not shorter: a realtime graph's
                                # scheduling gaps reach ~120 ms beside three busy loops (tests/test_realtime_load.py;
                                # 0.07 s sent the board into its fallback during the climb). Not longer: on a
                                # flapping uplink 0.25 s flipped the vehicle (docs/mavlink.md 1b, "Flapping uplink")
neutral_hold_after_s: 0.03      # a command not replaced after 1.5 control periods is held *neutral*: its mean on
                                # every rotor (thrust kept, no torque). A command is one period of the GNC's rotor
                                # inverse, which overdrives the voltages to reach its speeds in one period; held as
                                # sent, at take-off it spun the vehicle 12 deg in 0.1 s (3-5 rad/s in 0.25 s)
stale_window_s: 1.0             # a command stamped older than the newest one applied is stale and dropped
                                # (reordered or duplicated frames); older by more than this is a GNC
                                # restart (its clock starts again) and is accepted as a new stream
max_command_losses: 3           # the 3rd command loss within loss_window_s latches the fallback: no more hand-backs,
loss_window_s: 30.0             # the board lands (PX4 never resumes offboard control by itself). Flapping uplink
                                # (Gilbert-Elliott bursts of ~20 frames, 3 settings x 3 seeds, take-off to 3 m;
                                # tests/test_board.py): 0.25 s, held command, no latch: 9 of 9 flipped; this rule
                                # (0.15 s, neutral hold, latch 3): 0 of 9, max tilt 41 deg, all landed (2026-12-17)

fallback:                       # last-resort flight from the board's own IMU (+ its GNSS altitude)
  descent_m_s: 0.7              # descent rate: 15 m in ~21 s; touchdown well under the 2 m/s of issue 10
                                # (a 1.49 kg quad's skid legs take ~1 m/s; 0.7 leaves margin for the
                                # estimator's velocity error)
  velocity_gain_per_s: 1.5      # vertical-speed loop, a_cmd = k (v_ref - v): 0.67 s time constant, slower
                                # than the attitude loop and the 112 ms rotor lag (docs/plant.md)
  max_vertical_accel_m_s2: 2.0  # clamp of a_cmd (20 % of g): no violent thrust steps on entry
  attitude_bandwidth_rad_s: 4.0 # level hold, PD with w_n = 4 rad/s: 1/2.5 of the rotor pole q = 8.9 1/s
  attitude_damping: 0.9         # zeta of the level-hold PD (no overshoot worth speaking of)
  yaw_rate_gain_per_s: 2.0      # yaw: rate damping only (heading is irrelevant for a vertical descent)
  max_tilt_compensation_deg: 35.0  # thrust / cos(tilt) compensation capped at this tilt
  altitude_observer_rad_s: 1.0  # triple pole of the (z, vz, accel-bias) observer fed by the GNSS altitude
                                # at 10 Hz: 10x below the fix rate; absorbs the 20 mg turn-on accel bias
                                # (config/sensors.yaml) in ~3 s
  landed_speed_m_s: 0.15        # landed when |vz| stays below this ...
  landed_time_s: 1.0            # ... this long while the fallback asks for a descent -> motors off, disarm
