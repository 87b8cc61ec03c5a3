"""python oracle.py OBJ SEED [TIME ...] — could any relocation the gait search may reach carry more?

Runs the shipped weight experiment's force condition and, at the given times (default: the
hold's first sample), computes the gravity-load capacity of the current three contacts and of
every candidate location of the index / middle fingertip that Alg. 2 could return (level-0
units within R0 + ε_R of the finger's workspace, clear of the other tips): the largest upward
force with zero torque about the COM that the linearised friction cones (μ = 0.5, 8 edges)
supply with each contact's normal force ≤ 1 (so the number is newtons of load per newton of
squeeze). Read-only probe."""
import sys
import numpy as np
from scipy.optimize import linprog
import drake_grasp.adaptation.episode as ep
import drake_grasp.adaptation.experiments as ex
from drake_grasp.adaptation.gaiting import gait_search_for, TIP_RADIUS
from drake_grasp.adaptation.stability import StabilityModel
from drake_grasp.synthesis.quality import contact_wrenches
import drake_grasp.adaptation.experiments as _ex  # the weight experiment's settings of sessions 9-10 (session 11
_ex.WEIGHT_SUPERVISOR = {"stiffness_rate": 3000.0, "escalate_after": 0.05, "gait_last_resort": 1.5,  # changed
                         "gait_friction": 0.35}  # them: docs/adaptation.md "Session 11"), so these rows reproduce
_ex.WEIGHT_GAIT_SEARCH, _ex.WEIGHT_GAIT_GAIN = {}, 2000.0
from drake_grasp.synthesis import fingertip_space

import os
MU = float(os.environ.get("MU", "0.5"))
snap = []
_s = ep.HoldSampler.sample
def s(self, t, hold, p_rel=None):
    X_HO = self.hand.EvalPoseInWorld(self.pc).inverse() @ self.station.object_body.EvalPoseInWorld(self.pc)
    R_WO = self.station.object_body.EvalPoseInWorld(self.pc).rotation().matrix()
    tips = self.impedance.GetOutputPort("fingertip_positions").Eval(self.ctx["impedance"]).reshape(3, 3).copy()
    snap.append((t, X_HO, R_WO, tips, self.station))
    return _s(self, t, hold, p_rel)
ep.HoldSampler.sample = s


def capacity(points, normals, com, up):
    """points, normals (B, 3, 3) in O; returns (B,) N of upward load per N of normal force."""
    W = contact_wrenches(points, normals, mu=MU, num_edges=8, torque_scale=1.0, center=com)  # (B,3,8,6)
    out = np.empty(len(W))
    for b, w in enumerate(W):
        A = w.reshape(-1, 6).T  # 6 x 24
        A_eq = np.hstack([A, -np.r_[up, 0, 0, 0][:, None]])
        A_ub = np.zeros((3, 25)); [A_ub.__setitem__((i, slice(8 * i, 8 * i + 8)), 1.0) for i in range(3)]
        res = linprog(np.r_[np.zeros(24), -1.0], A_ub=A_ub, b_ub=np.ones(3), A_eq=A_eq, b_eq=np.zeros(6),
                      bounds=[(0, None)] * 25, method="highs")
        out[b] = -res.fun if res.status == 0 else 0.0
    return out


o, sd = sys.argv[1], int(sys.argv[2])
times = [float(x) for x in sys.argv[3:]] or [2.55]
r = ex.weight_run(o, "force", sd, model=StabilityModel.load(None))
print(o, sd, "force", round(1000 * r.weight_held_kg), r.reason)
station = snap[0][4]
gobj = station.grasp_object
search = gait_search_for(gobj, model_set=station.scenario.models)
fs = fingertip_space(gobj.mesh, num_samples=3000, seed=0)
P, N = np.asarray(fs.points), np.asarray(fs.normals)
com = np.asarray(gobj.com, float)
for T in times:
    t, X_HO, R_WO, tips_H, _ = min(snap, key=lambda z: abs(z[0] - T))
    up = R_WO.T @ np.array([0, 0, 1.0])
    X_OH = X_HO.inverse()
    tips_O = (X_OH.rotation().matrix() @ tips_H.T).T + X_OH.translation()
    u = search.current_units(tips_O)
    cur = capacity(P[u][None], N[u][None], com, up)[0]
    line = [f"t {t:.2f} current {cur:.3f}"]
    R_HO, p_HO = X_HO.rotation().matrix(), X_HO.translation()
    for f in (1, 2):
        cand_H = (P + TIP_RADIUS * N) @ R_HO.T + p_HO
        R = search.workspace.residual(f, cand_H)
        R0 = search.workspace.residual(f, tips_H[f][None])[0]
        others = [i for i in range(3) if i != f]
        clear = np.min(np.linalg.norm(cand_H[:, None] - tips_H[others][None], axis=2), axis=1) > 2 * TIP_RADIUS + 0.005
        ok = np.flatnonzero((R <= R0 + search.eps_r) & clear)
        sel = ok[:: max(1, len(ok) // 300)]
        pts = np.repeat(P[u][None], len(sel), 0); nrm = np.repeat(N[u][None], len(sel), 0)
        pts[:, f] = P[sel]; nrm[:, f] = N[sel]
        c = capacity(pts, nrm, com, up)
        move = 1000 * np.linalg.norm(cand_H[sel] - tips_H[f], axis=1)
        best = "/".join(f"{np.max(c[move <= d], initial=0):.2f}" for d in (10, 20, 30, 45, 200))
        line.append(f"f{f}: {len(ok)} cand, best within 10/20/30/45/any mm {best}")
    print(" | ".join(line), flush=True)
