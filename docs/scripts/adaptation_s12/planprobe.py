"""python planprobe.py OUT.jsonl SEARCHJSON obj:seed ... — the proactive plan of each job (committed settings and the
planner options SEARCHJSON on top; the hold cut at 0.8 s): per planned finger, the capacity of the plan (N/N),
of the current grasp, and p̂ (m, H). Read-only probe."""
import sys, json, os
import drake_grasp.adaptation.experiments as ex
import drake_grasp.adaptation.gaiting as g
from drake_grasp.adaptation.stability import StabilityModel
rows = []
_pf = g.GaitSearch.plan_finger
def pf(self, finger, *a, **k):
    p = _pf(self, finger, *a, **k); rows.append((finger, -p.objective, -p.start_objective - self.capacity_gain, [round(x,4) for x in p.p_hat])); return p
g.GaitSearch.plan_finger = pf
model = StabilityModel.load()
search = json.loads(sys.argv[2])
for job in sys.argv[3:]:
    o, sd = job.split(":"); rows.clear()
    ex.weight_run(o, "gait", int(sd), model=model, max_time=0.8, gait_search=search)
    with open(sys.argv[1], "a") as f: f.write(json.dumps({"object": o, "seed": int(sd), "plans": rows}) + "\n")
