"""Writes the SDF files in this folder from the published numbers below.

Run ``python models/generate.py`` after changing a number; ``tests/models`` checks
that the committed SDF files are what this script writes, so the numbers here are
the single source of truth. No third-party model file was copied: the kinematic and
inertial numbers are the published ones (see each folder's README), and the
geometry (primitives), collision filters, adapter and inertias of the Allegro
segments are ours.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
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


# --------------------------------------------------------------------------- iiwa14
# (offset xyz, rpy, limit, velocity, effort) for joints 1..7; every axis is local z.
IIWA_JOINTS = [
    ((0, 0, 0.1575), (0, 0, 0), 2.96706, 1.48353, 320),
    ((0, 0, 0.2025), (PI / 2, 0, PI), 2.09440, 1.48353, 320),
    ((0, 0.2045, 0), (PI / 2, 0, PI), 2.96706, 1.74533, 176),
    ((0, 0, 0.2155), (PI / 2, 0, 0), 2.09440, 1.30900, 176),
    ((0, 0.1845, 0), (-PI / 2, PI, 0), 2.96706, 2.26893, 110),
    ((0, 0, 0.2155), (PI / 2, 0, 0), 2.09440, 2.35619, 40),
    ((0, 0.081, 0), (-PI / 2, PI, 0), 3.05433, 2.35619, 40),
]
# (mass, com, (Ixx, Iyy, Izz)) for links 0..7
IIWA_LINKS = [
    (5.0, (-0.1, 0, 0.07), (0.05, 0.06, 0.03)),
    (5.76, (0, -0.03, 0.12), (0.033, 0.0333, 0.0123)),
    (6.35, (0.0003, 0.059, 0.042), (0.0305, 0.0304, 0.011)),
    (3.5, (0, 0.03, 0.13), (0.025, 0.0238, 0.0076)),
    (3.5, (0, 0.067, 0.034), (0.017, 0.0164, 0.006)),
    (3.5, (0.0001, 0.021, 0.076), (0.01, 0.0087, 0.00449)),
    (1.8, (0, 0.0006, 0.0004), (0.0049, 0.0047, 0.0036)),
    (1.2, (0, 0, 0.02), (0.001, 0.001, 0.001)),
]
IIWA_EE_OFFSET = 0.045
IIWA_RADII = [0.095, 0.075, 0.075, 0.07, 0.07, 0.065, 0.06, 0.045]
IIWA_JOINT_DAMPING = 0.5  # N·m·s/rad, a little viscous friction in each drive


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


# --------------------------------------------------------------------------- Allegro
@dataclass(frozen=True)
class FingerSpec:
    name: str
    first_joint: int
    base_xyz: tuple
    base_rpy: tuple
    # joint i+1 offset in link i frame (i = 0..2); last entry = tip centre offset
    offsets: tuple
    axes: tuple
    limits: tuple
    masses: tuple


FINGER_LIMITS = ((-0.47, 0.47), (-0.196, 1.61), (-0.174, 1.709), (-0.227, 1.618))
THUMB_LIMITS = ((0.263, 1.396), (-0.105, 1.163), (-0.189, 1.644), (-0.162, 1.719))
FINGER_OFFSETS = ((0, 0, 0.0164), (0, 0, 0.054), (0, 0, 0.0384), (0, 0, 0.0267))
THUMB_OFFSETS = ((-0.027, 0.005, 0.0399), (0, 0, 0.0177), (0, 0, 0.0514), (0, 0, 0.0423))
FINGER_AXES = ((0, 0, 1), (0, 1, 0), (0, 1, 0), (0, 1, 0))
THUMB_AXES = ((-1, 0, 0), (0, 0, 1), (0, 1, 0), (0, 1, 0))
FINGER_MASSES = (0.0119, 0.065, 0.0355, 0.0264)
THUMB_MASSES = (0.0176, 0.0119, 0.038, 0.0556)
DEG5 = np.deg2rad(5.0)
FINGERS = (
    FingerSpec("index", 0, (0, 0.0435, 0.093458), (-DEG5, 0, 0), FINGER_OFFSETS, FINGER_AXES, FINGER_LIMITS, FINGER_MASSES),
    FingerSpec("middle", 4, (0, 0, 0.0957), (0, 0, 0), FINGER_OFFSETS, FINGER_AXES, FINGER_LIMITS, FINGER_MASSES),
    FingerSpec("ring", 8, (0, -0.0435, 0.093458), (DEG5, 0, 0), FINGER_OFFSETS, FINGER_AXES, FINGER_LIMITS, FINGER_MASSES),
    FingerSpec("thumb", 12, (-0.0182, 0.019333, 0.049013), (PI, -1.48353, PI / 2), THUMB_OFFSETS, THUMB_AXES, THUMB_LIMITS, THUMB_MASSES),
)
PALM_MASS = 0.4154
PALM_BOX = ((0.0408, 0.113, 0.095), (-0.0093, 0, 0.0475))
SEGMENT_SECTION = (0.0196, 0.0275)
TIP_RADIUS = 0.012
HAND_EFFORT = 0.7  # N·m
HAND_DAMPING = 0.015  # N·m·s/rad
HAND_VELOCITY = 6.0  # rad/s; not published, a generous bound for the simulated servos
ADAPTER = dict(radius=0.045, length=0.02, mass=0.15)  # flange-to-palm adapter plate


def allegro_sdf() -> str:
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
                bsize = (0.03, 0.03, 0.04)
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
            body.append(
                f'    <link name="{link}">\n'
                f'      <pose relative_to="{parent}">{_v(pose)}</pose>\n'
                + _inertial(m, com, *bi)
                + _visual(f"{link}_visual", bpose, _box(bsize), colour)
                + _collision(f"{link}_collision", bpose, _box(bsize))
                + extra
                + "    </link>\n"
            )
            lo, hi = f.limits[k]
            body.append(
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
        body.append(
            f'    <frame name="{f.name}_tip" attached_to="link_{f.first_joint + 3}">\n'
            f"      <pose>{_v(f.offsets[3])} 0 0 0</pose>\n    </frame>\n"
        )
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


# --------------------------------------------------------------------------- table
TABLE = dict(size=(1.4, 1.4, 0.05), centre=(0.45, 0.0, -0.025))


def table_sdf() -> str:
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
        f"<!-- Generated by models/generate.py; edit the numbers there, not here. -->\n"
        f'<sdf version="1.9" xmlns:drake="http://drake.mit.edu">\n  <model name="{name}">\n'
        f"{body}  </model>\n</sdf>\n"
    )


FILES = {
    "iiwa14/iiwa14.sdf": iiwa_sdf,
    "allegro_right/allegro_right.sdf": allegro_sdf,
    "table/table.sdf": table_sdf,
}


def main() -> None:
    for rel, make in FILES.items():
        path = HERE / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(make())
        print("wrote", path)


if __name__ == "__main__":
    main()
