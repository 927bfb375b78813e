# Example channel map for `rotor-crack-monitor import-daq` (docs/import_daq.md).
# Strict: an unknown key is an error naming it. Angles in degrees in the model's (x, y) plane
# (x horizontal, y vertical up), measured from +x (horizontal) towards +y, as in the rig file
# (config/rig.yaml): a probe at angle a reads s = x cos(a) + y sin(a). API 670 X/Y probes at
# 45 deg either side of vertical: [45, 135]. (A map without `format: 2` is read in the former
# convention, from +y towards +x, converted, with a warning.)
daq_map:
  format: 2                           # probe angles from +x towards +y (the rig file's)
  time: {column: Time, unit: s}       # or, without a time column: sample_rate_hz: 25600
  delimiter: ','                      # CSV field separator
  probes:                             # one or more pairs -> (y1, y2), (y3, y4), ... = (x, y)
    - channels: [NDE_X, NDE_Y]        # pair 1, near bearing 1
      angles_deg: [45, 135]
      unit: V                         # m | mm | um | mils | V
      sensitivity_mv_per_mil: 200.0   # V needs this or sensitivity_mv_per_um (7.874 = 200 mV/mil)
      offset: -10.0                   # gap voltage [V] subtracted first (or: mean)
      sign: -1                        # proximitor output falls as the gap closes
    - channels: [AMB_X, AMB_Y]        # pair 2, at the AMB
      angles_deg: [45, 135]
      unit: um
    - channels: [DE_X, DE_Y]          # pair 3, near bearing 2
      angles_deg: [45, 135]
      unit: mils
  amb: {fx: AMB_FX, fy: AMB_FY, unit: N}   # or: amb: none (forces written as zeros)
  keyphasor:                          # or, without one: speed: {channel: SPEED, unit: rpm,
                                      #   angle_offset_deg: 0.0} (or constant: 1620 for channel)
    channel: KPH                      # once-per-revolution pulse [V]
    threshold_v: -12.0
    edge: falling                     # rising | falling
    notch_angle_deg: 0.0              # shaft angle at the pulse edge [deg]
