"""python batch.py OUT.jsonl SUPJSON obj:seed ...  env GAIN (gait_gain), COND (gait)"""
import sys, json, os, time, dataclasses
import numpy as np
import drake_grasp.adaptation.experiments as ex
from drake_grasp.adaptation.stability import StabilityModel
out, sup = sys.argv[1], json.loads(sys.argv[2])
# the weight experiment's gaiting rule as in session 8 (session 9 changed WEIGHT_SUPERVISOR's)
sup = {"gait_last_resort": float("inf"), "gait_friction": 0.5, **sup}
gain = float(os.environ.get("GAIN", "2000"))
_wc = ex.weight_controller
def wc(max_stiffness=ex.MAX_STIFFNESS, supervisor=None):
    imp, s = _wc(max_stiffness, supervisor)
    return dataclasses.replace(imp, gait_gain=gain), s
ex.weight_controller = wc
eps = float(os.environ.get("EPS", "0"))
if eps:
    _sc = ex._scenario
    def sc(name, seed, friction):
        from drake_grasp.station.scenario import apply_overrides
        base = _sc(name, seed, friction)
        p = list(base.object.position); p[0] += eps
        return apply_overrides(base, {"object.position": p})
    ex._scenario = sc
done = set()
if os.path.exists(out):
    done = {(json.loads(l)["object"], json.loads(l)["seed"]) for l in open(out)}
model = StabilityModel.load(os.environ.get("MODEL") or None)
for job in sys.argv[3:]:
    o, sd = job.split(":"); sd = int(sd)
    if (o, sd) in done: continue
    w = time.time(); recs = []
    r = ex.weight_run(o, os.environ.get("COND", "gait"), sd, model=model, supervisor=sup, record=recs.append)
    d = {k: v for k, v in r.to_json().items() if k not in ("plan_times_ms", "plan_cpu_ms", "nodes_explored")}
    d["held_g"] = round(1000 * r.weight_held_kg); d["wall"] = round(time.time() - w, 1)
    d["log"] = [e for e in recs[0].switch_log if "gait" in e[1] or "gait" in e[2]]
    with open(out, "a") as f: f.write(json.dumps(d) + "\n")
    print(o, sd, d["held_g"], d["reason"], d["gaits"], d["gait_durations_ms"], flush=True)
