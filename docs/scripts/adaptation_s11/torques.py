"""python torques.py COND OBJ SEED — which joints sit at the ±0.7 N·m clip, and when (session 10's
proactive settings with Γ = 20000 when COND = gait; env NOSTOP=1: no 2 s rule). Prints, per 0.5 s
of the hold, the mass and the saturated joints per finger (thumb, index, middle). Read-only probe."""
import sys, os, dataclasses, numpy as np
import drake_grasp.adaptation.experiments as ex
import drake_grasp.adaptation.impedance as imp
from drake_grasp.adaptation.stability import StabilityModel
from drake_grasp.adaptation.gaiting import FINGER_JOINTS
import drake_grasp.adaptation.experiments as _ex  # the weight experiment's settings of sessions 9-10, on which
_ex.WEIGHT_SUPERVISOR = {"stiffness_rate": 3000.0, "escalate_after": 0.05, "gait_last_resort": 1.5,  # these probes
                         "gait_friction": 0.35}  # ran (session 11 changed the experiment's)
_ex.WEIGHT_GAIT_SEARCH, _ex.WEIGHT_GAIT_GAIN = {}, 2000.0

cond, o, sd = sys.argv[1], sys.argv[2], int(sys.argv[3])
if os.environ.get("NOSTOP"):
    ex.UNSTABLE_STOP = float("inf")
_wc = ex.weight_controller
def _gain(max_stiffness=ex.MAX_STIFFNESS, supervisor=None):
    i, s = _wc(max_stiffness, supervisor)
    return dataclasses.replace(i, gait_gain=20000.0), s
ex.weight_controller = _gain
log = []
_jt = imp.joint_torques
def jt(J, F, limit=0.7):
    tau = np.einsum("fij,fi->j", np.asarray(J, float), np.asarray(F, float))
    log.append((np.abs(tau) >= limit, np.linalg.norm(np.asarray(F), axis=1)))
    return _jt(J, F, limit)
imp.joint_torques = jt
sup = {"gait_proactive": 0.3, "gait_reactive": False} if cond == "gait" else {}
search = {"objective": "capacity", "min_margin": 0.01, "max_move": 0.03} if cond == "gait" else {}
recs = []
r = ex.weight_run(o, cond, sd, model=StabilityModel.load(None), supervisor=sup, gait_search=search, record=recs.append)
print(o, sd, cond, round(1000 * r.weight_held_kg), r.reason)
n = len(log)
step = max(1, n // 30)
for k in range(0, n, step):
    sat, F = log[k]
    per = [int(sat[s].sum()) for s in (FINGER_JOINTS[0], FINGER_JOINTS[1], FINGER_JOINTS[2])]
    print(f"{k/n:5.2f} sat thumb/index/middle {per} |F| {np.round(F, 1)}")
