name: disturbance-fig9b
description: >
  The paper's disturbance experiment (Fig. 10), fig9b configuration: the team holds the level payload
  at 1.5 m and a 0.25 N s push (2.5 N for 0.1 s along x) hits the payload at t = 5 s.
duration: 25.0
seed: 0
hold_s: 25.0
configuration:
  pose: [0.0, 0.0, 1.5, 0.0, 0.0, 0.0]
  normalized: [-0.2724, -0.3054, -0.3054]
disturbances:
  - {time: 5.0, duration: 0.1, force: [2.5, 0.0, 0.0]}
