"""python squeeze_angle.py OUT obj:seed ... — for the proactive gait of the committed weight
experiment: the angle between the impedance squeeze at the planned location (toward the centroid
of the three new tip centres) and the inward surface normal there, and the same for the tip
before the gait (the hold is cut at 0.8 s; the plan comes 0.3 s in). Read-only probe."""
import sys, json
import numpy as np
import drake_grasp.adaptation.experiments as ex
import drake_grasp.adaptation.gaiting as g
from drake_grasp.adaptation.stability import StabilityModel

info = []
_pc = g.GaitSearch._plan_capacity
def pc(self, finger, tips_H, X_HO, units, up_O, *a):
    p = _pc(self, finger, tips_H, X_HO, units, up_O, *a)
    tips_O = self._unit_tips[units].copy()
    def angle(f, tip, normal, tips):
        t = tips.copy(); t[f] = tip
        d = t.mean(axis=0) - tip
        return float(np.degrees(np.arccos(np.clip(-normal @ d / np.linalg.norm(d), -1, 1))))
    row = {"finger": finger, "improves": bool(p.improves),
           "before_deg": angle(finger, tips_O[finger], self._normals[units[finger]], tips_O),
           "others_deg": [angle(i, tips_O[i], self._normals[units[i]], tips_O) for i in range(3) if i != finger]}
    if p.improves:
        X_OH = X_HO.inverse()
        new_O = X_OH.rotation().matrix() @ p.p_hat + X_OH.translation()
        k = int(np.argmin(np.linalg.norm(self._unit_tips - new_O, axis=1)))
        row["after_deg"] = angle(finger, self._unit_tips[k], self._normals[k], tips_O)
        t = tips_O.copy(); t[finger] = self._unit_tips[k]
        row["others_after_deg"] = [float(np.degrees(np.arccos(np.clip(-self._normals[units[i]] @ (t.mean(0) - t[i]) /
                                   np.linalg.norm(t.mean(0) - t[i]), -1, 1)))) for i in range(3) if i != finger]
        row["move_mm"] = float(1000 * np.linalg.norm(self._unit_tips[k] - tips_O[finger]))
    info.append(row)
    return p
g.GaitSearch._plan_capacity = pc
model = StabilityModel.load(None)
for job in sys.argv[2:]:
    o, sd = job.split(":"); info.clear()
    ex.weight_run(o, "gait", int(sd), model=model, max_time=0.8)
    d = {"object": o, "seed": int(sd), "plans": list(info)}
    with open(sys.argv[1], "a") as f: f.write(json.dumps(d) + "\n")
    print(json.dumps(d), flush=True)
