# The paper's machine (Breaz et al., section 3): two identical DC servo feed
# drives (GE Fanuc alpha 6/3000 motors, 10 mm lead screws, 2500-line encoders).
#
# Position gain: the paper prints Kpx = 2730.7 bit/m. Read literally that
# gives a servo gain K_s = Kp Kc K_omega Kg = 0.02 1/s, i.e. a following error
# of metres at 2000 mm/min: impossible (docs/errata.md#e2). We use the paper's
# own eq. (27) instead: 1 mm of following error at F = 2000 of Fmax = 10000
# mm/min asks for F Umax / Fmax = 2 V, so Kp = 2 V / Kc per mm
# = 1.3889e7 bit/m, K_s = 104.8 1/s, following error 0.32 mm at 2000 mm/min.
# Either kp_bit_per_m or ks_per_s may be given for each axis.
/**:
  ros__parameters:
    machine:
      name: paper
      fmax_mm_min: 10000.0
    limits:                            # motion planning (--planner); docs/planner.md
      # vmax: the machine's Fmax (10000 mm/min, where the DAC reaches Umax).
      # amax: the alpha 6/3000 motor's 6 N m rated torque over the inertia J
      # at the table, 6 / 0.0026 * Kg = 3.7 m/s^2; 3.0 m/s^2 (0.3 g) leaves
      # torque for friction. No jerk limit (the paper gives none).
      x: {vmax_m_s: 0.16666666666666666, amax_m_s2: 3.0, jmax_m_s3: 0.0}
      y: {vmax_m_s: 0.16666666666666666, amax_m_s2: 3.0, jmax_m_s3: 0.0}
      rapid_m_s: 0.16666666666666666   # G0 at Fmax
      path_tol_m: 5.0e-5               # G64 P0.05 mm when the program gives none
      naive_tol_m: 0.0                 # G64 Q: no merging
    x:
      r_ohm: 0.18                      # armature resistance R
      j_kg_m2: 0.0026                  # rotor + load inertia J
      b_nm_s_per_rad: 0.000075         # viscous friction B
      kt_nm_per_a: 0.6                 # torque constant Kt
      kv_v_s_per_rad: 0.2              # back-emf constant Kv
      ka: 8.557                        # amplifier gain Ka
      kth_v_s_per_rad: 0.007           # tachometer gain Kth
      kp_bit_per_m: 13888888.888888889 # eq. (27): 2 V / Kc per mm (see above)
      kd_bit_s_per_m: 0.0              # Kdx = 0
      kff: 0.0                         # Kffx = 0
      kaff: 0.0
      kc_v_per_bit: 0.000144           # DAC gain Kc
      ke_pulses_per_rad: 397.88735772973837   # 2500 / (2 pi)
      kg_m_per_rad: 0.0015915494309189533     # 0.01 m / (2 pi)
      umax_v: 10.0
      l_h: 0.0
      quadrature: 1                    # BLU = Kg / Ke = 4 um
      dac_bits: 18
      quantize_encoder: true
      ferror_limit_m: 0.005
      coulomb_nm: 0.0
      backlash_m: 0.0
      delay_samples: 0
    y:                                 # identical to X
      r_ohm: 0.18                      # armature resistance R
      j_kg_m2: 0.0026                  # rotor + load inertia J
      b_nm_s_per_rad: 0.000075         # viscous friction B
      kt_nm_per_a: 0.6                 # torque constant Kt
      kv_v_s_per_rad: 0.2              # back-emf constant Kv
      ka: 8.557                        # amplifier gain Ka
      kth_v_s_per_rad: 0.007           # tachometer gain Kth
      kp_bit_per_m: 13888888.888888889 # eq. (27): 2 V / Kc per mm (see above)
      kd_bit_s_per_m: 0.0              # Kdx = 0
      kff: 0.0                         # Kffx = 0
      kaff: 0.0
      kc_v_per_bit: 0.000144           # DAC gain Kc
      ke_pulses_per_rad: 397.88735772973837   # 2500 / (2 pi)
      kg_m_per_rad: 0.0015915494309189533     # 0.01 m / (2 pi)
      umax_v: 10.0
      l_h: 0.0
      quadrature: 1                    # BLU = Kg / Ke = 4 um
      dac_bits: 18
      quantize_encoder: true
      ferror_limit_m: 0.005
      coulomb_nm: 0.0
      backlash_m: 0.0
      delay_samples: 0
