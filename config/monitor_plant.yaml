# Crack monitor for a machine whose operating point moves (issue 22; docs/baseline.md,
# "Nuisance parameters" and "Envelope baselines"): config/monitor.yaml with the probe gains
# and the coupling's 2X as free parameters of the change statistic, the healthy reference
# learned as a function of the speed and the probe map at each window's own speed.
# Calibrate on healthy records over the machine's load (speed) range, one or several:
#   rotor-crack-monitor calibrate BAG... --config config/monitor_plant.yaml --out base.json
# Only what differs from the base is stated (`extends`: merged key by key over it).
extends: monitor.yaml
monitor:
  change:
    nuisances: [probe_gain, coupling]   # a gain per probe, the coupling's 2X force [-]
    reference_speed_order: 1            # reference linear in the speed (+-2 %: measured enough)
    probe_map_speed: window             # the runout's image at each window's speed
