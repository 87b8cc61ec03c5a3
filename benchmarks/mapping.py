"""Grasp mapping from demonstrations: segmentation and recognition accuracy, side by side at
several keypoint noise levels, on the shipped demonstrations and on freshly generated ones.

For each noise level, ``--seeds`` generated sets (one demonstration per grasp class each,
seeds 1 … N: not the shipped set, seed 0) are segmented and recognised; the shipped set is
evaluated as it is (5 mm noise). Reports per set: the fraction of demonstrations whose three
breakpoints are all within ±3 frames of the labels, the mean and largest breakpoint errors
(frames and s), the grasped-object identification rate (§VI.C, one distractor each), the
grasp-class accuracy and its confusion matrix, and the time per demonstration (recipes the
generator could not realise for a seed are listed, not scored). Prints tables
and writes JSON to ``--out`` (default ``out/bench/mapping.json``).

    python benchmarks/mapping.py --seeds 3 --out out/bench/mapping.json
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
from tqdm import tqdm

from drake_grasp.errors import DrakeGraspError, PlanningError
from drake_grasp.mapping import ObjectSurface, identify_grasped_object, load_demo, motion_profiles, segment_task
from drake_grasp.mapping.demo_io import validate_demo
from drake_grasp.mapping.generate_demos import make_demo
from drake_grasp.mapping.grasp_recipes import RECIPES
from drake_grasp.mapping.recognition import recognise
from drake_grasp.mapping.taxonomy import GRASP_CLASSES

SHIPPED = Path(__file__).resolve().parents[1] / "drake_grasp" / "mapping" / "demos"
_SURFACES: dict = {}


def _surface(spec):
    key = spec.name or spec.mesh
    if key not in _SURFACES:
        _SURFACES[key] = ObjectSurface(spec.load())
    return _SURFACES[key]


def evaluate(demo) -> dict:
    """Segment, identify the object and recognise the grasp of one labelled demonstration."""
    t0 = time.perf_counter()
    truth = demo.labels
    fps = 1.0 / float(np.median(np.diff(demo.t)))
    row = {"class": truth["grasp_class"], "recognised": None, "breakpoint_error_frames": None, "object_ok": False}
    try:
        profiles = motion_profiles(demo.t, demo.keypoints, hand=demo.hand)
        seg = segment_task(profiles)
        row["breakpoint_error_frames"] = [round(float(x), 2) for x in
                                          (np.array(seg.times) - truth["breakpoints_s"]) * fps]
        candidates = [(_surface(demo.object), demo.object_pose[0])] + [(_surface(s), X) for s, X in demo.distractors]
        row["object_ok"] = identify_grasped_object(profiles.centroid[seg.frames[1] - 1], candidates)[0] == 0
        row["recognised"] = recognise(demo, seg, _surface(demo.object)).grasp_class
    except DrakeGraspError as e:
        row["error"] = str(e)
    row["time_s"] = round(time.perf_counter() - t0, 3)
    return row


def summarise(rows: list[dict]) -> dict:
    errs = np.array([r["breakpoint_error_frames"] for r in rows if r["breakpoint_error_frames"] is not None])
    n = len(rows)
    conf = {c: {d: 0 for d in GRASP_CLASSES + ("failed",)} for c in GRASP_CLASSES}
    for r in rows:
        conf[r["class"]][r["recognised"] or "failed"] += 1
    within = int(np.sum(np.all(np.abs(errs) <= 3, axis=1))) if len(errs) else 0
    return {
        "demos": n, "segmented": len(errs), "segmentation_within_3_frames": round(within / n, 3),
        "breakpoint_mean_abs_error_frames": np.round(np.abs(errs).mean(axis=0), 2).tolist() if len(errs) else None,
        "breakpoint_max_abs_error_frames": round(float(np.abs(errs).max()), 2) if len(errs) else None,
        "object_identified": round(sum(r["object_ok"] for r in rows) / n, 3),
        "class_accuracy": round(sum(r["recognised"] == r["class"] for r in rows) / n, 3),
        "time_per_demo_s": round(float(np.median([r["time_s"] for r in rows])), 3),
        "confusion": conf,
    }


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--seeds", type=int, default=3, help="generated sets per noise level (seeds 1..N)")
    p.add_argument("--noise", type=float, nargs="+", default=[0.005, 0.010, 0.020], help="keypoint noise levels, m")
    p.add_argument("--out", type=Path, default=Path("out/bench/mapping.json"))
    args = p.parse_args()
    results = {"shipped": summarise([evaluate(load_demo(f)) for f in sorted(SHIPPED.glob("*.npz"))])}
    for noise in args.noise:
        rows, skipped = [], []
        for seed in tqdm(range(1, args.seeds + 1), desc=f"noise {1000 * noise:.0f} mm"):
            for r in RECIPES:
                try:
                    demo = validate_demo(make_demo(r, seed, noise=noise))
                except PlanningError as e:  # the generator found no hand length realising the recipe
                    skipped.append(str(e))
                    continue
                rows.append(evaluate(demo))
        results[f"generated_{1000 * noise:.0f}mm"] = {**summarise(rows), "not_generated": skipped}
    print(f"{'set':<18} {'demos':>5} {'seg ±3 fr':>9} {'bp err (fr)':>17} {'max':>5} {'object':>6} "
          f"{'class acc':>9} {'s/demo':>6}")
    for name, s in results.items():
        bp = " ".join(f"{x:.1f}" for x in s["breakpoint_mean_abs_error_frames"] or [])
        print(f"{name:<18} {s['demos']:>5} {s['segmentation_within_3_frames']:>9.2f} {bp:>17} "
              f"{s['breakpoint_max_abs_error_frames'] or 0:>5.1f} {s['object_identified']:>6.2f} "
              f"{s['class_accuracy']:>9.2f} {s['time_per_demo_s']:>6.2f}")
    for name, s in results.items():
        print(f"\nconfusion, {name} (rows: true class; columns: recognised, nonzero only)")
        for c, row in s["confusion"].items():
            cells = ", ".join(f"{k} {v}" for k, v in row.items() if v)
            print(f"  {c:<28} {cells}")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(results, indent=1))
    print(f"\nwrote {args.out}")


if __name__ == "__main__":
    main()
