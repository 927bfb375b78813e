# Crack monitor for the compressor (config/compressor.yaml, 143.24 Hz): config/monitor.yaml
# with the numbers the compressor needs; analyse with
#   rotor-crack-monitor analyze BAG --config config/compressor_monitor.yaml
# Only what differs from the base is stated (`extends`: merged key by key over it).
# Measurements behind them: docs/compressor.md.
extends: monitor.yaml
monitor:
  observer:
    sample_rate_hz: 2500.0            # 4X = 573 Hz needs > 1146 Hz; the bag's rate
  candidate_span: between_bearings    # elements 8..48 (bearings at nodes 8, 49)
