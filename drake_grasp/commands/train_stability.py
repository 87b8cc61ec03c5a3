"""``drake-grasp train-stability``: simulate labelled grasps and train the GMM stability model."""

from __future__ import annotations

import json
import sys
from pathlib import Path

from drake_grasp.errors import InvalidInputError

NAME = "train-stability"
DEFAULT_TACTILE = "centroid"
HELP = "simulate randomised grasps, label drops within 2 s, train the GMM stability model, report ROC AUC"


def add_arguments(p) -> None:
    p.add_argument("--grasps", type=int, default=200, help="number of simulated grasps (default 200)")
    p.add_argument("--workers", type=int, default=1, help="parallel simulation processes (default 1)")
    p.add_argument("--seed", type=int, default=0, help="seed of the randomised grasps and the fit (default 0)")
    p.add_argument("--out", type=Path, default=Path("out/stability"),
                   help="folder for the episode cache, model and report (default out/stability); "
                        "a rerun resumes the cached episodes")
    p.add_argument("--components", type=int, default=3, help="Gaussian components (default 3)")
    p.add_argument("--tactile-components", type=int, default=4,
                   help="principal components kept of the 57 tactile readings (default 4)")
    p.add_argument("--tactile-features", choices=["pca", "moments", "centroid"], default=DEFAULT_TACTILE,
                   help=f"what the PCA reduces: the raw readings or 12 per-fingertip moments (default {DEFAULT_TACTILE})")
    p.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    p.add_argument("--json", action="store_true", help="print only the JSON line")


def run(args) -> int:
    from drake_grasp.adaptation.training import collect, train

    for name in ("grasps", "workers", "components", "tactile_components"):
        if getattr(args, name) < 1:
            raise InvalidInputError(f"--{name.replace('_', '-')} must be >= 1, got {getattr(args, name)}")
    folder = collect(args.out, grasps=args.grasps, seed=args.seed, workers=args.workers,
                     progress=not args.no_progress)
    model, report = train(folder, grasps=args.grasps, seed=args.seed, n_components=args.components,
                          n_tactile=args.tactile_components, tactile_kind=args.tactile_features,
                          log_stiffness=True)
    path = model.save(Path(args.out) / "stability_model.npz")
    out = report.to_json() | {"model": str(path)}
    (Path(args.out) / "report.json").write_text(json.dumps(out, indent=2))
    print(json.dumps(out))
    if not args.json:
        target = "meets" if report.auc_heldout >= 0.9 else "is BELOW"
        print(f"held-out ROC AUC {report.auc_heldout:.3f} ({target} the 0.9 target) on {report.samples} samples "
              f"of {report.episodes} grasps; log-likelihood threshold {report.threshold:.2f}; model: {path}",
              file=sys.stderr)
    return 0
