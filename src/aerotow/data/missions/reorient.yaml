name: reorient
description: Large orientation change in place, roll +0.3 -> -0.3 rad and yaw 0 -> 1.5 rad.
team: null
start: {pose: [0, 0, 1.3, 0.3, 0, 0]}
goal: {pose: [0, 0, 1.3, -0.3, 0, 1.5]}
limits: {lambda_max_frac: 0.5, min_separation_m: 1.0, clearance_m: 0.1, max_tilt_rad: 0.5}
robot_limits: {v_max: 0.5, a_max: 0.5}
planner: {name: RRTConnect, time_limit_s: 5.0, seed: 0}
