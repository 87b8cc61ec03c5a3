"""The record of a held grasp: what is sampled during a hold, and when the object is lost.

:class:`HoldSampler` reads the adaptation systems of a diagram every sample (the grasp
state g = (K, L, S), the estimator's output, the supervisor's phase, the object's mass and
its displacement in the hand) and returns an :class:`EpisodeRecord`. The pipeline's hold
and the adaptation experiments' episodes use it, so they record the same thing the same way.

**Slip/drop.** The object is *lost* at the first sample where its centre of mass, in the
hand frame, has moved more than ``slip_distance`` (default 20 mm) from where it was when
the hold began, or where fewer than two fingertips touch it for ``contact_loss_time``
(0.2 s). That time is the record's ``drop_time``.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from drake_grasp.adaptation.stability_model import NO_DATA

__all__ = ["EpisodeRecord", "HoldSampler", "loss_check"]


@dataclasses.dataclass
class EpisodeRecord:
    """Samples (rows) of one episode; SI units. ``drop_time`` is NaN if never lost."""

    t: np.ndarray
    stiffness: np.ndarray  # (n, 3) N/m: the grasp's K (the supervisor's grasp_stiffness; not the isotropic K of a gait)
    rest_length: np.ndarray  # (n, 3) m, measured
    tactile: np.ndarray  # (n, 57) N
    tactile_valid: np.ndarray  # (n, 3)
    phase: np.ndarray  # (n,)
    stability: np.ndarray  # (n, 4): score (StabilityModel.score), m_d, nearest, decision
    mass: np.ndarray  # (n,) kg
    displacement: np.ndarray  # (n,) m, object in hand since the hold began
    contacts: np.ndarray  # (n,) fingertips touching
    hold_start: float
    drop_time: float
    stop_time: float  # when "unstable for more than unstable_stop s" ended the run, else NaN
    switch_log: list
    wall_time_s: float
    finite: bool

    @property
    def dropped(self) -> bool:
        return bool(np.isfinite(self.drop_time))


def loss_check(t: float, displacement: float, contacts: int, lost_since, slip_distance: float,
               contact_loss_time: float):
    """The episodes' loss rule for one hold sample: (lost_since, lost). The object is lost
    once it has moved more than ``slip_distance`` m in the hand since the hold began, or
    fewer than two fingertips have touched it for ``contact_loss_time`` s (``lost_since``:
    when that began, or None)."""
    lost_since = (lost_since if lost_since is not None else t) if contacts < 2 else None
    lost = displacement > slip_distance or (lost_since is not None and t - lost_since >= contact_loss_time)
    return lost_since, bool(lost)


class HoldSampler:
    """The per-sample rows of an :class:`EpisodeRecord` and the loss rule, read from the
    adaptation systems of a diagram: used by :func:`run_episode` and by
    :func:`~drake_grasp.pipeline.run_pipeline` (``record=``), so the two record the same
    thing the same way.

    Args:
        root: the diagram's root context; station: the station in it (object pose and mass).
        tactile, impedance, supervisor: the TactileSensor, VirtualFrameImpedanceController
            and supervisor systems; estimator: the GmmStabilityEstimator or None (the
            decision is then recorded as NO_DATA).
        slip_distance (m), contact_loss_time (s): :func:`loss_check`.
    """

    KEYS = ("t", "K", "L", "S", "valid", "phase", "stab", "mass", "disp", "n")

    def __init__(self, root, station, *, tactile, impedance, supervisor, estimator=None,
                 slip_distance: float = 0.02, contact_loss_time: float = 0.2):
        self.root, self.station = root, station
        self.pc = station.plant_context(root)
        self.hand = station.plant.GetBodyByName("hand_root", station.robot.allegro)
        self.com = np.asarray(station.grasp_object.com, float)
        self.tactile, self.impedance, self.supervisor = tactile, impedance, supervisor
        self.ctx = {name: sys.GetMyContextFromRoot(root) for name, sys in
                    (("tactile", tactile), ("impedance", impedance), ("supervisor", supervisor))}
        self.estimator = estimator
        self.est_ctx = estimator.GetMyContextFromRoot(root) if estimator is not None else None
        self.slip, self.loss_time = float(slip_distance), float(contact_loss_time)
        self.rows: dict[str, list] = {k: [] for k in self.KEYS}
        self.p_hold, self.drop_time, self.lost_since = None, np.nan, None

    @property
    def decision(self) -> int:
        """The estimator's decision at the last sample."""
        return int(self.rows["stab"][-1][3])

    def object_in_hand(self) -> np.ndarray:
        """The object's COM in the hand frame (m): the COM, not the body origin (a small
        tilt swings the bottom face far)."""
        return (self.hand.EvalPoseInWorld(self.pc).inverse()
                @ self.station.object_body.EvalPoseInWorld(self.pc)).multiply(self.com)

    def sample(self, t: float, hold: bool, p_rel=None) -> bool:
        """Appends one row; ``hold`` whether the hold has begun (the displacement counts
        from its first sample), ``p_rel`` :meth:`object_in_hand` if already computed.
        Returns True at the sample where the object is first lost."""
        p_rel = self.object_in_hand() if p_rel is None else p_rel
        r, c = self.rows, self.ctx
        if hold and self.p_hold is None:
            self.p_hold = np.asarray(p_rel, float)
        disp = float(np.linalg.norm(np.asarray(p_rel, float) - self.p_hold)) if self.p_hold is not None else 0.0
        forces = self.tactile.GetOutputPort("fingertip_forces").Eval(c["tactile"])
        n = int(np.sum(forces > 0.05))
        r["t"].append(t)
        # the grasp's K (what the estimator sees; during an isotropic gait the pre-gait K)
        r["K"].append(self.supervisor.GetOutputPort("grasp_stiffness").Eval(c["supervisor"]).copy())
        r["L"].append(self.impedance.GetOutputPort("rest_length_measured").Eval(c["impedance"]).copy())
        r["S"].append(self.tactile.GetOutputPort("tactile").Eval(c["tactile"]).copy())
        r["valid"].append(self.tactile.GetOutputPort("tactile_valid").Eval(c["tactile"]).copy())
        r["phase"].append(self.supervisor.GetOutputPort("phase").Eval(c["supervisor"])[0])
        r["stab"].append(self.estimator.GetOutputPort("stability").Eval(self.est_ctx).copy()
                         if self.est_ctx is not None else np.array([0.0, 0.0, -1.0, float(NO_DATA)]))
        r["mass"].append(float(self.station.object_mass(self.root)))
        r["disp"].append(disp)
        r["n"].append(n)
        if hold and np.isnan(self.drop_time):
            self.lost_since, lost = loss_check(t, disp, n, self.lost_since, self.slip, self.loss_time)
            if lost:
                self.drop_time = t
                return True
        return False

    def record(self, *, hold_start: float, stop_time: float = float("nan"), finite: bool = True,
               wall_time_s: float = 0.0) -> EpisodeRecord:
        """The :class:`EpisodeRecord` of the rows so far. ``finite`` is also False if a
        state row (K, L, phase, mass, displacement) is not finite; tactile readings may be
        NaN by design (dropout)."""
        a = {k: np.array(v, float) for k, v in self.rows.items()}
        finite = bool(finite and all(np.all(np.isfinite(a[k])) for k in ("K", "L", "phase", "mass", "disp")))
        log = list(self.supervisor.GetOutputPort("switch_log").Eval(self.ctx["supervisor"]))
        return EpisodeRecord(t=a["t"], stiffness=a["K"].reshape(-1, 3), rest_length=a["L"].reshape(-1, 3),
                             tactile=a["S"].reshape(-1, 57), tactile_valid=a["valid"].reshape(-1, 3),
                             phase=a["phase"], stability=a["stab"].reshape(-1, 4), mass=a["mass"],
                             displacement=a["disp"], contacts=a["n"].astype(int), hold_start=float(hold_start),
                             drop_time=float(self.drop_time), stop_time=float(stop_time), switch_log=log,
                             wall_time_s=float(wall_time_s), finite=finite)
