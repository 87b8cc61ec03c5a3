"""Scenario dataclasses: the station's configuration and its YAML schema.

A scenario file is loaded with Drake's ``yaml_load_typed``, so every field below is
also a YAML key; fields left out keep their defaults. Units are SI.

Example (``drake_grasp/station/scenarios/default.yaml``)::

    plant: {contact_model: point, friction: 1.0}
    object: {name: bottle1, position: [0.62, 0.0, 0.0]}
"""

# No `from __future__ import annotations`: yaml_load_typed reads the field types.

import dataclasses as dc
import math
from pathlib import Path

import numpy as np

from drake_grasp.errors import InvalidInputError, UnknownNameError

CONTACT_MODELS = ("point", "hydroelastic")
MODEL_SETS = ("local", "drake")
APPROXIMATIONS = ("sap", "lagged", "similar", "tamsi")
#: Horizontal distance from the arm base (m) within which the arm reaches an object on the
#: table (the reach scenes and the pipeline use the same bounds).
REACH_RADIUS = (0.35, 0.85)
#: How far (m) an object's bottom may be from the table top (z = 0) and still stand on it.
ON_TABLE_TOLERANCE = 1e-3


@dc.dataclass
class PlantSettings:
    """Physics of the simulated world.

    Contact parameters (see docs/contact.md for the measurements behind them):
    ``point_stiffness`` is the per-geometry point-contact stiffness (N/m; two touching
    geometries combine in series, so a fingertip on an object sees half of it), and
    ``dissipation_time`` the SAP relaxation time (s).
    """

    time_step: float = 0.001
    contact_model: str = "point"
    discrete_contact_approximation: str = "sap"
    friction: float = 1.0
    point_stiffness: float = 3.0e4
    dissipation_time: float = 0.01
    hydroelastic_modulus: float = 2.0e6
    sap_near_rigid_threshold: float = 1.0
    gravity: float = 9.81


@dc.dataclass
class ObjectSettings:
    """The free object on the table.

    ``name`` picks a built-in object; ``mesh`` (a path to OBJ/STL/PLY) overrides it
    and then needs ``mass``; ``scale`` converts the mesh file's units to m (0.001 for a
    file in mm). ``mass`` = 0 keeps the built-in object's mass.
    ``position`` is where the object's bottom-face centre stands, in the world frame:
    on the table (z = 0), 0.35-0.85 m from the arm base (:data:`REACH_RADIUS`);
    ``yaw`` turns it about the vertical (rad).
    """

    name: str = "bottle1"
    mesh: str = ""
    mass: float = 0.0
    scale: float = 1.0
    position: list[float] = dc.field(default_factory=lambda: [0.62, 0.0, 0.0])
    yaw: float = 0.0


@dc.dataclass
class Gains:
    """Joint PD gains of the in-plant controllers (N·m/rad, N·m·s/rad)."""

    arm_kp: list[float] = dc.field(default_factory=lambda: [2000.0, 2000.0, 1500.0, 1500.0, 800.0, 400.0, 300.0])
    arm_kd: list[float] = dc.field(default_factory=lambda: [120.0, 120.0, 80.0, 80.0, 40.0, 20.0, 15.0])
    hand_kp: float = 3.0
    hand_kd: float = 0.05


@dc.dataclass
class Scenario:
    """Everything that defines one station: physics, robot models, object, gains."""

    plant: PlantSettings = dc.field(default_factory=PlantSettings)
    object: ObjectSettings = dc.field(default_factory=ObjectSettings)
    gains: Gains = dc.field(default_factory=Gains)
    models: str = "local"
    # Initial arm configuration (rad); the demo and planners overwrite it.
    iiwa_q0: list[float] = dc.field(default_factory=lambda: [0.0, 0.4, 0.0, -1.4, 0.0, 1.0, 0.0])

    def validate(self):
        """Raises InvalidInputError naming the first bad field; returns self."""
        p = self.plant
        _positive("plant.time_step", p.time_step, upper=0.01)
        if p.contact_model not in CONTACT_MODELS:
            raise UnknownNameError("contact model", p.contact_model, CONTACT_MODELS)
        if p.discrete_contact_approximation not in APPROXIMATIONS:
            raise UnknownNameError("discrete contact approximation", p.discrete_contact_approximation, APPROXIMATIONS)
        _nonnegative("plant.friction", p.friction)
        _positive("plant.point_stiffness", p.point_stiffness)
        _positive("plant.dissipation_time", p.dissipation_time)
        _positive("plant.hydroelastic_modulus", p.hydroelastic_modulus)
        _nonnegative("plant.sap_near_rigid_threshold", p.sap_near_rigid_threshold)
        _nonnegative("plant.gravity", p.gravity)
        if self.models not in MODEL_SETS:
            raise UnknownNameError("model set", self.models, MODEL_SETS)
        o = self.object
        _check_position(o.position)
        if not math.isfinite(o.scale) or o.scale <= 0:
            raise InvalidInputError(f"object.scale must be > 0 (mesh file units to m), got {o.scale}")
        if o.scale != 1.0 and not o.mesh:
            raise InvalidInputError("object.scale applies to a user mesh (object.mesh, --mesh); the built-in "
                                    "objects have their own size")
        if not math.isfinite(o.yaw):
            raise InvalidInputError(f"object.yaw must be finite, got {o.yaw}")
        if not math.isfinite(o.mass) or o.mass < 0:
            raise InvalidInputError(f"object.mass must be >= 0 kg (0 = the object's own mass), got {o.mass}")
        if o.mesh and o.mass <= 0:
            raise InvalidInputError("object.mesh needs object.mass > 0 (kg): a user mesh has no mass of its own")
        g = self.gains
        for name, values, n in (("arm_kp", g.arm_kp, 7), ("arm_kd", g.arm_kd, 7)):
            if len(values) != n or not all(math.isfinite(x) and x >= 0 for x in values):
                raise InvalidInputError(f"gains.{name} must be {n} finite numbers >= 0, got {values}")
        _nonnegative("gains.hand_kp", g.hand_kp)
        _nonnegative("gains.hand_kd", g.hand_kd)
        if len(self.iiwa_q0) != 7 or not np.all(np.isfinite(self.iiwa_q0)):
            raise InvalidInputError(f"iiwa_q0 must be 7 finite joint angles (rad), got {self.iiwa_q0}")
        return self


def _check_position(position) -> None:
    """On the table and within the arm's reach: the rule of the reach scenes (``reach/scene.py``)."""
    if len(position) != 3 or not all(math.isfinite(x) for x in position):
        raise InvalidInputError(f"object.position must be 3 finite numbers (m), got {position}")
    if abs(position[2]) > ON_TABLE_TOLERANCE:
        raise InvalidInputError(
            f"object.position z = {position[2]} m: the object must stand on the table (z = 0, the bottom-face "
            "centre on the table top)"
        )
    r = math.hypot(position[0], position[1])
    if not REACH_RADIUS[0] <= r <= REACH_RADIUS[1]:
        raise InvalidInputError(
            f"object.position {list(position)} is {r:.2f} m from the arm base; place it "
            f"{REACH_RADIUS[0]}-{REACH_RADIUS[1]} m away (horizontally)"
        )


def _positive(name: str, value: float, upper=None) -> None:
    if not math.isfinite(value) or value <= 0 or (upper is not None and value > upper):
        bound = f" and <= {upper}" if upper is not None else ""
        raise InvalidInputError(f"{name} must be > 0{bound}, got {value}")


def _nonnegative(name: str, value: float) -> None:
    if not math.isfinite(value) or value < 0:
        raise InvalidInputError(f"{name} must be >= 0, got {value}")


SCENARIO_DIR = Path(__file__).resolve().parent / "scenarios"


def load_scenario(path=None, *, overrides=None) -> Scenario:
    """Loads a scenario YAML file (None: the default scenario) and validates it.

    Raises:
        InvalidInputError: the file is missing, is not valid YAML for the schema, or a
            field is out of range.
    """
    from drake_grasp.typed_yaml import load_typed_yaml

    scenario = load_typed_yaml(SCENARIO_DIR / "default.yaml" if path is None else path, Scenario, kind="scenario file")
    if overrides:
        scenario = apply_overrides(scenario, overrides)
    return scenario.validate()


def apply_overrides(scenario: Scenario, overrides: dict) -> Scenario:
    """Returns a copy with dotted-key overrides applied, e.g. ``{"object.name": "jug"}``."""
    scenario = _deepcopy(scenario)
    for key, value in overrides.items():
        target = scenario
        *parents, leaf = key.split(".")
        for part in parents:
            target = getattr(target, part)
        if not hasattr(target, leaf):
            raise InvalidInputError(f"scenario has no field {key!r}")
        setattr(target, leaf, value)
    return scenario


def _deepcopy(scenario: Scenario) -> Scenario:
    import copy

    return copy.deepcopy(scenario)
