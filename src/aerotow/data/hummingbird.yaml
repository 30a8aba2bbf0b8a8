# AscTec-Hummingbird-like quadrotor (Sect. IV-A of the paper). All values SI; every key overridable.
# The paper identifies K_p, K_v, f_max, alpha_max, beta_max and gamma_inc by system identification but
# does not publish them; these are plausible values for a 0.5 kg vehicle, chosen so the attitude
# loop settles in about 0.15 s (omega ~ 20 rad/s, damping ~ 0.8).
mass: 0.5              # kg, with battery
inertia: [0.0035, 0.0035, 0.0065]   # kg m^2, principal, body axes
f_max: 12.5            # N, thrust at nu4 = 1
alpha_max: 0.6         # rad, roll at nu1 = 1
beta_max: 0.6          # rad, pitch at nu2 = 1
gamma_inc: 1.0         # rad per unit nu3 (yaw-rate command scale)
kp_att: [1.4, 1.4, 0.05]     # N m / rad (x, y); z: N m per rad of gamma_inc * nu3
kv_att: [0.112, 0.112, 0.05] # N m s / rad
radius: 0.3            # m, bounding sphere of the vehicle (paper: R = 0.3 m)
payload_capacity: 0.2  # kg (documentation only)
motor_tau: 0.0         # s, first-order thrust lag behind nu4 (0: none; ~0.02-0.05 for small rotors)
# Drag (aerotow/model/drag.py has the formulas). Rotor drag is linear in airspeed (blade flapping
# and induced drag: about k T v / (Omega R), T = 4.9 N, tip speed Omega R ~ 60 m/s, k ~ 1-2, so
# 0.1-0.2 N s/m horizontally; identified rotor-drag models of small quadrotors, e.g. Faessler,
# Franchi and Scaramuzza, RA-L 2018, are of this order); little along the rotor axis.
drag_linear: [0.15, 0.15, 0.05]       # N s/m
# Airframe pressure drag 0.5 rho C_d A: side area ~0.015 m^2, top ~0.05 m^2, C_d ~ 1.
drag_quadratic: [0.009, 0.009, 0.03]  # N s^2/m^2
drag_rotational: [0.0, 0.0, 0.0]      # N m s/rad (the attitude loop's kv_att dominates)
# Attitude loop by bandwidth: 0 keeps kp_att/kv_att above (their bandwidth is 20 rad/s, damping 0.8)
attitude_bandwidth: 0.0               # rad/s
attitude_damping: 0.8
