"""Attractor/repeller Newton field for the reach path (reach paper §2.2), in any dimension.

The paper's iteration (§2.2.2) sums separate Newton steps on the attractor polynomial
``H_A(z) = prod_i (z - a_i)`` and on each obstacle set's ``H_Rj(z) = prod_k (z - r_jk)``;
taken literally it diverges (``docs/reach.md``, deviations). Implemented instead is
**one Newton step on the product**

    F(z) = H_A(z) / prod_j H_Rj(z)^(κ_j w_j(z)),
    z_{k+1} = z_k - F/F' = z_k - 1 / (H_A'/H_A - sum_j κ_j w_j H_Rj'/H_Rj),

whose zeros (the attractors) are reached quadratically and whose poles (the repellers)
repel; ``F/F'`` points along ``-∇U``, ``U = log|F|``, so a path cannot pass through a
repeller. ``w_j(z) = 1 - smoothstep(d_j(z) / influence_radius)`` confines each set's
influence (frozen within a step). Gains come from class entropies (lower entropy,
stronger pull or push), ``g = 1 / max(v, ENTROPY_FLOOR)``; under the step-length limit
``max_step`` only the ratios ``κ_j = v_A / v_Rj`` shape the path (T: κ = 0.8; S: κ = 0.25).

In vector form ``H'/H`` becomes ``conj`` of ``∇ log|H| = sum_k (x - r_k) / |x - r_k|^2`` and
the step is ``Δx = -∇U / |∇U|^2``, the Newton step with the gradient pseudo-inverse on
``f(x) = exp U(x)``: in 2D the complex step above; the same code runs in 3D
(:mod:`.palm_field`).

Units: positions in metres in the robot (SI); the paper's 2D example (``PAPER_*``) uses
abstract units. All lengths (``max_step``, ``tol``, ``influence_radius``,
``obstacle_radius``) are in the units of the positions.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from drake_grasp.errors import InvalidInputError

#: Entropies below this are clipped so a certain class (entropy 0) has a finite gain.
ENTROPY_FLOOR = 0.05


class FieldStatus(str, enum.Enum):
    """How a field iteration ended."""

    CONVERGED = "converged"  #: within ``tol`` of an attractor
    SINGULAR = "singular"  #: ∇U ≈ 0: critical point of F, the Newton step is undefined
    STALLED = "stalled"  #: no net progress over a window (e.g. circling a saddle)
    DIVERGED = "diverged"  #: left the region around the scene
    MAX_ITERATIONS = "max_iterations"


@dataclass(frozen=True)
class FieldResult:
    """Result of :meth:`ReachField.run`.

    Attributes:
        status: how the iteration ended.
        path: (k+1, dim) positions, start included; always finite.
        iterations: number of steps taken.
        attractor_index: index of the attractor reached (CONVERGED only), else -1.
        min_clearance: per obstacle set, the smallest distance from the path to a repeller
            of that set (``inf`` for an empty set).
        collided: the path came within ``obstacle_radius`` of some repeller.
    """

    status: FieldStatus
    path: np.ndarray
    iterations: int
    attractor_index: int
    min_clearance: tuple[float, ...]
    collided: bool

    @property
    def converged(self) -> bool:
        return self.status is FieldStatus.CONVERGED

    @property
    def final(self) -> np.ndarray:
        return self.path[-1]


def gains_from_entropies(v_attractor: float, v_repellers: Sequence[float]) -> np.ndarray:
    """Relative repeller strengths ``κ_j = g_Rj / g_A = max(v_A, floor) / max(v_Rj, floor)``."""
    values = np.asarray([v_attractor, *v_repellers], dtype=float)
    if not np.all(np.isfinite(values)) or np.any(values < 0):
        raise InvalidInputError(f"entropies must be finite and >= 0, got {values.tolist()}")
    v = np.maximum(values, ENTROPY_FLOOR)
    return v[0] / v[1:]


def as_points(name: str, x, dim: int | None) -> np.ndarray:
    arr = np.asarray(x, dtype=float)
    if arr.ndim == 1:
        arr = arr[None, :]
    if arr.ndim != 2 or (dim is not None and arr.shape[1] != dim) or arr.shape[1] not in (2, 3):
        want = f"(n, {dim})" if dim else "(n, 2) or (n, 3)"
        raise InvalidInputError(f"{name} must have shape {want}, got {np.shape(x)}")
    if not np.all(np.isfinite(arr)):
        raise InvalidInputError(f"{name} contains NaN or inf: {arr.tolist()}")
    return arr


def _smoothstep_weight(d: np.ndarray, radius: float) -> np.ndarray:
    t = np.clip(d / radius, 0.0, 1.0)
    return 1.0 - t * t * (3.0 - 2.0 * t)


class ReachField:
    """The attractor/repeller Newton field; immutable, cheap to rebuild on new beliefs.

    Args:
        attractors: (n_A, dim) targets, dim 2 or 3.
        repeller_sets: one (n_j, dim) array per obstacle set (class).
        entropies: ``(v_A, [v_R1, v_R2, ...])`` class entropies of the target class and
            of each obstacle set (reach paper §2.2.2; e.g. T = (1, [1.25, 1.25])).
        influence_radius: distance beyond which an obstacle set has no effect (> 0).
        obstacle_radius: clearance below which a path counts as a collision; an
            attractor closer than this to a repeller is rejected (>= 0).
        max_step: step-length limit (> 0).
        tol: convergence radius around an attractor (> 0).
        max_iterations: iteration limit of :meth:`run`.
        singular_tol: ``|∇U| * max_step`` below this means the Newton step is undefined.
        stall_window, stall_fraction: STALLED when the net displacement over the last
            ``stall_window`` steps is below ``stall_fraction * stall_window * max_step``.
        divergence_factor: DIVERGED beyond this many scene radii from the scene centre.

    Raises:
        InvalidInputError: bad shapes, NaN, no attractor, wrong number of entropies,
            non-positive lengths, or an attractor inside an obstacle.
    """

    def __init__(
        self,
        attractors,
        repeller_sets: Sequence = (),
        entropies: tuple[float, Sequence[float]] | None = None,
        *,
        influence_radius: float = 1.0,
        obstacle_radius: float = 0.0,
        max_step: float = 0.05,
        tol: float = 1e-6,
        max_iterations: int = 2000,
        singular_tol: float = 1e-12,
        stall_window: int = 60,
        stall_fraction: float = 0.02,
        divergence_factor: float = 10.0,
    ):
        a = as_points("attractors", attractors, None)
        dim = a.shape[1]
        sets = [as_points(f"repeller_sets[{j}]", r, dim) for j, r in enumerate(repeller_sets)]
        if entropies is None:
            entropies = (1.0, [1.0] * len(sets))
        v_a, v_r = entropies
        v_r = list(v_r)
        if len(v_r) != len(sets):
            raise InvalidInputError(
                f"{len(sets)} repeller sets but {len(v_r)} repeller entropies; give one per set"
            )
        for name, value in (("influence_radius", influence_radius), ("max_step", max_step), ("tol", tol)):
            if not (np.isfinite(value) and value > 0):
                raise InvalidInputError(f"{name} must be finite and > 0, got {value}")
        if not (np.isfinite(obstacle_radius) and obstacle_radius >= 0):
            raise InvalidInputError(f"obstacle_radius must be finite and >= 0, got {obstacle_radius}")
        if int(max_iterations) < 1 or int(stall_window) < 2:
            raise InvalidInputError("max_iterations must be >= 1 and stall_window >= 2")
        all_r = np.concatenate(sets) if sets else np.zeros((0, dim))
        if len(all_r):
            gap = np.linalg.norm(a[:, None, :] - all_r[None, :, :], axis=2)
            i, k = np.unravel_index(np.argmin(gap), gap.shape)
            if gap[i, k] <= max(obstacle_radius, 1e-12):
                raise InvalidInputError(
                    f"attractor {a[i].tolist()} is inside an obstacle: {gap[i, k]:.3g} from "
                    f"repeller {all_r[k].tolist()}, obstacle_radius is {obstacle_radius}"
                )
        self.dim = dim
        self.attractors = a
        self.repeller_sets = tuple(sets)
        self.entropies = (float(v_a), tuple(float(v) for v in v_r))
        self.kappa = gains_from_entropies(v_a, v_r) if sets else np.zeros(0)
        self.influence_radius = float(influence_radius)
        self.obstacle_radius = float(obstacle_radius)
        self.max_step = float(max_step)
        self.tol = float(tol)
        self.max_iterations = int(max_iterations)
        self.singular_tol = float(singular_tol)
        self.stall_window = int(stall_window)
        self.stall_fraction = float(stall_fraction)
        # Flat arrays for the vectorised step: all points, the set of each point
        # (-1 for attractors) and the base charge (+1 attractor, -κ_j repeller).
        self._points = np.concatenate([a, all_r])
        self._n_a = len(a)
        self._set_sizes = np.array([len(r) for r in sets], dtype=int)
        self._set_starts = np.concatenate([[0], np.cumsum(self._set_sizes)[:-1]]).astype(int)
        self._kappa_per_point = np.repeat(self.kappa, self._set_sizes)
        self._has_repellers = len(all_r) > 0
        pad = (lambda p: np.pad(p, ((0, 0), (0, 3 - dim))).tolist())
        self._attractor_list = pad(a)
        self._repeller_lists = [(float(k), pad(r)) for k, r in zip(self.kappa, sets)]
        centre = self._points.mean(axis=0)
        radius = max(np.max(np.linalg.norm(self._points - centre, axis=1)), self.influence_radius)
        self._centre = centre
        self._escape_radius = divergence_factor * radius

    # -- the field ----------------------------------------------------------------
    def grad_log_f(self, x: np.ndarray) -> np.ndarray:
        """``∇U(x)`` for (N, dim) points (frozen weights); inf entries near a root."""
        diff = x[:, None, :] - self._points[None, :, :]
        r2 = np.einsum("nkd,nkd->nk", diff, diff)
        with np.errstate(divide="ignore", invalid="ignore"):
            terms = diff / r2[:, :, None]
        charge = np.empty(r2.shape)
        charge[:, : self._n_a] = 1.0
        if self._has_repellers:
            dist_r = np.sqrt(r2[:, self._n_a :])
            nearest = np.minimum.reduceat(dist_r, self._set_starts, axis=1)
            w = _smoothstep_weight(nearest, self.influence_radius)
            charge[:, self._n_a :] = -np.repeat(w * self.kappa, self._set_sizes, axis=1)
            # A zero-weight repeller contributes nothing, even at its own position.
            terms[:, self._n_a :][charge[:, self._n_a :] == 0.0] = 0.0
        return np.einsum("nk,nkd->nd", charge, terms)

    def step_many(self, x) -> np.ndarray:
        """One Newton step for each row of ``x`` (N, dim); never NaN.

        At a root (an attractor or a repeller) the step is 0; where ``∇U ≈ 0`` (a critical
        point of F) the point does not move either — :meth:`run` reports SINGULAR there.
        """
        x = np.asarray(x, dtype=float)
        g = self.grad_log_f(x)
        g2 = np.einsum("nd,nd->n", g, g)
        ok = np.all(np.isfinite(g), axis=1) & (np.sqrt(g2) * self.max_step > self.singular_tol)
        step = np.zeros_like(x)
        step[ok] = -g[ok] / g2[ok, None]
        length = np.linalg.norm(step, axis=1)
        too_long = length > self.max_step
        step[too_long] *= (self.max_step / length[too_long])[:, None]
        return x + step

    def step(self, x) -> np.ndarray:
        """One Newton step from position ``x`` (dim,): the next desired position.

        Raises:
            InvalidInputError: ``x`` has the wrong shape or is not finite.
        """
        x = np.asarray(x, dtype=float)
        if x.shape != (self.dim,) or not np.all(np.isfinite(x)):
            raise InvalidInputError(f"position must be a finite ({self.dim},) vector, got {x!r}")
        return np.array(self._step_scalar(x.tolist()))

    def _step_scalar(self, x: list[float]) -> list[float]:
        # Same arithmetic as step_many in plain Python floats, unrolled to 3 coordinates
        # (2D scenes carry z = 0): for the few points of a reach scene this beats numpy's
        # per-call overhead several times over, which matters at the control rate.
        px, py = x[0], x[1]
        pz = x[2] if self.dim == 3 else 0.0
        gx = gy = gz = 0.0
        for ax, ay, az in self._attractor_list:
            dx, dy, dz = px - ax, py - ay, pz - az
            r2 = dx * dx + dy * dy + dz * dz
            if r2 == 0.0:
                return list(x)
            gx += dx / r2
            gy += dy / r2
            gz += dz / r2
        radius = self.influence_radius
        for kappa, pts in self._repeller_lists:
            sx = sy = sz = 0.0
            nearest2 = math.inf
            for rx, ry, rz in pts:
                dx, dy, dz = px - rx, py - ry, pz - rz
                r2 = dx * dx + dy * dy + dz * dz
                if r2 < nearest2:
                    nearest2 = r2
                if r2 == 0.0:
                    return list(x)
                sx += dx / r2
                sy += dy / r2
                sz += dz / r2
            t = math.sqrt(nearest2) / radius
            if t >= 1.0:
                continue
            c = kappa * (1.0 - t * t * (3.0 - 2.0 * t))
            gx -= c * sx
            gy -= c * sy
            gz -= c * sz
        g2 = gx * gx + gy * gy + gz * gz
        if not (math.isfinite(g2) and math.sqrt(g2) * self.max_step > self.singular_tol):
            return list(x)
        sx, sy, sz = -gx / g2, -gy / g2, -gz / g2
        length = math.sqrt(sx * sx + sy * sy + sz * sz)
        if length > self.max_step:
            scale = self.max_step / length
            sx, sy, sz = sx * scale, sy * scale, sz * scale
        if self.dim == 3:
            return [px + sx, py + sy, pz + sz]
        return [px + sx, py + sy]

    # -- iteration ----------------------------------------------------------------
    def clearance(self, path: np.ndarray) -> tuple[float, ...]:
        """Smallest distance from the points of ``path`` to each obstacle set."""
        return tuple(
            float(np.min(np.linalg.norm(path[:, None, :] - r[None, :, :], axis=2))) if len(r) else np.inf
            for r in self.repeller_sets
        )

    def run(self, start) -> FieldResult:
        """Iterate from ``start`` until convergence or failure; never raises on failure.

        Raises:
            InvalidInputError: ``start`` is not a finite (dim,) vector or lies inside an
                obstacle (within ``obstacle_radius`` of a repeller).
        """
        x = np.asarray(start, dtype=float)
        if x.shape != (self.dim,) or not np.all(np.isfinite(x)):
            raise InvalidInputError(f"start must be a finite ({self.dim},) vector, got {start!r}")
        if self._has_repellers and self.obstacle_radius > 0:
            d = np.linalg.norm(self._points[self._n_a :] - x, axis=1)
            if np.min(d) < self.obstacle_radius:
                raise InvalidInputError(f"start {x.tolist()} is inside an obstacle (clearance {np.min(d):.3g})")
        path = [x]
        status = FieldStatus.MAX_ITERATIONS
        attractor = -1
        for _ in range(self.max_iterations):
            dist_a = np.linalg.norm(self.attractors - x, axis=1)
            if np.min(dist_a) <= self.tol:
                status, attractor = FieldStatus.CONVERGED, int(np.argmin(dist_a))
                break
            g = self.grad_log_f(x[None, :])[0]
            if np.all(np.isfinite(g)) and np.linalg.norm(g) * self.max_step <= self.singular_tol:
                status = FieldStatus.SINGULAR
                break
            x = np.array(self._step_scalar(x.tolist()))
            path.append(x)
            if np.linalg.norm(x - self._centre) > self._escape_radius:
                status = FieldStatus.DIVERGED
                break
            w = self.stall_window
            if len(path) > w and np.linalg.norm(path[-1] - path[-1 - w]) < self.stall_fraction * w * self.max_step:
                status = FieldStatus.STALLED
                break
        else:
            dist_a = np.linalg.norm(self.attractors - x, axis=1)
            if np.min(dist_a) <= self.tol:
                status, attractor = FieldStatus.CONVERGED, int(np.argmin(dist_a))
        arr = np.asarray(path)
        clearance = self.clearance(arr)
        collided = bool(self._has_repellers and min(clearance) < self.obstacle_radius)
        return FieldResult(status, arr, len(path) - 1, attractor, clearance, collided)

    def basins(self, points, iterations: int | None = None) -> np.ndarray:
        """Which attractor each of (N, dim) ``points`` reaches (-1: none), vectorised.

        Runs ``iterations`` (default ``max_iterations``) steps on all points together; a
        point counts as converged once it is within ``tol`` of an attractor.
        """
        x = as_points("points", points, self.dim).copy()
        label = np.full(len(x), -1)
        active = np.ones(len(x), dtype=bool)
        for _ in range(iterations or self.max_iterations):
            d = np.linalg.norm(x[active, None, :] - self.attractors[None], axis=2)
            hit = np.min(d, axis=1) <= self.tol
            idx = np.flatnonzero(active)
            label[idx[hit]] = np.argmin(d[hit], axis=1)
            active[idx[hit]] = False
            if not active.any():
                break
            x[active] = self.step_many(x[active])
        return label


# -- convenience ----------------------------------------------------------------------
def reach_path_2d(start, attractors, repeller_sets, entropies, **kwargs) -> FieldResult:
    """Run the 2D field from ``start``; kwargs go to :class:`ReachField`."""
    return ReachField(attractors, repeller_sets, entropies, **kwargs).run(start)


#: The reach paper's 2D example (§2.2.3). Repellers as printed; the attractor
#: coordinates are unreadable in the scan, these two (3, 1) and (4.5, 4.5) are our choice.
PAPER_ATTRACTORS = np.array([[3.0, 1.0], [4.5, 4.5]])
PAPER_REPELLERS = (
    np.array([[1.5, 3.0], [2.5, 2.0], [3.5, 3.5]]),  # PYRD
    np.array([[1.0, 1.0], [2.0, 4.0], [4.0, 3.0], [5.0, 2.0]]),  # LSHP
)
#: Entropy settings (v_A, [v_PYRD, v_LSHP]) of the paper's T and S trajectories.
PAPER_SETTINGS = {"T": (1.0, (1.25, 1.25)), "S": (0.5, (2.0, 2.0))}
