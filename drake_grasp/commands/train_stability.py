"""``drake-grasp train-stability``: simulate labelled grasps, train the GMM stability model,
report its held-out ROC AUC by nested cross-validation over grasps."""

from __future__ import annotations

import json
import sys
from pathlib import Path

from drake_grasp.commands.common import add_batch_arguments
from drake_grasp.errors import InvalidInputError, TaskFailedError

NAME = "train-stability"
DEFAULT_TACTILE = "centroid"
DEFAULT_HISTORY = "absdL:0.1,dL:1"
DEFAULT_UNSTABLE = "4,8"
DEFAULT_COMPONENTS = "6,8"
DEFAULT_TACTILE_COMPONENTS = 12
HELP = ("simulate randomised grasps, label drops within 2 s, train the GMM stability model, report ROC AUC "
        "(with the defaults, 200 grasps, over 20 minutes on 2 cores; --workers 2 halves the simulation)")
AUC_TARGET = 0.9  # held-out ROC AUC (HFTS §IV)


def _int_list(text: str, option: str = "--components", minimum: int = 1) -> list[int]:
    try:
        values = [int(v) for v in str(text).split(",") if v.strip()]
    except ValueError:
        raise InvalidInputError(f"{option} takes integers separated by commas, got {text!r}") from None
    if not values:
        raise InvalidInputError(f"{option} needs at least one integer, got {text!r}")
    if min(values) < minimum:
        raise InvalidInputError(f"{option} must be >= {minimum}, got {text!r}")
    return sorted(set(values))


def candidates_of(args, histories, components, unstable) -> list:
    """The model configurations the command chooses among (every history × Θ size × Θ_u size)."""
    from drake_grasp.experiments.stability_training import ModelConfig

    return [ModelConfig(n_components=c, n_tactile=args.tactile_components, tactile_kind=args.tactile_features,
                        history=h, unstable_components=u, held_grasps_only=not args.all_stable_samples,
                        fits=args.fits)
            for h in histories for c in components for u in unstable]


def add_arguments(p) -> None:
    p.add_argument("--grasps", type=int, default=200, help="number of simulated grasps (default 200)")
    p.add_argument("--seed", type=int, default=0, help="seed of the randomised grasps and the fit (default 0)")
    p.add_argument("--out", type=Path, default=Path("out/stability"),
                   help="folder for the episode cache, model and report (default out/stability); "
                        "a rerun resumes the cached episodes")
    p.add_argument("--components", default=DEFAULT_COMPONENTS,
                   help="Gaussian components of Θ: one number, or candidates separated by commas chosen by "
                        f"cross-validation on the training grasps (default {DEFAULT_COMPONENTS})")
    p.add_argument("--unstable-components", default=DEFAULT_UNSTABLE,
                   help="components of Θ_u, the mixture of the unstable samples whose likelihood the score "
                        "is divided by (0: Eq. 18 alone; with --all-stable-samples --tactile-components 4 that is "
                        "v6's procedure); candidates separated by commas are chosen by "
                        f"cross-validation with --components (default {DEFAULT_UNSTABLE})")
    p.add_argument("--fits", type=int, default=1,
                   help="fit Θ and Θ_u this many times with consecutive seeds and pool the fits into one "
                        "mixture each (seed-bagging; the cross-validation costs this many times more; default 1)")
    p.add_argument("--all-stable-samples", action="store_true",
                   help="fit Θ on every sample labelled stable (also the early samples of grasps lost later), "
                        "not only on the grasps held to the end (the default; v6 and earlier used all)")
    p.add_argument("--tactile-components", type=int, default=DEFAULT_TACTILE_COMPONENTS,
                   help="principal components kept of the tactile features (default "
                        f"{DEFAULT_TACTILE_COMPONENTS}: all 12 centroid coordinates; v6 and earlier used 4)")
    p.add_argument("--tactile-features", choices=["pca", "moments", "centroid"], default=DEFAULT_TACTILE,
                   help=f"what the PCA reduces: the raw readings or 12 per-fingertip moments (default {DEFAULT_TACTILE})")
    p.add_argument("--history", default=DEFAULT_HISTORY,
                   help="history features, kind:lag_s separated by commas (kinds absdL, ndL, dL of the rest "
                        "lengths, dT of the tactile centroid features; see stability_features.parse_history); candidate sets separated by ';' are chosen "
                        "by cross-validation like --components; 'none' for none "
                        f"(default {DEFAULT_HISTORY!r})")
    p.add_argument("--include", type=Path, action="append", default=[],
                   help="another training folder whose cached episodes are used too (only read; e.g. the "
                        "design-2 cache out/stability_v4); repeatable")
    p.add_argument("--design", type=int, default=None,
                   help="random design of new grasps (2-5; default 3; 4 = weight-experiment "
                        "controller runs with the v5 estimator in the loop; 5 = the pipeline's own grasps, "
                        "filled in the air, v7 in the loop)")
    p.add_argument("--folds", type=int, default=4, help="cross-validation folds over grasps (default 4: 25%% held out)")
    p.add_argument("--repeats", type=int, default=3, help="repetitions of the folds with new shuffles (default 3)")
    p.add_argument("--false-alarm", type=float, default=0.1,
                   help="threshold: the score that flags this fraction of the stable training "
                        "samples as unstable (default 0.1); 0 chooses Youden's J instead")
    p.add_argument("--test", type=Path, action="append", default=[],
                   help="a folder of episodes (with episodes/) never used for training or selection, e.g. grasps "
                        "simulated afterwards with another seed: the final model (and the baseline) is scored "
                        "on it, AUC with a 95%% CI over its grasps; repeatable")
    p.add_argument("--baseline", type=Path, default=None,
                   help="a model file scored on the same held-out grasps (default: the shipped model)")
    p.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    p.add_argument("--json", action="store_true", help="print only the JSON line")
    p.add_argument("--check", action="store_true",
                   help=f"exit 1 when the held-out ROC AUC is below its {AUC_TARGET} target")
    add_batch_arguments(p, "OUT/episodes")


def _checked(args) -> tuple[list[int], list[int], float | None, list[str]]:
    """(Θ sizes, Θ_u sizes, false-alarm rate or None for Youden's J, history specs) from the
    arguments; InvalidInputError (exit 2) for anything out of range or unreadable."""
    from drake_grasp.adaptation.stability_features import parse_history

    for name in ("grasps", "tactile_components", "repeats", "fits"):
        if getattr(args, name) < 1:
            raise InvalidInputError(f"--{name.replace('_', '-')} must be >= 1, got {getattr(args, name)}")
    if args.seed < 0:
        raise InvalidInputError(f"--seed must be >= 0, got {args.seed}")
    if args.folds < 2:
        raise InvalidInputError(f"--folds must be >= 2, got {args.folds}")
    components = _int_list(args.components)
    unstable = _int_list(args.unstable_components, "--unstable-components", 0)
    if not 0.0 <= args.false_alarm < 1.0:
        raise InvalidInputError(f"--false-alarm must be in [0, 1), got {args.false_alarm}")
    histories = ["" if h.strip().lower() in ("", "none") else h.strip() for h in str(args.history).split(";")]
    for h in histories:
        parse_history(h)  # bad input -> InvalidInputError (exit 2)
    for extra in args.include:
        if not (extra / "episodes").is_dir():
            raise InvalidInputError(f"--include {extra}: no episodes/ folder there")
    used = {Path(args.out).resolve()} | {e.resolve() for e in args.include}
    for t in args.test:
        if not (t / "episodes").is_dir():
            raise InvalidInputError(f"--test {t}: no episodes/ folder there")
        if t.resolve() in used:
            raise InvalidInputError(f"--test {t} is also a training folder (--out or --include); a test set must be new")
    return components, unstable, args.false_alarm or None, histories


def run(args) -> int:
    from drake_grasp.batch import BatchInterrupted

    try:
        return _run(args)
    except BatchInterrupted as exc:  # the finished episodes are kept; the same command resumes
        print(f"drake-grasp train-stability: {exc}", file=sys.stderr)
        return 130


def _run(args) -> int:
    from drake_grasp.batch import BatchOptions
    from drake_grasp.adaptation.stability_model import StabilityModel
    from drake_grasp.experiments.stability_training import train_selected
    from drake_grasp.experiments.stability_validation import cross_validate, score_on
    from drake_grasp.experiments.training_data import DESIGN, collect, labelled_samples

    components, unstable, false_alarm, histories = _checked(args)
    batch = BatchOptions.from_args(args)  # results default: the episode folder
    baseline = StabilityModel.load(args.baseline)  # None: the shipped model
    folder = collect(args.out, grasps=args.grasps, seed=args.seed, batch=batch,
                     progress=not args.no_progress, design=args.design or DESIGN)
    data = labelled_samples([folder] + [extra / "episodes" for extra in args.include], args.grasps)
    candidates = candidates_of(args, histories, components, unstable)
    import numpy as np

    designs = sorted({int(d) for d in np.unique(data["design"])})
    # Several designs: also the held-out AUC on each design's grasps alone (same models and folds).
    subsets = {f"design {d}": data["design"] == d for d in designs} if len(designs) > 1 else None
    if subsets and max(designs) >= 4:
        subsets["designs 2-3"] = data["design"] < 4
    cv = cross_validate(data, candidates, folds=args.folds, repeats=args.repeats, seed=args.seed,
                        baseline=baseline, false_alarm=false_alarm, progress=not args.no_progress,
                        subsets=subsets)
    model, selection = train_selected(data, candidates, seed=args.seed, false_alarm=false_alarm)
    y = data["y"]
    report = {"episodes": int(len(set(data["episode"].tolist()))), "samples": int(len(y)),
              "dropping_episodes": int(len(set(data["episode"][y == 1].tolist()))),
              "unstable_fraction": float(y.mean()), "auc_heldout": cv.auc_mean, "auc_sd": cv.auc_sd,
              "auc_ci95": list(cv.auc_ci), "baseline_auc": cv.baseline_mean,
              "baseline_ci95": list(cv.baseline_ci), "difference_ci95": list(cv.difference_ci),
              "heldout_tpr": cv.threshold_tpr, "heldout_fpr": cv.threshold_fpr, "threshold": model.threshold,
              "threshold_rule": model.info["threshold_rule"],
              "config": model.info["config"], "selection": [{"config": r["config"].label(), "inner_auc": r["inner_auc"]}
                                                              for r in selection],
              "splits": cv.to_json()["splits"], "seed": args.seed,
              "include": [str(e) for e in args.include], "by_design": cv.subsets}
    if args.test:
        test_data = labelled_samples([t / "episodes" for t in args.test])
        report["test"] = score_on(model, test_data, baseline=baseline, seed=args.seed) | {
            "folders": [str(t) for t in args.test]}
    model.info.update({k: report[k] for k in ("episodes", "samples", "auc_heldout", "auc_sd", "auc_ci95",
                                              "baseline_auc", "heldout_tpr", "heldout_fpr")})
    if args.test:
        model.info["auc_test"] = report["test"]["auc"]
    path = model.save(Path(args.out) / "stability_model.npz")
    out = report | {"model": str(path)}
    (Path(args.out) / "report.json").write_text(json.dumps(out, indent=2))
    print(json.dumps(out))
    if not args.json:
        target = "meets" if cv.auc_mean >= AUC_TARGET else "is BELOW"
        print(f"held-out ROC AUC {cv.auc_mean:.3f} ± {cv.auc_sd:.3f} over {len(cv.splits)} grasp splits, "
              f"95% CI {cv.auc_ci[0]:.3f}-{cv.auc_ci[1]:.3f} ({target} the {AUC_TARGET} target); baseline "
              f"{cv.baseline_mean:.3f}; {report['samples']} samples of {report['episodes']} grasps; "
              f"config {model.info['config']}, score threshold {model.threshold:.2f}; model: {path}",
              file=sys.stderr)
        if args.test:
            t = report["test"]
            print(f"on the {t['grasps']} test grasps ({t['dropping_grasps']} dropping): ROC AUC {t['auc']:.3f}, "
                  f"95% CI {t['auc_ci95'][0]:.3f}-{t['auc_ci95'][1]:.3f}; baseline {t['baseline_auc']:.3f}",
                  file=sys.stderr)
    if args.check and not cv.auc_mean >= AUC_TARGET:
        raise TaskFailedError(f"held-out ROC AUC {cv.auc_mean:.3f} is below the {AUC_TARGET} target (--check)")
    return 0
