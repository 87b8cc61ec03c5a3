"""Recognition during the reach: views from the hand, online evidence, the field's targets.

:class:`ReachPerception` stands in for a hand-mounted depth camera at the palm point:
every ``view_period`` seconds it takes one simulated view of every object on the table
(:func:`~drake_grasp.reach.sensing.observe`, noise and occlusion growing with the
distance from the palm), classifies it with the evidential classifier, combines it into
that object's belief (Dempster's rule, each view discounted by ``reliability`` so that
views keep being informative instead of locking the belief), and publishes the
:class:`~drake_grasp.reach.targets.ReachTargets` of the recognised scene. As the hand
approaches, views get cleaner, entropies fall and labels may change: the controller
rebuilds its field when they do.

Randomness: view ``k`` of object ``i`` draws from ``numpy.random.default_rng([seed, k,
i])``, so a run is reproducible bit for bit whatever the step sizes.
"""

from __future__ import annotations

import dataclasses as dc

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.systems.framework import LeafSystem

from drake_grasp.errors import InvalidInputError
from drake_grasp.reach.evidence import BeliefFunction, TotalConflictError, dempster_combine, disambiguate, discount
from drake_grasp.reach.sensing import observe
from drake_grasp.reach.targets import ReachTargets, repeller_points, targets_from_beliefs


@dc.dataclass(frozen=True)
class SceneItem:
    """An object the camera can see: its name, mesh (object frame, m) and pose X_WO (4x4)."""

    name: str
    mesh: object  # trimesh.Trimesh
    X_WO: np.ndarray
    catalog_class: str = "?"


@dc.dataclass(frozen=True)
class _PerceptionState:
    beliefs: tuple  # BeliefFunction | None per item (target first)
    targets: ReachTargets
    history: tuple  # one dict per round of views
    views: int  # rounds taken


class ReachPerception(LeafSystem):
    """Belief functions of the scene's objects from views at the palm, and the field's targets.

    Ports (in declaration order):
        input ``palm_pose_measured`` (abstract RigidTransform): X_WH (m).
        output ``reach_targets`` (abstract ReachTargets).
        output ``classification_history`` (abstract tuple of dicts): per round of views,
            time (s) and per object its label, class entropy and camera distance (m).

    Args:
        classifier: an :class:`~drake_grasp.reach.classifier.EvidentialClassifier`, or
            None for no classification (catalog classes, all entropies 1).
        items: the target first, then the obstacles.
        pregrasp_position, pregrasp_rotation: as in ReachTargets.
        p_HC: the palm point (camera position) in the hand frame (m).
        view_period: time between rounds of views (s, > 0).
    """

    def __init__(
        self,
        classifier,
        items,
        pregrasp_position,
        pregrasp_rotation,
        *,
        p_HC,
        view_period: float = 0.5,
        seed: int = 0,
        reliability: float = 0.8,
    ):
        super().__init__()
        if len(items) < 2:
            raise InvalidInputError("ReachPerception needs the target and at least one obstacle")
        if not (np.isfinite(view_period) and view_period > 0):
            raise InvalidInputError(f"view_period must be > 0 s, got {view_period}")
        self._clf = classifier
        self._items = tuple(items)
        self._pre = (np.asarray(pregrasp_position, float), np.asarray(pregrasp_rotation, float))
        self._p_HC = np.asarray(p_HC, float)
        self._seed, self._reliability = int(seed), float(reliability)
        self._points = [repeller_points(it.mesh.bounds, it.X_WO) for it in self._items[1:]]
        self._centres = [it.X_WO[:3, :3] @ it.mesh.bounds.mean(axis=0) + it.X_WO[:3, 3] for it in self._items]
        initial = _PerceptionState((None,) * len(self._items), self._targets((None,) * len(self._items)), (), 0)
        self._pose_in = self.DeclareAbstractInputPort("palm_pose_measured", AbstractValue.Make(RigidTransform()))
        self._state = self.DeclareAbstractState(AbstractValue.Make(initial))
        if classifier is not None:
            self.DeclareInitializationUnrestrictedUpdateEvent(self._look)
            self.DeclarePeriodicUnrestrictedUpdateEvent(view_period, view_period, self._look)
        only_state = {self.abstract_state_ticket(self._state)}
        self.DeclareAbstractOutputPort(
            "reach_targets",
            lambda: AbstractValue.Make(initial.targets),
            lambda c, o: o.set_value(self._get(c).targets),
            only_state,
        )
        self.DeclareAbstractOutputPort(
            "classification_history",
            lambda: AbstractValue.Make(()),
            lambda c, o: o.set_value(self._get(c).history),
            only_state,
        )

    def _get(self, context) -> _PerceptionState:
        return context.get_abstract_state(self._state).get_value()

    def _targets(self, beliefs) -> ReachTargets:
        return targets_from_beliefs(
            *self._pre, beliefs[0], self._points, beliefs[1:], [it.catalog_class for it in self._items[1:]]
        )

    def _look(self, context, state) -> None:
        s = self._get(context)
        X_WH = self._pose_in.Eval(context)
        camera = X_WH.multiply(self._p_HC)
        if not np.all(np.isfinite(camera)):
            raise InvalidInputError(f"ReachPerception input 'palm_pose_measured' holds NaN (t = {context.get_time():.3f} s)")
        beliefs, record = list(s.beliefs), []
        for i, (item, centre) in enumerate(zip(self._items, self._centres)):
            rng = np.random.default_rng([self._seed, s.views, i])
            offset = camera - centre
            distance = float(np.linalg.norm(offset))
            entry = {"object": item.name, "role": "target" if i == 0 else "obstacle", "distance_m": round(distance, 4)}
            try:
                obs = observe(item.mesh, item.X_WO[:3, :3].T @ offset, distance, rng)
                view = discount(self._clf.classify(obs), self._reliability)
                beliefs[i] = view if beliefs[i] is None else _combine(beliefs[i], view)
            except InvalidInputError:  # too few points visible from here: no evidence this round
                entry["skipped"] = True
            if beliefs[i] is not None:
                d = disambiguate(beliefs[i])
                entry.update(label=d.label, entropy=round(float(d.entropies[d.label]), 4))
            record.append(entry)
        history = (*s.history, {"t": round(context.get_time(), 4), "objects": record})
        beliefs = tuple(beliefs)
        new = _PerceptionState(beliefs, self._targets(beliefs), history, s.views + 1)
        state.get_mutable_abstract_state(self._state).set_value(new)


def _combine(old: BeliefFunction, view: BeliefFunction) -> BeliefFunction:
    try:
        return dempster_combine(old, view)
    except TotalConflictError:  # the new view contradicts everything so far: start over from it
        return view
