# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""typical + one plant nuisance at a time: calibrate 5 min, 15 min healthy, as bench realistic."""
import collections, dataclasses, json
import numpy as np
from rotor_crack_monitor.benchmarks import realistic as R
from rotor_crack_monitor.core.rig import nuisances as nz

typ, plant = nz.PRESETS['typical'], nz.PRESETS['plant']
cases = {
    'typical+load_speed': dataclasses.replace(typ, load=dataclasses.replace(
        plant.load, misalignment_torque_share=0.0)),
    'typical+load_misalignment': dataclasses.replace(typ, load=dataclasses.replace(
        plant.load, rated_slip=0.0)),
    'typical+gain_drift': dataclasses.replace(typ, gain_drift=plant.gain_drift),
    'typical+thermal_bow': dataclasses.replace(typ, thermal_bow=plant.thermal_bow),
}
results = {}
for name, settings in cases.items():
    nz.PRESETS[name] = settings
    cal = R.run_job(R.Job('calibrate', name, 11, 1000, 300.0))
    out = R.run_job(R.Job('growth', name, 11, 2000, 900.0, element=16, depth_final=0.0),
                    cal['baseline'])
    rows = out['rows']
    err = [r for r in rows if r['error']]
    res = {'windows': len(rows), 'raw_detections': out['raw_detections'],
           'error_alarms': out['error_alarms'], 'published_windows': len(err),
           'elements': dict(collections.Counter(r['top_element'] for r in err)),
           'confident_published': sum(r['confidence'] >= 0.9 for r in err),
           'max_glr': max(r['glr'] for r in rows if r['judged']),
           'glr_threshold': cal['baseline']['thresholds']['glr']}
    results[name] = res
    print(name, res, flush=True)
json.dump(results, open('/tmp/plant_bench/ablation.json', 'w'), indent=1)
