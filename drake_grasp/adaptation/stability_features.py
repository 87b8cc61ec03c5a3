"""Features of the grasp state g = (K, L, S) for the stability model Θ
(:mod:`~drake_grasp.adaptation.stability_model`): tactile reductions and the history features
of the rest lengths. Pure numpy; see that module's docstring for what each is for.
"""

from __future__ import annotations

import numpy as np

from drake_grasp.errors import InvalidInputError

__all__ = ["HISTORY_KINDS", "TACTILE_FEATURES", "TACTILE_HISTORY_KINDS", "history_features", "history_width",
           "needs_tactile_history", "parse_history", "tactile_features"]

TACTILE_FEATURES = ("pca", "moments", "centroid")
HISTORY_KINDS = ("absdL", "ndL", "dL", "dT")
TACTILE_HISTORY_KINDS = ("dT",)  # need the past tactile readings too, not only L


def parse_history(spec) -> tuple[tuple[str, float], ...]:
    """History features as (kind, lag s) pairs from ``"absdL:0.1,dL:1.0"`` or a sequence
    of such items. ``absdL``: log(10 µm + |L - L(t - lag)|) (3), the rest lengths' recent
    change, a slip signal; ``ndL``: log(10 µm + ||L - L(t - lag)||) (1); ``dL``:
    L - L(t - lag) (3, m), the signed drift of the rest lengths; ``dT``: the change of the
    12 ``centroid`` tactile features (:func:`tactile_features`) over the lag (12): how the
    pressure, and its centroid, has moved on each fingertip (a slip signal the rest lengths
    see late). ``dT`` needs the past tactile readings as well (:func:`history_features`)."""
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


def history_features(L, history: dict, spec, S=None) -> np.ndarray:
    """The history block of g (N, ·) from the current L (N, 3) and ``history``: lag (s) →
    the measurement at t - lag, either L (N, 3) or L and S side by side (N, 60); ``dT``
    features need the latter and the current S (N, 57). See :func:`parse_history`."""
    L = np.atleast_2d(np.asarray(L, float))
    cols = []
    for kind, lag in parse_history(spec):
        if lag not in history:
            raise InvalidInputError(f"history feature {kind}:{lag:g} needs the measurement {lag:g} s earlier")
        past = np.atleast_2d(np.asarray(history[lag], float))
        if kind == "dT":
            if S is None or past.shape[1] != 60:
                raise InvalidInputError(f"history feature dT:{lag:g} needs the tactile readings now and "
                                        f"{lag:g} s earlier (history values of L and S, 60 wide)")
            cols.append(tactile_features(S, "centroid") - tactile_features(past[:, 3:], "centroid"))
            continue
        dL = L - past[:, :3]
        if kind == "absdL":
            cols.append(np.log(1e-5 + np.abs(dL)))
        elif kind == "ndL":
            cols.append(np.log(1e-5 + np.linalg.norm(dL, axis=1, keepdims=True)))
        else:
            cols.append(dL)
    return np.hstack(cols) if cols else np.zeros((len(L), 0))


def history_width(spec) -> int:
    return sum({"ndL": 1, "dT": 12}.get(kind, 3) for kind, _ in parse_history(spec))


def needs_tactile_history(spec) -> bool:
    """Whether the history features need past tactile readings (``dT``), not only L."""
    return any(kind in TACTILE_HISTORY_KINDS for kind, _ in parse_history(spec))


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
