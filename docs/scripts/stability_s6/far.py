"""Share of samples scored 'stable' when pushed out of the data: L (and its history) + 1/2/4 cm, S = 0, K x 3."""
import sys, warnings, numpy as np
from pathlib import Path
warnings.filterwarnings("ignore")
from drake_grasp.adaptation.training import labelled_samples, history_of
from drake_grasp.adaptation.stability import StabilityModel
d = labelled_samples([Path("out/stability_v7/episodes")], 235)
for path in sys.argv[1:]:
    m = StabilityModel.load(path)
    h = history_of(d, lags=m.history_lags)
    rows = {}
    def frac(K, L, S, hist):
        z = m.encode(K, L, S, hist); return round(float(np.mean(m.score(z) >= m.threshold)), 3)
    rows["as recorded"] = frac(d["K"], d["L"], d["S"], h)
    for cm in (1, 2, 4):
        rows[f"L+{cm}cm"] = frac(d["K"], d["L"] + cm / 100, d["S"], {k: v + cm / 100 for k, v in h.items()})
    rows["S=0"] = frac(d["K"], d["L"], np.zeros_like(d["S"]), h)
    rows["Kx3"] = frac(d["K"] * 3, d["L"], d["S"], h)
    print(path, rows)
