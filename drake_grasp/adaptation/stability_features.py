"""Features of the grasp state g = (K, L, S) for the stability model Θ
(:mod:`~drake_grasp.adaptation.stability`): tactile reductions and the history features
of the rest lengths. Pure numpy; see that module's docstring for what each is for.
"""

from __future__ import annotations

import numpy as np

from drake_grasp.errors import InvalidInputError

__all__ = ["HISTORY_KINDS", "TACTILE_FEATURES", "history_features", "history_width", "parse_history",
           "tactile_features"]

TACTILE_FEATURES = ("pca", "moments", "centroid")
HISTORY_KINDS = ("absdL", "ndL", "dL")


def parse_history(spec) -> tuple[tuple[str, float], ...]:
    """History features as (kind, lag s) pairs from ``"absdL:0.1,dL:1.0"`` or a sequence
    of such items. ``absdL``: log(10 µm + |L - L(t - lag)|) (3), the rest lengths' recent
    change, a slip signal; ``ndL``: log(10 µm + ||L - L(t - lag)||) (1); ``dL``:
    L - L(t - lag) (3, m), the signed drift of the rest lengths."""
    if spec is None or spec == "" or spec == ():
        return ()
    items = spec.split(",") if isinstance(spec, str) else list(spec)
    out = []
    for item in items:
        if isinstance(item, (tuple, list)):
            kind, lag = item
        else:
            kind, _, lag = str(item).strip().partition(":")
        try:
            lag = float(lag)
        except ValueError:
            raise InvalidInputError(f"history feature {item!r}: expected kind:lag_seconds") from None
        if kind not in HISTORY_KINDS or not (np.isfinite(lag) and lag > 0):
            raise InvalidInputError(f"history feature {item!r}: kind must be one of {HISTORY_KINDS} "
                                    "and the lag > 0 s")
        out.append((str(kind), lag))
    return tuple(out)


def history_features(L, history: dict, spec) -> np.ndarray:
    """The history block of g (N, ·) from the current L (N, 3) and ``history``: lag (s) →
    L at t - lag (N, 3). See :func:`parse_history`."""
    L = np.atleast_2d(np.asarray(L, float))
    cols = []
    for kind, lag in parse_history(spec):
        if lag not in history:
            raise InvalidInputError(f"history feature {kind}:{lag:g} needs L {lag:g} s earlier")
        dL = L - np.atleast_2d(np.asarray(history[lag], float))
        if kind == "absdL":
            cols.append(np.log(1e-5 + np.abs(dL)))
        elif kind == "ndL":
            cols.append(np.log(1e-5 + np.linalg.norm(dL, axis=1, keepdims=True)))
        else:
            cols.append(dL)
    return np.hstack(cols) if cols else np.zeros((len(L), 0))


def history_width(spec) -> int:
    return sum(1 if kind == "ndL" else 3 for kind, _ in parse_history(spec))


def tactile_features(S, kind: str) -> np.ndarray:
    """The tactile part of g before PCA: ``pca`` → the 57 readings themselves;
    ``moments`` → per fingertip log(1 + total/0.1 N) and the first moment Σ_k s_k e_k
    (N, 3 coordinates in the distal link frame), 12 numbers. The moment points where the
    pressure is; because shear tilts the pressure centroid by ``shear_gain``·|f_t|/f_n,
    its sideways part is about ``shear_gain``·|f_t| — the absolute tangential load, which
    carries the object's weight. ``centroid`` → the same with the moment divided by the
    total (the pressure centroid: where, and by the shear ratio how tilted)."""
    from drake_grasp.adaptation.tactile import electrode_directions

    S = np.atleast_2d(np.asarray(S, float))
    if kind == "pca":
        return S
    if kind not in ("moments", "centroid"):
        from drake_grasp.errors import UnknownNameError

        raise UnknownNameError("tactile feature", kind, TACTILE_FEATURES)
    S3 = np.clip(S.reshape(len(S), 3, 19), 0.0, None)
    total = S3.sum(axis=2)
    moment = np.einsum("nte,ed->ntd", S3, electrode_directions())  # N; its sideways part ≈ shear_gain |f_t|
    if kind == "centroid":
        moment = moment / np.maximum(total, 1e-6)[..., None]
    return np.concatenate([np.log1p(total / 0.1)[..., None], moment], axis=2).reshape(len(S), 12)
