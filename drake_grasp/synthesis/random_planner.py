"""The baseline of the HFTS benchmark: uniform random contact triples, no hierarchy.

Same objective (Q from the same epsilon, R from the same reachability table, the same
hard constraints), same realisation and checks as :class:`HFTSPlanner`; only the search
differs: each run draws ``evaluations`` random triples of distinct fingertip units
(level 0), in batches of ``proposals``, and realises the best ones. By default a run
evaluates as many triples as a full HFTS run does (levels x max_iter x proposals), so
the two are compared at equal evaluation budgets.
"""

from __future__ import annotations

import copy

import numpy as np

from drake_grasp.synthesis.hfts_graph import HFTSNode
from drake_grasp.synthesis.hfts_planner import HFTSPlanner

__all__ = ["RandomContactPlanner"]


class RandomContactPlanner(HFTSPlanner):
    """An :class:`HFTSPlanner` whose search is uniform random sampling of unit triples."""

    evaluations_per_run: int | None = None

    @classmethod
    def like(cls, planner: HFTSPlanner, evaluations_per_run: int | None = None) -> RandomContactPlanner:
        """A baseline sharing ``planner``'s fingertip space, table, graph and checker."""
        out = copy.copy(planner)
        out.__class__ = cls
        out._cache = {}
        out.evaluations_per_run = evaluations_per_run
        return out

    def _search(self, rng: np.random.Generator) -> tuple[dict, int, int]:
        s = self.settings
        n_units = self.hierarchy.num_units
        budget = self.evaluations_per_run or max(self.graph.num_levels - 1, 1) * s.max_iter * s.proposals
        bottom: dict[HFTSNode, np.ndarray] = {}
        evaluations = iterations = 0
        while evaluations < budget:
            batch = [HFTSNode(0, tuple(int(j) for j in rng.choice(n_units, 3, replace=False)))
                     for _ in range(min(s.proposals, budget - evaluations))]
            bottom.update(zip(batch, self.evaluate(batch)))
            evaluations += len(batch)
            iterations += 1
        return bottom, iterations, evaluations
