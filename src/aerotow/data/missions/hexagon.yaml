name: hexagon
description: >-
  Six robots carry a hexagonal plate (circumradius 0.8 m, 0.6 kg, 1.2 m cables) across the arena
  through a 2.6 m gap in a wall and turn it by 0.8 rad on the way (planning state: pose + 12 free
  force coordinates; six taut cables hold the payload rigidly).
team: teams/hexagon.yaml
room: {min: [-3.35, -2.2, 0.0], max: [3.35, 2.2, 2.75]}
obstacles:
  - {center: [0.0, 1.75, 1.375], size: [0.2, 0.9, 2.75]}
  - {center: [0.0, -1.75, 1.375], size: [0.2, 0.9, 2.75]}
start: {pose: [-1.8, 0, 1.0, 0, 0, 0]}
goal: {pose: [1.8, 0, 1.0, 0, 0, 0.8]}
limits: {lambda_max_frac: 0.4, min_separation_m: 1.0, clearance_m: 0.1, max_tilt_rad: 0.5}
robot_limits: {v_max: 0.5, a_max: 0.5}
# seeds 0-99 need 0.06-4.9 CPU-s (median 0.17; seed 27: 60,601 edges), so the limit leaves twice that
planner: {name: RRTConnect, time_limit_s: 10.0, seed: 0}
