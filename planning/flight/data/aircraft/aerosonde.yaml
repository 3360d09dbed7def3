# Aerosonde small UAV — parameter set for uavplan's flight model (SI units).
#
# Source: R. W. Beard and T. W. McLain, "Small Unmanned Aircraft: Theory and Practice",
# Princeton University Press, 2012, with T. W. McLain's propeller/motor addendum; values as
# published in the book's public companion parameter file ("aerosonde_parameters", 2025
# revision). The numbers are facts typed in from that table; no code was copied.
# Rate derivatives multiply the non-dimensional rates p*b/(2Va), q*c/(2Va), r*b/(2Va).
#
# Entries under "limits" and "autopilot" are uavplan's own choices (not from the book);
# see docs/decisions.md ("Flight model").
name: aerosonde
citation: >-
  R. W. Beard and T. W. McLain, Small Unmanned Aircraft: Theory and Practice, Princeton
  University Press, 2012; propeller/motor addendum by T. W. McLain; companion parameter file
  aerosonde_parameters (2025 revision).

mass:
  m: 11.0            # kg
  Jx: 0.8244         # kg m^2
  Jy: 1.135
  Jz: 1.759
  Jxz: 0.1204
geometry:
  S_wing: 0.55       # m^2
  b: 2.8956          # m
  c: 0.18994         # m
  S_prop: 0.2027     # m^2 (not used by the motor/prop model)
air:
  rho: 1.2682        # kg/m^3, sea-level density as published; altitude via the ISA ratio
  e: 0.9             # Oswald efficiency
longitudinal:
  C_L_0: 0.23
  C_L_alpha: 5.61
  C_L_q: 7.95
  C_L_delta_e: 0.13
  C_D_0: 0.0424      # listed in the book; the drag polar below uses C_D_p
  C_D_alpha: 0.132   # listed in the book; unused by the drag polar
  C_D_q: 0.0
  C_D_delta_e: 0.0135
  C_D_p: 0.043
  C_m_0: 0.0135
  C_m_alpha: -2.74
  C_m_q: -38.21
  C_m_delta_e: -0.99
stall:
  M: 50.0
  alpha0: 0.47       # rad
  epsilon: 0.16      # not used
lateral:
  C_Y_0: 0.0
  C_Y_beta: -0.98
  C_Y_p: 0.0
  C_Y_r: 0.0
  C_Y_delta_a: 0.075
  C_Y_delta_r: 0.19
  C_ell_0: 0.0
  C_ell_beta: -0.13
  C_ell_p: -0.51
  C_ell_r: 0.25
  C_ell_delta_a: 0.17
  C_ell_delta_r: 0.0024
  C_n_0: 0.0
  C_n_beta: 0.073
  C_n_p: 0.069
  C_n_r: -0.095
  C_n_delta_a: -0.011
  C_n_delta_r: -0.069
propulsion:
  D_prop: 0.508      # m (20 in)
  KV: 0.0658572178   # V s/rad  = (1/145 rpm/V) * 60/(2 pi)
  KQ: 0.0658572178   # N m/A
  R_motor: 0.042     # ohm
  i0: 1.5            # A
  V_max: 44.4        # V (12 cells x 3.7 V)
  C_Q2: -0.01664
  C_Q1: 0.004970
  C_Q0: 0.005230
  C_T2: -0.1079
  C_T1: -0.06044
  C_T0: 0.09357
  propulsive_efficiency: 0.6   # uavplan choice: divides the energy increments of SPEC 3.4

limits:                        # uavplan choice: actuator saturation
  throttle: [0.0, 1.0]
  elevator_deg: 30.0
  aileron_deg: 30.0
  rudder_deg: 30.0

autopilot:                     # uavplan choice: reference shaping, clamps and LQR weights
  design_altitude_m: 0.0       # trim / linearization altitude (ISA)
  grid_step_mps: 1.524         # 5 ft/s between scheduled designs
  max_climb_rate_mps: 2.5      # altitude reference rate limit
  altitude_ref_gain: 0.5       # 1/s, first-order approach of the altitude reference
  max_accel_mps2: 0.6          # airspeed reference rate limit
  airspeed_ref_gain: 0.5       # 1/s
  heading_error_clamp_rad: 0.35
  altitude_error_clamp_m: 10.0
  airspeed_error_clamp_mps: 3.0
  # Bryson-rule maxima (state or input deviation that costs 1)
  lon_state_max: [2.0, 2.0, 0.5, 0.15, 3.0, 20.0, 10.0]   # du, dw, q, dtheta, dh, int dh, int dVa
  lon_input_max: [0.2, 0.5]                               # elevator rad, throttle
  lat_state_max: [2.0, 3.0, 1.0, 0.5, 0.3, 5.0]           # v, p, r, phi, dpsi, int dpsi
  lat_input_max: [0.12, 0.12]                             # aileron, rudder rad
