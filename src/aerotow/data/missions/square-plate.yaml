name: square-plate
description: >-
  Four robots carry a 1.2 m square plate (0.4 kg, 1 m cables) from one end of the arena to the
  other over a 0.8 m high bench and through a 2.2 m gap in a wall (planning state: pose + 6 free
  force coordinates). The plan keeps 5 cm of clearance beyond clearance_m for the flight's
  tracking error (with 3 cm its dynamic plan flew at 0.097 m). The search may take 20 CPU-s:
  with that margin the passages are narrow, and seeds 55 and 86 need 10-20 s (the median seed
  needs a fraction of a second).
team: teams/square-plate.yaml
room: {min: [-3.35, -2.2, 0.0], max: [3.35, 2.2, 2.75]}
obstacles:
  - {center: [-0.6, 0.0, 0.4], size: [0.6, 1.6, 0.8]}
  - {center: [0.8, 1.6, 1.375], size: [0.2, 1.2, 2.75]}
  - {center: [0.8, -1.6, 1.375], size: [0.2, 1.2, 2.75]}
start: {pose: [-2.0, 0, 1.0, 0, 0, 0]}
goal: {pose: [2.0, 0, 1.0, 0, 0, 0]}
limits: {lambda_max_frac: 0.5, min_separation_m: 1.0, clearance_m: 0.1, max_tilt_rad: 0.5,
         tracking_margin_m: 0.05}
robot_limits: {v_max: 0.5, a_max: 0.5}
planner: {name: RRTConnect, time_limit_s: 20.0, seed: 0}
