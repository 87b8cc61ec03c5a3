"""The train-stability and experiment subcommands: exit codes and outputs."""

import json

import numpy as np
import pytest

from drake_grasp.experiments.training_data import DESIGN, HOLD_TIME
from drake_grasp.cli import main


def test_train_stability_on_a_cached_dataset(tmp_path, capsys, fake_episode):
    folder = tmp_path / "episodes"
    folder.mkdir()
    rng = np.random.default_rng(0)
    for i in range(16):
        fake_episode(folder, i, rng, drop=i % 2 == 0)
    (folder / "seed.json").write_text(json.dumps({"seed": 0, "hold_time": HOLD_TIME, "design": DESIGN}))
    code = main(["train-stability", "--grasps", "16", "--out", str(tmp_path), "--components", "2",
                 "--no-progress", "--json", "--check"])
    out = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert out["episodes"] == 16 and 0.0 <= out["auc_heldout"] <= 1.0
    assert code == (0 if out["auc_heldout"] >= 0.9 else 1)  # --check: exit 1 below the target
    assert (tmp_path / "stability_model.npz").is_file() and (tmp_path / "report.json").is_file()


def test_train_stability_scores_the_model_on_new_test_grasps(tmp_path, capsys, fake_episode):
    rng = np.random.default_rng(0)
    folders = {}
    for name, n in (("train", 16), ("new", 8)):
        folder = tmp_path / name / "episodes"
        folder.mkdir(parents=True)
        for i in range(n):
            fake_episode(folder, i, rng, drop=i % 2 == 0)
        (folder / "seed.json").write_text(json.dumps({"seed": 0, "hold_time": HOLD_TIME, "design": DESIGN}))
        folders[name] = folder.parent
    base = ["train-stability", "--grasps", "16", "--out", str(folders["train"]), "--components", "2",
            "--unstable-components", "0,1", "--no-progress"]
    assert main(base + ["--test", str(folders["new"]), "--json"]) == 0
    out = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    t = out["test"]
    assert t["grasps"] == 8 and t["dropping_grasps"] >= 1 and t["folders"] == [str(folders["new"])]
    assert 0.0 <= t["auc_ci95"][0] <= t["auc"] <= t["auc_ci95"][1] <= 1.0
    assert 0.0 <= t["fpr"] <= 1.0 and 0.0 <= t["tpr"] <= 1.0 and np.isfinite(t["baseline_auc"])
    from drake_grasp.adaptation.stability_model import StabilityModel

    assert StabilityModel.load(folders["train"] / "stability_model.npz").info["auc_test"] == t["auc"]
    # A test set must not be a training folder.
    assert main(base + ["--test", str(folders["train"])]) == 2
    assert "also a training folder" in capsys.readouterr().err


@pytest.mark.parametrize("argv, message", [
    (["train-stability", "--grasps", "0"], "--grasps must be >= 1"),
    (["experiment", "weight", "--seeds", "0"], "--seeds must be >= 1"),
    (["experiment", "weight", "--objects", "teapot"], "unknown object 'teapot'"),
    (["experiment", "weight", "--rate", "5"], "--rate must be in"),
    (["experiment", "weight", "--workers", "0"], "--workers must be in"),
    (["train-stability", "--seed", "-1"], "must be an integer >= 0"),
    # checked before any run, also with worker processes (the error crosses a process boundary intact)
    (["experiment", "weight", "--conditions", "none", "bogus", "--workers", "2"], "unknown condition 'bogus'"),
])
def test_bad_input_exits_2(argv, message, capsys, tmp_path):
    assert main(argv + ["--out", str(tmp_path)]) == 2
    assert message in capsys.readouterr().err


def test_weight_experiment_smallest_run(tmp_path, capsys, monkeypatch):
    argv = ["experiment", "weight", "--objects", "bottle1", "--conditions", "none", "--seeds", "1",
            "--max-time", "1.0", "--out", str(tmp_path), "--json"]
    assert main(argv) == 0
    out = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    mean_g, _, n = out["summary_g"]["bottle1"]["none"]
    assert n == 1 and mean_g == pytest.approx(34.0 + 100.0, abs=1.0)  # held 1 s of filling at 0.1 kg/s
    assert (tmp_path / "weight.png").is_file() and (tmp_path / "time_bottle1_none.png").is_file()
    assert len((tmp_path / "weight.jsonl").read_text().splitlines()) == 1
    # A rerun simulates nothing (the time plot's record was kept), and --check fails on the missed targets.
    import drake_grasp.experiments.weight as ex

    monkeypatch.setattr(ex, "weight_run", lambda *a, **k: pytest.fail("a resumed run simulated again"))
    (tmp_path / "time_bottle1_none.png").unlink()
    assert main(argv + ["--check"]) == 1
    assert "target(s) missed (--check)" in capsys.readouterr().err
    assert (tmp_path / "time_bottle1_none.png").is_file()
    assert len((tmp_path / "weight.jsonl").read_text().splitlines()) == 1


@pytest.mark.parametrize("argv, message", [
    (["experiment", "weight", "--backend", "serial", "--workers", "2"], "needs --backend process or ray"),
    (["experiment", "weight", "--address", "10.0.0.1:6379"], "needs --backend ray"),
    (["train-stability", "--workers", "0"], "--workers must be in"),
])
def test_bad_batch_options_exit_2(argv, message, capsys, tmp_path):
    assert main(argv + ["--out", str(tmp_path)]) == 2
    assert message in capsys.readouterr().err


def test_an_unknown_backend_is_a_usage_error(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["experiment", "shake", "--backend", "dask"])
    assert exc.value.code == 2 and "invalid choice: 'dask'" in capsys.readouterr().err
