"""Virtual-frame impedance control of a three-fingertip grasp (HFTS §IV, §V-A).

Each fingertip i (thumb, index, middle) hangs on a virtual spring from the virtual
frame's centre o (Eq. 17, :mod:`~drake_grasp.adaptation.virtual_frame`). With commanded
rest length ℓ_i (m), current distance d_i = |p_i - o| and u_i = (p_i - o) / d_i, the
fingertip force (N, in the fingertips' frame) is

    F_i = R_o diag(K) R_o^T (ℓ_i - d_i) u_i  -  (1/3) Σ_j (same for j),

K = (K_x, K_y, K_z) the grasp stiffness in the virtual frame (N/m). Subtracting the mean
leaves only internal (squeezing) forces (two fingers against one thumb would otherwise
push the object toward the thumb). Commanding ℓ_i a little shorter than the contact
distance (the *squeeze depth*) presses the fingertips into the object with about K·depth.
The squeeze has zero net force, so every fingertip also gets the same spring-damper toward
the centre reference c (the virtual frame's origin when the hold began, H frame),
F_i += k_c (c - o) - d_c ȯ (ȯ the mean fingertip velocity): k_c and d_c carry the object's
weight (k_c = 400 N/m per fingertip lets 0.5 kg sag ~4 mm), while K, hence the friction
available, is what force adaptation changes. A gaiting fingertip f_o gets an extra spring
toward its new location p̂, F_fo += Γ d_p̂ (p̂ - p_fo), d_p̂ = |p̂ - p_fo| (HFTS §V-A).
With ``ImpedanceParams.gait_pinch`` the squeeze during a gait is balanced between the two
holding fingertips only, and they share the centre spring and damper (3/2 k_c, 3/2 d_c each).

Joint torques are τ = Σ_i J_i^T F_i (J_i the translational Jacobian of tip centre i with
respect to the 16 hand joints), clipped to the Allegro's ±0.7 N·m effort limit; the
station adds gravity compensation. K0 = (240, 40, 40) N/m keeps the paper's 6 : 1 : 1
ratio: with a 10 mm squeeze about 2.4 N along v_x (index → thumb), room to adapt before
a joint reaches 0.7 N·m.
"""

# No `from __future__ import annotations`: yaml_load_typed reads ImpedanceParams's field types.

import dataclasses

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from drake_grasp.adaptation.virtual_frame import DegenerateFrameError, rest_lengths, virtual_frame
from drake_grasp.errors import InvalidInputError

__all__ = [
    "DEFAULT_STIFFNESS",
    "HandJacobians",
    "ImpedanceParams",
    "VirtualFrameImpedanceController",
    "impedance_forces",
    "joint_torques",
]

DEFAULT_STIFFNESS = np.array([240.0, 40.0, 40.0])  # N/m, K0 (see the module docstring)
TIP_NAMES = ("thumb", "index", "middle")
NO_GAIT = -1


@dataclasses.dataclass
class ImpedanceParams:
    """Controller constants, the one home of the bounds the supervisor also uses.
    ``torque_limit`` N·m; ``gait_gain`` Γ in N/m²; ``max_stiffness`` N/m bounds every
    component of K (the controller clips K to it; the supervisor's force adaptation stops
    there); ``centre_stiffness`` k_c N/m per fingertip (the supervisor's load estimate too).
    (The squeeze depth, ℓ = L − depth, is the supervisor's:
    :class:`~drake_grasp.adaptation.supervisor_config.SupervisorConfig`.)"""

    torque_limit: float = 0.7
    gait_gain: float = 2000.0
    max_stiffness: float = 600.0  # N/m; bottle1 held most at K_x ≈ 600 (179 g at 240, 279 g at 600, 184 g at 1200)
    centre_stiffness: float = 400.0  # N/m per fingertip, k_c (module docstring)
    centre_damping: float = 4.0  # N·s/m per fingertip, d_c
    gait_pinch: bool = False  # during a gait: squeeze balanced between the two holding fingertips (module docstring)

    def applied_stiffness(self, stiffness) -> np.ndarray:
        """The K (3,) the controller actually applies for a commanded ``stiffness``: every
        component clipped to [0, ``max_stiffness``]. A recorder of the grasp state must store
        this, not the command (training data once recorded commanded K in (600, 800] N/m
        that had been applied as 600)."""
        return np.clip(np.asarray(stiffness, float), 0.0, self.max_stiffness)

    def validate(self) -> "ImpedanceParams":
        for name in ("torque_limit", "gait_gain", "max_stiffness", "centre_stiffness",
                     "centre_damping"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise InvalidInputError(f"impedance {name} must be finite and > 0, got {value}")
        return self


def impedance_forces(p, stiffness, rest_length, *, gait_finger: int = NO_GAIT, gait_target=None,
                     gait_gain: float = 2000.0, centre=None, centre_stiffness: float = 0.0,
                     centre_velocity=None, centre_damping: float = 0.0, gait_pinch: bool = False) -> np.ndarray:
    """Fingertip forces F (3, 3; thumb, index, middle; N) of the impedance law above.

    Args:
        p: fingertip centres (3, 3), m.
        stiffness: K (3,) in the virtual frame, N/m (>= 0).
        rest_length: commanded ℓ (3,), m.
        gait_finger: 0, 1, 2 (thumb, index, middle) for the fingertip being relocated, or -1.
        gait_target: p̂ (3,), m, in the frame of ``p``; needed when gait_finger >= 0.
        gait_gain: Γ, N/m².
        centre: the centre reference c (3,), m, or None (no centre spring).
        centre_stiffness: k_c, N/m per fingertip.
        centre_velocity: ȯ (3,), m/s, or None; centre_damping: d_c, N·s/m per fingertip.
        gait_pinch: while ``gait_finger`` gaits, balance the squeeze between the other two
            fingertips and give them the centre spring (module docstring).

    Raises:
        DegenerateFrameError: collinear fingertips.
        InvalidInputError: bad shapes, NaN, or negative stiffness.
    """
    p = np.asarray(p, float)
    K = np.asarray(stiffness, float)
    ell = np.asarray(rest_length, float)
    if K.shape != (3,) or ell.shape != (3,) or not (np.all(np.isfinite(K)) and np.all(np.isfinite(ell))):
        raise InvalidInputError(f"stiffness and rest_length must be finite (3,) arrays; got {K}, {ell}")
    if np.any(K < 0):
        raise InvalidInputError(f"stiffness must be >= 0 N/m, got {K}")
    frame = virtual_frame(p)
    offset = p - frame.origin
    d = np.linalg.norm(offset, axis=1)
    u = offset / np.maximum(d, 1e-9)[:, None]
    stretch = (ell - d)[:, None] * u  # (3, 3): spring displacement in the fingertips' frame
    K_frame = frame.R @ np.diag(K) @ frame.R.T
    if gait_finger != NO_GAIT and (gait_finger not in (0, 1, 2) or gait_target is None):
        raise InvalidInputError(f"gait_finger must be -1 or 0..2 with a gait_target; got {gait_finger}")
    F = stretch @ K_frame.T
    # the fingertips that carry the object, and the share of the centre spring each takes
    holding = [i for i in range(3) if not (gait_pinch and i == gait_finger)]
    share = np.zeros(3)
    share[holding] = 3.0 / len(holding)
    F[holding] -= F[holding].mean(axis=0)  # internal forces only: the squeeze does not push the object around
    if len(holding) < 3:
        F[gait_finger] = 0.0
    if centre is not None:
        c = np.asarray(centre, float)
        if c.shape != (3,) or not np.all(np.isfinite(c)):
            raise InvalidInputError(f"centre must be a finite (3,) point, got {centre}")
        F += share[:, None] * (centre_stiffness * (c - frame.origin))
    if centre_velocity is not None:
        F -= share[:, None] * (centre_damping * np.asarray(centre_velocity, float))
    if gait_finger != NO_GAIT:
        delta = np.asarray(gait_target, float) - p[gait_finger]
        F[gait_finger] += gait_gain * np.linalg.norm(delta) * delta
    return F


def joint_torques(jacobians, forces, torque_limit: float = 0.7) -> np.ndarray:
    """τ = Σ_i J_i^T F_i (16,), N·m, clipped to ±torque_limit.

    Args:
        jacobians: (3, 3, 16) translational Jacobians of the tip centres, same frame as F.
        forces: (3, 3) fingertip forces, N.
    """
    tau = np.einsum("fij,fi->j", np.asarray(jacobians, float), np.asarray(forces, float))
    return np.clip(tau, -torque_limit, torque_limit)


class HandJacobians:
    """Fingertip centres and translational Jacobians in the hand frame H (Drake plant).

    Uses the robot-only plant of :class:`~drake_grasp.station.kinematics.RobotKinematics`;
    the arm does not move H's view of the fingers, so the arm stays at zero.
    """

    def __init__(self, model_set: str = "local"):
        from drake_grasp.station.kinematics import RobotKinematics

        self.kin = RobotKinematics(model_set)
        plant = self.kin.plant
        self._tips = [plant.GetFrameByName(f"{n}_tip", self.kin.robot.allegro) for n in TIP_NAMES]
        self._columns = plant.GetVelocitiesFromArray(self.kin.robot.allegro, np.arange(plant.num_velocities()))
        self._columns = self._columns.astype(int)

    def __call__(self, hand_q) -> tuple[np.ndarray, np.ndarray]:
        """(p (3, 3) m, J (3, 3, 16)) for hand joint angles ``hand_q`` (16,), rad."""
        from pydrake.multibody.tree import JacobianWrtVariable

        plant, ctx, H = self.kin.plant, self.kin.context, self.kin.hand_frame
        self.kin.set(np.zeros(7), hand_q)
        p = np.array([f.CalcPose(ctx, H).translation() for f in self._tips])
        J = np.array([plant.CalcJacobianTranslationalVelocity(ctx, JacobianWrtVariable.kV, f, np.zeros(3), H, H)
                      [:, self._columns] for f in self._tips])
        return p, J


class VirtualFrameImpedanceController(LeafSystem):
    """The impedance law above, sampled at ``period`` (s), driving ``hand_torque_ff``.

    Ports:
        input ``hand_state`` (32): Allegro joint positions (rad) and velocities (rad/s).
        input ``stiffness`` (3, N/m): K in the virtual frame.
        input ``rest_length`` (3, m): commanded ℓ (thumb, index, middle).
        input ``gait_target`` (4): fingertip to relocate (0 thumb, 1 index, 2 middle,
            -1 none), then p̂ (3, m) in the hand frame H.
        input ``enabled`` (1): > 0.5 applies the torques; otherwise outputs zero torque.
        input ``grasp_centre`` (4): > 0.5 to hold the centre, then c (3, m, H).
        output ``hand_torque_ff`` (16, N·m): τ, clipped to ±``torque_limit``.
        output ``fingertip_positions`` (9, m): tip centres in H, thumb, index, middle.
        output ``rest_length_measured`` (3, m): L, the tips' distances from their centroid.
        output ``fingertip_forces_desired`` (9, N): F in H (zero when disabled or degenerate).
    """

    def __init__(self, *, model_set: str = "local", params: ImpedanceParams | None = None, period: float = 0.005):
        super().__init__()
        if not (np.isfinite(period) and period > 0):
            raise InvalidInputError(f"impedance period must be > 0 s, got {period}")
        self.params = (params or ImpedanceParams()).validate()
        self._jac = HandJacobians(model_set)
        self._hand = self.DeclareVectorInputPort("hand_state", 32)
        self._K = self.DeclareVectorInputPort("stiffness", 3)
        self._ell = self.DeclareVectorInputPort("rest_length", 3)
        self._gait = self.DeclareVectorInputPort("gait_target", 4)
        self._enabled = self.DeclareVectorInputPort("enabled", 1)
        self._centre = self.DeclareVectorInputPort("grasp_centre", 4)
        self._state = self.DeclareDiscreteState(16 + 9 + 3 + 9)
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)
        self.DeclareForcedDiscreteUpdateEvent(self._update)
        ticket = {self.discrete_state_ticket(self._state)}
        for name, lo, hi in (("hand_torque_ff", 0, 16), ("fingertip_positions", 16, 25),
                             ("rest_length_measured", 25, 28), ("fingertip_forces_desired", 28, 37)):
            self.DeclareVectorOutputPort(name, BasicVector(hi - lo), self._reader(lo, hi), ticket)

    def _reader(self, lo, hi):
        def calc(context, output):
            output.SetFromVector(context.get_discrete_state(self._state).value()[lo:hi])
        return calc

    def compute(self, hand_q, K, ell, gait, enabled, centre=None, hand_v=None) -> np.ndarray:
        """The state vector [τ (16), p (9), L (3), F (9)] for one sample (pure function);
        ``centre`` is the ``grasp_centre`` input (4) or None, ``hand_v`` (16, rad/s) or None."""
        p, J = self._jac(hand_q)
        L = rest_lengths(p)
        tau, F = np.zeros(16), np.zeros((3, 3))
        inputs_ok = np.all(np.isfinite(K)) and np.all(np.isfinite(ell)) and np.all(np.isfinite(gait))
        c, v = None, None
        if centre is not None and centre[0] > 0.5 and np.all(np.isfinite(centre[1:])):
            c = np.asarray(centre[1:], float)
            if hand_v is not None and np.all(np.isfinite(hand_v)):
                v_tips = np.einsum("fij,j->fi", J, np.asarray(hand_v, float))
                gaiting = int(round(gait[0])) if np.isfinite(gait[0]) else NO_GAIT
                if self.params.gait_pinch and gaiting in (0, 1, 2):  # the holding tips move with the object
                    v_tips = np.delete(v_tips, gaiting, axis=0)
                v = v_tips.mean(axis=0)
        if enabled > 0.5 and inputs_ok:
            K = self.params.applied_stiffness(K)
            finger = int(round(gait[0]))
            finger = finger if finger in (0, 1, 2) else NO_GAIT
            try:
                F = impedance_forces(p, K, ell, gait_finger=finger, gait_target=gait[1:],
                                     gait_gain=self.params.gait_gain, centre=c,
                                     centre_stiffness=self.params.centre_stiffness, centre_velocity=v,
                                     centre_damping=self.params.centre_damping,
                                     gait_pinch=self.params.gait_pinch)
                tau = joint_torques(J, F, self.params.torque_limit)
            except DegenerateFrameError:
                F = np.zeros((3, 3))  # no frame: leave the hand to its position hold
        return np.concatenate([tau, p.ravel(), L, F.ravel()])

    def _update(self, context, discrete_state):
        hand = self._hand.Eval(context)
        x = self.compute(hand[:16], self._K.Eval(context), self._ell.Eval(context), self._gait.Eval(context),
                         float(self._enabled.Eval(context)[0]), self._centre.Eval(context), hand[16:])
        discrete_state.get_mutable_vector(self._state).SetFromVector(x)
