"""python oldplaced.py OUT obj:seed ... — weight runs with the committed settings but the "placed"
rule as the validation batch ran it (before the review: any touch past the path's peak ended
the gait, also when the tip had never let go). Read-only probe."""
import json, sys
import drake_grasp.adaptation.experiments as ex
import drake_grasp.adaptation.supervisor as sv
from drake_grasp.adaptation.stability import StabilityModel

_sg = sv._start_gait
def start(s, *a, **k):
    _sg(s, *a, **k)
    s.gait_left = True  # as if the tip had let go: the old rule
sv._start_gait = start
model = StabilityModel.load(None)
for job in sys.argv[2:]:
    o, sd = job.split(":")
    r = ex.weight_run(o, "gait", int(sd), model=model)
    d = {"object": o, "seed": int(sd), "held_g": round(1000 * r.weight_held_kg), "reason": r.reason}
    with open(sys.argv[1], "a") as f: f.write(json.dumps(d) + "\n")
    print(d, flush=True)
