"""python batch.py OUT.jsonl SUPJSON SEARCHJSON obj:seed ...  — weight runs (condition env COND,
default gait) with SupervisorConfig overrides SUPJSON and GaitSearch options SEARCHJSON on top of
the committed weight experiment's settings (env PIN10=1: on the settings of sessions 9-10 instead of the committed ones, env GAIN: the gait
spring's Γ, env MODEL: the estimator, env NOSTOP=1: no 2 s rule). Each line: the run's JSON (without the per-plan
lists), held_g, the gait-related switch log, the plans' CPU times (ms)."""
import sys, json, os, time
import dataclasses
import drake_grasp.adaptation.experiments as ex
from drake_grasp.adaptation.stability import StabilityModel
if os.environ.get("PIN10"):  # env PIN10=1: on the weight experiment's settings of sessions 9-10 (the probes
    ex.WEIGHT_SUPERVISOR = {"stiffness_rate": 3000.0, "escalate_after": 0.05, "gait_last_resort": 1.5,  # before
                            "gait_friction": 0.35}  # the validation ran on them), else on the committed ones
    ex.WEIGHT_GAIT_SEARCH, ex.WEIGHT_GAIT_GAIN = {}, 2000.0
out, sup, search = sys.argv[1], json.loads(sys.argv[2]), json.loads(sys.argv[3])
if os.environ.get("GAIN"):  # env GAIN: ImpedanceParams.gait_gain (Γ, N/m²)
    _wc = ex.weight_controller
    def _gain(max_stiffness=ex.MAX_STIFFNESS, supervisor=None):
        imp, settings = _wc(max_stiffness, supervisor)
        return dataclasses.replace(imp, gait_gain=float(os.environ["GAIN"])), settings
    ex.weight_controller = _gain
done = set()
if os.path.exists(out):
    done = {(json.loads(l)["object"], json.loads(l)["seed"]) for l in open(out)}
if os.environ.get("NOSTOP"):  # env NOSTOP=1: no 2 s rule, a run ends only by a drop or the time limit
    ex.UNSTABLE_STOP = float("inf")
model = StabilityModel.load(os.environ.get("MODEL") or None)
for job in sys.argv[4:]:
    o, sd = job.split(":"); sd = int(sd)
    if (o, sd) in done: continue
    w = time.time(); recs = []
    r = ex.weight_run(o, os.environ.get("COND", "gait"), sd, model=model, supervisor=sup, gait_search=search,
                      record=recs.append)
    d = {k: v for k, v in r.to_json().items() if k not in ("plan_times_ms", "nodes_explored")}
    d["held_g"] = round(1000 * r.weight_held_kg); d["wall"] = round(time.time() - w, 1)
    d["log"] = [e for e in recs[0].switch_log if "gait" in e[1] or "gait" in e[2] or "gait" in e[3]]
    with open(out, "a") as f: f.write(json.dumps(d) + "\n")
    with open(out + ".runs", "a") as f: f.write(json.dumps(r.to_json()) + "\n")  # WeightRun rows (weight_runs.jsonl format)
    print(o, sd, d["held_g"], d["reason"], d["gaits"], d["log"][:3], flush=True)
