"""Reach scenes: a target and two to four obstacles on the table, and their station.

A :class:`ReachScene` is also the YAML schema (loaded with Drake's ``yaml_load_typed``;
fields left out keep their defaults). Positions are bottom-face centres in the world
frame (m; the table top is z = 0, the arm base is the origin), ``yaw`` turns an object
about the vertical (rad). Example (``drake_grasp/reach/scenes/default.yaml``)::

    target: {name: jug, position: [0.62, 0.0, 0.0]}
    obstacles:
      - {name: milk, position: [0.72, 0.22, 0.0]}
      - {name: spray, position: [0.76, -0.20, 0.0]}

The target is the station's free object; the obstacles are welded to the world
(``make_station(extra_objects=...)``): the reach must not touch them, so they need no
dynamics, and a fixed obstacle cannot be knocked out of the way.
"""

# No `from __future__ import annotations`: yaml_load_typed reads the field types.

import dataclasses as dc
import math
from pathlib import Path

import numpy as np

from drake_grasp.errors import InvalidInputError
from drake_grasp.station.scenario import REACH_RADIUS, Gains, PlantSettings

SCENE_DIR = Path(__file__).resolve().parent / "scenes"


@dc.dataclass
class SceneObject:
    """One catalog object standing on the table."""

    name: str = "milk"
    position: list[float] = dc.field(default_factory=lambda: [0.5, 0.2, 0.0])
    yaw: float = 0.0


@dc.dataclass
class ArmClearanceSettings:
    """Collision limits of the reach's differential IK (:mod:`drake_grasp.reach.clearance`).

    Attributes:
        enabled: add the velocity dampers to the diff IK QP.
        influence_distance: ``d_i`` (m): robot-object pairs closer than this are constrained.
        safety_distance: ``d_s`` (m) to the obstacles.
        target_safety_distance: ``d_s`` (m) to the target (smaller: the pre-grasp pose is
            near it by design).
        gain: ``k``, the fraction of ``d - d_s`` that may close per control period.
    """

    enabled: bool = True
    influence_distance: float = 0.06
    safety_distance: float = 0.015
    target_safety_distance: float = 0.005
    gain: float = 0.1


@dc.dataclass
class ReachScene:
    """A reach task: what is on the table, where the arm starts, how fast it may move.

    Attributes:
        target: the object to reach (the station's free object).
        obstacles: two to four objects the robot must not touch.
        iiwa_q0: initial arm configuration (rad).
        standoff: pre-grasp stand-off from the grasp pose along the approach (m).
        max_palm_speed: speed limit of the palm point (m/s).
        duration: simulated time limit of the reach (s).
        view_period: time between two classification views of every object (s);
            0 switches classification off (all entropies 1).
        arm_clearance: the diff IK's collision limits.
        plant, gains: the station's physics and PD gains.
    """

    target: SceneObject = dc.field(default_factory=lambda: SceneObject("jug", [0.62, 0.0, 0.0]))
    obstacles: list[SceneObject] = dc.field(
        default_factory=lambda: [
            SceneObject("milk", [0.72, 0.22, 0.0]),
            SceneObject("spray", [0.76, -0.20, 0.0]),
            SceneObject("box", [0.45, -0.30, 0.0]),
        ]
    )
    iiwa_q0: list[float] = dc.field(default_factory=lambda: [0.485, 0.747, -0.04, -1.702, -0.847, 2.055, -2.089])
    standoff: float = 0.12
    max_palm_speed: float = 0.25
    duration: float = 5.0
    view_period: float = 0.5
    arm_clearance: ArmClearanceSettings = dc.field(default_factory=ArmClearanceSettings)
    plant: PlantSettings = dc.field(default_factory=PlantSettings)
    gains: Gains = dc.field(default_factory=Gains)

    def validate(self):
        """Raises InvalidInputError (naming the field and what is valid); returns self.

        Checks: known object names, finite poses, two to four obstacles, a target
        within reach, no two footprints overlapping (a target inside an obstacle).
        """
        from drake_grasp.objects import get_object

        if not 2 <= len(self.obstacles) <= 4:
            raise InvalidInputError(f"a reach scene needs 2 to 4 obstacles, got {len(self.obstacles)}")
        everything = [("target", self.target)] + [(f"obstacles[{i}]", o) for i, o in enumerate(self.obstacles)]
        for where, o in everything:
            get_object(o.name)  # UnknownNameError lists the valid names
            if len(o.position) != 3 or not all(math.isfinite(x) for x in o.position) or not math.isfinite(o.yaw):
                raise InvalidInputError(
                    f"{where}.position must be 3 finite numbers (m) and yaw finite, got {o.position}, {o.yaw}"
                )
            if abs(o.position[2]) > 1e-3:
                raise InvalidInputError(f"{where} must stand on the table (position z = 0), got z = {o.position[2]}")
        r = math.hypot(*self.target.position[:2])
        if not REACH_RADIUS[0] <= r <= REACH_RADIUS[1]:
            raise InvalidInputError(
                f"target {self.target.name} is {r:.2f} m from the arm base; place it "
                f"{REACH_RADIUS[0]}-{REACH_RADIUS[1]} m away"
            )
        prints = [footprint(o) for _, o in everything]
        for i in range(len(everything)):
            for j in range(i + 1, len(everything)):
                if _polygons_overlap(prints[i], prints[j]):
                    (wi, oi), (wj, oj) = everything[i], everything[j]
                    what = "target is inside an obstacle" if i == 0 else "obstacles overlap"
                    raise InvalidInputError(
                        f"{what}: {wi} {oi.name} at {oi.position[:2]} and {wj} {oj.name} at "
                        f"{oj.position[:2]} overlap on the table; move them apart"
                    )
        if len(self.iiwa_q0) != 7 or not np.all(np.isfinite(self.iiwa_q0)):
            raise InvalidInputError(f"iiwa_q0 must be 7 finite joint angles (rad), got {self.iiwa_q0}")
        for name in ("standoff", "max_palm_speed", "duration"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise InvalidInputError(f"{name} must be finite and > 0, got {value}")
        if not (math.isfinite(self.view_period) and self.view_period >= 0):
            raise InvalidInputError(f"view_period must be >= 0 s (0: no classification), got {self.view_period}")
        c = self.arm_clearance
        d_s = (c.safety_distance, c.target_safety_distance)
        if not (math.isfinite(c.influence_distance) and all(math.isfinite(x) and 0 <= x < c.influence_distance for x in d_s)):
            raise InvalidInputError(
                f"arm_clearance needs 0 <= safety distances < influence_distance (m), got "
                f"{list(d_s)} and {c.influence_distance}"
            )
        if not (math.isfinite(c.gain) and 0 < c.gain <= 1):
            raise InvalidInputError(f"arm_clearance.gain must be in (0, 1], got {c.gain}")
        return self


def object_pose(o: SceneObject):
    """X_WO of a scene object (bottom-face centre at ``position``, turned by ``yaw``)."""
    from pydrake.math import RigidTransform, RollPitchYaw

    return RigidTransform(RollPitchYaw(0, 0, o.yaw), np.asarray(o.position, float))


def footprint(o: SceneObject) -> np.ndarray:
    """The object's convex footprint on the table: (k, 2) hull vertices (m, world), CCW."""
    from scipy.spatial import ConvexHull

    from drake_grasp.objects import get_object

    xy = get_object(o.name).mesh.vertices[:, :2]
    c, s = math.cos(o.yaw), math.sin(o.yaw)
    xy = xy @ np.array([[c, s], [-s, c]]) + np.asarray(o.position[:2], float)
    return xy[ConvexHull(xy).vertices]


def _polygons_overlap(a: np.ndarray, b: np.ndarray) -> bool:
    """Separating-axis test for two convex polygons (touching edges count as apart)."""
    for poly in (a, b):
        edges = np.roll(poly, -1, axis=0) - poly
        for n in np.c_[-edges[:, 1], edges[:, 0]]:
            pa, pb = a @ n, b @ n
            if pa.max() <= pb.min() or pb.max() <= pa.min():
                return False
    return True


def load_scene(path=None) -> ReachScene:
    """Loads a reach scene YAML file (None: the default scene) and validates it.

    Raises:
        InvalidInputError: missing file, YAML that does not fit :class:`ReachScene`, an
            unknown object, overlapping objects, a target out of reach.
    """
    from drake_grasp.typed_yaml import load_typed_yaml

    return load_typed_yaml(SCENE_DIR / "default.yaml" if path is None else path, ReachScene, kind="scene file").validate()


def station_scenario(scene: ReachScene):
    """The station :class:`~drake_grasp.station.Scenario` of a scene (target = the free object)."""
    from drake_grasp.station import ObjectSettings, Scenario

    t = scene.target
    return Scenario(
        plant=scene.plant,
        object=ObjectSettings(name=t.name, position=list(t.position), yaw=t.yaw),
        gains=scene.gains,
        iiwa_q0=list(scene.iiwa_q0),
    )


def make_reach_station(*, scene: ReachScene, meshcat=None, asset_dir=None):
    """The station with the scene's target as free object and its obstacles welded."""
    from drake_grasp.objects import get_object
    from drake_grasp.station import make_station

    scene.validate()
    extra = [(get_object(o.name), object_pose(o)) for o in scene.obstacles]
    return make_station(scenario=station_scenario(scene), meshcat=meshcat, asset_dir=asset_dir, extra_objects=extra)
