"""Short closed-loop runs of the whole adaptation diagram on the station (shipped model)."""

import numpy as np
import pytest

from drake_grasp.experiments.episode import run_episode
from drake_grasp.adaptation.impedance import DEFAULT_STIFFNESS
from drake_grasp.adaptation.stability_model import StabilityModel
from drake_grasp.adaptation.tactile import TactileNoise
from drake_grasp.station import Scenario
from drake_grasp.station.scenario import apply_overrides


@pytest.fixture(scope="module")
def model():
    return StabilityModel.load()  # the model shipped in drake_grasp/adaptation/data


RIVELLA = apply_overrides(Scenario(), {"object.name": "rivella"})  # the lightest paper object, 24 g


def _run(kinematics, **kw):
    # A station diagram can be built into one diagram only, so every run builds its own.
    return run_episode(RIVELLA, kinematics=kinematics, **kw)


def test_shipped_model_loads_with_its_report(model):
    assert model.info["auc_heldout"] > 0.5
    assert np.isfinite(model.threshold)


def test_added_mass_triggers_force_adaptation_and_the_object_stays(model, kinematics):
    m0 = 0.024
    rec = _run(kinematics, duration=2.5, model=model, adaptation="force",
               mass_schedule=lambda t: m0 + 0.3 * max(t, 0.0))
    reasons = [e[3] for e in rec.switch_log]
    assert rec.finite and not rec.dropped, rec.switch_log
    assert "unstable: adapt force" in reasons
    assert rec.stiffness[-1, 0] > DEFAULT_STIFFNESS[0]  # force adaptation raised K
    assert rec.mass[-1] == pytest.approx(m0 + 0.75, abs=0.02)  # 774 g: 30 times its empty weight


def test_tactile_dropout_degrades_to_a_safe_hold(model, kinematics):
    rec = _run(kinematics, duration=1.5, model=model, adaptation="gait",
               tactile_noise=TactileNoise(dropout=0.6, seed=3))
    assert rec.finite and not rec.dropped
    assert "safe_hold" in [e[2] for e in rec.switch_log]
    assert np.all(np.isfinite(rec.tactile)) and np.all(np.isfinite(rec.stiffness))


def test_all_nan_tactile_still_grasps_by_timeout_and_holds(model, kinematics):
    rec = _run(kinematics, duration=1.0, model=model, adaptation="gait",
               tactile_noise=TactileNoise(dropout=1.0, seed=0))
    phases = [e[2] for e in rec.switch_log]
    assert rec.finite
    assert phases[:3] == ["close", "hold", "safe_hold"]
    assert rec.switch_log[1][3] == "close timeout"
    assert np.all(rec.tactile == 0) and np.all(rec.stability[:, 3][rec.t > 1.5] == 3)  # no_data


def test_an_episode_without_an_estimator_records_no_decision(kinematics):
    # episode.HoldSampler (shared with the pipeline's record): NO_DATA, never "stable", without a model
    rec = _run(kinematics, duration=0.5)
    assert rec.finite and len(rec.t) > 10
    assert np.all(rec.stability[:, 3] == 3) and rec.contacts.dtype.kind == "i"
    assert np.all(rec.contacts[rec.t >= rec.hold_start] == 3) and np.isnan(rec.stop_time)
