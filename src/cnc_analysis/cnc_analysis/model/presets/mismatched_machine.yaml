# A mismatched-axis machine: X as in the paper, Y on a heavier gantry whose
# drive has a lower amplifier gain (Ka 5.187 instead of 8.557) and 1.73 times
# the inertia. Y's velocity loop gain K_omega is 21.95 rad/s/V against X's
# 32.92, so with equal Kp the Y servo gain is 1.5 times lower (K_sy = 69.9 1/s
# against K_sx = 104.8 1/s): Y lags, the circle shows a 45-degree ellipse of
# (F/2)|1/K_sx - 1/K_sy| = 79 um at 2000 mm/min, and Kpy = 1.5 Kpx re-matches
# the axes, as the paper observed on its machine (its Fig. 6, 9 and 10).
# Position gains from eq. (27) as on the paper machine (see paper_machine.yaml).
/**:
  ros__parameters:
    machine:
      name: mismatched
      fmax_mm_min: 10000.0
    limits:                            # motion planning (--planner); docs/planner.md
      # as the paper machine (paper_machine.yaml), Y with 1.73 times the
      # inertia: amax_y = 3.0 / 1.73 = 1.73 m/s^2
      x: {vmax_m_s: 0.16666666666666666, amax_m_s2: 3.0, jmax_m_s3: 0.0}
      y: {vmax_m_s: 0.16666666666666666, amax_m_s2: 1.73, jmax_m_s3: 0.0}
      rapid_m_s: 0.16666666666666666
      path_tol_m: 5.0e-5
      naive_tol_m: 0.0
    x:
      r_ohm: 0.18
      j_kg_m2: 0.0026
      b_nm_s_per_rad: 0.000075
      kt_nm_per_a: 0.6
      kv_v_s_per_rad: 0.2
      ka: 8.557
      kth_v_s_per_rad: 0.007
      kp_bit_per_m: 13888888.888888889
      kd_bit_s_per_m: 0.0
      kff: 0.0
      kaff: 0.0
      kc_v_per_bit: 0.000144
      ke_pulses_per_rad: 397.88735772973837
      kg_m_per_rad: 0.0015915494309189533
      umax_v: 10.0
      l_h: 0.0
      quadrature: 1
      dac_bits: 18
      quantize_encoder: true
      ferror_limit_m: 0.005
      coulomb_nm: 0.0
      backlash_m: 0.0
      delay_samples: 0
    y:
      r_ohm: 0.18
      j_kg_m2: 0.0045                  # heavier gantry
      b_nm_s_per_rad: 0.000075
      kt_nm_per_a: 0.6
      kv_v_s_per_rad: 0.2
      ka: 5.187                        # lower amplifier gain: K_omega 21.95 rad/s/V
      kth_v_s_per_rad: 0.007
      kp_bit_per_m: 13888888.888888889
      kd_bit_s_per_m: 0.0
      kff: 0.0
      kaff: 0.0
      kc_v_per_bit: 0.000144
      ke_pulses_per_rad: 397.88735772973837
      kg_m_per_rad: 0.0015915494309189533
      umax_v: 10.0
      l_h: 0.0
      quadrature: 1
      dac_bits: 18
      quantize_encoder: true
      ferror_limit_m: 0.005
      coulomb_nm: 0.0
      backlash_m: 0.0
      delay_samples: 0
