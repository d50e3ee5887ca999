# ROS 2 params-file of the control node (borea_ros/nodes/control.py; fields: borea_ros/params.py NodeParams).
# Used by both middlewares: `python -m borea_ros.nodes.control --params config/ros/control.yaml` and
# `ros2 run borea_ros control --ros-args --params-file config/ros/control.yaml`. The runner overrides the run
# settings (scenario, seed, duration_s, ideal_sensors, realtime) with -p key:=value.
control:
  ros__parameters:
    config_dir: ""          # "" = the repository's config/ (vehicle, sensors, site, gnc, environment)
    scenario: ""            # "" = no scenario: wait landed at O for /borea/setpoint targets
    seed: 1                 # noise seed; config/scenarios/paper.yaml uses 1
    duration_s: 0.0         # 0 = run until stopped
    ideal_sensors: false
    controller: ""          # control law: emc | pid; "" = config/gnc.yaml control.law
    realtime: false         # false = lockstep sim time (plant waits for each control command)
    recorder: false         # true when `borea run sim` records: its reader must be matched before start
    status_period_s: 0.5    # /borea/status period; 2x diagnostic_updater's 1 s default for a livelier CLI
    ready_poll_s: 0.02      # discovery check period before start (one control step, 20 ms)
    wait_for: []
