"""python capinfo.py OUT.jsonl obj:seed ... — the LP load capacity (N/N) of the grasp when the weight
experiment's proactive gait is planned (committed settings; the hold cut at 0.8 s, so a run costs a few
seconds; up to the plan the simulation is the full run's), and each planned finger's best new location
(when the capacity gate lets it search; since session 12 the experiment plans only the middle; a finger
the pendulum check refuses has objective inf). Used to pick the jobs that can gait (capacity below the gate).
Read-only probe."""
import sys, json
import drake_grasp.adaptation.experiments as ex
import drake_grasp.adaptation.gaiting as g
from drake_grasp.adaptation.stability import StabilityModel

plans = []
_pf = g.GaitSearch.plan_finger
def pf(self, finger, tips_H, X_HO, L_star, up_O=None):
    p = _pf(self, finger, tips_H, X_HO, L_star, up_O)
    plans.append({"finger": finger, "objective": p.objective, "start": p.start_objective, "n": p.nodes_explored})
    return p
g.GaitSearch.plan_finger = pf
model = StabilityModel.load()
out = sys.argv[1]
for job in sys.argv[2:]:
    o, sd = job.split(":"); sd = int(sd)
    plans.clear()
    ex.weight_run(o, "gait", sd, model=model, max_time=0.8)
    search = g._SEARCH_CACHE[next(iter(k for k in g._SEARCH_CACHE if k[0] == o))]
    current = [-p["start"] - search.capacity_gain for p in plans if p["start"] != float("inf")]
    d = {"object": o, "seed": sd, "current": min(current) if current else None, "plans": [dict(p) for p in plans]}
    with open(out, "a") as f: f.write(json.dumps(d) + "\n")
    print(json.dumps(d), flush=True)
