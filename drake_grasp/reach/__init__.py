"""Reach phase: evidential object recognition and the attractor/repeller Newton field.

Data flow: partial views (:func:`observe`) → shape features → evidential k-NN belief
functions (:class:`EvidentialClassifier`, combined online with Dempster's rule) →
minimum-entropy class and class entropies (:func:`disambiguate`) → entropies set the
strengths of attractors (target) and repellers (obstacle sets) in :class:`ReachField`,
whose :meth:`ReachField.step` gives the next desired palm position.

Drake systems (import from their modules): :mod:`~drake_grasp.reach.system`
(``ReachFieldController``), :mod:`~drake_grasp.reach.perception` (``ReachPerception``),
:mod:`~drake_grasp.reach.diff_ik` (``PalmDiffIK``, with the collision dampers of
:mod:`~drake_grasp.reach.clearance`), :mod:`~drake_grasp.reach.monitor`
(``ClearanceMonitor``, ``BodyPoseSelector``); scenes in :mod:`~drake_grasp.reach.scene`.
"""

from drake_grasp.reach.classifier import (
    EvidentialClassifier,
    default_classifier,
    evaluate_accuracy,
    evaluate_catalog,
)
from drake_grasp.reach.evidence import (
    BeliefFunction,
    Disambiguation,
    TotalConflictError,
    class_entropy,
    combine_all,
    conflict,
    default_shares,
    dempster_combine,
    disambiguate,
    discount,
)
from drake_grasp.reach.field import (
    ENTROPY_FLOOR,
    PAPER_ATTRACTORS,
    PAPER_REPELLERS,
    PAPER_SETTINGS,
    FieldResult,
    FieldStatus,
    ReachField,
    gains_from_entropies,
    reach_path_2d,
)
from drake_grasp.reach.palm_field import Reach3DResult, pregrasp_point, reach_path_3d
from drake_grasp.reach.prototypes import CLASSES, OBJECT_CLASSES, catalog_mesh, prototype_mesh
from drake_grasp.reach.scene import ReachScene, SceneObject, load_scene
from drake_grasp.reach.sensing import (
    FEATURE_NAMES,
    Observation,
    SensorModel,
    observe,
    random_viewpoint,
    shape_features,
)
from drake_grasp.reach.targets import ReachTargets, repeller_points, targets_from_beliefs

__all__ = [
    "CLASSES",
    "ENTROPY_FLOOR",
    "FEATURE_NAMES",
    "OBJECT_CLASSES",
    "PAPER_ATTRACTORS",
    "PAPER_REPELLERS",
    "PAPER_SETTINGS",
    "BeliefFunction",
    "Disambiguation",
    "EvidentialClassifier",
    "FieldResult",
    "FieldStatus",
    "Observation",
    "Reach3DResult",
    "ReachField",
    "ReachScene",
    "ReachTargets",
    "SceneObject",
    "SensorModel",
    "TotalConflictError",
    "catalog_mesh",
    "class_entropy",
    "combine_all",
    "conflict",
    "default_classifier",
    "default_shares",
    "dempster_combine",
    "disambiguate",
    "discount",
    "evaluate_accuracy",
    "evaluate_catalog",
    "gains_from_entropies",
    "load_scene",
    "observe",
    "pregrasp_point",
    "prototype_mesh",
    "random_viewpoint",
    "reach_path_2d",
    "reach_path_3d",
    "repeller_points",
    "shape_features",
    "targets_from_beliefs",
]
