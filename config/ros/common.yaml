# ROS 2 params-file shared by every graph node (the wildcard section /**; fields: borea_ros/params.py NodeParams).
# Read first, then the node's own config/ros/<node>.yaml (its keys win): `python -m borea_ros.nodes.<node>`
# without --params reads both; `ros2 run borea_ros <node> --ros-args --params-file config/ros/common.yaml
# --params-file config/ros/<node>.yaml` is the ROS form. The runner overrides the run settings (scenario, seed,
# duration_s, ideal_sensors, realtime, recorder, wait_for) with -p key:=value.
/**:
  ros__parameters:
    config_dir: ""          # "" = the repository's config/ (vehicle, sensors, site, gnc, environment)
    scenario: ""            # "" = no scenario: wait landed at O for /borea/setpoint targets
    seed: 1                 # noise seed; config/scenarios/paper.yaml uses 1
    duration_s: 0.0         # 0 = run until stopped
    ideal_sensors: false
    realtime: false         # false = lockstep sim time (plant waits for each control command)
    recorder: false         # true when `borea run` records: its reader must be matched before start
    status_period_s: 0.5    # /borea/status period; 2x diagnostic_updater's 1 s default for a livelier CLI
    ready_poll_s: 0.02      # discovery check period before start (one control step, 20 ms)
    # Lockstep: the viewer-only topics (/tf, /borea/truth/odometry, /borea/nav/odometry, /borea/nav/model_error,
    # /borea/guidance/reference) at 10 Hz of simulation time, not at the 50 Hz control rate (Table 2). Nothing in
    # the graph reads them; sim time runs 20-50x faster than the wall in lockstep, so 10 Hz of sim time is
    # 200-500 Hz on screen, above RViz's / Foxglove's 30-60 Hz redraw. Each message costs every reader a
    # wake-up: 6 of the ~19 messages per control tick (issue 8 section 6). 0 = every control tick.
    # Realtime runs publish them every control tick regardless (the wall-clock rate viewers see).
    viewer_rate_hz: 10.0
    sensor_grade: rtk       # config/sensor_grades.yaml: rtk | gnss | paper (`borea sim/run sim --sensors`)
    use_sim_time: false     # ROS standard: true = node time (status/log stamps) follows /clock (borea run sim sets it)
    wait_for: []            # node names to see ready before starting; the runner and the launch file give
                            # the clock-starting node (borea_msgs_schema/graph.py start="last") every other node
