name: power-loss-above
description: >
  Robot 0 flies above the payload (its cable leans inward from P1, normalized (0.45, 0.26), so
  it hovers over the frame's inside, 0.87 m above its plane) while the team holds the level frame
  at 1.5 m; at t = 4 s it loses all thrust for 0.5 s, falls onto the payload's rods (contact:
  rotor disk on the frame), rides it down and climbs back when power returns; the team recovers.
  It never passes below the payload's plane over its footprint.
duration: 16.0
seed: 0
configuration:
  pose: [0.0, 0.0, 1.5, 0.0, 0.0, 0.0]
  normalized: [0.45, 0.26, -0.8]
faults:
  - {robot: 0, start: 4.0, end: 4.5, thrust_scale: 0.0}
