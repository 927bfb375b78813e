# ROS 2 parameters of the monitoring graph (`--ros-args --params-file config/graph.yaml`).
# Read by `rotor-crack-monitor demo` and launch/monitor.launch.py. Every parameter, its unit
# and range is listed in docs/parameters.md (generated from the nodes' declarations:
# `rotor-crack-monitor params`); `ros2 param describe` shows the same.
# Keys are '/**/<node>': a node of that name in any namespace (one namespace per machine;
# a plain 'rig:' matches /rig only). Relative topic patterns resolve in the node's namespace.
/**/rig:
  ros__parameters:
    rig_config: ''                  # '' = packaged config/rig.yaml
    simulation_config: ''           # '' = packaged config/simulation.yaml
    crack_element: 16               # paper: element 16; -1: the simulation config's
    crack_depth: 0.4                # mu = a/(2R) [-]; 0 = healthy; -1: the simulation config's
    crack_phase_rad: -99.0          # -99: the simulation config's (0.0)
    speed_hz: 0.0                   # 0: the rig config's (27 Hz, the paper's 1620 rpm)
    noise_std_m: -1.0               # white probe noise [m]; -1: the simulation config's (0)
    seed: -1                        # -1: the simulation config's (0)
    block_size: 50                  # samples per message: 20 messages/s per topic at 1 kHz
    rate: 1.0                       # 1 = real time
    duration_s: 0.0                 # 0 = until stopped
    wait_for_subscribers: 0
/**/observer_bank:
  ros__parameters:
    rig_config: ''
    monitor_config: ''              # '' = the one rig_config names, else config/monitor.yaml
    candidates: [0]                 # [0] = all candidates
/**/localiser:
  ros__parameters:
    rig_config: ''
    monitor_config: ''
    candidates: [0]
    stale_timeout_s: 5.0
    danger_windows: 0               # 0 = judge.danger_windows of the monitor config (5)
/**/order_tracker:
  ros__parameters:
    rig_config: ''                  # its exciters fix the /rig/amb_force channels
    revolutions: 8.0                # per row: one point of the Bode / polar plots
    orders: [1, 2]
    stale_timeout_s: 2.0
/**/recorder:
  ros__parameters:
    output_dir: bags
    bag_name: ''                    # '' = run_<UTC time>; an existing bag is never overwritten
    topics: ['rig/*', 'crack_monitor/location', 'crack_monitor/q*/indicators',
             'crack_monitor/orders', '/diagnostics']
    discovery_period_s: 0.5
