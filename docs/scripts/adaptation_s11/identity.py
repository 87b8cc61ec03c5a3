"""python identity.py obj:cond:seed ... — re-simulates weight runs with the current settings and
compares them with the session-9 rows (out/weight_s9p): the session-11 gait settings act only in
the gait condition, so none / force rows must be identical (held weight, reason, switches,
unstable fraction, max K). Read-only probe."""
import json, sys
import drake_grasp.adaptation.experiments as ex
from drake_grasp.adaptation.stability import StabilityModel

old = {(r["object"], r["condition"], r["seed"]): r for r in map(json.loads, open("out/weight_s9p/weight_runs.jsonl"))}
model = StabilityModel.load(None)
for job in sys.argv[1:]:
    o, c, sd = job.split(":"); sd = int(sd)
    r = ex.weight_run(o, c, sd, model=model).to_json()
    a = old[(o, c, sd)]
    same = all(r[k] == a[k] for k in ("weight_held_kg", "reason", "switches", "unstable_fraction", "max_stiffness",
                                       "gaits"))
    print(job, "identical" if same else "DIFFERENT", r["weight_held_kg"], a["weight_held_kg"], r["settings"], a["settings"],
          flush=True)
