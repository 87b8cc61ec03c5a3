"""python probe.py OBJ COND SEED [supjson] -> prints timeline, saves npz"""
import sys, json, numpy as np, pickle
from drake_grasp.adaptation.experiments import weight_run
from drake_grasp.adaptation.stability import StabilityModel
o, c, s = sys.argv[1], sys.argv[2], int(sys.argv[3])
sup = json.loads(sys.argv[4]) if len(sys.argv) > 4 and sys.argv[4] != '-' else None
sup = {"gait_last_resort": float("inf"), "gait_friction": 0.5, **(sup or {})}  # the gaiting rule before session 9
tag = sys.argv[5] if len(sys.argv) > 5 else ''
recs = []
import os, dataclasses
import drake_grasp.adaptation.experiments as ex
gain = float(os.environ.get("GAIN", "2000"))
_wc = ex.weight_controller
def wc(max_stiffness=ex.MAX_STIFFNESS, supervisor=None):
    imp, s = _wc(max_stiffness, supervisor)
    return dataclasses.replace(imp, gait_gain=gain), s
ex.weight_controller = wc
weight_run = ex.weight_run
import drake_grasp.adaptation.shake as sh
_gs = sh.gait_statistics
cap = {}
def gs(rec, samples):
    cap.update(samples); return _gs(rec, samples)
sh.gait_statistics = gs
r = weight_run(o, c, s, model=StabilityModel.load(), record=recs.append, supervisor=sup)
rec = recs[0]
print(o, c, s, round(1000*r.weight_held_kg), r.reason, 'gaits', r.gaits)
for e in rec.switch_log: print('  ', e)
rec.samples = cap
pickle.dump(rec, open(f'out/weight_s8/rec_{o}_{c}_{s}{tag}.pkl', 'wb'))
