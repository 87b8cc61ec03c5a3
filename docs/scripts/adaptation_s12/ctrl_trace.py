"""python ctrl_trace.py OBJ SEED T0 T1 [COND] — the impedance controller's every sample between T0 and T1
(s) of one weight run with the committed settings (env NOSTOP=1: no 2 s rule; env SUP / SEARCH: JSON
overrides): time, the gait input (finger), K, ℓ, the tips' distances d from their centroid, and the
commanded force per tip (N, and its angle to the tip's direction toward the centroid). Read-only probe."""
import sys, os, json
import numpy as np
import drake_grasp.adaptation.experiments as ex
import drake_grasp.adaptation.impedance as imp
from drake_grasp.adaptation.stability import StabilityModel

o, sd, t0, t1 = sys.argv[1], int(sys.argv[2]), float(sys.argv[3]), float(sys.argv[4])
cond = sys.argv[5] if len(sys.argv) > 5 else "gait"
if os.environ.get("NOSTOP"):
    ex.UNSTABLE_STOP = float("inf")
_upd = imp.VirtualFrameImpedanceController._update
def upd(self, context, ds):
    _upd(self, context, ds)
    t = context.get_time()
    if t0 <= t <= t1:
        x = ds.get_vector(self._state).value()
        p, L, F = x[16:25].reshape(3, 3), x[25:28], x[28:37].reshape(3, 3)
        g = self._gait.Eval(context); K = self._K.Eval(context); ell = self._ell.Eval(context)
        c = p.mean(axis=0); u = (c - p) / np.linalg.norm(c - p, axis=1)[:, None]
        fn = np.linalg.norm(F, axis=1)
        ang = np.degrees(np.arccos(np.clip(np.sum(F * u, axis=1) / np.maximum(fn, 1e-9), -1, 1)))
        print(f"{t:6.3f} g {int(g[0]):2d} K {np.round(K).astype(int)} ell {np.round(1000*ell,1)} d {np.round(1000*L,1)} "
              f"|F| {np.round(fn,2)} ang {np.round(ang).astype(int)} p {np.round(1000*p,1).ravel()}", flush=True)
imp.VirtualFrameImpedanceController._update = upd
recs = []
r = ex.weight_run(o, cond, sd, model=StabilityModel.load(), supervisor=json.loads(os.environ.get("SUP", "{}")),
                  gait_search=json.loads(os.environ.get("SEARCH", "{}")), record=recs.append)
print(o, sd, cond, round(1000 * r.weight_held_kg), r.reason, "drop", recs[0].drop_time)
for e in recs[0].switch_log:
    print("  log", e)
