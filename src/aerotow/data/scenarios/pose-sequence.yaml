name: pose-sequence
description: >
  The paper's manipulation experiment (Figs. 7-8): take off with the payload on the ground, lift it
  to a first pose, visit tilted and translated poses (each reached in 4 s and held 5 s), and return
  to the first pose, set it down and land. Every configuration has lambda < m g/2 and robots more than 1 m apart.
duration: 75.0
land: true
seed: 0
start: ground
hold_s: 5.0
configuration:
  pose: [0.0, 0.0, 1.2, 0.0, 0.0, 0.0]
  normalized: [-0.2724, -0.3054, -0.3054]
plan:
  - {pose: [0.6, 0.0, 1.4, 0.15, 0.0, 0.0], normalized: [-0.2724, -0.3054, -0.3054]}
  - {pose: [0.6, 0.5, 1.4, 0.0, -0.25, 0.0], normalized: [-0.2724, -0.3054, -0.3054]}
  - {pose: [0.0, 0.5, 1.3, 0.15, 0.15, 0.4], normalized: [-0.2724, -0.3054, -0.3054]}
  - {pose: [0.0, 0.0, 1.2, 0.0, 0.0, 0.0], normalized: [-0.2724, -0.3054, -0.3054]}
