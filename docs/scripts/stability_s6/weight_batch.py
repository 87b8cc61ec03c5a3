"""python batch.py OUT.jsonl SUPJSON COND obj:seed ...  (appends; skips done)

MODEL=path selects the stability model (default: the shipped one — v7 in session 6, v8 since
session 7; the session-7 v7 probes: MODEL=drake_grasp/adaptation/data/stability_model_v7.npz)."""
import sys, json, os, time
import numpy as np
from drake_grasp.adaptation.experiments import weight_run
from drake_grasp.adaptation.stability import StabilityModel
out, sup, cond = sys.argv[1], json.loads(sys.argv[2]), sys.argv[3]
sup = {"gait_last_resort": float("inf"), "gait_friction": 0.5, **(sup or {})}  # the gaiting rule before session 9
done = set()
if os.path.exists(out):
    done = {(json.loads(l)["object"], json.loads(l)["seed"]) for l in open(out)}
model = StabilityModel.load(os.environ.get("MODEL") or None)
for job in sys.argv[4:]:
    o, sd = job.split(":"); sd = int(sd)
    if (o, sd) in done: continue
    w = time.time()
    r = weight_run(o, cond, sd, model=model, supervisor=sup)
    d = {k: v for k, v in r.to_json().items() if k not in ("plan_times_ms", "plan_cpu_ms", "nodes_explored")}
    d["held_g"] = round(1000 * r.weight_held_kg); d["wall"] = round(time.time() - w, 1)
    with open(out, "a") as f: f.write(json.dumps(d) + "\n")
    print(o, sd, d["held_g"], d["reason"], d["gaits"], flush=True)
