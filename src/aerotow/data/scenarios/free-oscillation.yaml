name: free-oscillation
description: >
  Robots held still at the Fig. 9(b) configuration; the payload is released from a small offset
  (2 cm in x, 0.05 rad of yaw) and swings freely. Its frequencies are the natural frequencies of
  the stability analysis.
duration: 20.0
seed: 0
robots_fixed: true
payload_offset: [0.02, 0.0, 0.0, 0.0, 0.0, 0.05]
noise: {position_m: 0.0, attitude_rad: 0.0}
configuration:
  pose: [0.0, 0.0, 1.5, 0.0, 0.0, 0.0]
  normalized: [-0.2724, -0.3054, -0.3054]
