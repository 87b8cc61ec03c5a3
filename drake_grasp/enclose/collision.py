"""Inter-finger collision check of planned hand paths with Drake's geometry queries.

A hand-only ``MultibodyPlant`` + ``SceneGraph`` (``models/allegro_right/allegro_right.sdf``,
``hand_root`` welded at the world origin, so the world frame is the hand frame H) is built
once; :meth:`FingerCollisionChecker.clearance` sets the 16 hand joints and asks
``QueryObject.ComputeSignedDistancePairwiseClosestPoints`` for every pair of collision
geometries closer than ``max_distance``, keeping the pairs whose bodies belong to
different fingers (``link_0..3`` index, ``4..7`` middle, ``8..11`` ring, ``12..15`` thumb).
The palm and the finger-to-palm pairs are not inter-finger and are left out.

This replaces the capsule model of :func:`~.master_slave.finger_clearance` with the
simulated hand's own boxes and tip spheres.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from drake_grasp.enclose.allegro_kinematics import FINGER_NAMES
from drake_grasp.errors import InvalidInputError


def finger_of_body(name: str) -> str | None:
    """``index``/``middle``/``ring``/``thumb`` for an Allegro link name ``link_k``, else None."""
    if not name.startswith("link_"):
        return None
    try:
        k = int(name[5:])
    except ValueError:
        return None
    return FINGER_NAMES[k // 4] if 0 <= k < 16 else None


@dataclass(frozen=True)
class Clearance:
    """Smallest inter-finger signed distance (m; negative = penetration) and where.

    ``pair`` names the two bodies; ``index`` is the configuration's position in the
    checked path (0 for a single configuration). ``distance`` is ``inf`` when no pair is
    within ``max_distance``.
    """

    distance: float
    pair: tuple[str, str] | None
    index: int = 0

    def collides(self, margin: float = 0.0) -> bool:
        return self.distance < margin


class FingerCollisionChecker:
    """Inter-finger signed distances of the Allegro hand (local model set).

    Args:
        max_distance: pairs farther apart than this (m) are not reported.
    """

    def __init__(self, max_distance: float = 0.02):
        from pydrake.multibody.parsing import Parser
        from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
        from pydrake.systems.framework import DiagramBuilder

        from drake_grasp.paths import models_dir

        if not max_distance > 0:
            raise InvalidInputError(f"max_distance must be > 0 m, got {max_distance!r}")
        self.max_distance = float(max_distance)
        builder = DiagramBuilder()
        self.plant, self.scene_graph = AddMultibodyPlantSceneGraph(builder, 0.0)
        instance = Parser(self.plant).AddModels(str(models_dir() / "allegro_right" / "allegro_right.sdf"))[0]
        self.plant.WeldFrames(self.plant.world_frame(), self.plant.GetFrameByName("hand_root", instance))
        self.plant.Finalize()
        self.diagram = builder.Build()
        self.context = self.diagram.CreateDefaultContext()
        self._plant_ctx = self.plant.GetMyContextFromRoot(self.context)
        self._sg_ctx = self.scene_graph.GetMyContextFromRoot(self.context)
        inspector = self.scene_graph.model_inspector()
        self._finger = {}
        for gid in inspector.GetAllGeometryIds():
            body = self.plant.GetBodyFromFrameId(inspector.GetFrameId(gid))
            self._finger[gid] = (finger_of_body(body.name()), body.name())
        if self.plant.num_positions() != 16:
            raise RuntimeError(f"expected 16 hand joints, the model has {self.plant.num_positions()}")

    def clearance(self, hand_q) -> Clearance:
        """Smallest signed distance between geometries of different fingers at ``hand_q`` (rad)."""
        q = np.asarray(hand_q, dtype=float)
        if q.shape != (16,) or not np.isfinite(q).all():
            raise InvalidInputError(f"hand configuration must be 16 finite joint angles (rad), got {hand_q!r}")
        self.plant.SetPositions(self._plant_ctx, q)
        query = self.scene_graph.get_query_output_port().Eval(self._sg_ctx)
        best, pair = np.inf, None
        for d in query.ComputeSignedDistancePairwiseClosestPoints(self.max_distance):
            (fa, na), (fb, nb) = self._finger[d.id_A], self._finger[d.id_B]
            if fa is None or fb is None or fa == fb:
                continue
            if d.distance < best:
                best, pair = float(d.distance), (na, nb)
        return Clearance(best, pair)

    def path_clearance(self, hand_qs, substeps: int = 1) -> Clearance:
        """The smallest :meth:`clearance` over a path (K x 16), with ``substeps - 1``
        joint-linear points between consecutive configurations."""
        qs = np.asarray(hand_qs, dtype=float)
        worst = Clearance(np.inf, None, 0)
        for k in range(len(qs)):
            for s in range(substeps if k < len(qs) - 1 else 1):
                w = s / substeps
                q = qs[k] if w == 0 else (1 - w) * qs[k] + w * qs[k + 1]
                c = self.clearance(q)
                if c.distance < worst.distance:
                    worst = Clearance(c.distance, c.pair, k)
        return worst


def plan_avoiding_collisions(kind, hand_q, contact, checker: FingerCollisionChecker, *, margin: float = 0.0,
                             step: float = 0.003, max_offset: float = 0.012, stride: int = 4, **plan_kwargs):
    """:func:`~.hand_plan.plan_enclose`, with a slave steered clear where the path collides.

    Where the Drake check finds two fingers closer than ``margin`` on the planned path and
    one of them is a slave, that slave's coupled targets are offset by ``step`` (m) away
    from the other finger (the direction between their fingertips at the worst
    configuration, blended in over the first half of the path, see
    :func:`~.hand_plan.offset_weight`), and the plan is made again — up to ``max_offset``
    in all. The master's path is never changed, so its contact and arrival are not.

    Returns:
        ``(plan, clearance, note)``: the last plan, its :class:`Clearance` over every
        ``stride``-th sample, and what was adjusted (empty if nothing was). The plan still
        collides if ``clearance.collides(margin)``: a master/idle-finger pair, or no
        offset up to ``max_offset`` clears it.
    """
    from drake_grasp.enclose.allegro_kinematics import fingertip_position
    from drake_grasp.enclose.hand_plan import FINGER_SLICES, SLAVES, plan_enclose, preshape_name

    kind = preshape_name(kind)
    if not (step > 0 and max_offset >= step):
        raise InvalidInputError(f"need 0 < step <= max_offset (m), got {step}, {max_offset}")
    plan = plan_enclose(kind, hand_q, contact, **plan_kwargs)
    if not plan.converged:
        return plan, Clearance(np.inf, None), ""
    clear = checker.path_clearance(plan.trajectory.positions[::stride])
    offsets: dict[str, np.ndarray] = {}
    while clear.collides(margin):
        pair = [finger_of_body(b) for b in clear.pair]
        movable = [f for f in pair if f in SLAVES[kind]]
        if not movable:
            break
        name = movable[-1]
        other = pair[1] if pair[0] == name else pair[0]
        q = plan.trajectory.positions[clear.index * stride]
        d = fingertip_position(name, q[FINGER_SLICES[name]]) - fingertip_position(other, q[FINGER_SLICES[other]])
        if not np.linalg.norm(d) > 0:
            break
        new = offsets.get(name, np.zeros(3)) + step * d / np.linalg.norm(d)
        if np.linalg.norm(new) > max_offset + 1e-12:
            break
        offsets[name] = new
        candidate = plan_enclose(kind, hand_q, contact, slave_offsets=offsets, **plan_kwargs)
        if not candidate.converged:
            break
        plan, clear = candidate, checker.path_clearance(candidate.trajectory.positions[::stride])
    note = "; ".join(f"{n} offset {1e3 * np.linalg.norm(d):.0f} mm" for n, d in offsets.items())
    return plan, clear, note
