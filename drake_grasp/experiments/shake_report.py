"""The shaking experiment's report: the table of Fig. 20 / Fig. 21 statistics, its figure,
and the check that no run crashed.

The runs are :class:`~drake_grasp.experiments.shake.ShakeRun` records of
:func:`~drake_grasp.experiments.shake.run_shake_experiment`.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from drake_grasp.adaptation.supervisor import ADAPTATION_MODES
from drake_grasp.errors import TaskFailedError
from drake_grasp.experiments.plots import save_figure
from drake_grasp.experiments.shake import ShakeRun
from drake_grasp.experiments.shake_motion import ACCELERATIONS, AXES

__all__ = ["check_runs", "plot_max_accelerations", "summarise"]


def summarise(runs: list[ShakeRun]) -> dict:
    """{axis: {object: {condition: stats}}}: the max acceleration survived (mean, std, n,
    m/s²) by the paper's criterion and by drops alone, the mean achieved/commanded peak
    palm acceleration, and Fig. 21's means over all gaits of the runs (NaN where no gait
    happened)."""
    groups: dict = {}
    for r in runs:
        groups.setdefault(r.axis, {}).setdefault(r.object, {}).setdefault(r.condition, []).append(r)

    def mean(values):
        return round(float(np.mean(values)), 4) if len(values) else float("nan")

    out: dict = {}
    for axis, objs in groups.items():
        for o, conds in objs.items():
            for c, rs in conds.items():
                acc = [r.max_acceleration for r in rs]
                held = [r.max_acceleration_held for r in rs]
                ratio = [a / c_ for r in rs for a, c_ in zip(r.achieved_acc, r.commanded_acc)]
                out.setdefault(axis, {}).setdefault(o, {})[c] = {
                    "max_acc_mean": round(float(np.mean(acc)), 3), "max_acc_std": round(float(np.std(acc)), 3),
                    "n": len(rs), "survived": sum(r.reason == "survived" for r in rs),
                    "max_acc_held_mean": round(float(np.mean(held)), 3),
                    "max_acc_held_std": round(float(np.std(held)), 3),
                    "dropped": sum(r.dropped_at is not None for r in rs),
                    "unstable_at_rest": mean([r.unstable_at_rest for r in rs]),
                    "achieved_over_commanded": mean(ratio),
                    "gait_duration_ms": mean([d for r in rs for d in r.gait_durations_ms]),
                    "likelihood_improvement": mean([d for r in rs for d in r.likelihood_improvement]),
                    "plan_time_ms": mean([d for r in rs for d in r.plan_times_ms]),
                    "rest_length_error_m": mean([d for r in rs for d in r.rest_length_error_m]),
                    "nodes_explored": mean([d for r in rs for d in r.nodes_explored]),
                    "gaits_per_run": mean([r.gaits for r in rs]),
                }
    return out


def plot_max_accelerations(runs: list[ShakeRun], path) -> Path:
    """Fig. 20: max acceleration survived (mean ± std, m/s²) per object (and payload),
    condition and axis (H/V), as grouped bars; a black tick marks the mean by the drop
    criterion alone."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    labels = {"none": "A: no adaptation", "force": "B: force adaptation", "gait": "C: force + gaiting"}
    groups = sorted({(r.object, r.payload_kg) for r in runs}, key=lambda g: (g[0], g[1]))
    series = [(ax, c) for ax in AXES for c in ADAPTATION_MODES if any(r.axis == ax and r.condition == c for r in runs)]
    fig, axes_ = plt.subplots(figsize=(max(5.0, 2.0 + 1.3 * len(groups) * max(1, len(series)) / 3), 3.8))
    width = 0.8 / max(1, len(series))
    colors = {"none": "tab:gray", "force": "tab:blue", "gait": "tab:red"}
    for k, (ax, c) in enumerate(series):
        means, stds, held = [], [], []
        for g in groups:
            rs = [r for r in runs if (r.object, r.payload_kg) == g and r.axis == ax and r.condition == c]
            means.append(np.mean([r.max_acceleration for r in rs]) if rs else np.nan)
            stds.append(np.std([r.max_acceleration for r in rs]) if rs else 0.0)
            held.append(np.mean([r.max_acceleration_held for r in rs]) if rs else np.nan)
        x = np.arange(len(groups)) + (k - (len(series) - 1) / 2) * width
        axes_.bar(x, means, width, yerr=stds, capsize=2, color=colors[c], alpha=1.0 if ax == "horizontal" else 0.55,
                  hatch="" if ax == "horizontal" else "//", label=f"{ax[0].upper()}-{labels[c]}")
        axes_.plot(x, held, ls="none", marker="_", markersize=12, mew=2, color="k",
                   label="drops only" if k == 0 else None)
    multi = len({g[1] for g in groups}) > 1
    axes_.set_xticks(np.arange(len(groups)), [f"{o}\n+{1000 * p:.0f} g" if multi else o for o, p in groups])
    top = max([max(r.commanded_acc + [r.max_acceleration]) for r in runs] + [max(ACCELERATIONS)])
    axes_.set_ylim(0, top + 1)
    axes_.axhline(top, color="k", lw=0.6, ls=":")
    axes_.set_ylabel("max acceleration survived (m/s²)")
    payload = "" if multi else f", +{1000 * groups[0][1]:.0f} g" if groups else ""
    axes_.set_title(f"Shaking (cf. HFTS Fig. 20){payload}", fontsize=10)
    axes_.legend(frameon=False, fontsize=7, ncol=4, loc="upper center", bbox_to_anchor=(0.5, -0.12))
    return save_figure(fig, path)


def check_runs(runs: list[ShakeRun]) -> None:
    """Raises if a run crashed or produced NaN."""
    bad = [r for r in runs if not r.finite or not np.isfinite(r.max_acceleration)]
    if bad:
        which = [(r.object, r.condition, r.seed, r.axis, r.payload_kg) for r in bad]
        raise TaskFailedError(f"{len(bad)} shake runs crashed or produced NaN: {which}")
