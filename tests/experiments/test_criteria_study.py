"""The criteria planner's cylinder study on a coarse grid: what it enumerates is force-closure and
collision-free, the direct search never beats the exhaustive best, the statistics are right."""

import json

import numpy as np
import pytest

from drake_grasp.cli import main
from drake_grasp.experiments.criteria_study import fisher_interval, log_trend, run_study
from drake_grasp.models.allegro import GRASP_FINGERS
from drake_grasp.models.allegro_fk import hand_q_from_fingers
from drake_grasp.objects import get_object
from drake_grasp.synthesis.criteria_planner import CriteriaPlanner, CriteriaSettings
from drake_grasp.synthesis.quality import epsilon


@pytest.fixture(scope="module")
def study():
    from drake_grasp.synthesis.reachability import load_or_build_table

    planner = CriteriaPlanner(get_object("cylinder"), load_or_build_table(progress=False),
                              settings=CriteriaSettings(grid_spacing=0.012), num_samples=1500)
    return planner, run_study(planner, palm_pose_index=0, starts=4, progress=False)


def test_every_enumerated_grasp_is_force_closure_and_collision_free(study):
    planner, r = study
    assert len(r.triples) > 0 and r.compatible <= r.triples_total
    assert len(r.triples) <= r.force_closure <= r.compatible
    setup = planner.setup(r.palm_pose_index)
    assert np.all(planner.feasible(setup, r.triples))
    p, n = planner.contacts(setup, r.triples)
    eps = epsilon(p, n, mu=planner.settings.mu, num_edges=4, center=planner.center,
                  torque_scale=planner.torque_scale, signed=True)
    assert np.all(eps > 0) and np.all(r.values["GQ"] > 0)
    q = [setup.access[f].q for f in GRASP_FINGERS]
    for t in r.triples[:: max(1, len(r.triples) // 25)]:
        c = planner.checker.check(setup.palm.R_OH, setup.palm.p_OH,
                                  hand_q_from_fingers(np.concatenate([q[i][t[i]] for i in range(3)])))
        assert c["object_clear"] and c["table_clear"]
    assert np.all(np.isfinite(r.values["JTR"])) and np.all(r.values["vtr_Gh"] > 0)


def test_direct_search_never_exceeds_the_exhaustive_best(study):
    _, r = study
    best = r.search["exhaustive_best_eta_g"]
    assert best >= r.values["eta_g"].max() - 1e-6
    for run in r.search["runs"]:
        assert run["eta_g"] <= best + 1e-6
        assert run["evaluations"] >= 1
    assert r.search["exhaustive"]["evaluations"] == r.compatible


def test_torque_ratio_falls_as_force_transmission_times_gq_grows(study):
    _, r = study
    t = r.trends["fig3_JTR_vs_eta_ftr_GQ"]
    assert t["spearman_rho"] < 0 and t["ci95"][1] < 0 and t["log_trend"]["b"] < 0


def test_fisher_interval_and_log_trend():
    lo, hi = fisher_interval(0.5, 103)
    assert lo == pytest.approx(np.tanh(np.arctanh(0.5) - 1.959964 * np.sqrt(1.06 / 100)), abs=1e-5)
    assert hi == pytest.approx(np.tanh(np.arctanh(0.5) + 1.959964 * np.sqrt(1.06 / 100)), abs=1e-5)
    assert lo < 0.5 < hi and fisher_interval(0.5, 1003)[1] - fisher_interval(0.5, 1003)[0] < hi - lo
    x = np.geomspace(0.1, 10, 50)
    assert log_trend(x, 2.0 - 3.0 * np.log(x)) == pytest.approx((2.0, -3.0))


def test_cli_refuses_bad_input(capsys, tmp_path):
    assert main(["criteria-study", "--gamma", "1.5", "--out", str(tmp_path)]) == 2
    assert "--gamma must be in [0, 1]" in capsys.readouterr().err
    assert main(["criteria-study", "--palm-pose", "99", "--out", str(tmp_path), "--json"]) == 2
    assert "palm pose index must be in 0.." in capsys.readouterr().err


@pytest.mark.slow
def test_cli_writes_figures_and_json(tmp_path, capsys):
    assert main(["criteria-study", "--out", str(tmp_path), "--json", "--starts", "2"]) == 0
    out = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert out["collision_free_force_closure"] > 0
    assert (tmp_path / "criteria_fig3.png").stat().st_size > 0 and (tmp_path / "criteria_study.json").is_file()
