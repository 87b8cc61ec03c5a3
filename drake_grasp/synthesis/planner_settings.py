"""Parameters of Alg. 1 (:mod:`drake_grasp.synthesis.hfts_planner`) and of its realisation step
(:mod:`drake_grasp.synthesis.realise`), with their validation."""

from __future__ import annotations

import dataclasses
import math

from drake_grasp.errors import InvalidInputError

__all__ = ["PlannerSettings"]


@dataclasses.dataclass
class PlannerSettings:
    """Parameters of Alg. 1 and of the realisation step (SI units)."""

    alpha: float = 5.0  # 1/m, weight of R in θ (Eq. 15)
    zeta: float = 0.005  # randomness of Eq. 16 (units of θ)
    max_iter: int = 2  # iterations per level (maxIter)
    fine_iter_factor: int = 1  # the screened levels (<= screen_levels) get this many times max_iter
    proposals: int = 32  # neighbours evaluated per iteration (one batched call)
    stop_theta: float | None = None  # stopCondition: θ >= this ends a level; None: never
    mu: float = 0.5  # friction for Q (planning; the simulation uses its own)
    num_edges: int = 8
    # rad: node Q of triples with two parallel normals (box faces: C singular, the facet
    # enumeration does not apply) from normals tilted by this much, not qhull (0: qhull, exact)
    quality_tilt: float = 1e-4
    max_residual: float = 0.02  # m, largest R worth realising
    max_position_error: float = 0.0015  # m, fingertip centre error after refinement
    max_pad_angle: float = 0.8  # rad, pad vs −n after refinement
    realize_attempts: int = 4  # level-0 contact triples tried per descent
    diversity: float = 0.01  # m, skip triples with every contact this close to a failed triple's
    child_samples: int = 64  # children evaluated when descending a level (all when there are <= this many); the best is taken
    # Start nodes kept at least: the best by w θ when fewer are feasible (e.g. 16 for objects with 1–2
    # feasible top triples, so that restarts do not all begin at one node). 0: feasible ones only (benchmarked).
    min_starts: int = 16
    # When the starts are the min_starts best (fewer feasible; every object here): each descent starts
    # uniformly at one of the start_window best not yet used in the run (<= 0: any of them). The
    # start's rank predicts its descents' success (rivella T_p = 10: 14 of 19 descents from the best
    # start realised a grasp, 0 of 9 from the 12th; docs/synthesis.md).
    start_window: int = 4
    start_without_replacement: bool = True  # a run does not begin two descents at one start node
    restarts: int = 12  # further descents from new top-level nodes when a descent realises nothing
    abandon: bool = True  # end a descent whose climb on a screened level ends infeasible (then restart)
    # ... or ends not force closure on a level <= this (-1: never): below level 2 the climb almost
    # never recovers closure (rivella T_p = 10: 0 of 76 such descents found a level-0 candidate).
    abandon_unstable_below: int = 2
    # The level-0 climb goes on past max_iter, up to this many iterations, while it has no
    # candidate (Q > 0, R <= max_residual): a few more neighbours cost far less than a new descent.
    bottom_max_iter: int = 6
    # No climb on a level where at least this fraction of the hierarchy nodes has a single child
    # (level 1 of our trees: 89-98 % of its nodes are one unit, the level repeats level 0); > 1: off.
    chain_level_fraction: float = 0.8
    enough_candidates: int | None = 16  # level-0 climb ends once this many screened, Q > 0 nodes are seen
    # Pad, collision and residual screens on levels <= this. On every level by default: with
    # the coarse levels screened less strictly, the start nodes' children were all infeasible.
    screen_levels: int = 99
    screen_pad_angle: float = 0.8  # rad, worst pad vs −n at the Kabsch pose
    screen_depth: float = 0.002  # m, deepest palm probe point inside the object at the Kabsch pose
    link_clearance: float = 0.008  # m, finger-link centre lines keep this off the object (half a link section)
    lookup_eps: float = 1.0  # approximate KD search in the hill climbing (exact for realisation)
    lookup_k: int = 8  # nearest table entries in the climb's lookup (the most adaptable near-equal one is taken)
    table_alternatives: int = 2  # table configurations per triple that may fail realisation
    # Arm checks per triple: 1 + arm_alternatives (a configuration that realises but fails the arm
    # check does not count against table_alternatives; 0: stop at the first arm failure). jug
    # T_p = 10: after an arm failure the third configuration passed in 14 of 15 cases.
    arm_alternatives: int = 2
    max_finger_overlap: float = 0.001  # m, deepest finger-vs-finger penetration accepted (with a finger check)
    approach_distance: float = 0.08  # m, pre-grasp stand-off along the palm normal x_H
    open_distance: float = 0.025  # m, fingertips retreat along n in the opened hand
    squeeze_distance: float = 0.015  # m, close targets this far past contact, along −n
    table_clearance: float = 0.01  # m, palm/mount/wrist boxes above the table at the grasp pose
    max_approach_up: float = 0.5  # largest z component of the palm normal x_H (sin 30°)
    # Preferred approach (unit vector in O, e.g. from the arm base towards the object) and the
    # largest angle (rad) between it and the palm normal; None: any direction.
    approach_direction: tuple | None = None
    max_approach_angle: float = 1.4
    # Keep node values (screens, R, Q) across runs. False: every run starts from the per-object
    # offline values only (the start level), so a run's time does not depend on earlier runs.
    keep_node_values: bool = False

    def validate(self) -> PlannerSettings:
        for name in ("alpha", "zeta", "max_residual", "max_position_error", "approach_distance"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise InvalidInputError(f"planner setting {name} must be finite and > 0; got {value}")
        if int(self.start_window) != self.start_window:
            raise InvalidInputError(f"planner setting start_window must be an integer (<= 0: any start); "
                                    f"got {self.start_window}")
        if int(self.table_alternatives) != self.table_alternatives or self.table_alternatives < 1:
            raise InvalidInputError(f"planner setting table_alternatives must be an integer >= 1; "
                                    f"got {self.table_alternatives}")
        if int(self.arm_alternatives) != self.arm_alternatives or self.arm_alternatives < 0:
            raise InvalidInputError(f"planner setting arm_alternatives must be an integer >= 0; got {self.arm_alternatives}")
        if int(self.restarts) != self.restarts or self.restarts < 0:
            raise InvalidInputError(f"planner setting restarts must be an integer >= 0; got {self.restarts}")
        for name in ("max_iter", "proposals", "realize_attempts"):
            value = getattr(self, name)
            if int(value) != value or value < 1:
                raise InvalidInputError(f"planner setting {name} must be an integer >= 1; got {value}")
        return self
