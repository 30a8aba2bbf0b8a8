name: team-sweep
scenario: hover                    # the paper's team, resolved inline into every run
seeds: 1
set: {duration: 4.0}
grid:                              # fields of the team (as in a team file) and of the vehicle
  team.payload.mass: [0.25, 0.4]
  team.cables.axial_stiffness: [200.0, 2000.0]
metrics: [max_tension_holds_n, payload_position_error_rms_m]
