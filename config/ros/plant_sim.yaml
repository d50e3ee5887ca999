# ROS 2 params-file of the plant_sim node (borea_ros/nodes/plant_sim.py): only what differs from
# config/ros/common.yaml, which is read first (fields: borea_ros/params.py PlantSimParams).
/**/plant_sim:  # in any namespace (rcl wildcard; a bare 'plant_sim:' is the root namespace's only)
  ros__parameters:
    # Lockstep with a recorder: step tick i only once the recorder has every stream up to tick i - 16. The
    # recorder runs at idle priority (borea_ros/runner.py) and may fall behind; a reliable keep-last writer
    # drops its oldest unacknowledged sample once its history is full, and the smallest history in ticks is
    # /borea/imu's: depth 100 at 4 samples per tick = 25 ticks (borea_msgs_schema/topics.py). 16 ticks plus
    # the recorder's report period (16 / 4 = 4 ticks) stay below that; in wall time 16 ticks are ~11 ms at
    # 28x real time, several recorder wake-ups.
    recorder_max_lag_ticks: 16
