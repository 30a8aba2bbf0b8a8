name: lift-failure
description: >
  The paper's cooperative lifting experiment (Fig. 6): from the ground the team lifts the payload to
  1.5 m in the symmetric Fig. 9(b) configuration; at t = 20 s robot 1 loses power for 0.3 s and
  drops on its cable; the team recovers. The summary reports the peak error and the fitted time
  constant of the recovery.
duration: 35.0
seed: 0
start: ground
hold_s: 21.0
configuration:
  pose: [0.0, 0.0, 1.5, 0.0, 0.0, 0.0]
  normalized: [-0.2724, -0.3054, -0.3054]
faults:
  - {robot: 1, start: 20.0, end: 20.3, thrust_scale: 0.0}
