"""The weight experiment's bookkeeping: the summary table, Fig. 21 statistics, settings."""

import json

import numpy as np
import pytest

import dataclasses

from drake_grasp.adaptation.controller_config import ControllerConfig
from drake_grasp.adaptation.gait_search_config import GaitSearchConfig
from drake_grasp.experiments.weight import WEIGHT_CONTROLLER, WeightRun, gait_summary, summarise, weight_controller
from drake_grasp.errors import InvalidInputError


def _with(supervisor=None, gait_search=None, **impedance):
    """The weight experiment's controller with some fields replaced."""
    c = weight_controller()
    return ControllerConfig(impedance=dataclasses.replace(c.impedance, **impedance),
                            supervisor=dataclasses.replace(c.supervisor, **(supervisor or {})),
                            gait_search=dataclasses.replace(c.gait_search, **(gait_search or {})))


def _run(obj="jug", condition="gait", seed=0, held=0.5, **kw):
    fields = dict(object=obj, condition=condition, seed=seed, empty_mass_kg=0.1, weight_held_kg=held,
                  reason="dropped", gaits=0, switches=3, finite=True, wall_time_s=1.0, plan_times_ms=[],
                  nodes_explored=[])
    fields.update(kw)
    return WeightRun(**fields)


def test_summary_is_mean_and_sample_std_in_grams():
    runs = [_run(held=h, seed=i) for i, h in enumerate((0.4, 0.5, 0.6))] + [_run(condition="none", held=0.3)]
    table = summarise(runs)
    mean, std, n = table["jug"]["gait"]
    assert n == 3 and mean == pytest.approx(500.0)
    assert std == pytest.approx(100.0)  # ddof 1: sqrt((100² + 0 + 100²) / 2)
    assert table["jug"]["none"] == (pytest.approx(300.0), 0.0, 1)  # one run: no spread


def test_gait_summary_pools_the_gaiting_runs_only():
    runs = [_run(gaits=2, plan_times_ms=[2.0, 4.0, 9.0], nodes_explored=[800, 600, 700],
                 gait_durations_ms=[300.0, 500.0], likelihood_improvement=[1.5, -0.5], rest_length_error_m=[0.004]),
            _run(obj="milk", gaits=0),
            _run(condition="force", gaits=0, plan_times_ms=[99.0])]
    g = gait_summary(runs)
    assert set(g) == {"jug", "milk", "all"}
    assert g["all"]["runs"] == 2 and g["all"]["gaits_per_run"] == 1.0
    assert g["all"]["plan_time_ms"] == {"n": 3, "median": 4.0, "mean": 5.0}  # the force run's plan is not counted
    assert g["jug"]["gait_duration_ms"]["median"] == 400.0
    assert g["jug"]["likelihood_improvement"]["mean"] == 0.5
    assert g["milk"]["nodes_explored"]["n"] == 0 and np.isnan(g["milk"]["nodes_explored"]["median"])


def test_old_result_lines_still_load():
    line = {k: v for k, v in _run().to_json().items()
            if k not in ("gait_durations_ms", "likelihood_improvement", "rest_length_error_m")}
    r = WeightRun(**json.loads(json.dumps(line)))
    assert r.gait_durations_ms == [] and r.rest_length_error_m == []


def test_the_settings_fingerprint_names_the_controller_the_protocol_and_the_model(tmp_path):
    from drake_grasp.experiments.weight import settings_fingerprint
    from drake_grasp.adaptation.stability_model import StabilityModel

    model = StabilityModel.load(None)
    base = settings_fingerprint(model)
    assert len(base) == 12 and base == settings_fingerprint(StabilityModel.load(None))  # deterministic
    assert settings_fingerprint(model, controller=_with(supervisor={"gait_friction": 0.5})) != base  # a controller
    assert settings_fingerprint(model, controller=_with(max_stiffness=800.0)) != base  # its bound
    assert settings_fingerprint(model, rate=0.05) != base  # the protocol
    assert settings_fingerprint(model, controller=_with()) == base  # nothing on top of the experiment's options
    assert settings_fingerprint(model, controller=_with(gait_search={"min_margin": 0.02})) != base  # the planner's
    # the experiment relocates only the middle; the same fingertips however they are written
    assert settings_fingerprint(model, controller=_with(gait_search={"fingers": [2]})) == base
    assert settings_fingerprint(model, controller=_with(gait_search={"fingers": {2}})) == base
    assert settings_fingerprint(model, controller=_with(gait_search={"fingers": [1, 2]})) != base
    with pytest.raises(InvalidInputError, match="fingers"):
        settings_fingerprint(model, controller=_with(gait_search={"fingers": [0]}))
    other = StabilityModel.load(None)
    other.threshold += 1.0
    assert settings_fingerprint(other) != base  # the model
    assert WeightRun(**{k: v for k, v in _run().to_json().items() if k != "settings"}).settings == ""  # old lines


def test_the_weight_experiments_controller_is_its_yaml_file(tmp_path):
    c = weight_controller()
    assert WEIGHT_CONTROLLER.name == "weight.yaml" and c == weight_controller(WEIGHT_CONTROLLER)
    assert (c.impedance.max_stiffness, c.impedance.gait_gain, c.impedance.gait_pinch) == (1000.0, 20000.0, True)
    assert (c.supervisor.stiffness_rate, c.supervisor.escalate_after, c.supervisor.gait_friction) == (3000.0, 0.05, 0.35)
    assert (c.supervisor.gait_proactive, c.supervisor.gait_reactive, c.supervisor.gait_lift) == (0.3, False, 0.008)
    assert (c.gait_search.objective, c.gait_search.capacity_below, c.gait_search.fingers) == ("capacity", 1.2, (2,))
    assert c.supervisor.close_start == 1.0  # fields left out keep the package defaults
    # the fields a file may not have: unknown keys and values out of range name the field
    bad = tmp_path / "bad.yaml"
    bad.write_text("supervisor: {stiffness_rte: 3000.0}\n")
    with pytest.raises(InvalidInputError, match="stiffness_rte"):
        weight_controller(bad)
    bad.write_text("gait_search: {capacity_below: -1.0}\n")
    with pytest.raises(InvalidInputError, match="capacity_below"):
        weight_controller(bad)
    assert GaitSearchConfig().validate().fingers == (1, 2)


def test_report_checks_the_targets_on_the_runs():
    from drake_grasp.experiments.weight import report

    runs = []
    for obj, (none, force, gait) in {"jug": (0.2, 0.5, 0.45), "milk": (0.3, 0.4, 0.7)}.items():
        for seed in range(2):
            for c, held in (("none", none), ("force", force), ("gait", gait)):
                runs.append(_run(obj=obj, condition=c, seed=seed, held=held, max_stiffness=1000.0))
    text = report(runs)
    assert "| jug | 100 | 200 ± 0 (n=2) | 500 ± 0 (n=2) | 450 ± 0 (n=2) | 2.25 | 0.90 | 2.50 |" in text
    assert "on 2 of 2 objects (target: 5 of 6): NOT MET" in text  # 2 < 5
    assert "above force only on average (575 vs 450 g): met" in text
    assert "(12 runs): met" in text


def test_the_paired_difference_is_the_per_seed_mean_over_objects_with_a_t_interval():
    from drake_grasp.experiments.weight import paired_difference, report

    runs = []
    for seed, diff in enumerate((0.010, 0.020, 0.030)):  # kg: per seed, gait - force on both objects
        for obj in ("jug", "milk"):
            runs += [_run(obj=obj, condition="force", seed=seed, held=0.5),
                     _run(obj=obj, condition="gait", seed=seed, held=0.5 + diff),
                     _run(obj=obj, condition="none", seed=seed, held=0.2)]
    runs.append(_run(obj="jug", condition="gait", seed=3, held=2.0))  # seed 3 lacks the rest: ignored
    p = paired_difference(runs)
    half = 4.302653 * 10.0 / np.sqrt(3)  # t(0.975, 2) x sd 10 g / sqrt(3)
    assert p["n"] == 3 and p["mean"] == pytest.approx(20.0)
    assert p["low"] == pytest.approx(20.0 - half, abs=1e-3) and p["high"] == pytest.approx(20.0 + half, abs=1e-3)
    assert "not resolved: the interval contains 0" in report(runs[:-1])
    assert paired_difference(runs[:6])["n"] == 1 and np.isnan(paired_difference(runs[:6])["low"])


def test_an_episode_refuses_a_k0_above_the_controllers_bound_before_building_a_station():
    from drake_grasp.experiments.episode import run_episode
    from drake_grasp.station import Scenario

    with pytest.raises(InvalidInputError, match="exceeds max_stiffness"):
        run_episode(Scenario(), duration=1.0, adaptation="force", stiffness=[900.0, 150.0, 150.0])


def test_a_rerun_skips_only_runs_made_with_the_same_planner_options(tmp_path, monkeypatch):
    import drake_grasp.experiments.weight as ex

    calls = []

    def fake(name, condition, seed, *, model, controller=None, record=None, **kw):  # a row with its fingerprint
        calls.append(controller)
        return _run(obj=name, condition=condition, seed=seed,
                    settings=ex.settings_fingerprint(model, controller=controller, **kw))
    monkeypatch.setattr(ex, "weight_run", fake)

    def run(**kw):
        calls.clear()
        ex.run_weight_experiment(["jug"], conditions=["gait"], seeds=[0], out_dir=tmp_path, progress=False, **kw)
        return len(calls)
    assert run() == 1 and run() == 0
    assert run(controller=_with(gait_search={"min_margin": 0.02})) == 1  # other options: made again
    assert run(controller=_with(gait_search={"min_margin": 0.02})) == 0
    assert run(controller=_with(supervisor={"gait_lift": 0.0})) == 1  # another gaiting rule: made again


def test_without_planner_options_the_fingerprint_names_no_planner():
    import drake_grasp.experiments.weight as ex

    assert "gait_search" in ex.controller_settings(weight_controller())
    bare = _with(gait_search=dataclasses.asdict(GaitSearchConfig()))
    assert "gait_search" not in ex.controller_settings(bare)  # as rows made before the planner had options
    assert ex.controller_settings(bare)["supervisor"]["max_stiffness"] == 1000.0
