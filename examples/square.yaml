# A 1 m x 1 m uniform square plate carried by four robots on 1 m cables.
name: square
payload:
  mass: 0.4
  attachments: [[-0.5, -0.5, 0], [0.5, -0.5, 0], [0.5, 0.5, 0], [-0.5, 0.5, 0]]
cables:
  length: 1.0
robots:
  mass: 0.5
  radius: 0.3
