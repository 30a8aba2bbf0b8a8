# A three-point payload in its own body frame (not the paper's frame B): attachments run clockwise,
# the centre of mass is off the centroid and 5 cm below the attachment plane, cables differ.
name: triangle-offset
payload:
  mass: 0.3
  attachments: [[0.2, 0.1, 0.0], [-0.5, 0.6, 0.0], [0.6, 0.9, 0.0]]
  com: [0.15, 0.5, -0.05]
  inertia: [[0.012, 0.0, 0.0], [0.0, 0.010, 0.0], [0.0, 0.0, 0.02]]
cables:
  length: [1.0, 1.2, 0.8]
robots:
  mass: 0.5
  radius: 0.3
