"""The record of one synthesis trial (the ``synthesize`` command's JSON line).

The planner and its checks are :mod:`drake_grasp.synthesis.planning`; executing a grasp in
the station is :mod:`drake_grasp.experiments.grasp_execution`.
"""

from __future__ import annotations

from drake_grasp.synthesis.hfts_planner import SynthesisResult


def result_record(result: SynthesisResult, runs: int, elapsed: float, sims=None) -> dict:
    """One JSON record per trial (the CLI's output). ``sims``: the
    :func:`~drake_grasp.experiments.grasp_execution.execute_grasp` results of this grasp (a
    list, e.g. one per friction coefficient, or one dict); with them, ``stable`` also needs
    the six-direction test passed (2 cm) in every one."""
    rec = result.to_json()
    rec |= {"runs": runs, "time_s": round(elapsed, 5), "stable": bool(result.success and result.grasp.quality > 0)}
    if sims is not None:
        sims = [sims] if isinstance(sims, dict) else list(sims)
        rec["simulation"] = [{k: v for k, v in sim.items() if not k.startswith("_")} for sim in sims]
        rec["stable"] = rec["stable"] and all(bool(sim.get("stable_2cm")) for sim in sims)
    return rec
