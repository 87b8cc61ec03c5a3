"""python capinfo.py OUT.jsonl obj:seed ... — the load capacity (N/N) of the grasp when the
proactive gait is planned, and of the plan's new location, for session 10's proactive settings
(env GAIN, default 20000). The hold is cut at 0.8 s (the plan comes 0.3 s in), so a run costs a
few seconds; up to the plan the simulation is the full run's. Read-only probe."""
import sys, json, os, dataclasses
import drake_grasp.adaptation.experiments as ex
import drake_grasp.adaptation.gaiting as g
from drake_grasp.adaptation.stability import StabilityModel
import drake_grasp.adaptation.experiments as _ex  # the weight experiment's settings of sessions 9-10, on which
_ex.WEIGHT_SUPERVISOR = {"stiffness_rate": 3000.0, "escalate_after": 0.05, "gait_last_resort": 1.5,  # these probes
                         "gait_friction": 0.35}  # ran (session 11 changed the experiment's)
_ex.WEIGHT_GAIT_SEARCH, _ex.WEIGHT_GAIT_GAIN = {}, 2000.0

SUP = {"gait_proactive": 0.3, "gait_reactive": False}
SEARCH = {"objective": "capacity", "min_margin": 0.01, "max_move": 0.03}
GAIN = float(os.environ.get("GAIN", "20000"))
_wc = ex.weight_controller
def _gain(max_stiffness=ex.MAX_STIFFNESS, supervisor=None):
    imp, settings = _wc(max_stiffness, supervisor)
    return dataclasses.replace(imp, gait_gain=GAIN), settings
ex.weight_controller = _gain
plans = []
_pc = g.GaitSearch._plan_capacity
def pc(self, finger, *a, **k):
    p = _pc(self, finger, *a, **k)
    plans.append({"finger": finger, "current": -p.start_objective - self.capacity_gain, "best": -p.objective,
                  "n": p.nodes_explored})
    return p
g.GaitSearch._plan_capacity = pc
_pf = g.GaitSearch.plan_finger
def pf(self, finger, tips_H, X_HO, L_star, up_O=None):
    p = _pf(self, finger, tips_H, X_HO, L_star, up_O)
    if not (plans and plans[-1]["finger"] == finger and plans[-1].get("t") is None):
        plans.append({"finger": finger, "refused": True})
    plans[-1]["t"] = 1
    return p
g.GaitSearch.plan_finger = pf
model = StabilityModel.load(os.environ.get("MODEL") or None)
out = sys.argv[1]
for job in sys.argv[2:]:
    o, sd = job.split(":"); sd = int(sd)
    plans.clear()
    r = ex.weight_run(o, "gait", sd, model=model, supervisor=SUP, gait_search=SEARCH, max_time=0.8)
    d = {"object": o, "seed": sd, "plans": [dict(p) for p in plans]}
    with open(out, "a") as f: f.write(json.dumps(d) + "\n")
    print(json.dumps(d), flush=True)
