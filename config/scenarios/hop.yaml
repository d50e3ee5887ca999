# A hop: take off to 2 m, land at the start point (the supervisor's landing descent and land detector,
# docs/supervisor.md); the graph == batch test with a landing (tests/test_graph.py).
name: hop
description: "take-off to 2 m after the 3 s pre-flight alignment, landing at O at t = 7 s (touchdown detected, motors idle)"
duration_s: 15.0
seed: 1
initial_position_m: [0.0, 0.0, 0.0]
initial_yaw_deg: 0.0
setpoints:
  - {t_s: 0.0, position_m: [0.0, 0.0, 2.0]}
  - {t_s: 7.0, position_m: [0.0, 0.0, 0.0]}
