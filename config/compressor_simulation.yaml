# Simulated compressor (issue 13): crack, exciter, integration and output settings for the
# rig config/compressor.yaml (ROSS's compressor at 143.24 Hz = 900 rad/s): config/simulation.yaml
# with what the compressor needs (`extends`: only what differs is stated, merged key by key
# over the base); run with
#   rotor-crack-monitor simulate --config config/compressor_simulation.yaml \
#       --rig-config config/compressor.yaml --duration 60 --out bags/compressor
# Numbers measured for the choices below: docs/compressor.md.
extends: simulation.yaml
simulation:
  crack:
    element: 28                       # between the bearings (elements 8..48, all solid), next
                                      # to the middle impeller (node 27) and the midspan probe
  amb:
    # One forward-rotating 10 N tone at 215 Hz = 1.5X: halfway between 1X (143.2 Hz) and 2X
    # (286.5 Hz), so neither the tone nor its crack sidebands 215 +- k x 143.2 Hz (71.6, 358,
    # 501 Hz, ...) meet a shaft harmonic; and between the at-speed modes 160/165 Hz and
    # 244/248 Hz, so it is no resonance.
    frequency_hz: 215.0
  settings:
    # Newmark's error is O((w dt)^2): against the harmonic-balance steady state (exact), the
    # crack's 2X at the probes is off by 0.7 % at dt = 1e-4 s, 0.18 % at 5e-5 s, 0.04 % at
    # 2.5e-5 s, and 4X (573 Hz) by 6 %, 1.4 %, 0.4 %. 5e-5 s: 2X within 0.2 %, 4X within
    # 1.5 %, and the rig keeps real time live with a margin (`bench scale`: 2.5e-5 s ran at
    # 1.0x real time on one core of the slow machine, 5e-5 s at twice that). Offline studies
    # that want 4X within 0.5 % set 2.5e-5 s (16 steps per sample).
    integration_step_s: 5.0e-5
    # 4X = 573 Hz must be below Nyquist (1 kHz sampling aliases it): 2.5 kHz carries up to
    # 8X (1146 Hz) below its 1250 Hz Nyquist; 1 / (dt fs) = 8 steps per sample.
    sample_rate_hz: 2500.0
