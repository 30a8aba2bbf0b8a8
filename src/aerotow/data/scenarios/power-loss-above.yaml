name: power-loss-above
description: >
  Robot 0 flies above the payload (its cable leans inward, normalized (0.3, 0.17) from P1) while
  the team holds the level frame at 1.5 m; at t = 4 s it loses all thrust for 0.5 s, falls about
  0.9 m onto the payload's rods (contact: rotor disk on the frame), rides it down and climbs
  back when power returns. It never passes below the payload's plane over its footprint.
duration: 12.0
seed: 0
paper_inertia_model: frame
configuration:
  pose: [0.0, 0.0, 1.5, 0.0, 0.0, 0.0]
  normalized: [0.6, 0.35, -0.8]
faults:
  - {robot: 0, start: 4.0, end: 4.5, thrust_scale: 0.0}
