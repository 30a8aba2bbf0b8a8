name: thrust-failure
description: >
  Hover at Fig. 9(b); robot 1 loses all thrust for 0.3 s at t = 4 s (as in the paper's Fig. 6(b)):
  it falls on its cable and drags the payload down, then the team recovers.
duration: 12.0
seed: 0
configuration:
  pose: [0.0, 0.0, 1.5, 0.0, 0.0, 0.0]
  normalized: [-0.2724, -0.3054, -0.3054]
faults:
  - {robot: 1, start: 4.0, end: 4.3, thrust_scale: 0.0}
