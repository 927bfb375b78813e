# Recorder in trend/event mode (`--ros-args --params-file config/graph.yaml --params-file
# config/recorder_trend.yaml`; the later file wins): the continuous bag holds the trend only,
# the raw rig streams are written only around events, with pre- and post-trigger seconds
# from a ring buffer (README, recorder; docs/robustness.md). Units in docs/parameters.md.
#
# Trend (continuous `topics`, one message per window of hop_s = 1 s, or per status period):
#   crack_monitor/location        the localiser's row per window: verdict (detected, element,
#                                 position [m]), statistic_max, threshold, scores
#   crack_monitor/q*/indicators   each observer's window statistics and harmonic vectors
#   crack_monitor/orders          the order tracker's 1X/2X vectors (if it runs)
#   /diagnostics                  every node's status (levels, counters)
#   rig/info                      the rig description (latched, repeated in every file)
# Raw waveforms (`event_topics`): rig/probes, rig/amb_force, rig/shaft (1 kHz, 20 blocks/s
# each) around a WARN/ERROR of the localiser, a speed transient, or `recorder/capture`.
/**/recorder:
  ros__parameters:
    topics: ['crack_monitor/location', 'crack_monitor/q*/indicators', 'crack_monitor/orders',
             '/diagnostics', 'rig/info']
    event_topics: ['rig/*']
    pre_trigger_s: 5.0              # raw data before a trigger [s]
    post_trigger_s: 5.0             # raw data after the last trigger of an event [s]
    event_statuses: ['localiser']   # its WARN or ERROR triggers an event
    speed_transient_rad_s2: 2.0     # speed changing faster than this [rad/s^2] triggers
    speed_transient_span_s: 1.0     # ... measured over this much rig time [s]
    max_bag_duration: 3600.0        # a new file every hour of receive time [s]
    max_total_bytes: 0              # retention: 0 = keep every file [B]
    max_files: 0                    # retention: 0 = keep every file [-]
