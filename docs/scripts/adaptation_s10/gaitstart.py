"""python gaitstart.py OUT.jsonl obj:seed ...  — the shipped weight experiment's gait runs,
each with what the object was doing when its gaits started: the object's displacement in the
hand since the hold began (disp, m), its rate over the 0.2 s before (m/s), the mass, and how
each gait ended (the switch log). Read-only probe: the settings are the committed ones."""
import sys, json, os, time
import numpy as np
import drake_grasp.adaptation.experiments as ex
from drake_grasp.adaptation.stability import StabilityModel
from drake_grasp.adaptation.supervisor import PHASES
import drake_grasp.adaptation.experiments as _ex  # the weight experiment's settings of sessions 9-10 (session 11
_ex.WEIGHT_SUPERVISOR = {"stiffness_rate": 3000.0, "escalate_after": 0.05, "gait_last_resort": 1.5,  # changed
                         "gait_friction": 0.35}  # them: docs/adaptation.md "Session 11"), so these rows reproduce
_ex.WEIGHT_GAIT_SEARCH, _ex.WEIGHT_GAIT_GAIN = {}, 2000.0
out = sys.argv[1]
done = set()
if os.path.exists(out):
    done = {(json.loads(l)["object"], json.loads(l)["seed"]) for l in open(out)}
model = StabilityModel.load(None)
GAIT = PHASES.index("gait")
for job in sys.argv[2:]:
    o, sd = job.split(":"); sd = int(sd)
    if (o, sd) in done: continue
    w = time.time(); recs = []
    r = ex.weight_run(o, os.environ.get("COND", "gait"), sd, model=model, record=recs.append)
    rec = recs[0]
    t = np.asarray(rec.t); disp = np.asarray(rec.displacement)
    phase = np.asarray(rec.phase)
    starts = [i for i in range(1, len(t)) if phase[i] == GAIT and phase[i - 1] != GAIT]
    g = []
    for i in starts:
        j = int(np.searchsorted(t, t[i] - 0.2))
        g.append({"t": round(float(t[i]), 3), "mass_g": round(1000 * float(rec.mass[i])),
                  "disp_mm": round(1000 * float(disp[i]), 2),
                  "rate_mm_s": round(1000 * float(disp[i] - disp[j]) / max(t[i] - t[j], 1e-9), 2),
                  "disp_max_before_mm": round(1000 * float(np.max(disp[:i + 1])), 2)})
    d = {"object": o, "seed": sd, "held_g": round(1000 * r.weight_held_kg), "reason": r.reason, "gaits": r.gaits,
         "gait_durations_ms": r.gait_durations_ms, "starts": g,
         "log": [e for e in rec.switch_log if "gait" in e[1] or "gait" in e[2]],
         "settings": r.settings, "wall": round(time.time() - w, 1)}
    with open(out, "a") as f: f.write(json.dumps(d) + "\n")
    print(o, sd, d["held_g"], d["reason"], g, flush=True)
