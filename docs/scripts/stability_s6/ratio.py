"""Likelihood ratio of two GMMs (stable vs unstable samples), and an MLP, on z (screen)."""
import sys, warnings, numpy as np
from pathlib import Path
warnings.filterwarnings("ignore")
from sklearn.mixture import GaussianMixture
from sklearn.neural_network import MLPClassifier
from drake_grasp.adaptation.training import labelled_samples, grasp_folds, fit_config, ModelConfig, history_of, _auc
F = [Path("out/stability_s5/episodes"), Path("out/stability_v5/episodes"), Path("out/stability_v4/episodes")]
d = labelled_samples(F, 235)
cfg = ModelConfig(n_components=6, n_tactile=4, history="absdL:0.1,dL:1")
m = fit_config(d, np.ones(len(d["y"]), bool), cfg)
z = m.encode(d["K"], d["L"], d["S"], history_of(d, lags=m.history_lags))
masks = grasp_folds(d["episode"], d["y"], folds=4, repeats=1, seed=13)
y = d["y"]; des = d["design"]
for ns, nu in [(6, 3), (8, 4), (12, 6), (16, 8)]:
    a, a4 = [], []
    for test in masks:
        gs = GaussianMixture(ns, covariance_type="full", reg_covar=1e-3, random_state=0).fit(z[~test & (y == 0)])
        gu = GaussianMixture(nu, covariance_type="full", reg_covar=1e-3, random_state=0).fit(z[~test & (y == 1)])
        s = gu.score_samples(z[test]) - gs.score_samples(z[test])
        a.append(_auc(y[test], s)); a4.append(_auc(y[test][des[test] == 4], s[des[test] == 4]))
    print("ratio", ns, nu, f"all {np.mean(a):.3f} ± {np.std(a):.3f} d4 {np.mean(a4):.3f}", flush=True)
for h in [(32,), (64, 32)]:
    a, a4 = [], []
    for test in masks:
        c = MLPClassifier(h, alpha=1e-3, max_iter=300, early_stopping=True, random_state=0).fit(z[~test], y[~test])
        s = c.predict_proba(z[test])[:, 1]
        a.append(_auc(y[test], s)); a4.append(_auc(y[test][des[test] == 4], s[des[test] == 4]))
    print("mlp", h, f"all {np.mean(a):.3f} ± {np.std(a):.3f} d4 {np.mean(a4):.3f}", flush=True)
