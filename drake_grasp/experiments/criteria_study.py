"""The cylinder study of the criteria-based planner (Hester et al. §4, Figs. 3–4).

At one fixed palm pose (assumption 4; an index into
:func:`~drake_grasp.synthesis.criteria_palm.default_palm_poses`), every triple of the thumb's,
index's and middle finger's accessible grid points is enumerated; a triple is kept when the
fingers are pairwise compatible, the assembled hand is clear of the object and the table (the
whole-hand check of the realisation) and the contacts are in force closure (ε > 0, μ of the
settings). For every kept grasp: η_ftr, η_vtr (Eqs. 12, 16), GQ (Eq. 19), JTR (§4) and
vtr(G_h) (Eq. 20), with δ = (1, 10, 1, 1, 1, 1) as in the paper.

* **Trends** (Figs. 3 and 4): JTR against η_ftr·GQ and vtr(G_h) against η_vtr, each with the
  least-squares logarithmic trend y = a + b ln x (the paper's trend lines; also the power trend
  y = c x^k, fitted in log–log, which JTR ≈ const / (η_ftr GQ) follows) and Spearman's ρ with a
  95 % interval from Fisher's z with the rank-correlation variance 1.06 / (n − 3) (Fieller,
  Hartley and Pearson 1957).
* **Direct search vs exhaustive** (§3.5): η_g (Eq. 21) reached by the direct search from the
  deterministic preliminary grasp and from ``starts`` seeded preliminary grasps (each finger among
  its best few), their evaluations and time, against the best η_g of the enumeration.
"""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path

import numpy as np

from drake_grasp.errors import InvalidInputError
from drake_grasp.models.allegro import GRASP_FINGERS
from drake_grasp.models.allegro_fk import hand_q_from_fingers

__all__ = ["StudyResult", "fisher_interval", "log_trend", "run_study", "plot_study"]

SPEARMAN_VARIANCE = 1.06  # var(atanh ρ_s) ≈ 1.06 / (n − 3) for Spearman's ρ (Fieller et al. 1957)


@dataclasses.dataclass
class StudyResult:
    """The enumeration (arrays over the kept grasps), the trends and the search comparison."""

    object_name: str
    palm_pose_index: int
    accessible: tuple  # accessible grid points per finger (thumb, index, middle)
    grid_points: int
    triples_total: int  # product of the accessible counts
    compatible: int  # pairwise-compatible triples
    force_closure: int  # of those, in force closure
    triples: np.ndarray  # (n, 3) the kept grasps: of those, the whole hand clear of object and table
    values: dict  # per kept grasp: eta_ftr, eta_vtr, GQ, eta_g, JTR, vtr_Gh
    trends: dict
    search: dict
    seconds: float

    def to_json(self) -> dict:
        return {"object": self.object_name, "palm_pose_index": self.palm_pose_index,
                "grid_points": self.grid_points, "accessible": dict(zip(GRASP_FINGERS, map(int, self.accessible))),
                "triples_total": self.triples_total, "compatible": self.compatible,
                "force_closure": self.force_closure, "collision_free_force_closure": int(len(self.triples)),
                "trends": self.trends, "search": self.search, "seconds": round(self.seconds, 2)}


def fisher_interval(rho: float, n: int, level: float = 0.95) -> tuple[float, float]:
    """The ``level`` interval of Spearman's ρ from n pairs by Fisher's z (module doc)."""
    from scipy.stats import norm

    if n < 4:
        return (float("nan"), float("nan"))
    z, se = np.arctanh(np.clip(rho, -0.999999, 0.999999)), np.sqrt(SPEARMAN_VARIANCE / (n - 3))
    q = norm.ppf(0.5 + level / 2)
    return float(np.tanh(z - q * se)), float(np.tanh(z + q * se))


def log_trend(x: np.ndarray, y: np.ndarray) -> tuple[float, float]:
    """(a, b) of the least-squares trend y = a + b ln x over the pairs with x > 0."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    ok = (x > 0) & np.isfinite(y)
    if ok.sum() < 2:
        return float("nan"), float("nan")
    b, a = np.polyfit(np.log(x[ok]), y[ok], 1)
    return float(a), float(b)


def _trend(x, y) -> dict:
    from scipy.stats import spearmanr

    ok = np.isfinite(x) & np.isfinite(y)
    rho = float(spearmanr(x[ok], y[ok]).statistic) if ok.sum() >= 3 else float("nan")
    lo, hi = fisher_interval(rho, int(ok.sum()))
    a, b = log_trend(x[ok], y[ok])
    pos = ok & (y > 0)
    ln_c, k = log_trend(x[pos], np.log(y[pos])) if pos.sum() >= 2 else (float("nan"), float("nan"))
    return {"n": int(ok.sum()), "spearman_rho": round(rho, 4), "ci95": [round(lo, 4), round(hi, 4)],
            "log_trend": {"a": round(a, 6), "b": round(b, 6)},
            "power_trend": {"c": round(float(np.exp(ln_c)), 6), "k": round(k, 6)}}


def _collision_free(planner, setup, triples, progress: bool) -> np.ndarray:
    """(n,) whether the assembled hand of each triple is clear of the object and the table."""
    from tqdm import tqdm

    R, p = setup.palm.R_OH, setup.palm.p_OH
    q = [setup.access[f].q for f in GRASP_FINGERS]
    ok = np.zeros(len(triples), bool)
    for k, t in enumerate(tqdm(triples, desc="hand collision", unit="grasp", disable=not progress, leave=False)):
        c = planner.checker.check(R, p, hand_q_from_fingers(np.concatenate([q[i][t[i]] for i in range(3)])))
        ok[k] = c["object_clear"] and c["table_clear"]
    return ok


def _properties(planner, setup, triples, progress: bool) -> tuple[np.ndarray, np.ndarray]:
    from tqdm import tqdm

    jtr, vtr = np.zeros(len(triples)), np.zeros(len(triples))
    for k, t in enumerate(tqdm(triples, desc="JTR and vtr(G_h)", unit="grasp", disable=not progress, leave=False)):
        props = planner.properties(setup, t)
        jtr[k], vtr[k] = props["JTR"], props["vtr_Gh"]
    return jtr, vtr


def _search(planner, setup, best: float, starts: int, seed: int) -> dict:
    """The direct search from the deterministic and from ``starts`` seeded preliminary grasps."""
    rng = np.random.default_rng(seed)
    runs = []
    for k in range(starts + 1):
        start = planner.preliminary(setup, None if k == 0 else rng)
        e0, t0 = planner.evaluations, time.perf_counter()
        triple, values, its = planner.direct_search(setup, start)
        fc = bool(values["force_closure"][0])
        runs.append({"start": start.tolist(), "end": triple.tolist(), "force_closure": fc,
                     "eta_g": float(values["eta_g"][0]) if fc else 0.0, "iterations": int(its),
                     "evaluations": int(planner.evaluations - e0), "seconds": time.perf_counter() - t0})
    share = [r["eta_g"] / best for r in runs]
    first = runs[0]
    return {"exhaustive_best_eta_g": round(best, 6), "preliminary": first | {"share_of_best": round(share[0], 4)},
            "seeded_starts": starts, "seeded_share_median": round(float(np.median(share[1:])), 4) if starts else None,
            "seeded_share_min": round(float(np.min(share[1:])), 4) if starts else None,
            "seeded_evaluations_median": float(np.median([r["evaluations"] for r in runs[1:]])) if starts else None,
            "multistart_share": round(float(max(share)), 4),
            "multistart_evaluations": int(sum(r["evaluations"] for r in runs)),
            "runs": runs}


def run_study(planner, *, palm_pose_index: int = 0, starts: int = 10, seed: int = 0,
              progress: bool = True) -> StudyResult:
    """The study (module doc) with a :class:`~drake_grasp.synthesis.criteria_planner.CriteriaPlanner`."""
    if planner.failure is not None:
        raise InvalidInputError(f"the criteria planner cannot plan on {planner.object.name}: {planner.failure}")
    if not 0 <= palm_pose_index < len(planner.palm_poses):
        raise InvalidInputError(f"palm pose index must be in 0..{len(planner.palm_poses) - 1} "
                                f"(the object's {len(planner.palm_poses)} clear palm poses); got {palm_pose_index}")
    t0 = time.perf_counter()
    setup = planner.setup(palm_pose_index)
    if min(setup.sizes) == 0:
        raise InvalidInputError(f"at palm pose {palm_pose_index} a finger reaches no grid point "
                                f"(accessible {dict(zip(GRASP_FINGERS, setup.sizes))}); choose another")
    e0, t_enum = planner.evaluations, time.perf_counter()
    triples, values = planner.exhaustive(setup)
    exhaustive = {"evaluations": int(planner.evaluations - e0)}
    compatible = len(triples)
    fc = values["force_closure"]
    keep = fc.copy()
    keep[fc] = _collision_free(planner, setup, triples[fc], progress)
    exhaustive["seconds"] = time.perf_counter() - t_enum
    kept = {k: v[keep] for k, v in values.items() if k in ("eta_ftr", "eta_vtr", "GQ", "eta_g")}
    kept["JTR"], kept["vtr_Gh"] = _properties(planner, setup, triples[keep], progress)
    # the search's space is every compatible force-closure triple (it does not run the whole-hand check)
    best = float(values["eta_g"][fc].max()) if fc.any() else float("nan")
    search = _search(planner, setup, best, starts, seed) if fc.any() else {}
    if search:
        search["exhaustive"] = exhaustive | {"seconds": round(exhaustive["seconds"], 3)}
        search["evaluation_ratio"] = round(exhaustive["evaluations"] / max(1, search["preliminary"]["evaluations"]), 1)
    trends = {"fig3_JTR_vs_eta_ftr_GQ": _trend(kept["eta_ftr"] * kept["GQ"], kept["JTR"]),
              "fig4_vtr_Gh_vs_eta_vtr": _trend(kept["eta_vtr"], kept["vtr_Gh"])}
    return StudyResult(planner.object.name, palm_pose_index, setup.sizes, len(planner.grid),
                       int(np.prod(setup.sizes)), compatible, int(fc.sum()), triples[keep], kept, trends, search,
                       time.perf_counter() - t0)


def plot_study(result: StudyResult, folder) -> list:
    """Figs. 3 and 4 as PNGs in ``folder``: criteria_fig3.png, criteria_fig4.png."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from drake_grasp.experiments.plots import save_figure

    v = result.values
    figures = (("criteria_fig3.png", v["eta_ftr"] * v["GQ"], v["JTR"], "fig3_JTR_vs_eta_ftr_GQ",
                r"$\eta_{ftr}\cdot GQ$", "JTR", "Joint torque ratio vs force transmission"),
               ("criteria_fig4.png", v["eta_vtr"], v["vtr_Gh"], "fig4_vtr_Gh_vs_eta_vtr",
                r"$\eta_{vtr}$", r"vtr($G_h$)", "Grasp-matrix velocity transmission"))
    paths = []
    for name, x, y, key, xlabel, ylabel, title in figures:
        t = result.trends[key]
        fig, ax = plt.subplots(figsize=(4.8, 3.6))
        ok = np.isfinite(x) & np.isfinite(y) & (x > 0)
        ax.scatter(x[ok], y[ok], s=4, alpha=0.4, color="tab:blue", linewidths=0)
        ax.set_xscale("log")  # the paper's logarithmic trend is a straight line
        log_y = key.startswith("fig3")  # JTR spans four decades (near-zero GQ needs huge internal forces)
        if log_y:
            ax.set_yscale("log")
        if ok.sum() >= 2 and np.isfinite(t["log_trend"]["b"]):
            xs = np.geomspace(x[ok].min(), x[ok].max(), 200)
            ys = t["log_trend"]["a"] + t["log_trend"]["b"] * np.log(xs)
            shown = ys > 0 if log_y else np.ones(len(xs), bool)
            ax.plot(xs[shown], ys[shown], color="tab:red",
                    label=f"logarithmic: {t['log_trend']['a']:.3g} + {t['log_trend']['b']:.3g} ln x")
            if log_y and np.isfinite(t["power_trend"]["k"]):
                ax.plot(xs, t["power_trend"]["c"] * xs ** t["power_trend"]["k"], color="tab:green", ls="--",
                        label=f"power: {t['power_trend']['c']:.3g} x^{t['power_trend']['k']:.3g}")
            ax.legend(loc="best", fontsize=8)
        lo, hi = t["ci95"]
        ax.set(xlabel=xlabel, ylabel=ylabel,
               title=f"{title}\n{result.object_name}, n = {t['n']}, Spearman ρ = {t['spearman_rho']:.2f} "
                     f"[{lo:.2f}, {hi:.2f}]")
        ax.title.set_fontsize(9)
        paths.append(save_figure(fig, Path(folder) / name))
    return paths
