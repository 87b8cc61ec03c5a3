"""Seed-bagged mixtures: v7's procedure fitted with several GMM seeds, the fits pooled into one mixture (each fit's
weights / n; a mixture again, so Eq. 18 and the ratio keep their form), scored on the new grasps."""
import json, sys, warnings, numpy as np
from pathlib import Path
warnings.filterwarnings("ignore")
from drake_grasp.adaptation.training import labelled_samples, fit_config, ModelConfig, _scores, _auc
from drake_grasp.adaptation.stability import StabilityModel

TRAIN = [Path("out/stability_v7/episodes"), Path("out/stability_v5/episodes"), Path("out/stability_v4/episodes")]
cfg = ModelConfig(n_components=8, n_tactile=12, history="absdL:0.1,dL:1", unstable_components=4, held_grasps_only=True)
seeds = [int(s) for s in (sys.argv[1] if len(sys.argv) > 1 else "0,1,2,3,4").split(",")]
base = labelled_samples(TRAIN, 235)
new = {k: labelled_samples([Path(f"out/stability_test_{k}/episodes")]) for k in ("d3", "d4")}
fits = [fit_config(base, np.ones(len(base["y"]), bool), cfg, seed=s) for s in seeds]
# The PCA/standardisation do not depend on the seed (PCA with all 12 components is a rotation up to sign:
# use the first fit's transform and re-express the others' mixtures only if their transforms agree).
ref = fits[0]
same = all(np.allclose(np.abs(f.pca_components), np.abs(ref.pca_components)) and np.allclose(f.feature_mean, ref.feature_mean) for f in fits)
print("transforms agree up to sign:", same)
def pooled(fs):
    n = len(fs)
    w = np.concatenate([f.weights / n for f in fs]); mu = np.vstack([f.means for f in fs]); cov = np.concatenate([f.covariances for f in fs])
    wu = np.concatenate([f.unstable_weights / n for f in fs]); muu = np.vstack([f.unstable_means for f in fs]); covu = np.concatenate([f.unstable_covariances for f in fs])
    import dataclasses
    return dataclasses.replace(fs[0], weights=w, means=mu, covariances=cov, unstable_weights=wu, unstable_means=muu, unstable_covariances=covu)
res = {}
for k, t in new.items():
    single = [_auc(t["y"], _scores(f, t)) for f in fits]
    res[k] = {"single": [round(a, 4) for a in single], "pooled": round(_auc(t["y"], _scores(pooled(fits), t)), 4)}
    print(k, res[k], flush=True)
print(json.dumps(res))
print("transforms identical:", all(np.array_equal(f.pca_components, ref.pca_components) and np.array_equal(f.feature_mean, ref.feature_mean)
                                   and np.array_equal(f.feature_scale, ref.feature_scale) for f in fits))
allnew = {k: np.concatenate([new["d3"][k], new["d4"][k] + 10_000_000 if k == "episode" else new["d4"][k]])
          for k in new["d3"] if isinstance(new["d3"][k], np.ndarray)}
print("all new grasps: pooled", round(_auc(allnew["y"], _scores(pooled(fits), allnew)), 4),
      "singles", [round(_auc(allnew["y"], _scores(f, allnew)), 4) for f in fits])
