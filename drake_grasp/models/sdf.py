"""Writes the package's SDF files (``iiwa14/``, ``allegro_right/``, ``table/`` beside this
module) from the published numbers in :mod:`.iiwa`, :mod:`.allegro` and :mod:`.table`.

``python models/generate.py`` runs :func:`write_sdf_files` after a number changes;
``tests/models`` checks that the shipped SDF files are what it writes. No third-party
model file was copied: the kinematic and inertial numbers are the published ones (see
each folder's README), and the geometry (primitives), collision filters, adapter and
inertias of the Allegro segments are ours.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from drake_grasp.models.allegro import (
    ADAPTER,
    FINGERS,
    HAND_DAMPING,
    HAND_EFFORT,
    HAND_VELOCITY,
    PALM_BOX,
    PALM_MASS,
    SEGMENT_SECTION,
    THUMB_BRACKET,
    TIP_RADIUS,
)
from drake_grasp.models.iiwa import IIWA_EE_OFFSET, IIWA_JOINT_DAMPING, IIWA_JOINTS, IIWA_LINKS, IIWA_RADII
from drake_grasp.models.table import TABLE

__all__ = ["FILES", "MODELS_DIR", "allegro_sdf", "iiwa_sdf", "table_sdf", "write_sdf_files"]

MODELS_DIR = Path(__file__).resolve().parent
"""The folder holding the shipped ``iiwa14/``, ``allegro_right/`` and ``table/``."""
PI = np.pi


def _f(x: float) -> str:
    return f"{x:.9g}"


def _v(xs) -> str:
    return " ".join(_f(x) for x in xs)


def _inertial(mass, com, ixx, iyy, izz, ixy=0.0, ixz=0.0, iyz=0.0) -> str:
    return f"""      <inertial>
        <pose>{_v(com)} 0 0 0</pose>
        <mass>{_f(mass)}</mass>
        <inertia>
          <ixx>{_f(ixx)}</ixx><ixy>{_f(ixy)}</ixy><ixz>{_f(ixz)}</ixz>
          <iyy>{_f(iyy)}</iyy><iyz>{_f(iyz)}</iyz><izz>{_f(izz)}</izz>
        </inertia>
      </inertial>
"""


def _box_inertia(mass, size):
    x, y, z = size
    return mass * (y * y + z * z) / 12, mass * (x * x + z * z) / 12, mass * (x * x + y * y) / 12


def _visual(name, pose, geometry, rgba) -> str:
    return f"""      <visual name="{name}">
        <pose>{_v(pose)}</pose>
        <geometry>{geometry}</geometry>
        <material><diffuse>{_v(rgba)}</diffuse></material>
      </visual>
"""


def _collision(name, pose, geometry) -> str:
    return f"""      <collision name="{name}">
        <pose>{_v(pose)}</pose>
        <geometry>{geometry}</geometry>
      </collision>
"""


def _cyl(r, length) -> str:
    return f"<cylinder><radius>{_f(r)}</radius><length>{_f(length)}</length></cylinder>"


def _box(size) -> str:
    return f"<box><size>{_v(size)}</size></box>"


def _sphere(r) -> str:
    return f"<sphere><radius>{_f(r)}</radius></sphere>"


def _revolute(name, parent, child, pose, axis, lower, upper, effort, velocity, damping) -> str:
    return f"""    <joint name="{name}" type="revolute">
      <parent>{parent}</parent>
      <child>{child}</child>
      <pose relative_to="{parent}">{_v(pose)}</pose>
      <axis>
        <xyz expressed_in="__model__">{_v(axis)}</xyz>
        <limit>
          <lower>{_f(lower)}</lower><upper>{_f(upper)}</upper>
          <effort>{_f(effort)}</effort><velocity>{_f(velocity)}</velocity>
        </limit>
        <dynamics><damping>{_f(damping)}</damping></dynamics>
      </axis>
    </joint>
"""


def _segment_cylinder(p_child, radius, margin):
    """Cylinder pose (xyz rpy) and length spanning from the link origin to p_child."""
    p = np.asarray(p_child, float)
    length = float(np.linalg.norm(p))
    centre = p / 2
    if abs(p[1]) > 1e-9 and abs(p[2]) < 1e-9:  # along y: rotate the cylinder's z onto y
        rpy = (PI / 2, 0, 0)
    else:
        rpy = (0, 0, 0)
    return (*centre, *rpy), max(length - 2 * margin, 0.01)


def iiwa_sdf() -> str:
    """The text of ``iiwa14/iiwa14.sdf``."""
    body = []
    grey, orange = (0.6, 0.6, 0.62, 1), (1.0, 0.45, 0.1, 1)
    child_offsets = [j[0] for j in IIWA_JOINTS] + [(0, 0, IIWA_EE_OFFSET)]
    for i, (mass, com, (ixx, iyy, izz)) in enumerate(IIWA_LINKS):
        name = f"iiwa_link_{i}"
        pose_line = ""
        if i > 0:
            xyz, rpy, *_ = IIWA_JOINTS[i - 1]
            pose_line = f'      <pose relative_to="iiwa_link_{i - 1}">{_v(xyz)} {_v(rpy)}</pose>\n'
        pose, length = _segment_cylinder(child_offsets[i], IIWA_RADII[i], 0.0)
        r = IIWA_RADII[i]
        geo = _cyl(r, length)
        # A ball at the joint end of each link closes the gap between cylinders, so the
        # primitives cover the whole link at any joint angle.
        joint_ball = (*child_offsets[i], 0, 0, 0)
        body.append(
            f'    <link name="{name}">\n{pose_line}'
            + _inertial(mass, com, ixx, iyy, izz)
            + _visual(f"{name}_visual", pose, geo, orange if i in (2, 4, 6) else grey)
            + _collision(f"{name}_collision", pose, geo)
            + (_collision(f"{name}_joint_ball", joint_ball, _sphere(r * 0.95)) if i < 7 else "")
            + "    </link>\n"
        )
    for i, (_, _, lim, vel, eff) in enumerate(IIWA_JOINTS, start=1):
        body.append(
            f"""    <joint name="iiwa_joint_{i}" type="revolute">
      <parent>iiwa_link_{i - 1}</parent>
      <child>iiwa_link_{i}</child>
      <pose relative_to="iiwa_link_{i}">0 0 0 0 0 0</pose>
      <axis>
        <xyz>0 0 1</xyz>
        <limit>
          <lower>{_f(-lim)}</lower><upper>{_f(lim)}</upper>
          <effort>{_f(eff)}</effort><velocity>{_f(vel)}</velocity>
        </limit>
        <dynamics><damping>{_f(IIWA_JOINT_DAMPING)}</damping></dynamics>
      </axis>
    </joint>
"""
        )
    body.append(
        f'    <frame name="iiwa_link_ee" attached_to="iiwa_link_7">\n'
        f"      <pose>0 0 {_f(IIWA_EE_OFFSET)} 0 0 0</pose>\n    </frame>\n"
    )
    members = "\n".join(f"      <drake:member>iiwa_link_{i}</drake:member>" for i in range(8))
    body.append(
        f"""    <!-- The primitives of neighbouring links overlap near every joint; the arm's
         self-collision is not modelled (joint limits keep the real links apart). -->
    <drake:collision_filter_group name="iiwa_self">
{members}
      <drake:ignored_collision_filter_group>iiwa_self</drake:ignored_collision_filter_group>
    </drake:collision_filter_group>
"""
    )
    return _wrap("iiwa14", "".join(body))


def _finger_sdf(f, black, white, skin) -> str:
    """One finger's four links, their revolute joints and its ``<finger>_tip`` frame."""
    out = []
    parent = "hand_root"
    for k in range(4):
        j = f.first_joint + k
        link = f"link_{j}"
        if k == 0:
            pose = (*f.base_xyz, *f.base_rpy)
        else:
            pose = (*f.offsets[k - 1], 0, 0, 0)
        seg = np.asarray(f.offsets[k], float)
        length = float(np.linalg.norm(seg))
        if f.name == "thumb" and k == 0:
            # The thumb's first link is a bracket from joint 12 to joint 13.
            bsize = THUMB_BRACKET
            bpose = (*(seg / 2), 0, 0, 0)
        else:
            bsize = (*SEGMENT_SECTION, length)
            bpose = (0, 0, length / 2, 0, 0, 0)
        m = f.masses[k]
        bi = _box_inertia(m, bsize)
        com = bpose[:3]
        colour = white if k == 3 else black
        extra = ""
        if k == 3:
            tip = (*f.offsets[3], 0, 0, 0)
            extra = _visual(f"{f.name}_tip_visual", tip, _sphere(TIP_RADIUS), skin) + _collision(
                f"{f.name}_tip_collision", tip, _sphere(TIP_RADIUS)
            )
        out.append(
            f'    <link name="{link}">\n'
            f'      <pose relative_to="{parent}">{_v(pose)}</pose>\n'
            + _inertial(m, com, *bi)
            + _visual(f"{link}_visual", bpose, _box(bsize), colour)
            + _collision(f"{link}_collision", bpose, _box(bsize))
            + extra
            + "    </link>\n"
        )
        lo, hi = f.limits[k]
        out.append(
            f"""    <joint name="joint_{j}" type="revolute">
      <parent>{parent}</parent>
      <child>{link}</child>
      <pose relative_to="{link}">0 0 0 0 0 0</pose>
      <axis>
        <xyz>{_v(f.axes[k])}</xyz>
        <limit>
          <lower>{_f(lo)}</lower><upper>{_f(hi)}</upper>
          <effort>{_f(HAND_EFFORT)}</effort><velocity>{_f(HAND_VELOCITY)}</velocity>
        </limit>
        <dynamics><damping>{_f(HAND_DAMPING)}</damping></dynamics>
      </axis>
    </joint>
"""
        )
        parent = link
    out.append(
        f'    <frame name="{f.name}_tip" attached_to="link_{f.first_joint + 3}">\n'
        f"      <pose>{_v(f.offsets[3])} 0 0 0</pose>\n    </frame>\n"
    )
    return "".join(out)


def allegro_sdf() -> str:
    """The text of ``allegro_right/allegro_right.sdf``."""
    body = []
    black, white, skin = (0.15, 0.15, 0.15, 1), (0.9, 0.9, 0.9, 1), (0.95, 0.85, 0.75, 1)
    a = ADAPTER
    ixx, iyy, izz = (a["mass"] * (3 * a["radius"] ** 2 + a["length"] ** 2) / 12,) * 2 + (
        a["mass"] * a["radius"] ** 2 / 2,
    )
    apose = (0, 0, a["length"] / 2, 0, 0, 0)
    body.append(
        '    <link name="allegro_mount">\n'
        + _inertial(a["mass"], (0, 0, a["length"] / 2), ixx, iyy, izz)
        + _visual("allegro_mount_visual", apose, _cyl(a["radius"], a["length"]), (0.3, 0.3, 0.32, 1))
        + _collision("allegro_mount_collision", apose, _cyl(a["radius"], a["length"]))
        + "    </link>\n"
    )
    size, centre = PALM_BOX
    ixx, iyy, izz = _box_inertia(PALM_MASS, size)
    ppose = (*centre, 0, 0, 0)
    body.append(
        '    <link name="hand_root">\n'
        f'      <pose relative_to="allegro_mount">0 0 {_f(a["length"])} 0 0 0</pose>\n'
        + _inertial(PALM_MASS, centre, ixx, iyy, izz)
        + _visual("palm_visual", ppose, _box(size), black)
        + _collision("palm_collision", ppose, _box(size))
        + "    </link>\n"
        + '    <joint name="allegro_mount_weld" type="fixed">\n'
        "      <parent>allegro_mount</parent><child>hand_root</child>\n    </joint>\n"
    )
    for f in FINGERS:
        body.append(_finger_sdf(f, black, white, skin))
    body.append(
        """    <!-- The thumb's base bracket sits inside the palm box by design (as on the real
         hand); the palm, mount and the thumb's first two links never collide. -->
    <drake:collision_filter_group name="thumb_palm">
      <drake:member>allegro_mount</drake:member>
      <drake:member>hand_root</drake:member>
      <drake:member>link_12</drake:member>
      <drake:member>link_13</drake:member>
      <drake:ignored_collision_filter_group>thumb_palm</drake:ignored_collision_filter_group>
    </drake:collision_filter_group>
    <!-- Each finger's knuckle link (joint 0 to 1) sits on the palm's top face. -->
    <drake:collision_filter_group name="knuckles_palm">
      <drake:member>hand_root</drake:member>
      <drake:member>link_0</drake:member>
      <drake:member>link_4</drake:member>
      <drake:member>link_8</drake:member>
      <drake:member>link_1</drake:member>
      <drake:member>link_5</drake:member>
      <drake:member>link_9</drake:member>
      <drake:ignored_collision_filter_group>knuckles_palm</drake:ignored_collision_filter_group>
    </drake:collision_filter_group>
"""
    )
    return _wrap("allegro_right", "".join(body))


def table_sdf() -> str:
    """The text of ``table/table.sdf``."""
    size, centre = TABLE["size"], TABLE["centre"]
    pose = (*centre, 0, 0, 0)
    body = (
        '    <link name="table_top">\n'
        + _inertial(20.0, centre, *_box_inertia(20.0, size))
        + _visual("table_visual", pose, _box(size), (0.55, 0.42, 0.3, 1))
        + _collision("table_collision", pose, _box(size))
        + "    </link>\n"
    )
    return _wrap("table", body)


def _wrap(name: str, body: str) -> str:
    return (
        '<?xml version="1.0"?>\n'
        "<!-- Generated by models/generate.py from the numbers in drake_grasp/models/; edit them "
        "there, not here. -->\n"
        f'<sdf version="1.9" xmlns:drake="http://drake.mit.edu">\n  <model name="{name}">\n'
        f"{body}  </model>\n</sdf>\n"
    )


FILES = {
    "iiwa14/iiwa14.sdf": iiwa_sdf,
    "allegro_right/allegro_right.sdf": allegro_sdf,
    "table/table.sdf": table_sdf,
}


def write_sdf_files(root: Path | str = MODELS_DIR) -> list[Path]:
    """Writes every file of :data:`FILES` under ``root`` (default: the package's folder)."""
    paths = []
    for rel, make in FILES.items():
        path = Path(root) / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(make())
        paths.append(path)
    return paths
