# The paper's drives (see paper_machine.yaml) under the axis limits LinuxCNC's
# planner was measured with (X/Y 166.67 mm/s, 2000 mm/s^2); programs run at
# LinuxCNC's 1 ms servo period ([EMCMOT]SERVO_PERIOD; --ts overrides it).
/**:
  ros__parameters:
    machine:
      name: linuxcnc
      fmax_mm_min: 10000.0
      servo_period_s: 0.001          # the default sampling period of programs (docs/presets.md)
    limits:                            # LinuxCNC's trajectory planner anchor (docs/planner.md)
      # the limits LinuxCNC 2.9 was measured with: [AXIS_X]/[AXIS_Y]
      # MAX_VELOCITY = 166.67 mm/s, MAX_ACCELERATION = 2000 mm/s^2
      x: {vmax_m_s: 0.16667, amax_m_s2: 2.0, jmax_m_s3: 0.0}
      y: {vmax_m_s: 0.16667, amax_m_s2: 2.0, jmax_m_s3: 0.0}
      rapid_m_s: 0.16667
      path_tol_m: 5.0e-5
      naive_tol_m: 0.0
    x:
      r_ohm: 0.18                      # armature resistance R
      j_kg_m2: 0.0026                  # rotor + load inertia J
      b_nm_s_per_rad: 0.000075         # viscous friction B
      kt_nm_per_a: 0.6                 # torque constant Kt
      kv_v_s_per_rad: 0.2              # back-emf constant Kv
      ka: 8.557                        # amplifier gain Ka
      kth_v_s_per_rad: 0.007           # tachometer gain Kth
      kp_bit_per_m: 13888888.888888889 # eq. (27) (see paper_machine.yaml)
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
      kp_bit_per_m: 13888888.888888889 # eq. (27) (see paper_machine.yaml)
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
