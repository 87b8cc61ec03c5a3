"""Gaussian-mixture maths for the stability model Θ (HFTS Eq. 18, §IV): fitting,
log-likelihood, squared Mahalanobis distances and Gaussian mixture regression (GMR,
after Li et al. 2014). Plain numpy (scikit-learn only to fit); no Drake types.

A mixture is (weights π (n,), means μ (n, d), covariances Σ (n, d, d)).
:class:`Mixture` factorises the covariances once, because the stability estimator
evaluates the same mixture every sample; :class:`Regression` does the same for GMR.
"""

from __future__ import annotations

import numpy as np

from drake_grasp.errors import InvalidInputError

__all__ = ["Mixture", "Regression", "check_weights", "fit_mixture", "gmr", "log_gaussians", "logsumexp"]


def check_weights(w: np.ndarray, what: str) -> None:
    """Raises InvalidInputError unless ``w`` is finite, positive and sums to 1."""
    if not (np.all(np.isfinite(w)) and np.all(w > 0) and abs(float(np.sum(w)) - 1.0) < 1e-6):
        raise InvalidInputError(f"{what} weights must be finite, > 0 and sum to 1; got {np.round(w, 6).tolist()}")


def fit_mixture(z: np.ndarray, n_components: int, seed: int, n_fits: int = 1):
    """(weights, means, covariances) of a full-covariance Gaussian mixture fitted on z
    (scikit-learn, ``reg_covar`` 1e-3, 2 initialisations). ``n_fits`` > 1 pools that many
    fits with seeds seed … seed + n_fits − 1 into one mixture of n_fits × n_components
    components, each fit's weights divided by n_fits (seed-bagging: the average of the
    fits' densities, itself a mixture, so Eq. 18, the Mahalanobis gating and GMR keep their
    form; measured on new grasps in docs/stability.md)."""
    from sklearn.mixture import GaussianMixture

    if int(n_fits) != n_fits or n_fits < 1:
        raise InvalidInputError(f"n_fits must be a whole number >= 1, got {n_fits}")
    fits = [GaussianMixture(n_components=n_components, covariance_type="full", reg_covar=1e-3,
                            random_state=seed + i, n_init=2).fit(z) for i in range(int(n_fits))]
    return (np.concatenate([g.weights_ for g in fits]) / len(fits), np.vstack([g.means_ for g in fits]),
            np.concatenate([g.covariances_ for g in fits]))


def logsumexp(a: np.ndarray, axis: int) -> np.ndarray:
    """log Σ exp(a) along ``axis``, shifted by the maximum for range."""
    m = np.max(a, axis=axis, keepdims=True)
    return (m + np.log(np.sum(np.exp(a - m), axis=axis, keepdims=True))).squeeze(axis)


class Mixture:
    """A Gaussian mixture with its Cholesky factors computed once: the estimator evaluates
    the same mixture every sample, and a seed-bagged model has 40–60 components (the
    factorisations were most of the time an update took)."""

    def __init__(self, weights, means, covariances):
        self.log_weights = np.log(np.asarray(weights, float))
        self.means = np.atleast_2d(np.asarray(means, float))
        covariances = np.asarray(covariances, float)
        d = self.means.shape[1]
        chol = np.linalg.cholesky(covariances)
        self.inv_chol = np.linalg.solve(chol, np.broadcast_to(np.eye(d), chol.shape))  # L⁻¹, (n, d, d)
        self.log_norm = -np.sum(np.log(np.diagonal(chol, axis1=1, axis2=2)), axis=1) - 0.5 * d * np.log(2 * np.pi)

    def log_gaussians(self, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """log N(z | μ_i, Σ_i) (N, n) and squared Mahalanobis distances (N, n)."""
        z = np.atleast_2d(np.asarray(z, float))
        n = len(self.means)
        if len(z) * n <= 4096:  # a few samples: all components at once
            y = np.einsum("kij,knj->kni", self.inv_chol, z[None, :, :] - self.means[:, None, :])
            m2 = np.sum(y * y, axis=2).T
        else:  # training-sized batches: one component at a time (memory)
            m2 = np.empty((len(z), n))
            for i in range(n):
                y = (z - self.means[i]) @ self.inv_chol[i].T
                m2[:, i] = np.sum(y * y, axis=1)
        return self.log_norm[None, :] - 0.5 * m2, m2

    def log_likelihood(self, z, logn: np.ndarray | None = None) -> np.ndarray | float:
        """log Σ_i w_i N(z | μ_i, Σ_i): a float for one z (d,), else (N,). ``logn``: the
        :meth:`log_gaussians` of z if already computed."""
        z = np.asarray(z, float)
        if logn is None:
            logn, _ = self.log_gaussians(z)
        ll = logsumexp(self.log_weights[None, :] + logn, axis=1)
        return float(ll[0]) if z.ndim == 1 else ll


class Regression:
    """GMR of the first ``out_dims`` coordinates on the rest (see :func:`gmr`), with the
    marginal mixture over x and the gains Σ_yx Σ_xx⁻¹ computed once."""

    def __init__(self, weights, means, covariances, out_dims: int):
        means, covariances = np.atleast_2d(np.asarray(means, float)), np.asarray(covariances, float)
        k = self.k = int(out_dims)
        self.marginal = Mixture(weights, means[:, k:], covariances[:, k:, k:])
        self.mean_y, self.mean_x = means[:, :k], means[:, k:]
        self.gain = np.transpose(np.linalg.solve(covariances[:, k:, k:], covariances[:, k:, :k]), (0, 2, 1))  # (n, k, d-k)

    def predict(self, x) -> np.ndarray:
        """E[y | x]: (N, out_dims), or (out_dims,) for one x (d - out_dims,)."""
        x = np.asarray(x, float)
        single = x.ndim == 1
        x = np.atleast_2d(x)
        logn, _ = self.marginal.log_gaussians(x)
        logh = self.marginal.log_weights[None, :] + logn
        h = np.exp(logh - logsumexp(logh, axis=1)[:, None])  # (N, n)
        y = np.zeros((len(x), self.k))
        for i in range(len(h[0])):
            y += h[:, i:i + 1] * (self.mean_y[i] + (x - self.mean_x[i]) @ self.gain[i].T)
        return y[0] if single else y


def log_gaussians(z: np.ndarray, means: np.ndarray, covariances: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """log N(z | μ_i, Σ_i) (N, n) and squared Mahalanobis distances (N, n)."""
    return Mixture(np.ones(len(means)) / len(means), means, covariances).log_gaussians(z)


def gmr(weights, means, covariances, x, out_dims) -> np.ndarray:
    """Gaussian mixture regression E[y | x] with y = the first ``out_dims`` coordinates.

    E[y | x] = Σ_i h_i(x) (μ_y,i + Σ_yx,i Σ_xx,i⁻¹ (x - μ_x,i)),
    h_i(x) ∝ π_i N(x | μ_x,i, Σ_xx,i).

    Args:
        weights: π (n,); means (n, d); covariances (n, d, d).
        x: the conditioning coordinates (N, d - out_dims) or (d - out_dims,).
        out_dims: how many leading coordinates are regressed.
    Returns:
        (N, out_dims), or (out_dims,) for one x.
    """
    return Regression(weights, means, covariances, out_dims).predict(x)
