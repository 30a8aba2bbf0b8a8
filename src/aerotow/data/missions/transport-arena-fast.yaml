name: transport-arena-fast
description: >-
  transport-arena with robots allowed 2 m/s and 2 m/s^2: timed with the payload's dynamics it
  lasts a fraction of its quasi-static timing (the swing bound caps the quasi-static one). The
  planner's path is re-shaped before the dynamic timing (150 vertex moves: its corners are
  where OMPL turned, not where the robots turn fast; 8.1 s against 10.1 s at seed 0, a third
  of the quasi-static 25.1 s). The robots, faster, track their plan less closely (12-19 cm at
  2 m/s^2), so the plan keeps 8 cm of clearance beyond clearance_m for it (3 cm in
  transport-arena; with 6 cm it flew with 11.7 cm of payload error) and times at 0.7 of the
  robots' limits (at 0.9: 6.9 s, flown with 14.7 cm of payload error and 0.101 m of clearance).
team: null
room: {min: [-3.35, -2.2, 0.0], max: [3.35, 2.2, 2.75]}
obstacles:
  - {center: [0.0, 1.45, 1.375], size: [0.2, 1.5, 2.75]}
  - {center: [0.0, -1.45, 1.375], size: [0.2, 1.5, 2.75]}
start: {pose: [-2.5, 0, 1.2, 0, 0, 0]}
goal: {pose: [2.5, 0, 1.2, 0, 0, 0]}
limits: {lambda_max_frac: 0.5, min_separation_m: 1.0, clearance_m: 0.1, max_tilt_rad: 0.5,
         tracking_margin_m: 0.08}
robot_limits: {v_max: 2.0, a_max: 2.0}
planner: {name: RRTConnect, time_limit_s: 5.0, seed: 0}
timing: {reshape_moves: 150, margin: 0.7}
