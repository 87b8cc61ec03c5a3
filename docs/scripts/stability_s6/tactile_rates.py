"""Screen for the next model: v7's 24 features plus the change of the 12 tactile centroid features over a lag
(from the cached S_lag), the ratio of two mixtures (8 / 4 components + background), trained on the 574 training
grasps, scored on the 198 new ones. Needs no estimator change to measure; using it would (an S ring buffer)."""
import warnings, numpy as np
from pathlib import Path
warnings.filterwarnings("ignore")
from sklearn.mixture import GaussianMixture
from drake_grasp.adaptation.training import labelled_samples, fit_config, ModelConfig, history_of, _auc, LAGS, SAMPLE_PERIOD
from drake_grasp.adaptation.stability_features import tactile_features

tr = labelled_samples([Path("out/stability_v7/episodes"), Path("out/stability_v5/episodes"), Path("out/stability_v4/episodes")], 235)
te = labelled_samples([Path("out/stability_test_d4/episodes"), Path("out/stability_test_d3/episodes")])
cfg = ModelConfig(n_components=8, n_tactile=12, history="absdL:0.1,dL:1", unstable_components=4, held_grasps_only=True)
m = fit_config(tr, np.ones(len(tr["y"]), bool), cfg, seed=13)


def feats(d, lag_index):
    z = m.encode(d["K"], d["L"], d["S"], history_of(d, lags=m.history_lags))
    if lag_index is None:
        return z
    dT = tactile_features(d["S"], "centroid") - tactile_features(d["S_lag"][:, lag_index], "centroid")
    return np.hstack([z, dT])


def ratio_auc(lag_index):
    Xtr, Xte = feats(tr, lag_index), feats(te, lag_index)
    mu, sd = Xtr.mean(0), Xtr.std(0) + 1e-9
    Xtr, Xte = (Xtr - mu) / sd, (Xte - mu) / sd
    held = (tr["y"] == 0) & ~np.isfinite(tr["time_to_loss"])
    gs = GaussianMixture(8, covariance_type="full", reg_covar=1e-3, random_state=13, n_init=2).fit(Xtr[held])
    gu = GaussianMixture(4, covariance_type="full", reg_covar=1e-3, random_state=13, n_init=2).fit(Xtr[tr["y"] == 1])
    d = Xtr.shape[1]
    bg = -0.5 * (Xte ** 2).sum(1) / 9.0 - 0.5 * d * np.log(2 * np.pi * 9.0)
    lu = np.logaddexp(np.log(1 - 1e-3) + gu.score_samples(Xte), np.log(1e-3) + bg)
    s = lu - gs.score_samples(Xte)
    des = te["design"]
    return round(_auc(te["y"], s), 4), {int(k): round(_auc(te["y"][des == k], s[des == k]), 4) for k in np.unique(des)}


print("v7 features (refit here)", ratio_auc(None), flush=True)
for j, n in enumerate(LAGS):
    if n in (5, 10, 20):
        print(f"+ tactile centroid change over {n * SAMPLE_PERIOD:g} s", ratio_auc(j), flush=True)
