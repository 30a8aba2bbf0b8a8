name: pose-sequence
description: >-
  The poses of the paper's Figs. 7-8 (those of the pose-sequence scenario), now planned through
  Q_M instead of interpolated; the intermediate configurations are picked by the planner (the
  Fig. 9(b) one at the second pose brings a robot within 0.1 m of the ceiling).
team: null
start: {pose: [0.0, 0.0, 1.2, 0.0, 0.0, 0.0], normalized: [-0.2724, -0.3054, -0.3054]}
goal:
  waypoints:
    - {pose: [0.6, 0.0, 1.4, 0.15, 0.0, 0.0]}
    - {pose: [0.6, 0.5, 1.4, 0.0, -0.25, 0.0]}
    - {pose: [0.0, 0.5, 1.3, 0.15, 0.15, 0.4]}
    - {pose: [0.0, 0.0, 1.2, 0.0, 0.0, 0.0], normalized: [-0.2724, -0.3054, -0.3054]}
limits: {lambda_max_frac: 0.5, min_separation_m: 1.0, clearance_m: 0.1, max_tilt_rad: 0.5}
robot_limits: {v_max: 0.5, a_max: 0.5}
planner: {name: RRTConnect, time_limit_s: 5.0, seed: 0}
