name: latency-vs-noise
scenario: disturbance-fig9b        # a built-in name or a scenario file
seeds: 2                           # a count (0..N-1) or a list
set: {duration: 16.0}              # fixed for every run (the push is at 5 s)
grid:                              # cartesian product over dotted scenario paths
  rates.latency_s: [0.0, 0.03, 0.06]
  noise.position_m: [0.001, 0.003]
zip: {}                            # paths varied together: {path: [values], path2: [values]}
random: {n: 0, seed: 0, fields: {}}   # {path: {uniform: [lo, hi]} | {loguniform: [lo, hi]} | {choice: [...]}}
metrics: [recoveries.0.within_1cm_after_s, payload_position_error_rms_m]   # what the plots show
modal_fit: false                   # true: per-mode decay rates of the swing after the last push
compare: null                      # {path, values: [a, b], metric, x, series, labels}: where the
                                   # metric's medians for path = a and path = b cross along x
