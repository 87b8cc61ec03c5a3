"""Hand-level grasp properties of the criteria-based planner (Hester et al. §3.3–3.5, §4).

* **GQ** (Eqs. 17–19): GS is the convex hull of the primitive wrenches of unit forces along
  the pyramid edges of every contact (``contact_wrenches`` of :mod:`~drake_grasp.synthesis.quality`:
  normal component 1, torques scaled by λ); k_m = min{k : W ⊂ k GS} and GQ = 1 / k_m. For a
  polytope W given by its vertices t (the task wrenches), W ⊂ k GS iff every t lies in k GS, so
  GQ = min_t s*(t), s*(t) the largest s with s t ∈ GS (a ray cast from the origin to the hull's
  facets). Force closure is screened first with the batched ε of the same module; GQ is 0
  without it. With W the unit ball GQ would be ε itself (s*(t) >= ε / |t| always).
* **JTR** (§4, printed as Eq. 22; the exponent is not legible, read as Σ |τ_i| / τ_i,max):
  per task wrench t (physical N, N·m), the least JTR over contact forces in the linearised
  cones that balance t (a linear programme, HiGHS), τ = J_hᵀ f; the grasp's JTR is the
  largest over the task wrenches (the worst load). inf without force closure.
* **G_h** (Eq. 6): V_o = G_h θ̇, G_h = (G⁺)ᵀ J_h, G = [G_1 … G_n] the grip map (unitless as in
  :mod:`~drake_grasp.synthesis.criteria_transmission`), and **vtr(G_h)** (Eq. 20)
  = (U_majorᵀ (G_h G_hᵀ)⁻¹ U_major)^(-1/2).
* **η_f,i** (§3.4, printed as Eq. 22) = γ η_ftr,i + (1 − γ) η_vtr,i and **η_g** (Eq. 21)
  = γ η_ftr GQ + (1 − γ) η_vtr².

Task wrench files (``--task-wrenches``): JSON, a list of six-element wrenches
(f_x, f_y, f_z, τ_x, τ_y, τ_z) in N and N·m, object frame; or CSV/whitespace text, one per line.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from scipy.optimize import linprog
from scipy.spatial import ConvexHull, QhullError

from drake_grasp.errors import InvalidInputError
from drake_grasp.synthesis.quality import contact_wrenches, epsilon
from drake_grasp.synthesis.criteria_transmission import contact_maps

__all__ = [
    "grasp_matrix",
    "grasp_objective",
    "grasp_quality",
    "joint_torque_ratio",
    "load_task_wrenches",
    "selection_criterion",
    "unit_force_wrenches",
    "vtr_grasp_matrix",
]


def unit_force_wrenches() -> np.ndarray:
    """(6, 6) the paper's task wrench space: unit forces ±x, ±y, ±z in the object frame, no torque."""
    f = np.concatenate([np.eye(3), -np.eye(3)])
    return np.concatenate([f, np.zeros((6, 3))], axis=1)


def check_task_wrenches(wrenches) -> np.ndarray:
    """(k, 6) finite task wrenches with at least one non-zero (else InvalidInputError)."""
    w = np.atleast_2d(np.asarray(wrenches, float))
    if w.ndim != 2 or w.shape[1] != 6 or len(w) == 0:
        raise InvalidInputError(f"task wrenches must be a (k, 6) array (f_x, f_y, f_z, tau_x, tau_y, tau_z); "
                                f"got shape {w.shape}")
    if not np.all(np.isfinite(w)):
        raise InvalidInputError("task wrenches must be finite numbers")
    if not np.any(np.linalg.norm(w, axis=1) > 0):
        raise InvalidInputError("task wrenches are all zero: give at least one non-zero wrench")
    return w


def load_task_wrenches(path) -> np.ndarray:
    """Task wrenches from a JSON list or a CSV/text file of six numbers per line (module doc)."""
    path = Path(path)
    if not path.is_file():
        raise InvalidInputError(f"task wrench file {path} does not exist")
    text = path.read_text()
    try:
        data = json.loads(text) if path.suffix.lower() == ".json" else [
            [float(x) for x in line.replace(",", " ").split()] for line in text.splitlines()
            if line.strip() and not line.lstrip().startswith("#")]
    except (ValueError, json.JSONDecodeError) as e:
        raise InvalidInputError(f"task wrench file {path}: not a list of six numbers per wrench ({e})") from None
    try:
        return check_task_wrenches(data)
    except (ValueError, TypeError):
        raise InvalidInputError(f"task wrench file {path}: every wrench needs six numbers") from None


def _scaled(task: np.ndarray, torque_scale: float) -> np.ndarray:
    """Task wrenches in the unitless wrench coordinates of ``contact_wrenches`` (torques times λ)."""
    return np.concatenate([task[:, :3], torque_scale * task[:, 3:]], axis=1)


def _ray_scale(hull_points: np.ndarray, task: np.ndarray) -> float:
    """min over task wrenches t of max{s : s t ∈ conv(hull_points)} (origin inside the hull)."""
    try:
        eq = ConvexHull(hull_points).equations
    except QhullError:
        eq = ConvexHull(hull_points, qhull_options="QJ").equations
    normal, offset = eq[:, :-1], -eq[:, -1]  # n·x <= offset inside; offset > 0 (origin inside)
    proj = task @ normal.T  # (k, facets)
    with np.errstate(divide="ignore"):
        s = np.where(proj > 1e-15, offset / np.where(proj > 1e-15, proj, 1.0), np.inf)
    reach = s.min(axis=1)  # how far along each t the hull extends
    reach = reach[np.linalg.norm(task, axis=1) > 0]
    return float(max(reach.min(), 0.0))


def grasp_quality(points, normals, task_wrenches=None, *, mu: float, num_edges: int = 4, center=None,
                  torque_scale: float) -> np.ndarray:
    """GQ of Eqs. 17–19 for a batch of grasps (module doc).

    Args:
        points, normals: (B, m, 3) contacts (m) and outward unit normals, object frame.
        task_wrenches: (k, 6) in N and N·m (default :func:`unit_force_wrenches`).
        mu, num_edges: the linearised friction cones (4 edges: the paper's pyramid).
        center: torque centre (3,), m (the centre of mass).
        torque_scale: λ (1/m), one value for all grasps (the same as ε's).

    Returns:
        (B,) GQ >= 0; 0 without force closure.
    """
    task = _scaled(check_task_wrenches(unit_force_wrenches() if task_wrenches is None else task_wrenches),
                   float(torque_scale))
    p, n = np.asarray(points, float), np.asarray(normals, float)
    eps = np.atleast_1d(epsilon(p, n, mu=mu, num_edges=num_edges, center=center, torque_scale=torque_scale))
    gq = np.zeros(len(eps))
    if np.any(eps > 0):
        w = contact_wrenches(p[eps > 0], n[eps > 0], mu=mu, num_edges=num_edges, center=center,
                             torque_scale=torque_scale)
        gq[eps > 0] = [_ray_scale(g.reshape(-1, 6), task) for g in w]
    return gq


def _edge_forces(normals: np.ndarray, mu: float, num_edges: int, points: np.ndarray, center) -> np.ndarray:
    """(m, E, 3) edge forces (normal component 1) of one grasp, the tangents of ``contact_wrenches``."""
    w = contact_wrenches(points, normals, mu=mu, num_edges=num_edges, center=center, torque_scale=1.0)
    return w[..., :3]


def joint_torque_ratio(points, normals, jacobians, tau_max, task_wrenches=None, *, mu: float,
                       num_edges: int = 4, center=None) -> float:
    """JTR of one grasp (module doc): max over task wrenches of the least Σ |τ_i| / τ_i,max.

    Args:
        points, normals: (m, 3) contacts (m) and outward unit normals, object frame.
        jacobians: (m, 3, k) contact-point Jacobians of the contacting fingers in O (m/rad).
        tau_max: joint torque limits, scalar or (m k,) (N·m).
        task_wrenches: (t, 6) in N, N·m (default unit forces).

    Returns:
        JTR (unitless); inf where some task wrench cannot be balanced (no force closure).
    """
    task = check_task_wrenches(unit_force_wrenches() if task_wrenches is None else task_wrenches)
    p, n = np.asarray(points, float), np.asarray(normals, float)
    J = np.asarray(jacobians, float)
    m, k = J.shape[0], J.shape[2]
    c = np.zeros(3) if center is None else np.asarray(center, float)
    F = _edge_forces(n, mu, num_edges, p, c)  # (m, E, 3)
    E = F.shape[1]
    wrench = np.concatenate([F, np.cross((p - c)[:, None, :], F)], axis=-1).reshape(m * E, 6).T  # (6, mE)
    torque = np.zeros((m * k, m * E))  # τ = J_hᵀ f, f = Σ α edge forces
    for i in range(m):
        torque[i * k:(i + 1) * k, i * E:(i + 1) * E] = J[i].T @ F[i].T
    limit = np.broadcast_to(np.asarray(tau_max, float), (m * k,))
    nv, nj = m * E, m * k
    cost = np.concatenate([np.zeros(nv), 1.0 / limit])
    A_ub = np.block([[torque, -np.eye(nj)], [-torque, -np.eye(nj)]])
    A_eq = np.concatenate([wrench, np.zeros((6, nj))], axis=1)
    worst = 0.0
    for t in task:
        res = linprog(cost, A_ub=A_ub, b_ub=np.zeros(2 * nj), A_eq=A_eq, b_eq=-t, bounds=(0, None), method="highs")
        if res.status != 0:
            return float("inf")
        worst = max(worst, float(res.fun))
    return worst


def grasp_matrix(points, jacobians, *, center, length: float) -> np.ndarray:
    """G_h (Eq. 6) of one grasp: (6, m k) = (G⁺)ᵀ J_h, unitless (lengths over L).

    Args:
        points: (m, 3) contacts (m); jacobians: (m, 3, k) contact-point Jacobians in O (m/rad).
    """
    p, J = np.asarray(points, float), np.asarray(jacobians, float) / float(length)
    G = np.concatenate(list(contact_maps(p, center, length)), axis=1)  # (6, 3m)
    m, _, k = J.shape
    Jh = np.zeros((3 * m, m * k))
    for i in range(m):
        Jh[3 * i:3 * i + 3, i * k:(i + 1) * k] = J[i]
    return np.linalg.pinv(G).T @ Jh


def vtr_grasp_matrix(Gh: np.ndarray, u_major: np.ndarray) -> float:
    """Eq. 20: (U_majorᵀ (G_h G_hᵀ)⁻¹ U_major)^(-1/2); 0 when G_h G_hᵀ is singular."""
    M = np.asarray(Gh, float) @ np.asarray(Gh, float).T
    u = np.asarray(u_major, float)
    sv = np.linalg.svd(M, compute_uv=False)
    if sv[-1] <= 1e-12 * max(sv[0], 1e-300):
        return 0.0
    return float(1.0 / np.sqrt(u @ np.linalg.solve(M, u)))


def _check_gamma(gamma: float) -> float:
    gamma = float(gamma)
    if not (np.isfinite(gamma) and 0.0 <= gamma <= 1.0):
        raise InvalidInputError(f"gamma must be in [0, 1] (< 0.5 motion tasks, > 0.5 force tasks); got {gamma}")
    return gamma


def selection_criterion(eta_ftr_i, eta_vtr_i, gamma: float):
    """η_f,i = γ η_ftr,i + (1 − γ) η_vtr,i (§3.4): the finger ranking of the preliminary grasp."""
    g = _check_gamma(gamma)
    return g * np.asarray(eta_ftr_i, float) + (1.0 - g) * np.asarray(eta_vtr_i, float)


def grasp_objective(eta_ftr, eta_vtr, gq, gamma: float):
    """η_g = γ η_ftr GQ + (1 − γ) η_vtr² (Eq. 21): the objective of the direct search."""
    g = _check_gamma(gamma)
    return g * np.asarray(eta_ftr, float) * np.asarray(gq, float) + (1.0 - g) * np.asarray(eta_vtr, float) ** 2
