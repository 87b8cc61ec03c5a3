"""The record of one synthesis trial (the ``synthesize`` command's JSON line) and grasp diversity.

Keys defined once (docs/criteria.md, "The trial record"):

* ``success`` / ``reason``: planning only — the planner returned a force-closure, collision-free,
  reachable grasp ("ok"), or why not.
* ``held``: with a simulation, the object was held after the lift in every simulation of the
  trial (one per friction coefficient); None without one.
* ``stable``: with a simulation, the six-direction test passed (under 2 cm) in every simulation;
  None without one (nothing was tested).
* ``passed``: the trial's verdict, ``success`` and (when simulated) ``stable``. The command exits 0
  when at least one trial passed, 1 otherwise.

The planner and its checks are :mod:`drake_grasp.synthesis.planning` (HFTS) and
:mod:`drake_grasp.synthesis.criteria_planner`; executing a grasp in the station is
:mod:`drake_grasp.experiments.grasp_execution`.
"""

from __future__ import annotations

import numpy as np

from drake_grasp.synthesis.hfts_planner import SynthesisResult

__all__ = ["distinct_share", "result_record", "same_grasp"]

SAME_GRASP_RADIUS = 0.01  # m: two grasps are the same when every contact is within this distance


def result_record(result: SynthesisResult, runs: int, elapsed: float, sims=None) -> dict:
    """One JSON record per trial (module doc). ``sims``: the
    :func:`~drake_grasp.experiments.grasp_execution.execute_grasp` results of this grasp (a list,
    e.g. one per friction coefficient, or one dict), or None when it was not simulated."""
    rec = result.to_json()
    planned = bool(result.success and result.grasp is not None and result.grasp.quality > 0)
    rec |= {"runs": runs, "time_s": round(elapsed, 5), "success": planned, "held": None, "stable": None}
    if sims is not None:
        sims = [sims] if isinstance(sims, dict) else list(sims)
        rec["simulation"] = [{k: v for k, v in sim.items() if not k.startswith("_")} for sim in sims]
        rec["held"] = bool(sims) and all(bool(sim.get("held")) for sim in sims)
        rec["stable"] = bool(sims) and all(bool(sim.get("stable_2cm")) for sim in sims)
    rec["passed"] = planned and rec["stable"] is not False  # not simulated: planning decides
    return rec


def same_grasp(a, b, radius: float = SAME_GRASP_RADIUS) -> bool:
    """Whether two grasps' contacts (3, 3) (m, finger order) are all within ``radius``."""
    return bool(np.all(np.linalg.norm(np.asarray(a, float) - np.asarray(b, float), axis=1) <= radius))


def distinct_share(contacts: list, radius: float = SAME_GRASP_RADIUS) -> float | None:
    """The share of distinct grasps among ``contacts`` (a list of (3, 3)): each grasp that is not the
    same as an earlier distinct one counts; None for an empty list."""
    kept: list = []
    for c in contacts:
        if not any(same_grasp(c, k, radius) for k in kept):
            kept.append(c)
    return len(kept) / len(contacts) if contacts else None
