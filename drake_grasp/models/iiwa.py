"""The published numbers of the KUKA LBR iiwa 14 R820 (SI units: m, kg, rad, N·m).

Sources: ``drake_grasp/models/iiwa14/README.md``. :mod:`drake_grasp.models.sdf` writes
``iiwa14/iiwa14.sdf`` from them.
"""

from __future__ import annotations

import numpy as np

PI = np.pi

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
IIWA_EE_OFFSET = 0.045  # m, iiwa_link_ee (the media flange) on link 7
IIWA_RADII = [0.095, 0.075, 0.075, 0.07, 0.07, 0.065, 0.06, 0.045]  # m, collision cylinders
IIWA_JOINT_DAMPING = 0.5  # N·m·s/rad, a little viscous friction in each drive
