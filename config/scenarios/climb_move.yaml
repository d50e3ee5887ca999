# Climb-and-move mission of issue 10 item 8 ("real time under load"): climb to 10 m, then move 5 m along x
# and hold; flown by `borea run sim --realtime` beside three busy loops (tests/test_realtime_load.py,
# `borea bench --only load`). Positions in L = ENU, metres; times in seconds.
name: climb_move
description: "10 m climb, 5 m displacement, hold (realtime-under-load check)"
duration_s: 40.0           # 10 s climb + 10 s move + 20 s hold
seed: 1                    # noise seed of sensors and wind, as config/scenarios/paper.yaml
initial_position_m: [0.0, 0.0, 0.0]
initial_yaw_deg: 0.0
setpoints:
  - {t_s: 0.0, position_m: [0.0, 0.0, 10.0]}
  - {t_s: 12.0, position_m: [5.0, 0.0, 10.0]}
