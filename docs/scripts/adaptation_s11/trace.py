"""python trace.py COND OBJ SEED [T0] — per-sample rows of one weight run (session 10's proactive
settings with Γ = 20000 when COND = gait; env NOSTOP=1: no 2 s rule; env SUP: more
SupervisorConfig overrides as JSON, env GAIN: Γ): time, phase, mass, the
object's displacement in the hand, fingertips touching, tactile sum per fingertip, K, measured
rest lengths, score and decision. Read-only probe."""
import sys, os, dataclasses, numpy as np
import drake_grasp.adaptation.experiments as ex
from drake_grasp.adaptation.stability import StabilityModel
import drake_grasp.adaptation.experiments as _ex
COMMITTED = bool(os.environ.get("COMMITTED"))  # env COMMITTED=1: the committed settings, no session-10 overrides
if not COMMITTED:  # the weight experiment's settings of sessions 9-10, on which these probes ran
    _ex.WEIGHT_SUPERVISOR = {"stiffness_rate": 3000.0, "escalate_after": 0.05, "gait_last_resort": 1.5,
                             "gait_friction": 0.35}
    _ex.WEIGHT_GAIT_SEARCH, _ex.WEIGHT_GAIT_GAIN = {}, 2000.0

cond, o, sd = sys.argv[1], sys.argv[2], int(sys.argv[3])
t0 = float(sys.argv[4]) if len(sys.argv) > 4 else 0.0
if os.environ.get("NOSTOP"):
    ex.UNSTABLE_STOP = float("inf")
_wc = ex.weight_controller
def _gain(max_stiffness=ex.MAX_STIFFNESS, supervisor=None):
    i, s = _wc(max_stiffness, supervisor)
    return dataclasses.replace(i, gait_gain=float(os.environ.get("GAIN", "20000"))), s
ex.weight_controller = _gain if not COMMITTED else _wc
sup = {"gait_proactive": 0.3, "gait_reactive": False} if cond == "gait" and not COMMITTED else {}
import json
sup.update(json.loads(os.environ.get("SUP", "{}")))  # env SUP: more SupervisorConfig overrides (JSON)
search = {"objective": "capacity", "min_margin": 0.01, "max_move": 0.03} if cond == "gait" and not COMMITTED else {}
recs = []
r = ex.weight_run(o, cond, sd, model=StabilityModel.load(os.environ.get("MODEL") or None), supervisor=sup,
                  gait_search=search, record=recs.append)
rec = recs[0]
print(o, sd, cond, round(1000 * r.weight_held_kg), r.reason, "hold_start", rec.hold_start, "drop", rec.drop_time)
for e in rec.switch_log:
    if e[0] >= t0:
        print("  log", e)
S = rec.tactile.reshape(len(rec.t), 3, 19).sum(axis=2)
for k in range(len(rec.t)):
    if rec.t[k] < t0:
        continue
    print(f"{rec.t[k]:6.2f} ph {int(rec.phase[k])} m {1000*rec.mass[k]:5.0f} disp {1000*rec.displacement[k]:5.1f} "
          f"c {int(rec.contacts[k])} S {np.round(S[k], 1)} K {np.round(rec.stiffness[k]).astype(int)} "
          f"L {np.round(1000*rec.rest_length[k], 1)} sc {rec.stability[k, 0]:7.1f} d {int(rec.stability[k, 3])}")
