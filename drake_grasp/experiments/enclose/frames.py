"""Palm poses of the enclose experiment."""

from __future__ import annotations

import numpy as np

from drake_grasp.enclose.allegro_kinematics import TIP_RADIUS
from drake_grasp.station import Scenario
from drake_grasp.experiments.enclose.params import PINCH_TIP


def pinch_frame(scenario: Scenario, grasp_object):
    """X_WH for the pinch: the demo's side-grasp orientation (object axis along H's ``y``,
    fingers horizontal), with the palm moved back along the fingers so the object stands in
    front of the fingertips, between the index and the opposed thumb.

    At the demo's pose the object sits against the palm and the thumb can reach it only from
    the side: the coupled thumb (``P = -I``) then limits the index to a shallow arrival.
    Here the object's axis lies at ``x = PINCH_TIP[0]`` and its far face (``+z``) a tip
    radius short of ``z = PINCH_TIP[1]``, where the half-flexed index (``q ~ (0, 0.8, 0.6,
    0.4)``) moves along ``-z``, straight at the surface, and the thumb, opposed, moves
    along ``+z`` onto the near face. Same height and orientation as
    :func:`~.demo.grasp_frame`, so the arm keeps its clearance from the table.
    """
    from pydrake.math import RigidTransform

    from drake_grasp.experiments.station_check import grasp_frame

    X = grasp_frame(scenario, grasp_object)
    R_WH = X.rotation()
    z_w = R_WH.col(2)  # H's z (along the fingers) in the world: horizontal
    p_obj = np.asarray(scenario.object.position, float)
    z_grasp = float(X.translation()[2] - p_obj[2])  # the demo's grasp height above the object's base
    pts, _ = grasp_object.sample_surface(4000, seed=0)
    c, s = np.cos(scenario.object.yaw), np.sin(scenario.object.yaw)
    pts_w = pts @ np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]).T
    band = pts_w[np.abs(pts_w[:, 2] - z_grasp) < 0.01]
    far = float(np.max((band if len(band) else pts_w) @ z_w))  # object's far face along H's z (m)
    axis_in_h = np.array([PINCH_TIP[0], 0.0, PINCH_TIP[1] - TIP_RADIUS - far])
    p_WH = p_obj + np.array([0.0, 0.0, z_grasp]) - R_WH.multiply(axis_in_h)
    return RigidTransform(R_WH, p_WH)


SIDE, FRONT = "side", "front"
PALM_POSES = {"pinch": (FRONT,), "fingertip": (SIDE, FRONT), "cylindrical": (SIDE,), "hook": (SIDE,)}


def palm_frames(scenario: Scenario, grasp_object, preshape: str) -> list[tuple[str, object]]:
    """The palm poses ``(name, X_WH)`` tried, in order, for ``preshape``
    (:data:`PALM_POSES`): ``side`` is the demo's side grasp (:func:`~.demo.grasp_frame`,
    the object against the palm), ``front`` is :func:`pinch_frame` (the object in front of
    the fingertips, the thumb opposed). The fingertip grasp tries the front pose where the
    thumb cannot reach a coupled start at the side pose (the box)."""
    from drake_grasp.experiments.station_check import grasp_frame

    make = {SIDE: grasp_frame, FRONT: pinch_frame}
    return [(name, make[name](scenario, grasp_object)) for name in PALM_POSES[preshape]]


def palm_frame(scenario: Scenario, grasp_object, preshape: str):
    """The first palm pose of :func:`palm_frames` for ``preshape``."""
    return palm_frames(scenario, grasp_object, preshape)[0][1]
