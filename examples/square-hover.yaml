# Four robots hold the square plate of square.yaml level at 1.5 m, cables splayed outward (0.5 of
# the radial direction per unit of height); they take off with the payload on the ground, hold it,
# then set it down and land. Run: aerotow simulate examples/square-hover.yaml --out runs/square
name: square-hover
team: square.yaml
duration: 52.0
start: ground
hold_s: 10.0
land: true
configuration:
  pose: [0.0, 0.0, 1.5, 0.0, 0.0, 0.0]
  normalized: null
  robots:
    - [-0.7357, -0.7357, 2.4428]
    - [0.7357, -0.7357, 2.4428]
    - [0.7357, 0.7357, 2.4428]
    - [-0.7357, 0.7357, 2.4428]
