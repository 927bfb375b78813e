simulation:
  amb:
    amplitude_n: 10.0
    direction: rotating
    frequency_hz: 70.0
    phase_rad: 0.0
    tones: []
    waveform: sine
  crack:
    depth: 0.4
    element: 16
    phase_rad: 0.0
    route: mayes_davies
  nuisances:
    machine_seed: 11
    preset: typical
    seed: 500
  settings:
    harmonics: 20
    integration_step_s: 0.0001
    noise_std_m: 0.0
    sample_rate_hz: 1000.0
    seed: 0
    start: steady
