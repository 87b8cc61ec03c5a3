"""The pipeline's scenario: the reach scene, the phase timing and the adaptation mode.

A :class:`PipelineScenario` is also a YAML schema (``yaml_load_typed``; fields left out
keep their defaults), e.g.::

    scene: {target: {name: bottle1, position: [0.62, 0.0, 0.0]}}
    timing: {hold: 3.0}
    adaptation: gait
    controller: {impedance: {max_stiffness: 800.0}, supervisor: {stiffness_rate: 1200.0}}

The scene is a :class:`~drake_grasp.reach.scene.ReachScene` (target and two to four
welded obstacles; the target is the station's free object and the object grasped).
Times are in s, lengths in m.
"""

# No `from __future__ import annotations`: yaml_load_typed reads the field types.

import dataclasses as dc
import math
from pathlib import Path

from drake_grasp.adaptation.controller_config import ControllerConfig
from drake_grasp.adaptation.supervisor_config import ADAPTATION_MODES
from drake_grasp.errors import InvalidInputError, UnknownNameError
from drake_grasp.reach.scene import ReachScene

GRASPS = ("fingertip", "hfts", "criteria")


@dc.dataclass
class PipelineTiming:
    """Durations and limits of the phases (s).

    Attributes:
        reach_timeout: the reach fails if the palm has not arrived by then.
        arrive_dwell: time within the arrival tolerances before the reach counts as done.
        approach: pre-grasp to grasp pose along the palm normal (minimum jerk).
        approach_settle: still time after the approach before the fingers move.
        enclose: duration ``T`` of the minimum-momentum enclose plan.
        enclose_settle: time after the plan's end before the grip takes over.
        close: the supervisor's position control to contact (for fingers still short).
        grip_settle: time in the impedance hold, on the table, before the lift.
        lift: grasp pose to ``lift_height`` above it (minimum jerk).
        hold: time held in the air; the pipeline succeeds if the object is still held then.
    """

    reach_timeout: float = 6.0
    arrive_dwell: float = 0.2
    approach: float = 1.2
    approach_settle: float = 0.2
    enclose: float = 0.5
    enclose_settle: float = 0.15
    close: float = 0.8
    grip_settle: float = 0.4
    lift: float = 1.0
    hold: float = 2.0

    def validate(self):
        for f in dc.fields(self):
            value = getattr(self, f.name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise InvalidInputError(f"timing.{f.name} must be a finite time > 0 s, got {value!r}")
        return self


@dc.dataclass
class PipelineScenario:
    """Everything one pipeline run needs (SI units).

    Attributes:
        scene: what is on the table and where the arm starts (the target is grasped).
            Its ``duration`` (the ``reach`` command's limit) is not used here:
            ``timing.reach_timeout`` is the pipeline's.
        timing: phase durations.
        grasp: ``fingertip`` (the adaptation module's scripted grasp), ``hfts`` (HFTS
            synthesis for the target) or ``criteria`` (criteria-based synthesis;
            :mod:`drake_grasp.pipeline.grasps`).
        adaptation: the supervisor's mode, ``none``, ``force`` or ``gait``.
        stability_model: use a GMM stability model (False: always "stable").
        stability_model_path: that model's ``.npz`` file ("": the one shipped in
            ``adaptation/data``).
        lift_height: how far the grasp pose is lifted (m).
        drop_height: the object counts as dropped once it has risen less than this
            fraction of ``lift_height`` during the hold.
        turn_threshold_deg: palm turns from the start to the pre-grasp larger than this
            are made by a joint-space move (:mod:`drake_grasp.pipeline.turn`) before the
            field's reach; 180 switches it off.
        tactile_noise: Gaussian noise per electrode (N, seeded by the run's seed; 0: none;
            the adaptation experiments and training grasps use 0.01).
        controller: the adaptation controller's gains, bounds and gait-planner options
            (:class:`~drake_grasp.adaptation.controller_config.ControllerConfig`); its
            supervisor's ``adaptation`` and ``close_duration`` are replaced by ``adaptation``
            and ``timing.close``, its ``close_start`` and ``monitor_start`` by the phases'.
    """

    scene: ReachScene = dc.field(default_factory=ReachScene)
    timing: PipelineTiming = dc.field(default_factory=PipelineTiming)
    grasp: str = "fingertip"
    adaptation: str = "gait"
    stability_model: bool = True
    stability_model_path: str = ""
    lift_height: float = 0.10
    drop_height: float = 0.5
    turn_threshold_deg: float = 90.0
    tactile_noise: float = 0.0
    controller: ControllerConfig = dc.field(default_factory=ControllerConfig)

    def supervisor_config(self):
        """The controller's supervisor constants with this scenario's ``adaptation`` and ``timing.close``."""
        return dc.replace(self.controller.supervisor, close_duration=self.timing.close, adaptation=self.adaptation)

    def validate(self):
        """Raises InvalidInputError naming the bad field; returns self."""
        self.scene.validate()
        self.timing.validate()
        if self.grasp not in GRASPS:
            raise UnknownNameError("grasp", self.grasp, GRASPS)
        if self.adaptation not in ADAPTATION_MODES:
            raise UnknownNameError("adaptation mode", self.adaptation, ADAPTATION_MODES)
        if not (math.isfinite(self.lift_height) and 0.02 <= self.lift_height <= 0.3):
            raise InvalidInputError(f"lift_height must be 0.02-0.3 m, got {self.lift_height}")
        if not (math.isfinite(self.drop_height) and 0 < self.drop_height < 1):
            raise InvalidInputError(f"drop_height must be a fraction in (0, 1), got {self.drop_height}")
        if self.stability_model_path:
            _check_model_file(Path(self.stability_model_path))
        if not (math.isfinite(self.turn_threshold_deg) and 0 <= self.turn_threshold_deg <= 180):
            raise InvalidInputError(f"turn_threshold_deg must be 0-180 deg, got {self.turn_threshold_deg}")
        if not (math.isfinite(self.tactile_noise) and 0 <= self.tactile_noise <= 1):
            raise InvalidInputError(f"tactile_noise must be 0-1 N per electrode, got {self.tactile_noise}")
        try:
            ControllerConfig(impedance=self.controller.impedance, supervisor=self.supervisor_config(),
                             gait_search=self.controller.gait_search).validate()
        except InvalidInputError as exc:
            raise InvalidInputError(f"controller: {exc}") from exc
        return self


_MODEL_ARRAYS = ("weights", "means", "covariances", "feature_mean", "feature_scale", "threshold")


def _check_model_file(path: Path) -> None:
    """A stability model file is an .npz (a zip of .npy arrays) holding the model's arrays."""
    import zipfile

    if not path.is_file():
        raise InvalidInputError(f"stability model {path} does not exist")
    if path.suffix.lower() != ".npz" or not zipfile.is_zipfile(path):
        raise InvalidInputError(f"stability model {path} is not an .npz file; pass one written by "
                                "`drake-grasp train-stability`")
    with zipfile.ZipFile(path) as z:
        names = {n.removesuffix(".npy") for n in z.namelist()}
    missing = [k for k in _MODEL_ARRAYS if k not in names]
    if missing:
        raise InvalidInputError(f"stability model {path} lacks the arrays {', '.join(missing)}: not a file "
                                "written by `drake-grasp train-stability`")


def load_pipeline_scenario(path=None, *, scene=None, object_name: str | None = None) -> PipelineScenario:
    """A validated :class:`PipelineScenario`.

    Args:
        path: a pipeline YAML file (None: the defaults).
        scene: a reach scene YAML file replacing ``scene`` (the ``drake-grasp reach`` format).
        object_name: the target object's name (replaces ``scene.target.name``).

    Raises:
        InvalidInputError: a missing file, YAML that does not fit, an unknown object, a
            target out of reach or inside an obstacle, bad timing.
    """
    from drake_grasp.reach.scene import load_scene
    from drake_grasp.typed_yaml import load_typed_yaml

    scenario = PipelineScenario()
    if path is not None:
        scenario = load_typed_yaml(path, PipelineScenario, kind="pipeline scenario file", fit_kind="file")
    if scene is not None:
        scenario.scene = load_scene(scene)
    if object_name is not None:
        from drake_grasp.objects import get_object

        get_object(object_name)  # UnknownNameError lists the valid names
        scenario.scene.target.name = object_name
    return scenario.validate()
