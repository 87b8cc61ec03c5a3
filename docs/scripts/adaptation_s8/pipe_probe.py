"""python pipe_probe.py OBJ [grasp] -> out/weight_s8/pipe_OBJ.npz with z, score, decision per assess call"""
import sys, numpy as np
from drake_grasp.adaptation import stability as st
from drake_grasp.pipeline import load_pipeline_scenario, run_pipeline
obj = sys.argv[1]; grasp = sys.argv[2] if len(sys.argv) > 2 else "fingertip"
Z, SC, DEC, KK, LL = [], [], [], [], []
_assess = st.StabilityModel.assess
def assess(self, K, L, S, history=None):
    a = _assess(self, K, L, S, history)
    if self.history and history is None:
        history = self.history_at_rest(L, S)
    Z.append(np.atleast_2d(self.encode(K, L, S, history))[0]); SC.append(a["score"]); DEC.append(a["decision"])
    KK.append(np.array(K, float)); LL.append(np.array(L, float))
    return a
st.StabilityModel.assess = assess
sc = load_pipeline_scenario(None, object_name=obj); sc.grasp = grasp
r = run_pipeline(sc.validate(), seed=0)
print(obj, r.success, r.phase_log, r.to_json()["supervisor_log"])
np.savez(f"out/weight_s8/pipe_{obj}_{grasp}.npz", z=np.array(Z), score=np.array(SC), decision=np.array(DEC), K=np.array(KK), L=np.array(LL),
         phase_log=np.array([str(e) for e in r.phase_log]))
