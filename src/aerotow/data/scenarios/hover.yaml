name: hover
description: >
  The team holds the paper's payload at the Fig. 9(b) configuration (level, centre of mass at
  1.5 m), starting at rest in equilibrium; 100 Hz motion capture with noise, 20 Hz commands.
duration: 10.0
seed: 0
configuration:
  pose: [0.0, 0.0, 1.5, 0.0, 0.0, 0.0]
  normalized: [-0.2724, -0.3054, -0.3054]
