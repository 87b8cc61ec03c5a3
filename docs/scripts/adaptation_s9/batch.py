"""python batch.py OUT.jsonl SUPJSON obj:seed ...  env GAIN (gait_gain), PINCH (1: ImpedanceParams.gait_pinch), COND (gait), MODEL, EPS.
Each line also carries "checks": every two_fingers_hold check as [t, finger, load N, sum of the
other two tactile sums N, passed] (the friction a gait then needs is load / sum)."""
import sys, json, os, time, dataclasses
import numpy as np
import drake_grasp.adaptation.experiments as ex
from drake_grasp.adaptation.stability import StabilityModel
import drake_grasp.adaptation.experiments as _ex  # the weight experiment's settings of sessions 9-10 (session 11
_ex.WEIGHT_SUPERVISOR = {"stiffness_rate": 3000.0, "escalate_after": 0.05, "gait_last_resort": 1.5,  # changed
                         "gait_friction": 0.35}  # them: docs/adaptation.md "Session 11"), so these rows reproduce
_ex.WEIGHT_GAIT_SEARCH, _ex.WEIGHT_GAIT_GAIN = {}, 2000.0
out, sup = sys.argv[1], json.loads(sys.argv[2])
gain = float(os.environ.get("GAIN", "2000"))
_wc = ex.weight_controller
def wc(max_stiffness=ex.MAX_STIFFNESS, supervisor=None):
    imp, s = _wc(max_stiffness, supervisor)
    return dataclasses.replace(imp, gait_gain=gain, gait_pinch=os.environ.get("PINCH", "0") == "1"), s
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
import drake_grasp.adaptation.supervisor as sv
CHECKS = []
_tfh = sv.two_fingers_hold
def tfh(s, cfg, finger, tips, tip_force):
    ok = _tfh(s, cfg, finger, tips, tip_force)
    load = 3.0 * cfg.centre_stiffness * float(np.linalg.norm(s.centre[1:] - np.asarray(tips).mean(axis=0)))
    others = float(sum(tip_force[i] for i in range(3) if i != finger))
    CHECKS.append([round(float(s.log[-1][0]) if s.log else 0.0, 3), finger, round(load, 2), round(others, 2), ok])
    return ok
sv.two_fingers_hold = tfh
done = set()
if os.path.exists(out):
    done = {(json.loads(l)["object"], json.loads(l)["seed"]) for l in open(out)}
model = StabilityModel.load(os.environ.get("MODEL") or None)
for job in sys.argv[3:]:
    o, sd = job.split(":"); sd = int(sd)
    if (o, sd) in done: continue
    w = time.time(); recs = []; CHECKS.clear()
    r = ex.weight_run(o, os.environ.get("COND", "gait"), sd, model=model, supervisor=sup, record=recs.append)
    d = {k: v for k, v in r.to_json().items() if k not in ("plan_times_ms", "plan_cpu_ms", "nodes_explored")}
    d["held_g"] = round(1000 * r.weight_held_kg); d["wall"] = round(time.time() - w, 1)
    d["checks"] = list(CHECKS)
    d["log"] = [e for e in recs[0].switch_log if "gait" in e[1] or "gait" in e[2]]
    with open(out, "a") as f: f.write(json.dumps(d) + "\n")
    print(o, sd, d["held_g"], d["reason"], d["gaits"], d["gait_durations_ms"], flush=True)
