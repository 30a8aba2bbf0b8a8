name: fig10-sensitivity
description: >
  The paper's disturbance experiment (Fig. 10) in both configurations, over the attitude loop's
  bandwidth (kp_att = I w^2, kv_att = 2 zeta I w with zeta = 0.8, I = 0.0035 kg m^2, as in
  hummingbird.yaml at w = 20 rad/s) and the command latency, two seeds each; the decay rate of
  each swing mode is fitted to the logged payload pose after the push (modal_fit).
scenario: disturbance-fig9b
seeds: 2
set:
  duration: 18.0              # the push ends at 5.1 s; the fit window is 12 s after it
  physics.timestep: 0.002     # same results as 0.001 s (README), half the cost
grid:
  scenario: [disturbance-fig9b, disturbance-max-frequency]
  rates.latency_s: [0.0, 0.03, 0.06]
zip:
  tag.attitude_bandwidth_rad_s: [20, 40, 60, 80, 120, 160]
  vehicle.kp_att.0: [1.4, 5.6, 12.6, 22.4, 50.4, 89.6]
  vehicle.kp_att.1: [1.4, 5.6, 12.6, 22.4, 50.4, 89.6]
  vehicle.kv_att.0: [0.112, 0.224, 0.336, 0.448, 0.672, 0.896]
  vehicle.kv_att.1: [0.112, 0.224, 0.336, 0.448, 0.672, 0.896]
modal_fit: true
metrics:
  - modal.decay_rate_dominant_1_s
  - recoveries.0.within_1cm_after_s
  - recoveries.0.peak_error_m
  - payload_position_error_rms_m
compare:
  path: scenario
  values: [disturbance-fig9b, disturbance-max-frequency]
  metric: modal.decay_rate_dominant_1_s
  x: tag.attitude_bandwidth_rad_s
  series: rates.latency_s
  labels: [Fig. 9(b), max-frequency]
