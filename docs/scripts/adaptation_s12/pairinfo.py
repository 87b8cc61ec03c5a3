"""python pairinfo.py OUT.jsonl obj:seed ... — at the weight experiment's proactive plan (committed
settings, hold cut at 0.8 s): for each planned finger, the load capacity (N/N, mu = 1) of the two
fingertips that stay while it lifts, with soft-contact torsion 0 / 2 / 5 / 10 mm, and the pendulum
margin (m). A post-hoc check of whether a two-fingertip torsion test would have refused the gaits that
dropped the object. Read-only probe."""
import sys, json
import numpy as np
import drake_grasp.adaptation.experiments as ex
import drake_grasp.adaptation.gaiting as g
from drake_grasp.adaptation.load_capacity import gravity_capacity
from drake_grasp.adaptation.stability import StabilityModel

rows = []
_pf = g.GaitSearch.plan_finger
def pf(self, finger, tips_H, X_HO, L_star, up_O=None):
    p = _pf(self, finger, tips_H, X_HO, L_star, up_O)
    X_OH = X_HO.inverse()
    tips_O = (X_OH.rotation().matrix() @ np.asarray(tips_H, float).T).T + X_OH.translation()
    units = self.current_units(tips_O)
    others = [int(units[i]) for i in range(3) if i != finger]
    pts, nrm = self._units[others], self._normals[others]
    caps = {str(tau): round(float(gravity_capacity(pts, nrm, up_O, self.com, mu=1.0, num_edges=16, torsion=tau)), 4)
            for tau in (0.0, 0.002, 0.005, 0.01)}
    rows.append({"finger": finger, "objective": p.objective, "start": p.start_objective, "pair_capacity": caps,
                 "margin": round(float(self.margin(finger, units, up_O)), 4)})
    return p
g.GaitSearch.plan_finger = pf
model = StabilityModel.load()
for job in sys.argv[2:]:
    o, sd = job.split(":"); sd = int(sd)
    rows.clear()
    ex.weight_run(o, "gait", sd, model=model, max_time=0.8)
    d = {"object": o, "seed": sd, "plans": [dict(r) for r in rows]}
    with open(sys.argv[1], "a") as f: f.write(json.dumps(d) + "\n")
    print(json.dumps(d), flush=True)
