"""The baseline of the HFTS benchmark: uniform random contact triples, no hierarchy.

Same objective (Q from the same epsilon, R from the same reachability table, the same
hard constraints), same realisation and checks as :class:`HFTSPlanner`; only the search
differs: each descent draws ``evaluations`` random triples of distinct fingertip units
(level 0), in batches of ``proposals``, and realises the best ones (with the same
``restarts``). By default a descent evaluates as many triples as a full HFTS descent
can (children, iterations per level x proposals), so the two are compared at equal
evaluation budgets; the benchmark also compares them in wall time.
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
        out._screen = copy.copy(planner._screen)
        out._screen.reset_counts()
        out.rejections = {}
        out.evaluations_per_run = evaluations_per_run
        return out

    def _search(self, rng: np.random.Generator) -> tuple[dict, int, int]:
        s = self.settings
        n_units = self.hierarchy.num_units
        first = max(self.graph.num_levels - 2, 0)
        budget = self.evaluations_per_run or sum(
            1 + s.max_iter * (s.fine_iter_factor if level <= s.screen_levels else 1) * s.proposals + (s.child_samples if level < first else 0)
            for level in range(first + 1))
        bottom: dict[HFTSNode, np.ndarray] = {}
        evaluations = iterations = 0
        while evaluations < budget:
            batch = [HFTSNode(0, tuple(int(j) for j in rng.choice(n_units, 3, replace=False)))
                     for _ in range(min(s.proposals, budget - evaluations))]
            bottom.update(zip(batch, self.evaluate(batch)))
            evaluations += len(batch)
            iterations += 1
        return bottom, iterations, evaluations
