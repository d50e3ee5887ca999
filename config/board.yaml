# The Borea flight board's own rules (borea_sim/board.py), the one place shared by the simulated board
# (plant_sim) and the MAVLink vehicle emulator (the reference implementation of docs/mavlink.md,
# "The board's side of the contract"). Loaded strictly (unknown keys rejected, ranges checked).

command_timeout_s: 0.25         # no fresh rotor command for 12.5 control periods (Table 2: 20 ms) -> command
                                # loss: the board flies its own fallback (below). Not shorter: at 0.07 s a
                                # realtime graph's scheduling gaps (up to ~120 ms beside three busy loops)
                                # sent the board into its fallback during the climb and it landed
                                # (tests/test_realtime_load.py); the price is that the last command of an
                                # active attitude loop, held 0.25 s, can spin the vehicle up to ~3 rad/s
                                # before the fallback levels it (closed-loop trace, docs/mavlink.md)
stale_window_s: 1.0             # a command stamped older than the newest one applied is stale and dropped
                                # (reordered or duplicated frames); older by more than this is a GNC
                                # restart (its clock starts again) and is accepted as a new stream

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
