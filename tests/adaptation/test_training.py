"""Training: labels from cached episodes, a tiny fit, the held-out report, resume."""

import numpy as np
import pytest

from drake_grasp.adaptation.stability import StabilityModel
from drake_grasp.adaptation.training import HORIZON, SETTLE, collect, episode_parameters, labelled_samples, train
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
