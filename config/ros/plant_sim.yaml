# ROS 2 params-file of the plant_sim node (borea_ros/nodes/plant_sim.py; fields: borea_ros/params.py NodeParams).
# Used by both middlewares: `python -m borea_ros.nodes.plant_sim --params config/ros/plant_sim.yaml` and
# `ros2 run borea_ros plant_sim --ros-args --params-file config/ros/plant_sim.yaml`. The runner overrides the run
# settings (scenario, seed, duration_s, ideal_sensors, realtime) with -p key:=value.
plant_sim:
  ros__parameters:
    config_dir: ""          # "" = the repository's config/ (vehicle, sensors, site, gnc, environment)
    scenario: ""            # "" = no scenario: wait landed at O for /borea/setpoint targets
    seed: 1                 # noise seed; config/scenarios/paper.yaml uses 1
    duration_s: 0.0         # 0 = run until stopped
    ideal_sensors: false
    realtime: false         # false = lockstep sim time (plant waits for each control command)
    recorder: false         # true when `borea run sim` records: its reader must be matched before start
    status_period_s: 0.5    # /borea/status period; 2x diagnostic_updater's 1 s default for a livelier CLI
    ready_poll_s: 0.02      # discovery check period before start (one control step, 20 ms)
    wait_for: [sensors, navigation, guidance, control]   # lockstep: start the clock once these are ready
    # Lockstep with a recorder: step tick i only once the recorder has every stream up to tick i - 16. The
    # recorder runs at idle priority (borea_ros/runner.py) and may fall behind; a reliable keep-last writer
    # drops its oldest unacknowledged sample once its history is full, and the smallest history in ticks is
    # /borea/imu's: depth 100 at 4 samples per tick = 25 ticks (borea_msgs_schema/topics.py). 16 ticks plus
    # the recorder's report period (16 / 4 = 4 ticks) stay below that; in wall time 16 ticks are ~11 ms at
    # 28x real time, several recorder wake-ups.
    recorder_max_lag_ticks: 16
