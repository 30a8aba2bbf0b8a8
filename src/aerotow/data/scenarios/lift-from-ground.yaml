name: lift-from-ground
description: >
  The payload rests on the ground with the robots landed beside it and the cables slack; the robots
  rise along a smooth reference to the Fig. 9(b) configuration, the cables become taut and the team
  lifts the payload to 1.5 m and holds it.
duration: 20.0
seed: 0
start: ground
configuration:
  pose: [0.0, 0.0, 1.5, 0.0, 0.0, 0.0]
  normalized: [-0.2724, -0.3054, -0.3054]
