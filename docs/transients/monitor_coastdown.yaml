# The monitor of the coast-down benchmark and its live run (docs/transients.md;
# `benchmarks/coastdown.py` monitor_config): the packaged config/monitor.yaml with only what
# differs stated (`extends`: merged key by key over it).
extends: monitor.yaml
monitor:
  indicators:
    # order-domain windows (docs/speed_observers.md): 32 shaft revolutions each, a new one
    # every 16 revolutions (85 windows over the 35 -> 12 Hz coast-down)
    window_revolutions: 32.0
    hop_revolutions: 16.0
  schedule:
    speed_range_hz: [11.0, 36.0]      # the speed-scheduled bank over the whole coast-down
