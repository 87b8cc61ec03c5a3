"""Simulated fingertip tactile arrays: 19 electrodes per fingertip, BioTac-like.

The paper's grasp state carries S ∈ R^57: three SynTouch BioTac sensors (thumb, index,
middle) with 19 electrodes each (HFTS §IV). Here each electrode reads a share (N) of the
contact force on its fingertip sphere.

**Layout** (:func:`electrode_directions`), unit directions in the distal link frame L
(sphere centre at ``<finger>_tip``; +z along the finger, +x the pad) about the pad axis
``a = (cos 30°, 0, sin 30°)``: 1 at ``a``, 6 on a ring at 25° (azimuths 0°, 60°, ...),
12 on a ring at 55° (azimuths 15°, 45°, ...): the pad hemisphere's central 70° cap.

**Kernel** (:func:`electrode_readings`). A contact with normal force f_n (N) and
tangential force f_t at sphere direction c is spread by a von Mises–Fisher kernel,

    w_k = exp(κ (e_k · c_eff - 1)),    s_k = f_n w_k / Σ_j w_j,

so one contact's readings sum to f_n; shear moves the pressure centroid: c_eff is c
tilted along f_t by ``shear_gain · |f_t| / f_n`` rad (at most 45°). Defaults κ = 12
(1/e at 24°) and ``shear_gain`` = 0.5.

**Hydroelastic pressure** (:func:`pressure_readings`; ``source="auto"`` picks it when the
plant uses hydroelastic contact). Electrode k integrates the pressure over its Voronoi
cell on the sphere, s_k = ∫_{cell k} p dA ≈ Σ_j p_j A_j (N), the samples j being the
triangles each contact-surface face is cut into about its centroid (the field is linear
on a face, so the sum over all cells is the exact pressure integral). No shear tilt;
point pairs Drake still reports are added through the kernel.

**Faults** (seeded): Gaussian noise (N), a constant bias per electrode (N), and dropout
(an electrode reads NaN with probability ``dropout``). :class:`TactileSensor` replaces
non-finite readings with 0 and reports which fingertips are valid.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.multibody.plant import ContactResults
from pydrake.systems.framework import BasicVector, LeafSystem

from drake_grasp.errors import InvalidInputError

__all__ = [
    "ELECTRODES_PER_TIP",
    "TACTILE_FINGERS",
    "TACTILE_SOURCES",
    "TactileNoise",
    "TactileSensor",
    "electrode_cells",
    "electrode_directions",
    "electrode_readings",
    "pressure_readings",
    "sanitize_readings",
]

TACTILE_FINGERS = ("thumb", "index", "middle")
"""Fingertips with a tactile array, in the order of the 57 readings."""
ELECTRODES_PER_TIP = 19
PAD_TILT = np.radians(30.0)  # pad axis from +x toward +z of the distal link
RING_POLAR = (np.radians(25.0), np.radians(55.0))
TIP_BODIES = {"index": "link_3", "middle": "link_7", "ring": "link_11", "thumb": "link_15"}


def _orthonormal_basis(a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    helper = np.array([0.0, 1.0, 0.0]) if abs(a[1]) < 0.9 else np.array([1.0, 0.0, 0.0])
    u = np.cross(helper, a)
    u /= np.linalg.norm(u)
    return u, np.cross(a, u)


def electrode_directions() -> np.ndarray:
    """The 19 electrode directions (19, 3), unit vectors in the distal link frame."""
    a = np.array([np.cos(PAD_TILT), 0.0, np.sin(PAD_TILT)])
    u, v = _orthonormal_basis(a)
    dirs = [a]
    for polar, count, phase in ((RING_POLAR[0], 6, 0.0), (RING_POLAR[1], 12, np.radians(15.0))):
        for k in range(count):
            az = phase + 2 * np.pi * k / count
            dirs.append(np.cos(polar) * a + np.sin(polar) * (np.cos(az) * u + np.sin(az) * v))
    return np.array(dirs)


_ELECTRODES = electrode_directions()


def electrode_readings(directions, normal_forces, tangential_forces=None, *, kappa: float = 12.0,
                       shear_gain: float = 0.5, electrodes: np.ndarray | None = None) -> np.ndarray:
    """Readings (19,) in N of one fingertip from its contacts (see the module docstring).

    Args:
        directions: (n, 3) contact directions c in the link frame (need not be unit).
        normal_forces: (n,) normal force pressing into the fingertip, N (negatives count 0).
        tangential_forces: (n, 3) tangential force in the link frame, N; None for none.
        kappa: vMF concentration (> 0).
        shear_gain: centroid tilt per unit shear ratio |f_t|/f_n (rad).
    """
    e = _ELECTRODES if electrodes is None else electrodes
    c = np.atleast_2d(np.asarray(directions, float))
    fn = np.clip(np.atleast_1d(np.asarray(normal_forces, float)), 0.0, None)
    out = np.zeros(len(e))
    if len(c) == 0:
        return out
    c = c / np.linalg.norm(c, axis=1, keepdims=True)
    if tangential_forces is not None:
        ft = np.atleast_2d(np.asarray(tangential_forces, float))
        ft = ft - np.sum(ft * c, axis=1, keepdims=True) * c  # keep only the tangential part
        mag = np.linalg.norm(ft, axis=1)
        tilt = shear_gain * mag / np.maximum(fn, 1e-9)
        tilt = np.minimum(tilt, np.pi / 4)
        t_hat = ft / np.maximum(mag, 1e-12)[:, None]
        c = np.cos(tilt)[:, None] * c + np.sin(tilt)[:, None] * t_hat
    w = np.exp(kappa * (c @ e.T - 1.0))  # (n, 19)
    w /= w.sum(axis=1, keepdims=True)
    return fn @ w


def electrode_cells(directions, electrodes: np.ndarray | None = None) -> np.ndarray:
    """The electrode (0..18) whose Voronoi cell on the sphere holds each direction (n,)."""
    e = _ELECTRODES if electrodes is None else electrodes
    c = np.atleast_2d(np.asarray(directions, float))
    return np.argmax(c @ e.T, axis=1)  # nearest on the sphere = largest cosine; |c| does not matter


def pressure_readings(directions, pressures, areas, *, electrodes: np.ndarray | None = None) -> np.ndarray:
    """Readings (19,) in N of one fingertip from a sampled pressure field (module docstring).

    Args:
        directions: (n, 3) from the sphere centre to each surface sample, link frame.
        pressures: (n,) Pa at the samples (negatives count 0).
        areas: (n,) m² of surface each sample stands for.
    """
    e = _ELECTRODES if electrodes is None else electrodes
    p = np.clip(np.atleast_1d(np.asarray(pressures, float)), 0.0, None)
    a = np.atleast_1d(np.asarray(areas, float))
    if p.shape != a.shape or len(np.atleast_2d(directions)) != len(p):
        raise InvalidInputError(f"need one pressure and area per direction, got {np.shape(directions)}, "
                                f"{p.shape}, {a.shape}")
    if len(p) == 0:
        return np.zeros(len(e))
    return np.bincount(electrode_cells(directions, e), weights=p * a, minlength=len(e))


def _surface_samples(surface) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Samples of a ContactSurface's pressure: every face (triangle or polygon) is cut
    into triangles (its centroid, v_j, v_j+1); each sample is one such triangle's centroid
    (n, 3, world), mean pressure (n, Pa) and area (n, m²). The pressure is linear on each
    face, so Σ pressure · area is the exact integral of p over the surface."""
    if surface.is_triangle():
        mesh, field = surface.tri_mesh_W(), surface.tri_e_MN()
    else:
        mesh, field = surface.poly_mesh_W(), surface.poly_e_MN()
    pos = np.array([mesh.vertex(v) for v in range(mesh.num_vertices())]).reshape(-1, 3)
    pv = np.array([field.EvaluateAtVertex(v) for v in range(mesh.num_vertices())])
    cents, press, areas = [], [], []
    for f in range(surface.num_faces()):
        el = mesh.element(f)
        idx = np.array([el.vertex(j) for j in range(el.num_vertices())])
        c = np.asarray(mesh.element_centroid(f), float)
        pc = float(field.EvaluateCartesian(f, c))
        a, b = pos[idx], pos[np.roll(idx, -1)]
        cents.append((c + a + b) / 3.0)
        press.append((pc + pv[idx] + pv[np.roll(idx, -1)]) / 3.0)
        areas.append(0.5 * np.linalg.norm(np.cross(a - c, b - c), axis=1))
    if not cents:
        return np.zeros((0, 3)), np.zeros(0), np.zeros(0)
    return np.concatenate(cents), np.concatenate(press), np.concatenate(areas)


TACTILE_SOURCES = ("auto", "point", "hydroelastic")


@dataclasses.dataclass
class TactileNoise:
    """Sensor faults. ``noise`` and ``bias`` are standard deviations in N; ``dropout``
    the probability that an electrode reads NaN in a sample; ``seed`` seeds all three."""

    noise: float = 0.0
    bias: float = 0.0
    dropout: float = 0.0
    seed: int = 0

    def validate(self) -> "TactileNoise":
        for name in ("noise", "bias"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value >= 0):
                raise InvalidInputError(f"tactile {name} must be a finite standard deviation >= 0 N, got {value}")
        if not 0.0 <= self.dropout <= 1.0:
            raise InvalidInputError(f"tactile dropout must be a probability in [0, 1], got {self.dropout}")
        return self


def sanitize_readings(readings: np.ndarray, min_valid_fraction: float = 0.5) -> tuple[np.ndarray, np.ndarray]:
    """Non-finite readings → 0; a fingertip is valid if at least ``min_valid_fraction``
    of its 19 electrodes were finite. Returns (readings (57,), valid (3,) as 0/1)."""
    r = np.asarray(readings, float).reshape(len(TACTILE_FINGERS), ELECTRODES_PER_TIP)
    finite = np.isfinite(r)
    valid = finite.mean(axis=1) >= min_valid_fraction
    return np.where(finite, r, 0.0).ravel(), valid.astype(float)



class TactileSensor(LeafSystem):
    """Tactile arrays on the thumb, index and middle fingertips (module docstring).

    Sampled at ``period`` (s); outputs hold between samples.

    ``source``: ``point`` (point-pair forces through the kernel), ``hydroelastic`` (the
    pressure fields integrated over the electrode cells, plus any fallback point pairs)
    or ``auto`` (default: ``hydroelastic`` if the plant's contact model is hydroelastic,
    else ``point``). See the module docstring.

    Ports:
        input ``contact_results`` (ContactResults): the station's contact results.
        input ``body_poses`` (list of RigidTransform): the station's body poses X_WB.
        output ``tactile`` (57, N): electrode readings, thumb 0–18, index 19–37,
            middle 38–56; non-finite samples replaced by 0.
        output ``tactile_valid`` (3, 0/1): per fingertip (thumb, index, middle), 1 if
            at least half of its electrodes gave a finite sample.
        output ``fingertip_forces`` (3, N): total normal force per fingertip (noise-free).
    """

    def __init__(self, plant, allegro_instance, *, noise: TactileNoise | None = None,
                 period: float = 0.01, kappa: float = 12.0, shear_gain: float = 0.5, source: str = "auto"):
        super().__init__()
        if not (np.isfinite(period) and period > 0):
            raise InvalidInputError(f"tactile period must be > 0 s, got {period}")
        if source not in TACTILE_SOURCES:
            from drake_grasp.errors import UnknownNameError

            raise UnknownNameError("tactile source", source, TACTILE_SOURCES)
        if source == "auto":
            from pydrake.multibody.plant import ContactModel

            source = "point" if plant.get_contact_model() == ContactModel.kPoint else "hydroelastic"
        self.source = source
        self._noise = (noise or TactileNoise()).validate()
        self._kappa, self._shear = float(kappa), float(shear_gain)
        bodies = [plant.GetBodyByName(TIP_BODIES[f], allegro_instance) for f in TACTILE_FINGERS]
        self._body_index = {int(b.index()): k for k, b in enumerate(bodies)}
        self._tip_offsets = [plant.GetFrameByName(f"{f}_tip", allegro_instance).GetFixedPoseInBodyFrame()
                             for f in TACTILE_FINGERS]
        self._bodies = [int(b.index()) for b in bodies]
        self._geometry_tip = {gid: k for k, b in enumerate(bodies) for gid in plant.GetCollisionGeometriesForBody(b)}
        self._period = float(period)
        n = ELECTRODES_PER_TIP * len(TACTILE_FINGERS)
        bias_rng = np.random.default_rng([self._noise.seed, 0])
        self._bias = bias_rng.normal(0.0, self._noise.bias, n) if self._noise.bias > 0 else np.zeros(n)
        self._contacts = self.DeclareAbstractInputPort("contact_results", AbstractValue.Make(ContactResults()))
        self._poses = self.DeclareAbstractInputPort("body_poses", AbstractValue.Make([RigidTransform()]))
        self._state = self.DeclareDiscreteState(n + 3 + 3)
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)
        self.DeclareForcedDiscreteUpdateEvent(self._update)
        self.DeclareVectorOutputPort("tactile", BasicVector(n), lambda c, o: o.SetFromVector(
            c.get_discrete_state(self._state).value()[:n]), {self.discrete_state_ticket(self._state)})
        self.DeclareVectorOutputPort("tactile_valid", BasicVector(3), lambda c, o: o.SetFromVector(
            c.get_discrete_state(self._state).value()[n:n + 3]), {self.discrete_state_ticket(self._state)})
        self.DeclareVectorOutputPort("fingertip_forces", BasicVector(3), lambda c, o: o.SetFromVector(
            c.get_discrete_state(self._state).value()[n + 3:]), {self.discrete_state_ticket(self._state)})

    def ideal_readings(self, contact_results, poses) -> tuple[np.ndarray, np.ndarray]:
        """Noise-free readings (57,) and normal force per fingertip (3,)."""
        per_tip = [([], [], []) for _ in TACTILE_FINGERS]
        for i in range(contact_results.num_point_pair_contacts()):
            info = contact_results.point_pair_contact_info(i)
            a, b = int(info.bodyA_index()), int(info.bodyB_index())
            # contact_force is the force on body B; the fingertip may be either body.
            for body, sign in ((a, -1.0), (b, 1.0)):
                k = self._body_index.get(body)
                if k is None:
                    continue
                X_WL = poses[self._bodies[k]]
                R_LW = X_WL.rotation().inverse()
                p_WT = X_WL.multiply(self._tip_offsets[k].translation())
                p_WC = info.contact_point()
                c_W = p_WC - p_WT
                if np.linalg.norm(c_W) < 1e-9:
                    continue
                c_W = c_W / np.linalg.norm(c_W)
                f_W = sign * info.contact_force()
                fn = float(-f_W @ c_W)  # presses toward the centre
                ft_W = f_W + fn * c_W
                per_tip[k][0].append(R_LW.multiply(c_W))
                per_tip[k][1].append(fn)
                per_tip[k][2].append(R_LW.multiply(ft_W))
        readings = np.zeros((len(TACTILE_FINGERS), ELECTRODES_PER_TIP))
        forces = np.zeros(len(TACTILE_FINGERS))
        for k, (dirs, fns, fts) in enumerate(per_tip):
            if dirs:
                readings[k] += electrode_readings(np.array(dirs), np.array(fns), np.array(fts),
                                                  kappa=self._kappa, shear_gain=self._shear)
                forces[k] += float(np.clip(fns, 0, None).sum())
        if self.source == "hydroelastic":
            for i in range(contact_results.num_hydroelastic_contacts()):
                surface = contact_results.hydroelastic_contact_info(i).contact_surface()
                tips = {self._geometry_tip.get(gid) for gid in (surface.id_M(), surface.id_N())} - {None}
                if not tips:
                    continue
                centroids, pressures, areas = _surface_samples(surface)
                for k in tips:  # both ids on fingertips: two fingertips pressed together
                    X_WL = poses[self._bodies[k]]
                    p_WT = X_WL.multiply(self._tip_offsets[k].translation())
                    dirs_L = (X_WL.rotation().inverse().matrix() @ (centroids - p_WT).T).T
                    s = pressure_readings(dirs_L, pressures, areas)
                    readings[k] += s
                    forces[k] += float(s.sum())
        return readings.ravel(), forces

    def _update(self, context, discrete_state):
        raw, forces = self.ideal_readings(self._contacts.Eval(context), self._poses.Eval(context))
        nz = self._noise
        # One generator per sample, keyed by (seed, sample index): the same seed gives the
        # same faults whatever ran before in this process.
        rng = np.random.default_rng([nz.seed, 1, int(round(context.get_time() / self._period))])
        raw = raw + self._bias
        if nz.noise > 0:
            raw = raw + rng.normal(0.0, nz.noise, raw.shape)
        if nz.dropout > 0:
            raw = np.where(rng.random(raw.shape) < nz.dropout, np.nan, raw)
        readings, valid = sanitize_readings(raw)
        discrete_state.get_mutable_vector(self._state).SetFromVector(np.concatenate([readings, valid, forces]))
