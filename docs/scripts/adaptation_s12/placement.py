"""python placement.py OUT.jsonl obj:seed ... — where a gait ended: the gaiting tip's distance from p̂
when the gait ended, the planned move (tip at the engagement to p̂), the end reason and the weight held
(committed settings; env SUP / SEARCH: JSON overrides; env NOSTOP=1: no 2 s rule). Read-only probe."""
import sys, os, json
import numpy as np
import drake_grasp.adaptation.experiments as ex
import drake_grasp.adaptation.shake as sh
from drake_grasp.adaptation.stability import StabilityModel

if os.environ.get("NOSTOP"):
    ex.UNSTABLE_STOP = float("inf")
captured = {}
_gs = sh.gait_statistics
def gs(rec, samples):
    captured["s"] = samples
    return _gs(rec, samples)
sh.gait_statistics = gs
model = StabilityModel.load()
sup, search = json.loads(os.environ.get("SUP", "{}")), json.loads(os.environ.get("SEARCH", "{}"))
for job in sys.argv[2:]:
    o, sd = job.split(":"); sd = int(sd)
    recs = []
    r = ex.weight_run(o, "gait", sd, model=model, supervisor=sup, gait_search=search, record=recs.append)
    s = captured["s"]
    g = s["gait_target"]
    on = np.flatnonzero(g[:, 0] >= 0)
    d = {"object": o, "seed": sd, "held_g": round(1000 * r.weight_held_kg), "reason": r.reason,
         "log": [e for e in recs[0].switch_log if "gait" in e[1] or "gait" in e[2]]}
    if len(on):
        f = int(g[on[0], 0]); k0, k1 = on[0], on[-1]
        d.update(finger=f, t0=float(s["t"][k0]), t1=float(s["t"][k1]),
                 move_mm=round(1000 * float(np.linalg.norm(s["tips"][k0, f] - g[k0, 1:])), 1),
                 end_dist_mm=round(1000 * float(np.linalg.norm(s["tips"][k1, f] - g[k1, 1:])), 1),
                 drop=float(recs[0].drop_time))
    with open(sys.argv[1], "a") as fh: fh.write(json.dumps(d) + "\n")
    print(json.dumps(d), flush=True)
