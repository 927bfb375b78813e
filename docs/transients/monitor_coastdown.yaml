monitor:
  auxiliary:
    coupling_x_n_per_m: 1.0
    coupling_y_n_per_m: 1.0
    damping_n_s_per_m: 0.0
    mass_kg: 1.0
    stiffness_n_per_m: 5.12e4
  candidates: []
  change:
    alarm_statistic: glr
    evidence_windows: 10
    min_windows_per_dimension: 10.0
    monte_carlo_draws: 20000
    seed: 0
  detector:
    false_alarm_rate: 0.001
    harmonics:
    - 2
    - 3
    - 4
    probe_noise_m: 1.0e-07
  indicators:
    hop_revolutions: 16.0
    hop_s: 1.0
    n_harmonics: 4
    settle_s: 1.0
    window_revolutions: 32.0
    window_s: 2.0
  localiser:
    ambiguity_ratio: 0.9
    method: matched
    score: x_mean_sigma
  observer:
    gain_design: place
    hold: foh
    lq_aux_unit: normalised
    min_observability: 1.0e-08
    n_modes: 6
    pole_factor: 4.0
    pole_min_damping_ratio: 0.05
    pole_min_decay_rate_per_s: 5.0
    q_aux_displacement: 1.0
    q_aux_velocity: 1.0
    q_displacement: 1.0e8
    q_velocity: 1.0e8
    r_output: 0.1
    sample_rate_hz: 1000.0
  schedule:
    continuation_step_hz: 0.25
    interpolation: linear
    speed_grid_step_hz: 2.5
    speed_range_hz:
    - 11.0
    - 36.0
    switch_hysteresis_hz: 0.1
  transient:
    min_passes: 2
    min_speed_span: 0.05
    speed_resolution_hz: 0.01
    threshold_speeds: 12
