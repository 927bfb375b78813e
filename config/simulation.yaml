# Simulated rig (issue 3): crack, AMB diagnostic force, integration and output settings.
# Loaded by rotor_crack_monitor.core.rig.simulator.load_simulation (strict: unknown keys are errors).
# The rig itself (geometry, layout, speed) is config/rig.yaml.
simulation:
  crack:
    element: 16                       # paper: crack in element 16 (1-based, 1..31)
    depth: 0.4                        # mu = a/(2R); paper's "40 % crack"; 0 = healthy
    phase_rad: 0.0                    # f = (1 - cos(phi - phase))/2; open at phi = phase + pi
    route: compliance                 # the crack model, checked against 3D elasticity (docs/crack_model.md)
  amb:
    # The paper injects "about 10 N" at node 12 without giving the waveform. Default: one
    # forward-rotating 10 N tone at 70 Hz, between the two criticals (37.05, 229.05 Hz) and
    # clear of the crack harmonics k x 27 Hz and of 70 +- k x 27 Hz coinciding with them.
    waveform: sine                    # off | sine | multisine
    amplitude_n: 10.0                 # paper: Fa = 10 N
    frequency_hz: 70.0
    phase_rad: 0.0
    direction: rotating               # x | y | rotating (forward, [A cos, A sin])
    tones: []                         # multisine: [{amplitude_n, frequency_hz, phase_rad, direction}, ...]
  # amb is the rig's first exciter. A rig with several (docs/rotor_description.md): the
  # others' waveforms by exciter name, same form as amb; an exciter not named is off.
  # exciters:
  #   shaker: {waveform: sine, amplitude_n: 5.0, frequency_hz: 45.0, direction: y}
  settings:
    integration_step_s: 1.0e-4        # Newmark step; converged to < 1e-4 in the 2X amplitude (docs/crack_model.md)
    sample_rate_hz: 1000.0            # published rate; 1/(dt fs) must be an integer
    noise_std_m: 0.0                  # white probe noise std [m]
    seed: 0                           # noise seed
    start: steady                     # steady (harmonic balance) | static | rest
    harmonics: 20                     # harmonic-balance orders for the steady start
  nuisances:
    # What a real machine adds (docs/nuisances.md, core/rig/nuisances.py). `preset` is none |
    # typical | severe (`simulate --nuisances`, rig parameter `nuisances`); any field given
    # here replaces the preset's, e.g. noise: {white_rms_m: 1.0e-6}. none = the ideal rig.
    preset: none
    seed: 0                           # seed of the drawn runout, sensitivities and processes
