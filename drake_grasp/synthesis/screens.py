"""The cheap hard constraints of the HFTS hill climbing, batched over candidate grasps.

Realisation (palm pose refinement, the exact hand-versus-object check, the approach
check) costs tens of milliseconds per contact triple; most triples on an object fail
it for a handful of geometric reasons that can be tested in microseconds per triple
once the reachability lookup has given a hand configuration. :class:`HandScreen` does
that at the Kabsch palm pose of the looked-up table entry, for a batch:

* ``pair_gap``: the contacts at least 2 r + 2 mm apart (two fingertips on one spot);
* ``table_or_approach``: palm, mount and wrist box corners ``table_clearance`` above
  the table plane z = 0, the fingertip spheres at the contacts above it, also at the
  start of the approach (``approach_distance`` back along the palm normal x_H: lower when
  x_H points up; the exact check's approach rejected 21 of 24 failed milk descents at
  T_p = 10 for the table), the palm normal x_H up by at most ``max_approach_up``
  (no approach from below) and within ``max_approach_angle`` of ``approach_direction``;
* with ``fine`` (the finer levels of the hierarchy): ``residual`` R <= ``max_residual``;
  ``pad_angle``: every pad direction of the entry within ``screen_pad_angle`` of −n;
  ``collision``: no palm probe (box corners, a 5 x 5 grid on the palm face) deeper than
  ``screen_depth`` in the object, and no finger-link probe (joint origins and link
  midpoints of thumb, index, middle at the entry's angles, and of the straight ring
  finger) within ``link_clearance`` of the object (a
  :class:`~drake_grasp.synthesis.occupancy.DepthGrid`) or of the table;
* ``arm`` (on every level, only when an :class:`~drake_grasp.synthesis.arm_reach.ArmReach`
  is attached as ``arm``): the palm orientation within the map's tolerance of one the
  iiwa reaches at this object placement (excess in rad).

Each constraint's excess (0 when met; metres / 1 cm, cosines) is summed into a
violation, so that a rejected node can be scored θ = −1 − violation and the climb still
has a direction towards feasibility.
"""

from __future__ import annotations

import numpy as np

from drake_grasp.models.allegro import GRASP_FINGERS, TIP_RADIUS
from drake_grasp.models.allegro_fk import RING_OPEN, allegro_fingers, finger_link_points
from drake_grasp.synthesis.grasp_pose import contact_targets, kabsch
from drake_grasp.synthesis.hand_collision import BOX_CORNERS, hand_boxes
from drake_grasp.synthesis.occupancy import DepthGrid
from drake_grasp.synthesis.reachability import ReachabilityTable

__all__ = ["SCREENS", "HandScreen"]

_PAIR_A, _PAIR_B = [0, 0, 1], [1, 2, 2]
SCREENS = ("pair_gap", "table_or_approach", "arm", "residual", "pad_angle", "collision")


class HandScreen:
    """Batched cheap constraints for contact triples with their table entries (module doc).

    Args:
        table: the reachability table the entries index.
        depth: the object's depth grid.
        settings: a :class:`~drake_grasp.synthesis.hfts_planner.PlannerSettings` (read
            when called, so changes to it apply).
        table_clearance: m, the exact checker's clearance of the hand above the table.
    """

    def __init__(self, table: ReachabilityTable, depth: DepthGrid, settings, table_clearance: float):
        self.table, self.depth, self.settings = table, depth, settings
        self.table_clearance = float(table_clearance)
        boxes = hand_boxes(np.zeros(16))  # palm, mount, wrist do not move with the fingers
        self.base_corners = (boxes.centres[:3, None, :] + BOX_CORNERS[None] * boxes.half[:3, None, :]).reshape(-1, 3)
        ring = finger_link_points(allegro_fingers()["ring"], RING_OPEN[None])[0]
        self.base_probes = np.concatenate([self.base_corners, _palm_face_grid(boxes)])
        self.link_probes = ring  # the contact fingers' link points are added per entry
        self.counts = dict.fromkeys(SCREENS, 0)
        self.arm = None  # an ArmReach, or None: no arm screen
        self._links = None

    def reset_counts(self) -> None:
        self.counts = dict.fromkeys(SCREENS, 0)

    def __call__(self, pts: np.ndarray, nrm: np.ndarray, idx: np.ndarray, res: np.ndarray, *,
                 fine: bool = True) -> tuple[np.ndarray, np.ndarray]:
        """Screens for contacts (B, 3, 3), outward normals (B, 3, 3), entries (B,), residuals (B,) m.

        Returns:
            ok (B,) and violation (B,) >= 0 (module doc). Rejections are counted in
            ``counts`` under the first screen that fails.
        """
        s = self.settings
        gap = np.linalg.norm(pts[:, _PAIR_A] - pts[:, _PAIR_B], axis=2).min(axis=1)  # pairs (0,1), (0,2), (1,2)
        terms = {"pair_gap": (2 * TIP_RADIUS + 0.002 - gap) / 0.01}
        R, p = kabsch(self.table.centres[idx], contact_targets(pts, nrm))
        # the fingertip spheres (centres p + r n) above the table as the exact check wants them
        tips_low = (pts[..., 2] + TIP_RADIUS * nrm[..., 2]).min(axis=1) - TIP_RADIUS
        # With the palm normal x_H pointing up, the approach (from approach_distance back along x_H)
        # starts this much lower than the grasp pose: the fingertips must clear the table there too.
        # (The same for the palm/mount/wrist corners cost bottle1 T_p = 10 first-descent success,
        # 0.98 -> 0.83, and gained nothing on milk: not screened.)
        drop = s.approach_distance * np.clip(R[:, 2, 0], 0.0, None)
        terms["table_or_approach"] = (self._table_excess(R, p)
                                      + np.clip((self.table_clearance - (tips_low - drop)) / 0.01, 0.0, None))
        if self.arm is not None:
            terms["arm"] = self.arm.screen(R, p)
        if fine:
            terms["residual"] = (res - s.max_residual) / 0.01
            pads_O = np.einsum("bij,bfj->bfi", R, self.table.pads[idx])
            terms["pad_angle"] = np.cos(s.screen_pad_angle) - np.einsum("bfi,bfi->bf", pads_O, -nrm).min(axis=1)
            terms["collision"] = self._collision_excess(R, p, idx)
        excess = np.stack(list(terms.values()))  # (screens, B)
        bad = excess > 0
        ok = ~bad.any(axis=0)
        if not ok.all():  # count each rejected node under its first failing screen
            first = np.bincount(bad.argmax(axis=0)[~ok], minlength=len(terms))
            for name, count in zip(terms, first.tolist()):
                self.counts[name] += count
        # summed over the screens in order (a reduction along axis 0 adds row by row)
        return ok, np.maximum(excess, 0.0).sum(axis=0)

    def _table_excess(self, R: np.ndarray, p: np.ndarray) -> np.ndarray:
        """(B,) > 0 where the palm pose puts palm/mount/wrist below the table, the palm up, or out of the cone."""
        s = self.settings
        heights = np.einsum("bij,kj->bki", R, self.base_corners)[..., 2] + p[:, None, 2]
        out = np.clip((s.table_clearance - heights.min(axis=1)) / 0.01, 0.0, None)
        out += np.clip(R[:, 2, 0] - s.max_approach_up, 0.0, None)
        if s.approach_direction is not None:
            a = np.asarray(s.approach_direction, float)
            out += np.clip(np.cos(s.max_approach_angle) - R[:, :, 0] @ (a / np.linalg.norm(a)), 0.0, None)
        return out

    def entry_links(self, idx: np.ndarray) -> np.ndarray:
        """(B, 15, 3) link probe points in H of table entries ``idx``.

        Joint origins and link midpoints of thumb, index, middle; the distal midpoint is
        left out (it lies next to the contact by design). Computed for the whole table on
        first use (offline work of the table, ~1 s for 10^6 samples) and shared by copies.
        """
        if self._links is None:
            self._links = _table_links(self.table)
        return self._links[idx].astype(float)

    def _collision_excess(self, R: np.ndarray, p: np.ndarray, idx: np.ndarray) -> np.ndarray:
        """(B,) worst probe excess (in cm) into the object or the table at the palm poses (R, p), entries idx (B,)."""
        s = self.settings
        B = len(idx)
        probes_H = np.concatenate([np.broadcast_to(self.base_probes, (B,) + self.base_probes.shape),
                                   np.broadcast_to(self.link_probes, (B,) + self.link_probes.shape),
                                   self.entry_links(idx)], axis=1)
        probes_O = R @ np.swapaxes(probes_H, 1, 2)
        probes_O = np.swapaxes(probes_O, 1, 2) + p[:, None, :]
        need = np.where(np.arange(probes_O.shape[1]) >= len(self.base_probes), s.link_clearance, 0.0)
        into_object = (self.depth(probes_O) + need - s.screen_depth).max(axis=1)
        into_table = (self.table_clearance + need - probes_O[..., 2]).max(axis=1)
        return np.maximum(into_object, into_table) / 0.01


def _table_links(table: ReachabilityTable, chunk: int = 50_000) -> np.ndarray:
    """(N, 15, 3) float32 link probe points of every table entry (:meth:`HandScreen.entry_links`)."""
    fingers = allegro_fingers()
    out = np.empty((len(table), 15, 3), np.float32)
    for begin in range(0, len(table), chunk):
        q = table.q[begin:begin + chunk].astype(float)
        out[begin:begin + chunk] = np.concatenate(
            [finger_link_points(fingers[f], q[:, 4 * k:4 * k + 4])[:, :5] for k, f in enumerate(GRASP_FINGERS)], axis=1)
    return out


def _palm_face_grid(boxes, count: int = 5) -> np.ndarray:
    """(count², 3) points on the palm box's +x face (the side facing the object), in H."""
    c, h = boxes.centres[0], boxes.half[0]
    u = np.linspace(-1.0, 1.0, count)
    yy, zz = np.meshgrid(u * h[1], u * h[2], indexing="ij")
    return np.stack([np.full(yy.size, c[0] + h[0]), c[1] + yy.ravel(), c[2] + zz.ravel()], axis=1)
