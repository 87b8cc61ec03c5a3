"""python pair.py OBJ SEED [T]  — the gravity-load capacity (N of load per N of normal force, μ = 1)
of each pair of fingertips left holding when the index or the middle fingertip lifts, point
contacts and soft contacts (torsion up to γ N about the normal, γ = 3 / 6 mm), at time T
(default the hold's first sample) of the shipped force run. Read-only probe."""
import sys
import numpy as np
from scipy.optimize import linprog
import drake_grasp.adaptation.episode as ep
import drake_grasp.adaptation.experiments as ex
from drake_grasp.adaptation.gaiting import gait_search_for
from drake_grasp.adaptation.stability import StabilityModel
from drake_grasp.synthesis import fingertip_space
import drake_grasp.adaptation.experiments as _ex  # the weight experiment's settings of sessions 9-10 (session 11
_ex.WEIGHT_SUPERVISOR = {"stiffness_rate": 3000.0, "escalate_after": 0.05, "gait_last_resort": 1.5,  # changed
                         "gait_friction": 0.35}  # them: docs/adaptation.md "Session 11"), so these rows reproduce
_ex.WEIGHT_GAIT_SEARCH, _ex.WEIGHT_GAIT_GAIN = {}, 2000.0
from drake_grasp.synthesis.quality import contact_wrenches

snap = []
_s = ep.HoldSampler.sample
def s(self, t, hold, p_rel=None):
    X_HO = self.hand.EvalPoseInWorld(self.pc).inverse() @ self.station.object_body.EvalPoseInWorld(self.pc)
    R_WO = self.station.object_body.EvalPoseInWorld(self.pc).rotation().matrix()
    tips = self.impedance.GetOutputPort("fingertip_positions").Eval(self.ctx["impedance"]).reshape(3, 3).copy()
    snap.append((t, X_HO, R_WO, tips, self.station))
    return _s(self, t, hold, p_rel)
ep.HoldSampler.sample = s


def capacity(p, n, com, up, mu=1.0, gamma=0.0):
    w = contact_wrenches(p[None], n[None], mu=mu, num_edges=8, torque_scale=1.0, center=com)[0]  # (m,8,6)
    m = len(p)
    if gamma > 0:
        tor = np.zeros((m, 1, 6)); tor[:, 0, 3:] = gamma * (-n)
        w = np.concatenate([w + tor, w - tor], axis=1)
    e = w.shape[1]
    A_eq = np.hstack([w.reshape(-1, 6).T, -np.r_[up, 0, 0, 0][:, None]])
    A_ub = np.zeros((m, m * e + 1))
    for i in range(m):
        A_ub[i, e * i:e * i + e] = 1.0
    res = linprog(np.r_[np.zeros(m * e), -1.0], A_ub=A_ub, b_ub=np.ones(m), A_eq=A_eq, b_eq=np.zeros(6),
                  bounds=[(0, None)] * (m * e + 1), method="highs")
    return -res.fun if res.status == 0 else 0.0


o, sd = sys.argv[1], int(sys.argv[2]); T = float(sys.argv[3]) if len(sys.argv) > 3 else 2.55
ex.weight_run(o, "force", sd, model=StabilityModel.load(None), max_time=T + 0.2)
station = snap[0][4]; gobj = station.grasp_object
search = gait_search_for(gobj, model_set=station.scenario.models)
fs = fingertip_space(gobj.mesh, num_samples=3000, seed=0)
P, N = np.asarray(fs.points), np.asarray(fs.normals); com = np.asarray(gobj.com, float)
t, X_HO, R_WO, tips_H, _ = min(snap, key=lambda z: abs(z[0] - T))
up = R_WO.T @ np.array([0, 0, 1.0])
X_OH = X_HO.inverse(); tips_O = (X_OH.rotation().matrix() @ tips_H.T).T + X_OH.translation()
u = search.current_units(tips_O)
out = [f"{o} {sd} t {t:.2f} three {capacity(P[u], N[u], com, up):.2f}"]
for f, name in ((1, "index lifts"), (2, "middle lifts")):
    k = [i for i in range(3) if i != f]
    out.append(name + " " + "/".join(f"{capacity(P[u[k]], N[u[k]], com, up, gamma=g):.2f}" for g in (0, 0.003, 0.006)))
print(" | ".join(out))
