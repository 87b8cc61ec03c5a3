"""Robot and object models: where they come from and how they enter the plant.

Two robot model sets:

``local`` (default)
    Our SDF files, shipped in ``drake_grasp/models/`` (written by ``models/generate.py``
    from the published numbers in :mod:`drake_grasp.models`). Always available; needs no
    network.
``drake``
    Drake's official ``package://drake_models`` iiwa 14 and Allegro models. Drake
    fetches that package over the network on first use; offline,
    :func:`require_drake_models` fails within seconds with
    :class:`~drake_grasp.errors.ModelUnavailableError`.

Both sets expose the same names to the rest of the package: model instances
``iiwa`` and ``allegro``; frames ``iiwa_link_ee``, ``hand_root`` and
``{index,middle,ring,thumb}_tip`` (fingertip sphere centres); joints
``iiwa_joint_1..7`` and ``joint_0..15``.
"""

from __future__ import annotations

import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from drake_grasp.errors import ModelUnavailableError
from drake_grasp.models.allegro import FINGER_ORDER as FINGER_NAMES
from drake_grasp.models.allegro import FINGERS, TIP_RADIUS
from drake_grasp.paths import models_dir

__all__ = ["DRAKE_ALLEGRO", "DRAKE_IIWA", "FINGER_NAMES", "OBJECT_RGBA", "OBSTACLE_RGBA", "TIP_FRAMES", "TIP_RADIUS",
           "RobotInstances", "add_robot", "add_table", "object_sdf", "require_drake_models"]

TIP_FRAMES = tuple(f"{f}_tip" for f in FINGER_NAMES)
# Drake's official model files, used by ``models: drake``.
DRAKE_IIWA = "package://drake_models/iiwa_description/sdf/iiwa14_primitive_collision.sdf"
DRAKE_ALLEGRO = "package://drake_models/allegro_hand_description/sdf/allegro_hand_description_right.sdf"
_DRAKE_TIPS = {"index": "link_3", "middle": "link_7", "ring": "link_11", "thumb": "link_15"}
_DRAKE_TIP_OFFSETS = {f.name: f.offsets[3][2] for f in FINGERS}  # m, tip centre along the distal link's z


@dataclass(frozen=True)
class RobotInstances:
    iiwa: object  # ModelInstanceIndex
    allegro: object


def require_drake_models(timeout_s: float = 30.0) -> Path:
    """Returns the local path of Drake's ``drake_models`` package, fetching it if needed.

    The fetch runs in a subprocess with a timeout, so an offline machine gets a clear
    error quickly instead of a hang.

    Raises:
        ModelUnavailableError: the package cannot be fetched (offline) or timed out.
    """
    code = "from pydrake.multibody.parsing import PackageMap; print(PackageMap().GetPath('drake_models'))"
    try:
        out = subprocess.run(
            [sys.executable, "-c", code], capture_output=True, text=True, timeout=timeout_s, check=False
        )
    except subprocess.TimeoutExpired as exc:
        raise ModelUnavailableError(
            f"fetching Drake's drake_models package timed out after {timeout_s:.0f} s; "
            "use `models: local` (the default) on an offline machine"
        ) from exc
    if out.returncode != 0 or not out.stdout.strip():
        last = (out.stderr.strip().splitlines() or ["no output"])[-1]
        raise ModelUnavailableError(
            "Drake's drake_models package is not available on this machine (it is fetched "
            f"from the network on first use: {last}); use `models: local` (the default)"
        )
    return Path(out.stdout.strip().splitlines()[-1])


def add_robot(plant, parser, model_set: str = "local") -> RobotInstances:
    """Adds the iiwa (welded to the world at the origin) and the Allegro (on the flange)."""
    from pydrake.math import RigidTransform, RollPitchYaw

    if model_set == "local":
        root = models_dir()
        iiwa = parser.AddModels(str(root / "iiwa14" / "iiwa14.sdf"))[0]
        allegro = parser.AddModels(str(root / "allegro_right" / "allegro_right.sdf"))[0]
        plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("iiwa_link_0", iiwa))
        plant.WeldFrames(
            plant.GetFrameByName("iiwa_link_ee", iiwa), plant.GetFrameByName("allegro_mount", allegro)
        )
    elif model_set == "drake":
        require_drake_models()
        iiwa = parser.AddModels(url=DRAKE_IIWA)[0]
        allegro = parser.AddModels(url=DRAKE_ALLEGRO)[0]
        plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("iiwa_link_0", iiwa))
        link7 = plant.GetFrameByName("iiwa_link_7", iiwa)
        from pydrake.multibody.tree import FixedOffsetFrame

        ee = plant.AddFrame(FixedOffsetFrame("iiwa_link_ee", link7, RigidTransform([0, 0, 0.045]), iiwa))
        # Our adapter is 2 cm thick; keep the same flange-to-palm distance.
        plant.WeldFrames(ee, plant.GetFrameByName("hand_root", allegro), RigidTransform(RollPitchYaw(0, 0, 0), [0, 0, 0.02]))
        for finger, link in _DRAKE_TIPS.items():
            body = plant.GetBodyByName(link, allegro)
            plant.AddFrame(
                FixedOffsetFrame(f"{finger}_tip", body.body_frame(), RigidTransform([0, 0, _DRAKE_TIP_OFFSETS[finger]]), allegro)
            )
    else:
        from drake_grasp.errors import UnknownNameError

        raise UnknownNameError("model set", model_set, ("local", "drake"))
    plant.RenameModelInstance(iiwa, "iiwa")
    plant.RenameModelInstance(allegro, "allegro")
    return RobotInstances(iiwa=iiwa, allegro=allegro)


def add_table(parser):
    return parser.AddModels(str(models_dir() / "table" / "table.sdf"))[0]


OBJECT_RGBA = (0.2, 0.55, 0.85, 1.0)  # the free object: blue
OBSTACLE_RGBA = (0.75, 0.38, 0.32, 1.0)  # welded extra objects (obstacles): brick red


def object_sdf(obj, folder: Path, rgba=OBJECT_RGBA) -> Path:
    """Writes an SDF of a :class:`~drake_grasp.objects.GraspObject` (visual mesh + convex parts).

    The collision geometry is the object's convex parts, each declared convex, so the
    simulator's surface is the planners' surface (see ``objects.collision_surface_error``).
    """
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    assets = obj.write_assets(folder)
    com = np.asarray(obj.com, float)
    inertia = np.asarray(obj.inertia, float)
    collisions = "".join(
        f"""      <collision name="part{i:02d}">
        <geometry><mesh><uri>{Path(p).name}</uri><drake:declare_convex/></mesh></geometry>
      </collision>
"""
        for i, p in enumerate(assets["parts"])
    )
    text = f"""<?xml version="1.0"?>
<sdf version="1.9" xmlns:drake="http://drake.mit.edu">
  <model name="{obj.name}">
    <link name="{obj.name}">
      <inertial>
        <pose>{com[0]:.9g} {com[1]:.9g} {com[2]:.9g} 0 0 0</pose>
        <mass>{obj.mass:.9g}</mass>
        <inertia>
          <ixx>{inertia[0, 0]:.9g}</ixx><ixy>{inertia[0, 1]:.9g}</ixy><ixz>{inertia[0, 2]:.9g}</ixz>
          <iyy>{inertia[1, 1]:.9g}</iyy><iyz>{inertia[1, 2]:.9g}</iyz><izz>{inertia[2, 2]:.9g}</izz>
        </inertia>
      </inertial>
      <visual name="visual">
        <geometry><mesh><uri>{Path(assets["visual"]).name}</uri></mesh></geometry>
        <material><diffuse>{" ".join(f"{c:.3g}" for c in rgba)}</diffuse></material>
      </visual>
{collisions}    </link>
  </model>
</sdf>
"""
    path = folder / f"{obj.name}.sdf"
    path.write_text(text)
    return path
