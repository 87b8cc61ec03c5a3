"""Screen: conditional likelihood scores from the same Θ. 4-fold x1 grouped CV, fixed components."""
import sys, warnings, numpy as np
from pathlib import Path
warnings.filterwarnings("ignore")
from drake_grasp.adaptation.training import labelled_samples, grasp_folds, fit_config, ModelConfig, history_of, _auc
from drake_grasp.adaptation.stability import _log_gaussians, _logsumexp
F = [Path("out/stability_s5/episodes"), Path("out/stability_v5/episodes"), Path("out/stability_v4/episodes")]
d = labelled_samples(F, 235)
ncomp = int(sys.argv[1]) if len(sys.argv) > 1 else 6
reps = int(sys.argv[2]) if len(sys.argv) > 2 else 1
cfg = ModelConfig(n_components=ncomp, history="absdL:0.1,dL:1")
masks = grasp_folds(d["episode"], d["y"], folds=4, repeats=reps, seed=13)
def marg_ll(m, z, dims):
    mu = m.means[:, dims]; cov = m.covariances[:, dims][:, :, dims]
    logn, _ = _log_gaussians(z[:, dims], mu, cov)
    return _logsumexp(np.log(m.weights)[None] + logn, axis=1)
variants = {"joint": None, "|K": [0,1,2], "|L": [3,4,5], "|KL": [0,1,2,3,4,5], "|K,T": list(range(0,10)), "|KLhist": [0,1,2,3,4,5,10,11,12,13,14,15]}
res = {k: [] for k in variants}; res4 = {k: [] for k in variants}; resold = {k: [] for k in variants}
for test in masks:
    m = fit_config(d, ~test, cfg)
    h = history_of(d, test, lags=m.history_lags)
    z = m.encode(d["K"][test], d["L"][test], d["S"][test], h)
    ll = m.log_likelihood(z)
    y = d["y"][test]; des = d["design"][test]
    for k, dims in variants.items():
        s = -(ll if dims is None else ll - marg_ll(m, z, dims))
        res[k].append(_auc(y, s)); res4[k].append(_auc(y[des == 4], s[des == 4])); resold[k].append(_auc(y[des < 4], s[des < 4]))
for k in variants:
    print(f"{k:10s} all {np.mean(res[k]):.3f}  d4 {np.mean(res4[k]):.3f}  old {np.mean(resold[k]):.3f}")
