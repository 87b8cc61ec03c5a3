"""Joint-space paths for the pipeline's turn: a minimum-jerk move through waypoints, the
clearance check of a straight segment, and RRT-Connect with shortcuts (pure numpy; the
clearance is any function q → margin (m), >= 0 where clear)."""

from __future__ import annotations

import dataclasses as dc

import numpy as np


@dc.dataclass(frozen=True)
class JointMove:
    """A joint-space path through ``waypoints``, minimum jerk on each segment (rest at every
    waypoint; rad, s).

    Attributes:
        waypoints: (k, 7) arm configurations, the start first and the goal last.
        durations: (k - 1,) s per segment; every joint within its velocity and acceleration limits.
        min_margin: smallest (distance - safety distance) along the checked path (m).
        turn_deg: palm turn from the start to the goal orientation (deg).
        reason: why the move was chosen (for the sequencer's log).
        record: JSON-able details.
    """

    waypoints: np.ndarray
    durations: np.ndarray
    min_margin: float
    turn_deg: float
    reason: str
    record: dict = dc.field(default_factory=dict)

    @property
    def q_start(self) -> np.ndarray:
        return self.waypoints[0]

    @property
    def q_goal(self) -> np.ndarray:
        return self.waypoints[-1]

    @property
    def duration(self) -> float:
        return float(np.sum(self.durations))

    def sample(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """(q (7, rad), v (7, rad/s)) at ``t`` s after the start (held at the ends)."""
        for k, T in enumerate(self.durations):
            if t < T or k == len(self.durations) - 1:
                u = min(max(t / T, 0.0), 1.0)
                s = 10 * u**3 - 15 * u**4 + 6 * u**5
                ds = (30 * u**2 - 60 * u**3 + 30 * u**4) / T
                dq = self.waypoints[k + 1] - self.waypoints[k]
                return self.waypoints[k] + s * dq, ds * dq
            t -= T
        raise AssertionError("unreachable")


def move_duration(q0, q1, v_max, a_max) -> float:
    """Shortest minimum-jerk duration (s) of q0 → q1 within ``v_max`` (rad/s, per joint or scalar)
    and ``a_max`` (rad/s^2): peak speed 15/8 |dq|/T, peak acceleration 10/sqrt(3) |dq|/T^2."""
    dq = np.abs(np.asarray(q1, float) - np.asarray(q0, float))
    v_max = np.broadcast_to(np.asarray(v_max, float), dq.shape)
    a_max = np.broadcast_to(np.asarray(a_max, float), dq.shape)
    return float(max(np.max(1.875 * dq / v_max), np.max(np.sqrt(10 / np.sqrt(3) * dq / a_max)), 1e-3))


def path_margin(margin_fn, q0, q1, max_step: float = 0.05) -> float:
    """Smallest ``margin_fn(q)`` (m) at configurations sampled on the straight joint path q0 → q1,
    no joint moving more than ``max_step`` rad between samples (both ends included)."""
    q0, q1 = np.asarray(q0, float), np.asarray(q1, float)
    n = max(1, int(np.ceil(np.max(np.abs(q1 - q0)) / max_step)))
    return min(float(margin_fn(q0 + u * (q1 - q0))) for u in np.linspace(0.0, 1.0, n + 1))


def rrt_connect(margin_fn, q_a, q_b, lower, upper, rng, *, step: float = 0.4, check_step: float = 0.05,
                iterations: int = 1500):
    """A joint path (list of (7,) configurations, q_a first, q_b last) whose straight segments keep
    ``margin_fn >= 0`` at samples every ``check_step`` rad, by RRT-Connect (Kuffner & LaValle 2000)
    within [lower, upper]; None after ``iterations`` samples."""
    trees = [([np.asarray(q_a, float)], [-1]), ([np.asarray(q_b, float)], [-1])]

    def clear(q0, q1) -> bool:
        return path_margin(margin_fn, q0, q1, check_step) >= 0.0

    def extend(tree, q_to):
        nodes, parents = tree
        i = int(np.argmin([np.linalg.norm(n - q_to) for n in nodes]))
        d = q_to - nodes[i]
        dist = float(np.linalg.norm(d))
        q_new = q_to if dist <= step else nodes[i] + d * (step / dist)
        if not clear(nodes[i], q_new):
            return None
        nodes.append(q_new)
        parents.append(i)
        return len(nodes) - 1

    def branch(tree, i):
        nodes, parents = tree
        out = []
        while i >= 0:
            out.append(nodes[i])
            i = parents[i]
        return out

    for _ in range(iterations):
        q_rand = rng.uniform(lower, upper)
        i = extend(trees[0], q_rand)
        if i is not None:
            q_new = trees[0][0][i]
            while True:  # connect the other tree to q_new
                j = extend(trees[1], q_new)
                if j is None:
                    break
                if np.allclose(trees[1][0][j], q_new):
                    path = branch(trees[0], i)[::-1] + branch(trees[1], j)[1:]
                    return path if np.allclose(path[0], q_a) else path[::-1]
        trees.reverse()
    return None


def shortcut(margin_fn, path, rng, *, tries: int = 60, check_step: float = 0.05) -> list:
    """``path`` with random pairs of waypoints joined where the straight segment is clear."""
    path = list(path)
    for _ in range(tries):
        if len(path) <= 2:
            break
        i, j = sorted(rng.choice(len(path), 2, replace=False))
        if j - i > 1 and path_margin(margin_fn, path[i], path[j], check_step) >= 0.0:
            path = path[: i + 1] + path[j:]
    return path
