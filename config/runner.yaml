# `borea run sim` / `borea run hw` (borea_ros/runner.py, borea_ros/hw_runner.py) and the CLI's request
# commands (`borea arm`, `borea setpoint`; borea_ros/commands.py): how long they wait, and how the
# lockstep recorder batches its wake-ups. Fields: borea_ros/runner_config.py.

runner:
  stop_grace_s: 5.0          # nodes get this long to exit after SIGTERM before SIGKILL: a node's shutdown
                             # (writing its last diagnostics, destroying its DDS participant) takes < 1 s
  stall_timeout_s: 30.0      # a lockstep graph that logs no control tick for this long is declared stalled
                             # (a lockstep tick takes ~1 ms; 30 s covers a machine-wide pause of a loaded VM)
  startup_timeout_s: 150.0   # launch -> first logged tick: 1-3 s idle (rclpy nodes 3-5 s), but 60 s and
                             # more were measured with ~20 runnable processes on 2 cores
  drain_quiet_s: 0.2         # end of a run: the recorder takes samples until none came for this long ...
  drain_max_s: 2.0           # ... at most this long (a stuck graph must not hold the exit). In lockstep
                             # nothing is produced after the last tick; 0.2 s is hundreds of wake-ups
  recorder_coalesce_s: 0.002 # lockstep recorder: after a wake-up it takes every queued sample, then sleeps
                             # this long so the next wake-up finds several ticks' worth (~15 samples per tick
                             # could otherwise each wake it; docs/node_graph.md round 5). 2 ms is 3-5 ticks at
                             # 30-50x real time, inside plant_sim's recorder_max_lag_ticks (16,
                             # config/ros/plant_sim.yaml). Realtime runs never sleep (latency probe)
  recorder_batch: 512        # at most this many samples per wake-up (> one /borea/imu history of 100 x 4 topics)

commands:
  arm_timeout_s: 15.0        # `borea arm`: the bridge may wait arm_link_wait_s = 10 s for the link, then
                             # ack_timeout_s x (1 + ack_retries) = 2 s (config/mavlink.yaml), plus DDS
                             # discovery of a fresh participant (~1 s) and margin
  setpoint_ack_timeout_s: 5.0  # `borea setpoint`: the guidance node's acknowledgement window (issue 3)
  setpoint_resend_s: 0.5     # resend period of an unacknowledged setpoint: well below the answer window
