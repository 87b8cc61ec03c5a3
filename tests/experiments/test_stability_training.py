"""Training: labels from cached episodes, a tiny fit, the held-out report, grasp-grouped
cross-validation and model selection, resume."""

import json

import numpy as np
import pytest

from drake_grasp.adaptation.stability_model import StabilityModel
from drake_grasp.experiments.stability_training import (
    ModelConfig,
    fit_config,
    grasp_folds,
    select_config,
    train,
    train_selected,
)
from drake_grasp.experiments.stability_validation import cross_validate
from drake_grasp.experiments.training_data import (
    DESIGN2_MAX_STIFFNESS,
    HORIZON,
    LAGS,
    SAMPLE_PERIOD,
    SETTLE,
    TRAINING_MAX_STIFFNESS,
    collect,
    episode_parameters,
    labelled_samples,
)
from drake_grasp.errors import InvalidInputError


@pytest.fixture(scope="module")
def fake_folder(tmp_path_factory, fake_episode):
    folder = tmp_path_factory.mktemp("episodes")
    rng = np.random.default_rng(0)
    for i in range(24):
        fake_episode(folder, i, rng, drop=i % 2 == 0)
    return folder


def test_labels_follow_the_2_s_horizon(fake_folder):
    d = labelled_samples(fake_folder)
    assert d["episodes"] == 24
    assert set(np.unique(d["y"])) == {0, 1}
    # A dropped episode (drop at 4.5 s): samples in [2.5, 4.5) unstable, [1.5, 2.5) stable.
    ep0 = d["episode"] == 0
    assert d["y"][ep0].sum() == pytest.approx(HORIZON / 0.05, abs=1)
    assert (~d["y"][ep0]).sum() == pytest.approx((4.5 - HORIZON - 1.0 - SETTLE) / 0.05, abs=1)
    # A held episode: samples of its last 2 s are censored.
    ep1 = d["episode"] == 1
    assert not d["y"][ep1].any() and ep1.sum() == pytest.approx((6.0 - 1.0 - SETTLE - HORIZON) / 0.05, abs=2)


def test_tiny_training_reports_a_held_out_auc_and_saves(fake_folder, tmp_path):
    model, report = train(fake_folder, n_components=2, n_tactile=2, seed=0)
    assert report.auc_heldout > 0.9  # the load in S predicts the drop here
    assert np.isfinite(report.threshold) and report.threshold == model.threshold
    loaded = StabilityModel.load(model.save(tmp_path / "m.npz"))
    assert loaded.info["auc_heldout"] == pytest.approx(report.auc_heldout)


def test_episode_draws_are_seeded():
    assert episode_parameters(3, 7) == episode_parameters(3, 7)
    assert episode_parameters(3, 7) != episode_parameters(3, 8)


def test_collect_resumes_and_refuses_another_seed(tmp_path):
    folder = collect(tmp_path, grasps=1, seed=5, progress=False, hold_time=0.3)
    first = (folder / "ep_00000.npz").stat().st_mtime_ns
    collect(tmp_path, grasps=1, seed=5, progress=False, hold_time=0.3)  # nothing to do
    assert (folder / "ep_00000.npz").stat().st_mtime_ns == first
    with pytest.raises(InvalidInputError, match="same --seed"):
        collect(tmp_path, grasps=1, seed=6, progress=False, hold_time=0.3)
    with pytest.raises(InvalidInputError, match="grasps"):
        collect(tmp_path, grasps=0)


def test_a_push_that_had_not_begun_does_not_label_the_samples_before_it(tmp_path, fake_episode):
    rng = np.random.default_rng(1)
    fake_episode(tmp_path, 0, rng, drop=True)  # hold at 1 s, lost at 4.5 s
    path = tmp_path / "ep_00000.npz"
    with np.load(path) as f:
        d = dict(f)
    d["params"] = json.dumps({"push": [2.0, 0.3, [0.5, 0.0, 0.0]]})  # push 2 s into the hold, at t = 3 s
    np.savez(path, **d)
    t = labelled_samples(tmp_path)
    n_after_push = round((4.5 - 3.0) / 0.05)
    assert len(t["y"]) == pytest.approx(n_after_push, abs=1) and t["y"].all()


def test_folds_are_by_grasp_and_every_fold_holds_dropping_grasps(fake_folder):
    d = labelled_samples(fake_folder)
    masks = grasp_folds(d["episode"], d["y"], folds=4, repeats=2, seed=3)
    assert len(masks) == 8
    for r in range(2):
        rep = masks[4 * r:4 * r + 4]
        np.testing.assert_array_equal(np.sum(rep, axis=0), 1)  # each sample tested once per repeat
        for test in rep:
            held = set(d["episode"][test].tolist())
            assert held.isdisjoint(d["episode"][~test].tolist())  # no grasp on both sides
            assert d["y"][test].any() and not d["y"][test].all()
    assert not all(np.array_equal(a, b) for a, b in zip(masks[:4], masks[4:]))  # a repeat reshuffles
    with pytest.raises(InvalidInputError, match="too few"):
        grasp_folds(d["episode"], d["y"], folds=20)


def test_selection_never_looks_at_held_out_grasps(fake_folder):
    d = labelled_samples(fake_folder)
    test = grasp_folds(d["episode"], d["y"], folds=4, repeats=1, seed=0)[0]
    candidates = [ModelConfig(n_components=c, n_tactile=2) for c in (1, 2, 3)]
    best, rows = select_config(d, ~test, candidates)
    garbled = dict(d)
    garbled["S"] = d["S"].copy()
    garbled["S"][test] = np.random.default_rng(0).uniform(0, 50, (int(test.sum()), 57))
    garbled["y"] = d["y"].copy()
    garbled["y"][test] = ~d["y"][test]
    best2, rows2 = select_config(garbled, ~test, candidates)
    assert best2 == best and [r["inner_auc"] for r in rows2] == [r["inner_auc"] for r in rows]
    assert best in candidates and len(rows) == 3


def test_cross_validation_reports_splits_a_ci_and_a_paired_baseline(fake_folder):
    d = labelled_samples(fake_folder)
    # A baseline that knows nothing: fitted on tactile noise.
    rng = np.random.default_rng(5)
    baseline = StabilityModel.fit(d["K"][:60], d["L"][:60], rng.uniform(0, 3, (60, 57)), n_components=1,
                                  n_tactile=2)
    cv = cross_validate(d, [ModelConfig(n_components=2, n_tactile=2)], folds=3, repeats=2, seed=0,
                        baseline=baseline, n_boot=40)
    assert len(cv.splits) == 6 and all(r["dropping_grasps"] >= 1 for r in cv.splits)
    assert cv.auc_mean > 0.9  # the load in S predicts the drop in these episodes
    assert cv.auc_ci[0] <= cv.auc_mean <= cv.auc_ci[1] + 1e-9
    assert cv.baseline_mean < cv.auc_mean and cv.difference_ci[0] > 0
    assert 0 <= cv.threshold_fpr < cv.threshold_tpr <= 1
    json.dumps(cv.to_json())  # serialisable for report.json


def test_train_selected_fits_on_every_grasp_with_a_threshold(fake_folder, tmp_path):
    d = labelled_samples(fake_folder)
    model, rows = train_selected(d, [ModelConfig(n_components=c, n_tactile=2) for c in (1, 2)])
    assert model.info["config"] in {"1c/centroid-2/logK", "2c/centroid-2/logK"} and len(rows) == 2
    assert model.info["n_stable"] == int((~d["y"]).sum())
    ll = model.log_likelihood(model.encode(d["K"], d["L"], d["S"]))
    assert np.mean(ll[d["y"]] < model.threshold) > 0.5 > np.mean(ll[~d["y"]] < model.threshold)
    loaded = StabilityModel.load(model.save(tmp_path / "m.npz"))
    np.testing.assert_allclose(loaded.log_likelihood(loaded.encode(d["K"], d["L"], d["S"])), ll)


def test_a_false_alarm_threshold_flags_that_share_of_stable_samples(fake_folder):
    d = labelled_samples(fake_folder)
    model, _ = train_selected(d, [ModelConfig(n_components=1, n_tactile=2)], false_alarm=0.2)
    ll = model.log_likelihood(model.encode(d["K"], d["L"], d["S"]))
    assert np.mean(ll[~d["y"]] < model.threshold) == pytest.approx(0.2, abs=0.01)
    assert model.info["threshold_rule"] == "false alarm 0.2"
    with pytest.raises(InvalidInputError, match="false-alarm"):
        train_selected(d, [ModelConfig(n_components=1, n_tactile=2)], false_alarm=1.5)


def test_design_3_reaches_1000_n_per_m_and_runs_with_the_bound_raised():
    draws = [episode_parameters(12, i) for i in range(200)]
    kx = np.array([p["stiffness"][0] for p in draws])
    assert kx.max() > 1000 and kx.max() <= TRAINING_MAX_STIFFNESS and kx.min() >= 300
    assert all(p["max_stiffness"] >= max(p["stiffness"]) and p["design"] == 3 for p in draws)
    # design 2 is unchanged (its caches stay valid) and never had a recorded bound
    old = episode_parameters(11, 0, design=2)
    assert "max_stiffness" not in old and 150 <= old["stiffness"][0] <= 800
    # a firmer grasp gets more load (the drops stay in the data)
    heavy = np.array([p["added_mass"] for p in draws])
    assert heavy[kx > 800].max() > 0.6 > heavy[kx < 400].max()
    with pytest.raises(InvalidInputError, match="design"):
        episode_parameters(0, 0, design=7)


def test_design_2_samples_get_the_stiffness_the_controller_applied(tmp_path, fake_episode):
    rng = np.random.default_rng(4)
    fake_episode(tmp_path, 0, rng, drop=False)
    path = tmp_path / "ep_00000.npz"
    with np.load(path) as f:
        d = dict(f)
    d["K"] = np.tile([750.0, 130.0, 120.0], (len(d["t"]), 1))  # commanded; applied at 600 N/m
    np.savez(path, **d)
    got = labelled_samples(tmp_path)
    np.testing.assert_allclose(got["K"][0], [DESIGN2_MAX_STIFFNESS, 130.0, 120.0])
    d["params"] = json.dumps({"max_stiffness": 1200.0})  # design 3 records the bound it ran with
    np.savez(path, **d)
    np.testing.assert_allclose(labelled_samples(tmp_path)["K"][0], [750.0, 130.0, 120.0])


def test_samples_carry_their_past_and_folders_combine(fake_folder, tmp_path, fake_episode):
    d = labelled_samples(fake_folder)
    assert d["L_lag"].shape == (len(d["y"]), len(LAGS), 3)
    with np.load(fake_folder / "ep_00001.npz") as f:
        t, L = f["t"], f["L"]
    first = int(np.argmin(np.abs(t - 1.0 - SETTLE)))  # the first labelled sample of episode 1
    row = int(np.flatnonzero(d["episode"] == 1)[0])
    for j, lag in enumerate(LAGS):
        np.testing.assert_allclose(d["L_lag"][row, j], L[first - lag])
    fake_episode(tmp_path, 1, np.random.default_rng(9), drop=True)
    both = labelled_samples([fake_folder, tmp_path])
    assert both["episodes"] == 25 and 100_001 in set(both["episode"].tolist())
    assert len(both["y"]) > len(d["y"])
    hist = ModelConfig(n_components=2, n_tactile=2, history=f"ndL:{LAGS[1] * SAMPLE_PERIOD:g}")
    model, _ = train_selected(both, [hist])
    assert model.history == (("ndL", LAGS[1] * SAMPLE_PERIOD),) and model.dim == 6 + 2 + 1
    assert model.info["history"] == hist.history


@pytest.mark.parametrize("argv, message", [
    (["--history", "dK:0.1"], "history feature"),
    (["--include", "no/such/folder"], "no episodes/ folder"),
])
def test_train_stability_refuses_bad_history_or_include(argv, message, tmp_path, capsys):
    from drake_grasp.cli import main

    assert main(["train-stability", "--out", str(tmp_path)] + argv) == 2
    assert message in capsys.readouterr().err


def test_design_4_keeps_the_controller_its_cache_was_made_with():
    from drake_grasp.experiments.training_data import design4_controller

    p = episode_parameters(13, 5, design=4)
    controller = design4_controller(p)
    impedance, cfg = controller.impedance, controller.supervisor.validate()
    # the weight experiment's controller as the design-4 cache was made (before the pinch and the proactive lifted gait with its stiff spring): a later experiment change must not leak in
    assert impedance.gait_pinch is False and impedance.gait_gain == 2000.0
    assert impedance.max_stiffness == p["max_stiffness"]
    assert (cfg.gait_friction, cfg.gait_proactive, cfg.gait_reactive, cfg.gait_lift) == (0.5, float("inf"), True, 0.0)
    assert (cfg.stiffness_rate, cfg.escalate_after) == (p["stiffness_rate"], p["escalate_after"])


def test_design_4_draws_weight_experiment_runs_with_the_estimator_in_the_loop():
    from drake_grasp.experiments.training_data import DESIGN4_MODEL

    draws = [episode_parameters(13, i, design=4) for i in range(200)]
    assert draws[5] == episode_parameters(13, 5, design=4)
    assert all(p["design"] == 4 and p["model"] == DESIGN4_MODEL and p["push"] is None for p in draws)
    bound = np.array([p["max_stiffness"] for p in draws])
    k0 = np.array([p["stiffness"][0] for p in draws])
    assert bound.min() >= 600 and bound.max() <= 1200 and np.all(k0 < bound)
    assert np.mean(k0 == 240.0) == pytest.approx(0.5, abs=0.1)  # half start at the package K0
    modes = [p["adaptation"] for p in draws]
    assert set(modes) == {"force", "gait"} and 0.15 < modes.count("gait") / 200 < 0.45
    rate = np.array([p["mass_rate"] for p in draws])
    assert rate.min() >= 0.04 and rate.max() <= 0.16  # around the weight experiment's 0.1 kg/s
    from pathlib import Path

    import drake_grasp.experiments.training_data as td

    assert (Path(td.__file__).parent / "data" / DESIGN4_MODEL).is_file()


def test_samples_carry_their_design_and_cv_reports_subsets(fake_folder, tmp_path, fake_episode, monkeypatch):
    rng = np.random.default_rng(11)
    for i in range(12):
        fake_episode(tmp_path, i, rng, drop=i % 2 == 0)
        path = tmp_path / f"ep_{i:05d}.npz"
        with np.load(path) as f:
            d = dict(f)
        d["params"] = json.dumps({"design": 4})
        np.savez(path, **d)
    both = labelled_samples([tmp_path, fake_folder])
    assert set(np.unique(both["design"]).tolist()) == {2, 4}
    old = both["design"] == 2
    cfg = [ModelConfig(n_components=1, n_tactile=2)]
    cv = cross_validate(both, cfg, folds=3, repeats=1, seed=0, n_boot=20, subsets={"old": old, "new": ~old})
    sub = cv.subsets["old"]
    assert sub["grasps"] == 24 and len(sub["per_split"]) == 3 and sub["auc_ci"][0] <= sub["auc_ci"][1]
    assert cv.subsets["new"]["grasps"] == 12
    json.dumps(cv.to_json())
    # training restricted to the old grasps: same folds, other models
    from drake_grasp.experiments import stability_validation as validation

    fitted = []
    real_fit = validation.fit_config
    monkeypatch.setattr(validation, "fit_config", lambda d, mask, c, seed=0: (fitted.append(mask.copy()),
                                                                           real_fit(d, mask, c, seed))[1])
    within = cross_validate(both, cfg, folds=3, repeats=1, seed=0, n_boot=20, subsets={"old": old},
                            train_within=old)
    assert [r["grasps"] for r in within.splits] == [r["grasps"] for r in cv.splits]
    assert len(fitted) == 3 and all(m.any() and not (m & ~old).any() for m in fitted)  # old grasps only


def test_a_mixture_of_unstable_samples_makes_the_score_a_likelihood_ratio(fake_folder, tmp_path):
    d = labelled_samples(fake_folder)
    cfg = ModelConfig(n_components=2, n_tactile=2, unstable_components=1)
    assert cfg.label().endswith("/u1")
    model, _ = train_selected(d, [cfg], false_alarm=0.2)
    assert model.has_unstable and model.info["unstable_components"] == 1
    assert model.info["n_unstable"] == int(d["y"].sum())
    z = model.encode(d["K"], d["L"], d["S"])
    score = model.score(z)
    np.testing.assert_allclose(score, model.log_likelihood(z) - model.unstable_log_likelihood(z))
    # The threshold is calibrated on the score, not on Eq. 18.
    assert np.mean(score[~d["y"]] < model.threshold) == pytest.approx(0.2, abs=0.01)
    loaded = StabilityModel.load(model.save(tmp_path / "m.npz"))
    np.testing.assert_allclose(loaded.score(loaded.encode(d["K"], d["L"], d["S"])), score)


def test_train_stability_refuses_negative_unstable_components(tmp_path, capsys):
    from drake_grasp.cli import main

    assert main(["train-stability", "--out", str(tmp_path), "--unstable-components", "-1"]) == 2
    assert "--unstable-components must be >= 0" in capsys.readouterr().err


def test_held_grasps_only_fits_theta_on_the_grasps_never_lost(fake_folder):
    d = labelled_samples(fake_folder)
    held = ~np.isfinite(d["time_to_loss"])
    assert 0 < held.sum() < int((~d["y"]).sum())  # lost grasps have early samples labelled stable
    model, _ = train_selected(d, [ModelConfig(n_components=1, n_tactile=2, held_grasps_only=True)])
    assert model.info["n_stable"] == int(held.sum()) and model.info["config"].endswith("/held")
    never_held = {k: (v[~held] if isinstance(v, np.ndarray) else v) for k, v in d.items()}
    with pytest.raises(InvalidInputError, match="held to the end"):
        train_selected(never_held, [ModelConfig(n_components=1, n_tactile=2, held_grasps_only=True)])


def test_train_stability_defaults_choose_among_ratio_models_fitted_on_held_grasps():
    import argparse

    from drake_grasp.commands import train_stability as ts

    p = argparse.ArgumentParser()
    ts.add_arguments(p)
    args = p.parse_args([])
    cands = ts.candidates_of(args, ["absdL:0.1,dL:1"], ts._int_list(args.components),
                             ts._int_list(args.unstable_components, "--unstable-components", 0))
    assert {(c.n_components, c.unstable_components) for c in cands} == {(6, 4), (6, 8), (8, 4), (8, 8)}
    assert all(c.held_grasps_only and c.n_tactile == 12 for c in cands)
    old = p.parse_args(["--all-stable-samples", "--tactile-components", "4"])
    (c,) = ts.candidates_of(old, [""], [8], ts._int_list("0,0", "--unstable-components", 0))
    assert not c.held_grasps_only and c.unstable_components == 0 and c.n_tactile == 4
    with pytest.raises(InvalidInputError, match="at least one integer"):
        ts._int_list(" , ", "--unstable-components", 0)


def test_pooled_fits_make_one_mixture_of_every_seeded_fit(fake_folder):
    from drake_grasp.adaptation.mixture import fit_mixture

    d = labelled_samples(fake_folder)
    one = fit_config(d, np.ones(len(d["y"]), bool), ModelConfig(n_components=2, n_tactile=2, unstable_components=1))
    cfg = ModelConfig(n_components=2, n_tactile=2, unstable_components=1, fits=3)
    assert cfg.label().endswith("/u1/x3")
    pooled = fit_config(d, np.ones(len(d["y"]), bool), cfg)
    assert len(pooled.weights) == 6 and pooled.weights.sum() == pytest.approx(1.0)
    assert len(pooled.unstable_weights) == 3 + 1  # three fits + the background component
    # The first fit is the single fit (same seed, same z), at a third of the weight.
    np.testing.assert_allclose(pooled.means[:2], one.means)
    np.testing.assert_allclose(pooled.weights[:2], one.weights / 3)
    z = pooled.encode(d["K"], d["L"], d["S"])
    dens = [np.exp(StabilityModel(**{**{f: getattr(pooled, f) for f in ("feature_mean", "feature_scale",
                                                                         "pca_mean", "pca_components", "threshold")},
                                     "weights": pooled.weights[2 * i:2 * i + 2] * 3,
                                     "means": pooled.means[2 * i:2 * i + 2],
                                     "covariances": pooled.covariances[2 * i:2 * i + 2]}).log_likelihood(z))
            for i in range(3)]
    np.testing.assert_allclose(np.exp(pooled.log_likelihood(z)), np.mean(dens, axis=0), rtol=1e-9)
    np.testing.assert_allclose(pooled.score(z), fit_config(d, np.ones(len(d["y"]), bool), cfg).score(z))  # seeded
    with pytest.raises(InvalidInputError, match="n_fits"):
        fit_mixture(z, 1, 0, 0)


def test_design_5_draws_pipeline_episodes_within_their_ranges():
    from drake_grasp.experiments.training_data import DESIGN5_OBJECTS, episode_parameters

    draws = [episode_parameters(3, i, 5) for i in range(200)]
    assert draws[7] == episode_parameters(3, 7, 5)  # deterministic per (seed, index)
    assert {d["object"] for d in draws} == set(DESIGN5_OBJECTS)
    assert all(0 <= d["added_mass"] <= 0.3 and 0.02 <= d["mass_rate"] <= 0.12 and d["design"] == 5 for d in draws)
    hfts = np.mean([d["grasp"] == "hfts" for d in draws])
    gait = np.mean([d["adaptation"] == "gait" for d in draws])
    assert 0.2 < hfts < 0.4 and 0.2 < gait < 0.4 and {d["grasp"] for d in draws} == {"fingertip", "hfts"}
    assert all(d["model"] == "stability_model_v7.npz" and d["max_stiffness"] == 600.0 for d in draws)
