"""The enclose experiment's geometry in the station: the object's surface samples in the
hand frame, Drake signed distances between the hand and the object, the settled state."""

from __future__ import annotations

import numpy as np

from drake_grasp.enclose.allegro_kinematics import LINK_RADIUS
from drake_grasp.enclose.hand_plan import MASTER
from drake_grasp.station import Scenario, object_pose_on_table
from drake_grasp.experiments.enclose.params import SETTLE_TIME


def object_in_hand(scenario: Scenario, grasp_object, X_WH, n: int = 6000):
    pts, normals = grasp_object.sample_surface(n, seed=0)
    X_HO = X_WH.inverse() @ object_pose_on_table(scenario)
    R = X_HO.rotation().matrix()
    return pts @ R.T + X_HO.translation(), normals @ R.T, X_HO.translation()


def surface_point(pts, normals, axis_xz, phi, y, band=0.004, dphi=np.radians(4.0)):
    """The sample farthest from the axis near angle ``phi`` (from +x toward +z) at height ``y``."""
    rel = pts[:, [0, 2]] - axis_xz
    ang = np.arctan2(rel[:, 1], rel[:, 0])
    sel = (np.abs(pts[:, 1] - y) < band) & (np.abs(np.angle(np.exp(1j * (ang - phi)))) < dphi)
    if not sel.any():
        return None
    i = np.flatnonzero(sel)[np.argmax(np.linalg.norm(rel[sel], axis=1))]
    return pts[i], normals[i]


def link_clearance(finger, q, pts, upto: int) -> float:
    """Smallest gap between the capsules of segments ``0..upto-1`` and the surface samples (m)."""
    seg = finger.segments(q)
    best = np.inf
    for a, b in zip(seg[:upto], seg[1:upto + 1]):
        d = b - a
        t = np.clip((pts - a) @ d / max(d @ d, 1e-18), 0.0, 1.0)
        best = min(best, float(np.min(np.linalg.norm(a + t[:, None] * d - pts, axis=1))))
    return best - LINK_RADIUS


def is_master(geometry_name: str) -> bool:
    name = geometry_name.split("::")[-1]
    return name.startswith(f"{MASTER}_tip") or name in {f"link_{k}_collision" for k in range(4)}


def settled_state(station, iiwa_q, hand_q, duration: float = SETTLE_TIME) -> np.ndarray:
    """The plant state (positions and velocities) after holding the arm at ``iiwa_q`` and
    the hand at ``hand_q`` for ``duration`` s. At the demo's pose the hand sags ~2 mm and the
    object sinks ~0.2 mm into the table in the first 50 ms — as much as the whole
    arrival margin — so the setup's geometry and every run start from the settled state."""
    from pydrake.systems.analysis import Simulator

    # the station diagram on its own (before it is placed in a run's diagram), inputs fixed
    context = station.diagram.CreateDefaultContext()
    for port, value in (("iiwa_state_desired", np.r_[iiwa_q, np.zeros(7)]),
                        ("hand_state_desired", np.r_[hand_q, np.zeros(16)]), ("hand_torque_ff", np.zeros(16))):
        station.diagram.GetInputPort(port).FixValue(context, value)
    station.set_initial_state(context, iiwa_q=iiwa_q, hand_q=hand_q)
    Simulator(station.diagram, context).AdvanceTo(duration)
    return station.plant.GetPositionsAndVelocities(station.plant_context(context)).copy()


class HandObjectDistance:
    """Signed distances (m) between the hand's collision geometries and the object, in the
    station's own geometry, with the arm at ``iiwa_q`` and the hand at a given ``hand_q``."""

    def __init__(self, station, iiwa_q, plant_state=None):
        self.station = station
        self.context = station.diagram.CreateDefaultContext()
        plant = station.plant
        self.pc = plant.GetMyContextFromRoot(self.context)
        self.sg = station.scene_graph.GetMyContextFromRoot(self.context)
        if plant_state is not None:  # settled arm and object (settled_state)
            plant.SetPositionsAndVelocities(self.pc, plant_state)
        else:
            plant.SetPositions(self.pc, station.robot.iiwa, iiwa_q)
        inspector = station.scene_graph.model_inspector()
        self.tip = next(g for g in inspector.GetAllGeometryIds() if inspector.GetName(g).endswith("index_tip_collision"))
        self.parts = plant.GetCollisionGeometriesForBody(station.object_body)
        self.hand = {}  # hand collision geometry id -> short name
        for b in plant.GetBodyIndices(station.robot.allegro):
            for g in plant.GetCollisionGeometriesForBody(plant.get_body(b)):
                self.hand[g] = inspector.GetName(g).split("::")[-1]
        self.master = [g for g, n in self.hand.items() if is_master(n)]

    def _query(self, hand_q):
        self.station.plant.SetPositions(self.pc, self.station.robot.allegro, np.asarray(hand_q, float))
        return self.station.scene_graph.get_query_output_port().Eval(self.sg)

    def distances(self, hand_q, max_distance: float = 0.0) -> dict[str, float]:
        """Hand geometry name -> its smallest signed distance to the object, for the
        geometries closer than ``max_distance`` (m)."""
        parts, out = set(self.parts), {}
        for d in self._query(hand_q).ComputeSignedDistancePairwiseClosestPoints(max_distance):
            if (d.id_A in parts) == (d.id_B in parts):
                continue
            g = d.id_B if d.id_A in parts else d.id_A
            if g in self.hand:
                out[self.hand[g]] = min(out.get(self.hand[g], np.inf), float(d.distance))
        return out

    def touching(self, hand_q) -> list[str]:
        """Names of the hand geometries touching the object at ``hand_q``."""
        return sorted(n for n, d in self.distances(hand_q).items() if d <= 0)

    def master_distance(self, hand_q) -> float:
        """Smallest signed distance of the master's links and tip sphere to the object (m)."""
        query = self._query(hand_q)
        return min(query.ComputeSignedDistancePairClosestPoints(g, p).distance for g in self.master for p in self.parts)

    def __call__(self, hand_q) -> float:
        query = self._query(hand_q)
        return min(query.ComputeSignedDistancePairClosestPoints(self.tip, g).distance for g in self.parts)


def first_touch(distance, hand_qs, fn, steps: int = 12):
    """``(k, q)``: the first configuration of the joint-linear path ``hand_qs`` where
    ``fn(q) <= 0`` (bisected between samples ``k - 1`` and ``k``), or ``(None, None)``."""
    prev = None
    for k, q in enumerate(hand_qs):
        if fn(q) <= 0:
            if prev is None:
                return 0, q
            lo, hi = 0.0, 1.0
            for _ in range(steps):
                mid = 0.5 * (lo + hi)
                lo, hi = (lo, mid) if fn((1 - mid) * prev + mid * q) <= 0 else (mid, hi)
            return k, (1 - hi) * prev + hi * q
        prev = q
    return None, None
