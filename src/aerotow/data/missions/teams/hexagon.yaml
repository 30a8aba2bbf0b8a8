# A regular hexagonal plate (circumradius 0.8 m, 0.6 kg), six robots on 1.2 m cables (the
# hexagon mission's team; the same as examples/hexagon.yaml).
name: hexagon
payload:
  mass: 0.6
  attachments:
    - [0.8, 0.0, 0]
    - [0.4, 0.69282032, 0]
    - [-0.4, 0.69282032, 0]
    - [-0.8, 0.0, 0]
    - [-0.4, -0.69282032, 0]
    - [0.4, -0.69282032, 0]
cables:
  length: 1.2
robots:
  mass: 0.5
  radius: 0.25
