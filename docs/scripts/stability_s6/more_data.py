"""Does training on the new (current-code) grasps help? v7's procedure (8 / 4 components, held grasps, 12 tactile
coordinates) fitted on the 574 training grasps plus one of the two new sets, scored on the other new set."""
import json, warnings, numpy as np
from pathlib import Path
warnings.filterwarnings("ignore")
from drake_grasp.adaptation.training import labelled_samples, fit_config, ModelConfig, _scores, _auc

TRAIN = [Path("out/stability_v7/episodes"), Path("out/stability_v5/episodes"), Path("out/stability_v4/episodes")]
NEW = {"d3": Path("out/stability_test_d3/episodes"), "d4": Path("out/stability_test_d4/episodes")}
cfg = ModelConfig(n_components=8, n_tactile=12, history="absdL:0.1,dL:1", unstable_components=4, held_grasps_only=True)


def merge(ds):
    out = {}
    for i, d in enumerate(ds):
        for k, v in d.items():
            if isinstance(v, np.ndarray):
                v = v + 10_000_000 * i if k == "episode" else v
                out.setdefault(k, []).append(v)
    return {k: np.concatenate(v) for k, v in out.items()}


base = labelled_samples(TRAIN, 235)
new = {k: labelled_samples([f]) for k, f in NEW.items()}
res = {}
for test, extra in (("d4", None), ("d4", "d3"), ("d3", None), ("d3", "d4")):
    data = base if extra is None else merge([base, new[extra]])
    m = fit_config(data, np.ones(len(data["y"]), bool), cfg)
    t = new[test]
    key = f"train 574{' + new ' + extra if extra else ''} -> new {test}"
    res[key] = round(_auc(t["y"], _scores(m, t)), 4)
    print(key, res[key], flush=True)
print(json.dumps(res))
