name: transport-arena
description: >-
  Carry the payload from one end of the paper's arena to the other through a 1.4 m gap in a wall;
  the level Fig. 9(b) formation at the start's heading (robots 1.5 m apart) does not fit, so the
  team changes configuration (and turns or tilts) to pass.
team: null
room: {min: [-3.35, -2.2, 0.0], max: [3.35, 2.2, 2.75]}
obstacles:
  - {center: [0.0, 1.45, 1.375], size: [0.2, 1.5, 2.75]}
  - {center: [0.0, -1.45, 1.375], size: [0.2, 1.5, 2.75]}
start: {pose: [-2.5, 0, 1.2, 0, 0, 0]}
goal: {pose: [2.5, 0, 1.2, 0, 0, 0]}
limits: {lambda_max_frac: 0.5, min_separation_m: 1.0, clearance_m: 0.1, max_tilt_rad: 0.5}
robot_limits: {v_max: 0.5, a_max: 0.5}
planner: {name: RRTConnect, time_limit_s: 5.0, seed: 0}
