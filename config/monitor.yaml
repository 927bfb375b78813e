# Crack monitor defaults: observers, indicators, detector, localiser (core/monitor/bank.py
# MonitorConfig). Paper numbers: Kulesza & Sawicki (2011), sections 7.2-8.
# Decisions and their reasons: docs/observer_design.md.
monitor:
  observer:
    n_modes: 6                        # paper: r = 6
    gain_design: place                # 'place' (eq 39) or 'lq' (eqs 41-42); see docs
    q_displacement: 1.0e8             # paper q1
    q_aux_displacement: 1.0           # paper q3
    q_velocity: 1.0e8                 # paper q2
    q_aux_velocity: 1.0               # paper q4
    r_output: 0.1                     # paper r1 (outputs in metres)
    pole_factor: 4.0                  # paper eq 39: 4 Re(lambda) + j Im(lambda)
    pole_min_damping_ratio: 0.05      # floor on requested poles (undamped auxiliary mode)
    pole_min_decay_rate_per_s: 5.0    # floor on requested poles [1/s]
    lq_aux_unit: normalised           # LQ weights on xa in the normalised unit
    sample_rate_hz: 1000.0
    hold: foh                         # exact first-order-hold discretisation
    min_observability: 1.0e-8         # least scaled PBH margin
  auxiliary:                          # paper Figs 11, 14-17: ma = 1, ka = 5.12e4, kf = 1
    mass_kg: 1.0
    stiffness_n_per_m: 5.12e4
    damping_n_s_per_m: 0.0            # paper: da = 0, Da = 0
    coupling_x_n_per_m: 1.0           # kfx, on x of node q
    coupling_y_n_per_m: 1.0           # kfy, on y of node q
  candidates: []                      # empty: the solid elements of candidate_span
  candidate_span: shaft               # shaft (all solid elements: 1..31) | between_bearings
  indicators:
    window_s: 2.0                     # indicators change < 1 % when halved (test_reproduce)
    hop_s: 1.0                        # sliding windows, a new one every second
    settle_s: 1.0                     # observer start-up transient skipped
    n_harmonics: 4
    window_revolutions: 0.0           # > 0: order-domain windows of this many shaft revolutions
    hop_revolutions: 27.0             # order domain: revolutions between window starts
  detector:
    probe_noise_m: 1.0e-7             # 0.1 um rms probe noise assumed
    false_alarm_rate: 1.0e-3          # per window, whole bank
    harmonics: [2, 3, 4]
  localiser:
    method: matched                   # matched (core/monitor/localise_matched.py) | paper (Figs 14-15)
    score: x_mean_sigma
    ambiguity_ratio: 0.9
  change:                             # detection as change against a learned baseline (docs/baseline.md)
    alarm_statistic: glr              # glr (matched likelihood ratio, 2X/3X) | hotelling (2X..4X)
    min_windows_per_dimension: 10.0   # independent calibration windows per covariance dimension (12)
    monte_carlo_draws: 20000          # null-distribution draws for the thresholds
    seed: 0                           # threshold Monte Carlo seed
    evidence_windows: 10              # windows averaged for the location [-] (10 s)
    gain_tracking_s: 600.0            # time constant of the tracked probe gains that are named [s]
    nuisances: []                     # [probe_gain, coupling]: statistics invariant to them
    coupling_node: 1                  # node (1-based) of the coupling's 2X force (coupling)
    reference_speed_order: 0          # 0: one speed; 1, 2: reference polynomial in the speed
    envelope_margin: 0.001            # judged up to this fraction outside the learned speeds [-]
    probe_map_speed: design           # design | window: speed of the bank -> probe map
  schedule:                           # observers over a speed range (docs/speed_observers.md)
    speed_range_hz: []                # [low, high] [Hz], e.g. [12, 35]; [] = off (one design)
    speed_grid_step_hz: 2.5           # largest step between grid speeds [Hz] (docs: 1 Hz no better)
    interpolation: linear             # linear (discrete matrices) | nearest (switching)
    switch_hysteresis_hz: 0.1         # nearest: past the midpoint before a switch [Hz]
    continuation_step_hz: 0.25        # gain continuation step from the anchor design [Hz]
  transient:                          # run-up / coast-down against healthy passes (docs/transients.md)
    min_passes: 2                     # healthy transients of the same profile a baseline needs
    speed_resolution_hz: 0.01         # window speeds this close share probe map and predictions [Hz]
    threshold_speeds: 12              # speeds over the learned range the thresholds are computed at
    min_speed_span: 0.05              # calibrate: relative speed span above which a record is a transient
  stream:                             # the bank's input, live and offline
    speed_step_hz: 1.0                # speed change between two samples above this: restart [Hz]
    gap_factor: 1.5                   # a step above this many sample periods is a gap: restart
  judge:                              # how judged windows become the verdict, live and offline
    danger_windows: 5                 # consecutive detected windows: ERROR and the location
    speed_tolerance: 0.05             # no schedule: speed off the design by more is not judged [-]
  health:                             # every channel OK / NOT OK from the data (docs/channel_health.md)
    enabled: true                     # false: every channel taken as OK (no checks)
    span_s: 0.5                       # segments of the rig clock the channels are judged over [s]
    flat_pp_m: 1.0e-9                 # probe peak-to-peak at most this: dead (flat) [m]
    linear_range_m: 0.002             # |y| above: outside the linear range (API 670 probe: 2 mm) [m]
    plausible_pp_m: 0.004             # probe peak-to-peak above: implausible amplitude [m]
    angle_tolerance: 0.02             # angle advance off the integrated speed by more: NOT OK [-]
