"""The GMM stability model: Eq. 18, Mahalanobis distance, GMR, decisions, files."""

import numpy as np
import pytest
from scipy.stats import multivariate_normal

from drake_grasp.errors import InvalidInputError

from drake_grasp.adaptation.mixture import gmr
from drake_grasp.adaptation.stability_model import ADAPT, GAIT, NO_DATA, STABLE, StabilityModel
from drake_grasp.adaptation.stability_system import GmmStabilityEstimator


def test_gmr_matches_a_hand_computed_two_component_case():
    # y = first coordinate, x = second. Component 1: mean (0, 0), cov [[1, .5], [.5, 1]];
    # component 2: mean (2, 4), cov [[2, 0], [0, 1]]; weights 0.3 / 0.7.
    w = np.array([0.3, 0.7])
    mu = np.array([[0.0, 0.0], [2.0, 4.0]])
    cov = np.array([[[1.0, 0.5], [0.5, 1.0]], [[2.0, 0.0], [0.0, 1.0]]])
    x = 1.0
    # By hand: h_i ∝ w_i N(x | mu_x,i, s_xx,i); N(1|0,1) = 0.2419707, N(1|4,1) = 0.0044318.
    h1, h2 = 0.3 * 0.2419707, 0.7 * 0.0044318
    h1, h2 = h1 / (h1 + h2), h2 / (h1 + h2)
    # Conditional means: m1 = 0 + 0.5 (1 - 0) = 0.5; m2 = 2 + 0 = 2.
    expected = h1 * 0.5 + h2 * 2.0
    assert gmr(w, mu, cov, np.array([x]), 1)[0] == pytest.approx(expected, rel=1e-5)  # 7-digit pdfs
    assert expected == pytest.approx(0.5615, abs=1e-4)


def _model(threshold=-12.0):
    rng = np.random.default_rng(0)
    d = 6 + 2
    means = np.stack([np.zeros(d), np.full(d, 3.0)])
    A = rng.normal(size=(2, d, d)) * 0.2
    cov = np.eye(d)[None] + A @ A.transpose(0, 2, 1)
    pca = np.zeros((2, 57))
    pca[0, :19] = 1 / np.sqrt(19)
    pca[1, 19:38] = 1 / np.sqrt(19)
    return StabilityModel(weights=[0.4, 0.6], means=means, covariances=cov, feature_mean=np.zeros(d),
                          feature_scale=np.ones(d), pca_mean=np.zeros(57), pca_components=pca, threshold=threshold)


def test_log_likelihood_is_eq_18():
    m = _model()
    z = np.linspace(-1, 2, m.dim)
    expected = np.log(0.4 * multivariate_normal(m.means[0], m.covariances[0]).pdf(z)
                      + 0.6 * multivariate_normal(m.means[1], m.covariances[1]).pdf(z))
    assert m.log_likelihood(z) == pytest.approx(expected, rel=1e-10)
    d, nearest = m.mahalanobis(z)
    for i in range(2):
        diff = z - m.means[i]
        assert d[0, i] == pytest.approx(np.sqrt(diff @ np.linalg.solve(m.covariances[i], diff)))
    assert nearest[0] == np.argmin(d[0])


def test_decisions_stable_adapt_gait():
    m = _model()
    S = np.zeros(57)
    assert m.assess(np.zeros(3), np.zeros(3), S)["decision"] == STABLE
    # Slightly unlikely but near a component: adapt; far from both: gait.
    near = m.assess(np.full(3, 1.2), np.full(3, 1.2), S)
    far = m.assess(np.full(3, 20.0), np.full(3, -20.0), S)
    assert near["decision"] == ADAPT, near
    assert far["decision"] == GAIT
    np.testing.assert_allclose(far["rest_length_target"], m.means[far["nearest"], 3:6])
    assert m.adapt_radius == pytest.approx(np.sqrt(17.0), rel=0.05)  # 2σ mass in 8 dims


def test_save_and_load_round_trip(tmp_path):
    m = _model()
    m.info["auc"] = 0.93
    m2 = StabilityModel.load(m.save(tmp_path / "m.npz"))
    z = np.linspace(0, 1, m.dim)
    assert m2.log_likelihood(z) == pytest.approx(m.log_likelihood(z))
    assert m2.info["auc"] == 0.93 and m2.threshold == m.threshold


def test_fit_recovers_a_correlated_stiffness():
    rng = np.random.default_rng(1)
    n = 400
    load = rng.uniform(0, 1, n)
    K = np.column_stack([100 + 400 * load, 20 + 60 * load, 20 + 60 * load]) + rng.normal(0, 5, (n, 3))
    L = np.full((n, 3), 0.04) + rng.normal(0, 1e-3, (n, 3))
    S = np.outer(load, np.ones(57)) + rng.normal(0, 0.02, (n, 57))
    m = StabilityModel.fit(K, L, S, n_components=2, n_tactile=2, seed=0)
    heavy = m.assess(K[0] * 0 + 100, L[0], np.full(57, 0.9))
    assert heavy["stiffness"][0] > 350  # E[K | L, S] follows the load seen in S


def test_estimator_without_valid_tactile_reports_no_data():
    m = _model()
    est = GmmStabilityEstimator(m)
    ctx = est.CreateDefaultContext()
    est.GetInputPort("stiffness").FixValue(ctx, [1.0, 2.0, 3.0])
    est.GetInputPort("rest_length").FixValue(ctx, np.zeros(3))
    est.GetInputPort("tactile").FixValue(ctx, np.full(57, np.nan))
    est.GetInputPort("tactile_valid").FixValue(ctx, [1.0, 0.0, 1.0])
    est.ExecuteForcedEvents(ctx)
    out = est.GetOutputPort("stability").Eval(ctx)
    assert out[3] == NO_DATA and np.all(np.isfinite(out))
    np.testing.assert_allclose(est.GetOutputPort("stiffness_adapted").Eval(ctx), [1, 2, 3])
    est.GetInputPort("tactile").FixValue(ctx, np.zeros(57))
    est.GetInputPort("tactile_valid").FixValue(ctx, np.ones(3))
    est.GetInputPort("stiffness").FixValue(ctx, np.zeros(3))
    est.ExecuteForcedEvents(ctx)
    assert est.GetOutputPort("stability").Eval(ctx)[3] == STABLE


def test_standardised_tactile_pca_is_folded_into_the_saved_projection(tmp_path):
    rng = np.random.default_rng(2)
    n = 200
    K = np.exp(rng.uniform(5, 6.5, (n, 3)))
    L = 0.05 + 0.005 * rng.normal(size=(n, 3))
    S = rng.gamma(2.0, 0.3, (n, 57))
    plain = StabilityModel.fit(K, L, S, n_components=2, n_tactile=3, tactile_kind="centroid", log_stiffness=True)
    std = StabilityModel.fit(K, L, S, n_components=2, n_tactile=3, tactile_kind="centroid", log_stiffness=True,
                             standardise_tactile=True)
    from drake_grasp.adaptation.stability_features import tactile_features
    from sklearn.decomposition import PCA

    T = tactile_features(S, "centroid")
    mu, sd = T.mean(axis=0), T.std(axis=0)
    expected = PCA(3, random_state=0).fit_transform((T - mu) / sd)
    got = (T - std.pca_mean) @ std.pca_components.T
    np.testing.assert_allclose(np.abs(got), np.abs(expected), atol=1e-8)  # PCA signs are arbitrary
    assert not np.allclose(np.abs(plain.pca_components), np.abs(std.pca_components))
    loaded = StabilityModel.load(std.save(tmp_path / "s.npz"))
    np.testing.assert_allclose(loaded.encode(K, L, S), std.encode(K, L, S))


def _history_model(spec="absdL:0.04,dL:0.1"):
    rng = np.random.default_rng(3)
    n = 300
    K = np.exp(rng.uniform(5, 6.5, (n, 3)))
    L = 0.05 + 0.002 * rng.normal(size=(n, 3))
    S = rng.gamma(2.0, 0.3, (n, 57))
    hist = {0.04: L + 1e-4 * rng.normal(size=(n, 3)), 0.1: L + 2e-4 * rng.normal(size=(n, 3))}
    return StabilityModel.fit(K, L, S, n_components=2, n_tactile=2, tactile_kind="centroid", log_stiffness=True,
                              history_spec=spec, history=hist), K, L, S, hist


def test_history_features_need_past_rest_lengths_and_survive_a_file(tmp_path):
    from drake_grasp.adaptation.stability_features import history_features, parse_history
    from drake_grasp.errors import InvalidInputError

    assert parse_history("absdL:0.1,ndL:0.1,dL:1") == (("absdL", 0.1), ("ndL", 0.1), ("dL", 1.0))
    for bad in ("dK:0.1", "dL:-1", "dL:x"):
        with pytest.raises(InvalidInputError, match="history feature"):
            parse_history(bad)
    L = np.array([[0.05, 0.05, 0.05]])
    f = history_features(L, {0.1: L - [[0.001, 0.0, -0.002]]}, "absdL:0.1,ndL:0.1,dL:0.1")
    np.testing.assert_allclose(f[0, :3], np.log(1e-5 + np.array([0.001, 0.0, 0.002])))
    assert f[0, 3] == pytest.approx(np.log(1e-5 + np.sqrt(0.001**2 + 0.002**2)))
    np.testing.assert_allclose(f[0, 4:], [0.001, 0.0, -0.002])
    m, K, L, S, hist = _history_model()
    assert m.dim == 6 + 2 + 6 and m.history_lags == (0.04, 0.1)
    with pytest.raises(InvalidInputError, match="earlier"):
        m.encode(K, L, S)
    loaded = StabilityModel.load(m.save(tmp_path / "h.npz"))
    assert loaded.history == m.history
    np.testing.assert_allclose(loaded.encode(K, L, S, hist), m.encode(K, L, S, hist))
    # A grasp whose rest lengths jump (slip) is less likely than the same grasp at rest.
    still = m.assess(K[0], L[0], S[0], {0.04: L[0], 0.1: L[0]})
    jump = m.assess(K[0], L[0], S[0], {0.04: L[0] - 0.004, 0.1: L[0] - 0.008})
    assert jump["log_likelihood"] < still["log_likelihood"] - 5


def test_estimator_keeps_the_rest_lengths_history_it_needs():
    from drake_grasp.errors import InvalidInputError

    m, K, L, S, _ = _history_model()
    with pytest.raises(InvalidInputError, match="whole number"):
        GmmStabilityEstimator(m, period=0.03)
    est = GmmStabilityEstimator(m, period=0.02)
    ctx = est.CreateDefaultContext()
    est.GetInputPort("stiffness").FixValue(ctx, K[0])
    est.GetInputPort("tactile").FixValue(ctx, S[0])
    est.GetInputPort("tactile_valid").FixValue(ctx, np.ones(3))
    for _ in range(6):  # at rest for 0.12 s: the buffer holds L at 0.04 s and 0.1 s ago
        est.GetInputPort("rest_length").FixValue(ctx, L[0])
        est.ExecuteForcedEvents(ctx)
    rest = est.GetOutputPort("stability").Eval(ctx)[0]
    assert rest == pytest.approx(m.assess(K[0], L[0], S[0])["log_likelihood"])
    est.GetInputPort("rest_length").FixValue(ctx, L[0] + 0.004)  # the fingertips move: slip
    est.ExecuteForcedEvents(ctx)
    moved = est.GetOutputPort("stability").Eval(ctx)[0]
    expected = m.assess(K[0], L[0] + 0.004, S[0], {0.04: L[0], 0.1: L[0]})["log_likelihood"]
    assert moved == pytest.approx(expected) and moved < rest - 5


def _tactile_history_model():
    rng = np.random.default_rng(5)
    n = 300
    K = np.exp(rng.uniform(5, 6.5, (n, 3)))
    L = 0.05 + 0.002 * rng.normal(size=(n, 3))
    S = rng.gamma(2.0, 0.3, (n, 57))
    past = np.hstack([L, S * (1 + 0.02 * rng.normal(size=(n, 57)))])  # the readings barely change over 0.04 s
    return StabilityModel.fit(K, L, S, n_components=2, n_tactile=2, tactile_kind="centroid", log_stiffness=True,
                              history_spec="absdL:0.04,dT:0.04", history={0.04: past}), K, L, S


def test_tactile_history_is_the_change_of_the_centroid_features():
    from drake_grasp.adaptation.stability_features import history_features, tactile_features
    from drake_grasp.errors import InvalidInputError

    rng = np.random.default_rng(2)
    L, S, S_then = np.full((1, 3), 0.05), rng.gamma(2.0, 0.3, (1, 57)), rng.gamma(2.0, 0.3, (1, 57))
    f = history_features(L, {0.1: np.hstack([L - 0.001, S_then])}, "dL:0.1,dT:0.1", S)
    assert f.shape == (1, 3 + 12)
    np.testing.assert_allclose(f[0, :3], [0.001] * 3)
    np.testing.assert_allclose(f[0, 3:], (tactile_features(S, "centroid") - tactile_features(S_then, "centroid"))[0])
    # Unchanged readings give zero tactile change; the L-only history cannot supply it.
    assert np.allclose(history_features(L, {0.1: np.hstack([L, S])}, "dT:0.1", S), 0.0)
    with pytest.raises(InvalidInputError, match="tactile readings"):
        history_features(L, {0.1: L}, "dT:0.1", S)
    with pytest.raises(InvalidInputError, match="tactile readings"):
        history_features(L, {0.1: np.hstack([L, S])}, "dT:0.1")


def test_estimator_keeps_the_tactile_history_a_dT_model_needs(tmp_path):
    m, K, L, S = _tactile_history_model()
    assert m.tactile_history and m.dim == 6 + 2 + 3 + 12
    m = StabilityModel.load(m.save(tmp_path / "t.npz"))
    assert m.tactile_history
    est = GmmStabilityEstimator(m, period=0.02)
    ctx = est.CreateDefaultContext()
    est.GetInputPort("stiffness").FixValue(ctx, K[0])
    est.GetInputPort("rest_length").FixValue(ctx, L[0])
    est.GetInputPort("tactile_valid").FixValue(ctx, np.ones(3))
    for _ in range(4):  # at rest: the buffer holds L and S of 0.04 s ago
        est.GetInputPort("tactile").FixValue(ctx, S[0])
        est.ExecuteForcedEvents(ctx)
    rest = est.GetOutputPort("stability").Eval(ctx)[0]
    assert rest == pytest.approx(m.assess(K[0], L[0], S[0])["score"])
    # The pressure moves to the other half of each array (L unchanged): only dT sees it.
    moved_S = S[0].reshape(3, 19)[:, ::-1].ravel() * 1.5
    est.GetInputPort("tactile").FixValue(ctx, moved_S)
    est.ExecuteForcedEvents(ctx)
    moved = est.GetOutputPort("stability").Eval(ctx)[0]
    expected = m.assess(K[0], L[0], moved_S, {0.04: np.r_[L[0], S[0]]})["score"]
    assert moved == pytest.approx(expected) and moved < rest - 5
    # A dropout (the tactile system's 0 N with valid = 0) or a NaN sample is stored as the last
    # valid readings: two samples (0.04 s) later dT compares with moved_S, not with zeros.
    for bad_S, valid in ((np.zeros(57), np.array([1.0, 0.0, 1.0])), (np.full(57, np.nan), np.ones(3))):
        est.GetInputPort("tactile").FixValue(ctx, moved_S)
        est.GetInputPort("tactile_valid").FixValue(ctx, np.ones(3))
        est.ExecuteForcedEvents(ctx)
        est.GetInputPort("tactile").FixValue(ctx, bad_S)
        est.GetInputPort("tactile_valid").FixValue(ctx, valid)
        est.ExecuteForcedEvents(ctx)
        assert est.GetOutputPort("stability").Eval(ctx)[3] == NO_DATA
        est.GetInputPort("tactile").FixValue(ctx, S[0])
        est.GetInputPort("tactile_valid").FixValue(ctx, np.ones(3))
        for _ in range(2):
            est.ExecuteForcedEvents(ctx)
        after = est.GetOutputPort("stability").Eval(ctx)[0]
        assert after == pytest.approx(m.assess(K[0], L[0], S[0], {0.04: np.r_[L[0], moved_S]})["score"])
        assert after != pytest.approx(m.assess(K[0], L[0], S[0], {0.04: np.r_[L[0], np.zeros(57)]})["score"])


def _with_unstable(m):
    """``_model`` plus a one-component Θ_u at z = (1.5, ..., 1.5), unit covariance."""
    d = m.dim
    return StabilityModel(**{**{f: getattr(m, f) for f in ("weights", "means", "covariances", "feature_mean",
                                                           "feature_scale", "pca_mean", "pca_components")},
                             "threshold": 0.0, "unstable_weights": [1.0], "unstable_means": np.full((1, d), 1.5),
                             "unstable_covariances": np.eye(d)[None]})


def test_the_score_with_an_unstable_mixture_is_the_likelihood_ratio(tmp_path):
    m = _model()
    assert not m.has_unstable and m.score(np.zeros(m.dim)) == m.log_likelihood(np.zeros(m.dim))
    r = _with_unstable(m)
    z = np.linspace(-1, 2, r.dim)
    expected = m.log_likelihood(z) - multivariate_normal(np.full(r.dim, 1.5), np.eye(r.dim)).logpdf(z)
    assert r.score(z) == pytest.approx(expected, rel=1e-10)
    # Θ alone still drives the gating: the same m_d and nearest component as without Θ_u.
    a, b = r.assess(np.full(3, 1.2), np.full(3, 1.2), np.zeros(57)), m.assess(np.full(3, 1.2), np.full(3, 1.2),
                                                                             np.zeros(57))
    assert a["mahalanobis"] == pytest.approx(b["mahalanobis"]) and a["log_likelihood"] == pytest.approx(
        b["log_likelihood"])
    # A grasp at Θ_u's mean is more likely unstable than stable: below the ratio threshold 0.
    at_u = r.assess(np.full(3, 1.5), np.full(3, 1.5), np.zeros(57))
    assert at_u["score"] < 0 and at_u["decision"] != STABLE
    assert r.assess(np.zeros(3), np.zeros(3), np.zeros(57))["decision"] == STABLE
    loaded = StabilityModel.load(r.save(tmp_path / "r.npz"))
    assert loaded.has_unstable and loaded.score(z) == pytest.approx(r.score(z))
    # Files written before Θ_u existed (no unstable_* keys) load as Eq. 18 models.
    from pathlib import Path

    v6_file = Path(__file__).parent / "data" / "stability_model_v6_no_unstable.npz"
    with np.load(v6_file) as f:
        assert not any(k.startswith("unstable") for k in f.files)
    v6 = StabilityModel.load(v6_file)
    z6 = np.linspace(-1, 1, v6.dim)
    assert not v6.has_unstable and v6.score(z6) == v6.log_likelihood(z6)


def test_a_grasp_far_from_every_training_grasp_is_never_stable():
    """The ratio of two mixtures grows without bound where Θ is wider than Θ_u; Θ_u's broad
    background component (BACKGROUND) keeps an unfamiliar grasp from scoring "stable"."""
    rng = np.random.default_rng(4)
    n = 400
    K = np.exp(rng.normal(5.5, 0.3, (n, 3)))
    L = 0.04 + 0.004 * rng.normal(size=(n, 3))
    S = rng.gamma(2.0, 0.3, (n, 57))
    m = StabilityModel.fit(K, L, S, n_components=2, n_tactile=2, tactile_kind="centroid", log_stiffness=True)
    # Θ_u: tight, on a shifted cloud (the unstable grasps), so Θ is the wider mixture.
    Ku, Lu, Su = K[:200] * 0.8, L[:200] - 0.002, S[:200] * 0.7
    bare = m.with_unstable(Ku, Lu, Su, n_components=1, background=None)
    safe = m.with_unstable(Ku, Lu, Su, n_components=1)
    assert len(safe.unstable_weights) == 2 and safe.unstable_weights[-1] == pytest.approx(1e-3)
    z_in = m.encode(K, L, S)
    thr = float(np.quantile(safe.score(z_in), 0.1))
    far = m.encode(K[:50], L[:50] + 0.03, S[:50])  # every fingertip 3 cm out
    assert np.mean(bare.score(far) >= thr) > 0.5  # without the background: "stable"
    assert np.all(safe.score(far) < thr)
    # Inside the data the background hardly moves the score (only in Θ_u's far tail).
    assert np.median(np.abs(safe.score(z_in) - bare.score(z_in))) < 0.01


def test_the_estimator_reports_the_score_and_an_unstable_mixture_must_fit_its_units():
    r = _with_unstable(_model())
    est = GmmStabilityEstimator(r)
    ctx = est.CreateDefaultContext()
    est.GetInputPort("stiffness").FixValue(ctx, np.full(3, 1.5))
    est.GetInputPort("rest_length").FixValue(ctx, np.full(3, 1.5))
    est.GetInputPort("tactile").FixValue(ctx, np.zeros(57))
    est.GetInputPort("tactile_valid").FixValue(ctx, np.ones(3))
    est.ExecuteForcedEvents(ctx)
    out = est.GetOutputPort("stability").Eval(ctx)
    assert out[0] == pytest.approx(r.assess(np.full(3, 1.5), np.full(3, 1.5), np.zeros(57))["score"])
    with pytest.raises(InvalidInputError, match="unstable mixture"):
        StabilityModel(**{**{f: getattr(r, f) for f in ("weights", "means", "covariances", "feature_mean",
                                                        "feature_scale", "pca_mean", "pca_components",
                                                        "threshold", "unstable_weights")},
                          "unstable_means": np.zeros((1, r.dim + 1)), "unstable_covariances": np.eye(r.dim)[None]})
    with pytest.raises(InvalidInputError, match="too few"):
        _model().with_unstable(np.ones((3, 3)), np.ones((3, 3)), np.ones((3, 57)), n_components=2)
    with pytest.raises(InvalidInputError, match="no mixture of unstable"):
        _model().unstable_log_likelihood(np.zeros(8))
