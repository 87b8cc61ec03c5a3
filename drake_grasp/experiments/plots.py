"""Figures of the adaptation experiments: the weight test's bars (HFTS Fig. 15) and time
plot (Fig. 18), and the PNG writer the shaking experiment's figure uses too."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from drake_grasp.adaptation.supervisor_config import ADAPTATION_MODES

__all__ = ["plot_time_series", "plot_weights", "save_figure", "score_label"]


def plot_weights(runs, path) -> Path:
    """A grouped bar chart of weight held (mean ± std, g) per object and condition."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from drake_grasp.experiments.weight import summarise

    table = summarise(runs)
    objects = list(table)
    conditions = [c for c in ADAPTATION_MODES if any(c in table[o] for o in objects)]
    fig, ax = plt.subplots(figsize=(1.8 + 1.4 * len(objects), 3.6))
    width = 0.8 / len(conditions)
    labels = {"none": "no adaptation", "force": "force adaptation", "gait": "force + gaiting"}
    for k, c in enumerate(conditions):
        means = [table[o].get(c, (np.nan,))[0] for o in objects]
        stds = [table[o].get(c, (0, 0))[1] for o in objects]
        ax.bar(np.arange(len(objects)) + (k - (len(conditions) - 1) / 2) * width, means, width, yerr=stds,
               capsize=3, label=labels[c])
    ax.set_xticks(np.arange(len(objects)), objects)
    ax.set_ylabel("weight held (g)")
    ax.set_title("Weight test (cf. HFTS Fig. 15)")
    ax.legend(frameon=False, fontsize=8)
    return save_figure(fig, path)


def plot_time_series(record, path, title: str = "", threshold: float | None = None,
                     score_label: str = "log p(g | Θ)") -> Path:
    """Fig. 18: |K| with gaiting events (red) and the object's mass (green, top) and the
    stability score (bottom, with the threshold: Eq. 18's log-likelihood, or its ratio to
    Θ_u for such a model, see :func:`score_label`) from the start of impedance control; a
    dotted line marks the hold start, a dashed one the drop."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = record.t
    fig, (a, b) = plt.subplots(2, 1, sharex=True, figsize=(6, 4))
    a.plot(t, np.linalg.norm(record.stiffness, axis=1), color="k")
    for e in record.switch_log:
        if e[2] == "gait" and e[1] != "gait":  # gait starts (not a switch of fingertip within one)
            a.axvline(e[0], color="r", lw=0.8)
    a.set_ylabel("|K| (N/m)")
    m = a.twinx()  # the filling, as the paper's x axis is time while the object fills
    m.plot(t, 1000 * np.asarray(record.mass), color="tab:green", lw=0.8)
    m.set_ylabel("mass (g)", color="tab:green")
    if np.isfinite(record.drop_time):
        a.axvline(record.drop_time, color="k", ls="--", lw=0.8)
    gripping = record.phase >= 2  # hold, adapt, gait, safe_hold
    ll = np.where((record.stability[:, 3] < 3) & gripping, record.stability[:, 0], np.nan)
    if np.any(np.isfinite(ll)):  # a drop sends the score to -1e3 or below: keep the scale of the hold
        lo = (threshold - 30.0) if threshold is not None else float(np.nanpercentile(ll, 2))
        ll = np.maximum(ll, lo)
        # The top: the hold's values, not the spike of the first samples on the table (at K0
        # exactly, where a mixture with a near-constant log K coordinate is very narrow).
        hi = float(np.nanpercentile(ll[t >= record.hold_start], 99)) if np.any(
            np.isfinite(ll[t >= record.hold_start])) else float(np.nanmax(ll))
        b.set_ylim(lo - 1.0, max(hi, threshold if threshold is not None else hi) + 5.0)
    b.plot(t, ll, color="b")
    if threshold is not None:
        b.axhline(threshold, color="gray", ls="--", lw=0.8)
    for ax in (a, b):
        ax.axvline(record.hold_start, color="gray", ls=":", lw=0.8)
    b.set_ylabel(score_label)
    b.set_xlabel("t (s)")
    a.set_title(title or "grasp stiffness, gaiting (red) and stability likelihood")
    return save_figure(fig, path)


def score_label(model) -> str:
    """The axis label of a model's stability score."""
    return "log p(g|Θ) − log p(g|Θ_u)" if getattr(model, "has_unstable", False) else "log p(g | Θ)"


def save_figure(fig, path) -> Path:
    """Lays out ``fig``, writes it to ``path`` (PNG, 120 dpi, folders created), closes it."""
    import matplotlib.pyplot as plt

    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
