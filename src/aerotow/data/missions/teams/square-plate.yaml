# A 1.2 m x 1.2 m uniform square plate (0.4 kg) carried by four robots on 1 m cables (the
# square-plate mission's team).
name: square-plate
payload:
  mass: 0.4
  attachments: [[-0.6, -0.6, 0], [0.6, -0.6, 0], [0.6, 0.6, 0], [-0.6, 0.6, 0]]
cables:
  length: 1.0
robots:
  mass: 0.5
  radius: 0.3
