"""The stability monitor as a Drake system: :class:`GmmStabilityEstimator` samples
g = (K, L, S) periodically, keeps the past samples the model's history features need,
and publishes :meth:`StabilityModel.assess`'s score and decision (HFTS §IV). The
mathematics is in :mod:`~drake_grasp.adaptation.stability_model` and
:mod:`~drake_grasp.adaptation.mixture`; this module only declares ports and state.
"""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from drake_grasp.adaptation.stability_model import NO_DATA, StabilityModel
from drake_grasp.errors import InvalidInputError

__all__ = ["GmmStabilityEstimator"]


class GmmStabilityEstimator(LeafSystem):
    """Monitors g = (K, L, S) with a :class:`StabilityModel`, sampled at ``period`` (s).

    A model with history features needs L at fixed lags: the system keeps the
    last max(lag)/period samples of L in its state (a ring buffer, filled from the first
    update; until it is full the oldest sample stands in), and of S as well for tactile
    history features (``dT``). Every lag must be a whole number of periods. Where a sample's
    L or S is non-finite, or S is flagged invalid, the last stored value stands in (the
    lags stay aligned in time; a dropout's zeros are never compared with later readings).

    Ports:
        input ``stiffness`` (3, N/m): the current K.
        input ``rest_length`` (3, m): the measured L.
        input ``tactile`` (57, N): the readings S.
        input ``tactile_valid`` (3, 0/1): per fingertip; any 0 → decision ``no_data``.
        output ``stability`` (4): the score compared with the threshold (Eq. 18's
            log-likelihood, or its ratio to Θ_u: :meth:`StabilityModel.score`), m_d, nearest component,
            decision (0 stable, 1 adapt, 2 gait, 3 no_data).
        output ``stiffness_adapted`` (3, N/m): E[K | L, S] (the input K when no_data).
        output ``rest_length_target`` (3, m): L* of the nearest component.
    """

    def __init__(self, model: StabilityModel, *, period: float = 0.02):
        super().__init__()
        if not (np.isfinite(period) and period > 0):
            raise InvalidInputError(f"estimator period must be > 0 s, got {period}")
        self.model = model
        self._steps = {}
        for lag in model.history_lags:
            n = lag / period
            if abs(n - round(n)) > 1e-6 or round(n) < 1:
                raise InvalidInputError(f"history lag {lag:g} s is not a whole number of estimator periods "
                                        f"({period:g} s)")
            self._steps[lag] = int(round(n))
        self._depth = max(self._steps.values(), default=0) + 1 if self._steps else 0
        self._width = 60 if model.tactile_history else 3  # one stored sample: L, or L and S
        self._K = self.DeclareVectorInputPort("stiffness", 3)
        self._L = self.DeclareVectorInputPort("rest_length", 3)
        self._S = self.DeclareVectorInputPort("tactile", 57)
        self._valid = self.DeclareVectorInputPort("tactile_valid", 3)
        # [outputs (10), samples stored (1), ring buffer (depth x width: L, or L and S), newest first]
        self._state = self.DeclareDiscreteState(np.r_[0.0, 0.0, 0.0, NO_DATA, np.zeros(6), 0.0,
                                                      np.zeros(self._width * self._depth)])
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)
        self.DeclareForcedDiscreteUpdateEvent(self._update)
        ticket = {self.discrete_state_ticket(self._state)}
        for name, lo, hi in (("stability", 0, 4), ("stiffness_adapted", 4, 7), ("rest_length_target", 7, 10)):
            self.DeclareVectorOutputPort(name, BasicVector(hi - lo), self._reader(lo, hi), ticket)

    def _reader(self, lo, hi):
        def calc(context, output):
            output.SetFromVector(context.get_discrete_state(self._state).value()[lo:hi])
        return calc

    def _update(self, context, discrete_state):
        K, L, S = self._K.Eval(context), self._L.Eval(context), self._S.Eval(context)
        valid = self._valid.Eval(context)
        old = context.get_discrete_state(self._state).value()
        count, ring = int(old[10]), old[11:].reshape(self._depth, self._width)
        history = None
        if self._depth:
            now = np.r_[L, S] if self._width == 60 else np.asarray(L, float)
            # An unusable part (non-finite L or S, or readings flagged invalid: the tactile
            # system reports a dropout as 0 N with valid = 0) repeats the last stored one,
            # so every lag still points at the same time and no dropout zeros are stored.
            bad = ~np.isfinite(now)
            if self._width == 60 and np.any(valid < 0.5):
                bad[3:] = True
            if count > 0:
                now = np.where(bad, ring[0], now)
            if count > 0 or not np.any(bad):
                ring = np.vstack([now[None, :], ring[:-1]])
                count = min(count + 1, self._depth)
            history = {lag: ring[min(n, max(count - 1, 0))] for lag, n in self._steps.items()}
        finite = np.all(np.isfinite(K)) and np.all(np.isfinite(L)) and np.all(np.isfinite(S))
        a = None
        if finite and not np.any(valid < 0.5) and not (self._depth and count == 0):
            a = self.model.assess(K, L, S, history)
            if not (np.isfinite(a["score"]) and np.isfinite(a["mahalanobis"])):
                a = None  # a non-finite score counts as no data
        if a is None:
            # Finite sentinels (no NaN leaves this system): very unlikely, far, no component.
            x = np.r_[-1e9, 1e9, -1, NO_DATA, np.where(np.isfinite(K), K, 0.0), np.where(np.isfinite(L), L, 0.0)]
        else:
            x = np.r_[a["score"], a["mahalanobis"], a["nearest"], a["decision"], a["stiffness"],
                      a["rest_length_target"]]
        discrete_state.get_mutable_vector(self._state).SetFromVector(np.r_[x, count, ring.ravel()])
