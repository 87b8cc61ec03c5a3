"""python capgait.py OUT.jsonl SUPJSON obj:seed ...  — weight runs (gait condition) whose gait
planner picks, instead of Eq. 19's objective, the candidate with the largest gravity-load
capacity (oracle.py's LP, μ = env MU, default 1.0) among the level-0 units within MOVE m
(env, default 0.03) of the fingertip, inside Alg. 2's reachability bound and clear of the other
tips; no plan unless it beats the current grasp's capacity by GAIN_MIN (env, default 0.2).
A probe of whether a load-aware relocation can hold more (slow: an LP per candidate)."""
import sys, json, os, time
import numpy as np
from scipy.optimize import linprog
import drake_grasp.adaptation.experiments as ex
import drake_grasp.adaptation.gaiting as ga
from drake_grasp.adaptation.stability import StabilityModel
from drake_grasp.synthesis.quality import contact_wrenches
import drake_grasp.adaptation.experiments as _ex  # the weight experiment's settings of sessions 9-10 (session 11
_ex.WEIGHT_SUPERVISOR = {"stiffness_rate": 3000.0, "escalate_after": 0.05, "gait_last_resort": 1.5,  # changed
                         "gait_friction": 0.35}  # them: docs/adaptation.md "Session 11"), so these rows reproduce
_ex.WEIGHT_GAIT_SEARCH, _ex.WEIGHT_GAIT_GAIN = {}, 2000.0

MU = float(os.environ.get("MU", "1.0")); MOVE = float(os.environ.get("MOVE", "0.03"))
GAIN_MIN = float(os.environ.get("GAIN_MIN", "0.2"))
HMIN = float(os.environ.get("HMIN", "-1"))  # m: the holding pair's pendulum margin a finger needs to be lifted


def pendulum_margin(pa, pb, com, up):
    """How far (m) the COM hangs below the axis through contacts pa, pb, along the direction
    it would swing to (down, projected off the axis): > 0 a hanging pendulum, < 0 inverted."""
    a = (pb - pa) / np.linalg.norm(pb - pa)
    r = com - pa
    r_perp = r - (r @ a) * a
    d = -up + (up @ a) * a
    return float(r_perp @ d)
out, sup = sys.argv[1], json.loads(sys.argv[2])


def capacity(points, normals, com, up):
    W = contact_wrenches(points, normals, mu=MU, num_edges=8, torque_scale=1.0, center=com)
    res_all = np.empty(len(W))
    A_ub = np.zeros((3, 25))
    for i in range(3):
        A_ub[i, 8 * i:8 * i + 8] = 1.0
    for b, w in enumerate(W):
        A_eq = np.hstack([w.reshape(-1, 6).T, -np.r_[up, 0, 0, 0][:, None]])
        res = linprog(np.r_[np.zeros(24), -1.0], A_ub=A_ub, b_ub=np.ones(3), A_eq=A_eq, b_eq=np.zeros(6),
                      bounds=[(0, None)] * 25, method="highs")
        res_all[b] = -res.fun if res.status == 0 else 0.0
    return res_all


CTX = {}
_init = ga.GaitSearch.__init__
def init(self, hierarchy, unit_points, unit_normals, workspace, **kw):
    _init(self, hierarchy, unit_points, unit_normals, workspace, **kw)
    self._P, self._N = np.asarray(unit_points, float), np.asarray(unit_normals, float)
ga.GaitSearch.__init__ = init
PLANS = []
def plan(self, tips_H, X_HO, L_star):
    t0, c0 = time.perf_counter(), time.process_time()
    tips_H = np.asarray(tips_H, float)
    X_OH = X_HO.inverse()
    tips_O = (X_OH.rotation().matrix() @ tips_H.T).T + X_OH.translation()
    u = self.current_units(tips_O)
    up, com = CTX["up_O"], CTX["com"]
    cur = float(capacity(self._P[u][None], self._N[u][None], com, up)[0])
    R_HO, p_HO = X_HO.rotation().matrix(), X_HO.translation()
    best = None
    margins = {}
    for f in ga.RELOCATABLE:
        k2 = [i for i in range(3) if i != f]
        margins[f] = pendulum_margin(self._P[u[k2[0]]], self._P[u[k2[1]]], com, up)
        if margins[f] < HMIN:
            continue
        cand_H = self._unit_tips @ R_HO.T + p_HO
        R = self.workspace.residual(f, cand_H)
        R0 = self.workspace.residual(f, tips_H[f][None])[0]
        others = [i for i in range(3) if i != f]
        clear = np.min(np.linalg.norm(cand_H[:, None] - tips_H[others][None], axis=2), axis=1) > 2 * ga.TIP_RADIUS + 0.005
        near = np.linalg.norm(cand_H - tips_H[f], axis=1) <= MOVE
        ok = np.flatnonzero((R <= R0 + self.eps_r) & clear & near)
        if not len(ok):
            continue
        ok = ok[:: max(1, len(ok) // 120)]
        pts = np.repeat(self._P[u][None], len(ok), 0); nrm = np.repeat(self._N[u][None], len(ok), 0)
        pts[:, f] = self._P[ok]; nrm[:, f] = self._N[ok]
        c = capacity(pts, nrm, com, up)
        k = int(np.argmax(c))
        if best is None or c[k] > best[0]:
            best = (float(c[k]), f, cand_H[ok[k]], len(ok))
    PLANS.append({"cur": round(cur, 3), "best": round(best[0], 3) if best else None,
                  "finger": best[1] if best else None, "margins_mm": {f: round(1000 * m, 1) for f, m in margins.items()}, "ms": round(1000 * (time.perf_counter() - t0), 1)})
    if best is None:
        return ga.GaitPlan(finger=1, node=(0, 0), p_hat=tips_H[1], objective=0.0, start_objective=0.0,
                           nodes_explored=0, plan_time=time.perf_counter() - t0, cpu_time=time.process_time() - c0)
    gain_ok = best[0] > cur + GAIN_MIN
    return ga.GaitPlan(finger=best[1], node=(0, 0), p_hat=np.asarray(best[2]), objective=-best[0],
                       start_objective=(-cur if gain_ok else -best[0]),
                       nodes_explored=best[3], plan_time=time.perf_counter() - t0, cpu_time=time.process_time() - c0)
if os.environ.get("PLANNER", "capacity") == "capacity":  # PLANNER=eq19: the committed planner
    ga.GaitSearch.plan = plan
_upd = ga.GaitingPlanner._update
def upd(self, context, discrete_state):
    poses = self._poses.Eval(context)
    CTX["up_O"] = poses[self._obj].rotation().matrix().T @ np.array([0, 0, 1.0])
    return _upd(self, context, discrete_state)
ga.GaitingPlanner._update = upd
_gpf = ga.gaiting_planner_for
def gpf(station, **kw):
    CTX["com"] = np.asarray(station.grasp_object.com, float)
    return _gpf(station, **kw)
ga.gaiting_planner_for = gpf

EARLY = os.environ.get("EARLY")
if EARLY:  # one gait in the window (s after the hold's start), none later: the probe's trigger
    import drake_grasp.adaptation.supervisor as sv
    a, b = (float(x) for x in EARLY.split(","))
    _step = sv.step
    def step(s, cfg, t, **kw):
        st = np.array(kw["stability"], float)
        if s.phase == sv.GAITING and s.gaits == 1:
            st[3] = 1.0 if st[3] in (0.0, 1.0, 2.0) else st[3]  # ADAPT: the gait runs to its own end
        elif s.gaits == 0 and cfg.monitor_start + a <= t <= cfg.monitor_start + b and s.phase in (sv.HOLD, sv.ADAPTING):
            st[3] = 2.0  # GAIT
        elif st[3] == 2.0:
            st[3] = 1.0
        kw["stability"] = st
        return _step(s, cfg, t, **kw)
    sv.step = step
done = set()
if os.path.exists(out):
    done = {(json.loads(l)["object"], json.loads(l)["seed"]) for l in open(out)}
model = StabilityModel.load(None)
for job in sys.argv[3:]:
    o, sd = job.split(":"); sd = int(sd)
    if (o, sd) in done: continue
    w = time.time(); recs = []; PLANS.clear()
    r = ex.weight_run(o, os.environ.get("COND", "gait"), sd, model=model, supervisor=sup, record=recs.append)
    d = {k: v for k, v in r.to_json().items() if k not in ("plan_times_ms", "plan_cpu_ms", "nodes_explored")}
    d["held_g"] = round(1000 * r.weight_held_kg); d["wall"] = round(time.time() - w, 1)
    d["plans"] = list(PLANS)
    d["log"] = [e for e in recs[0].switch_log if "gait" in e[1] or "gait" in e[2]]
    with open(out, "a") as f: f.write(json.dumps(d) + "\n")
    print(o, sd, d["held_g"], d["reason"], d["gaits"], d["gait_durations_ms"], PLANS[:3], flush=True)
