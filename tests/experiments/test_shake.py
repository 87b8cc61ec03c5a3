"""The shaking experiment: its palm profile, arm path, a short closed-loop run, bad input."""

import json

import numpy as np
import pytest

from drake_grasp.adaptation.grasp import HAND_PRESHAPE
from drake_grasp.experiments.shake import gait_statistics, shake_run
from drake_grasp.experiments.shake_motion import (
    ACCELERATIONS,
    AMPLITUDE,
    ShakeProfile,
    _feedforward_offset,
    shake_direction,
    shake_path,
)
from drake_grasp.cli import main
from drake_grasp.errors import InvalidInputError, UnknownNameError


def test_profile_has_the_commanded_stroke_and_peak_acceleration_per_level():
    p = ShakeProfile()
    assert p.accelerations == ACCELERATIONS == (2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0)
    t = np.linspace(0, p.duration, 400_001)[:-1]
    s, sd, sdd = p.displacement(t)
    level = p.level(t)
    for k, a in enumerate(p.accelerations):
        on = level == k
        assert s[on].max() - s[on].min() == pytest.approx(0.10, abs=1e-6)  # the 10 cm stroke
        assert np.abs(sdd[on]).max() == pytest.approx(a, rel=1e-6)  # a = A ω²
        assert p.omegas[k] == pytest.approx(np.sqrt(a / AMPLITUDE))
        assert np.sum(np.diff(np.sign(sd[on])) != 0) >= 2 * p.cycles - 1  # `cycles` back-and-forths
    assert s.min() >= 0.0
    # The derivatives are those of s, and the levels join at rest at s = 0.
    dt = t[1] - t[0]
    assert np.allclose(np.gradient(s, dt)[1:-1], sd[1:-1], atol=2e-3)
    starts = p.level_starts[1:-1]
    s0, sd0, _ = p.displacement(starts)
    assert np.allclose(s0, 0.0, atol=1e-12) and np.allclose(sd0, 0.0, atol=1e-12)


@pytest.mark.parametrize("kwargs, message", [
    ({"accelerations": (2.0, -1.0)}, "accelerations must be finite numbers > 0"),
    ({"accelerations": (np.nan,)}, "accelerations must be finite numbers > 0"),
    ({"accelerations": ()}, "accelerations must be finite numbers > 0"),
    ({"cycles": 0}, "cycles must be an integer >= 1"),
    ({"amplitude": -0.05}, "amplitude must be in (0, 0.2] m"),
])
def test_bad_profile_is_an_invalid_input(kwargs, message):
    with pytest.raises(InvalidInputError, match=message.replace("(", r"\(").replace(")", r"\)")
                       .replace("[", r"\[").replace("]", r"\]")):
        ShakeProfile(**kwargs)


def test_unknown_axis_lists_the_valid_ones():
    from pydrake.math import RigidTransform

    with pytest.raises(UnknownNameError, match="horizontal, vertical"):
        shake_direction("diagonal", RigidTransform())
    with pytest.raises(InvalidInputError, match="horizontal, vertical"):
        shake_run("rivella", "none", 0, axis="sideways", model=None)
    with pytest.raises(InvalidInputError, match="payload must be in"):
        shake_run("rivella", "none", 0, payload=-0.01, model=None)


def test_horizontal_direction_is_the_palm_normal_made_level():
    from pydrake.math import RigidTransform, RotationMatrix

    X = RigidTransform(RotationMatrix.MakeZRotation(0.3) @ RotationMatrix.MakeYRotation(0.2), np.zeros(3))
    d = shake_direction("horizontal", X)
    assert d[2] == 0.0 and np.linalg.norm(d) == pytest.approx(1.0)
    assert d == pytest.approx([np.cos(0.3), np.sin(0.3), 0.0])
    assert shake_direction("vertical", X) == pytest.approx([0, 0, 1])


def test_arm_path_keeps_the_palm_on_the_line(kinematics):
    q0 = np.array([0.53, 1.16, -0.13, -1.48, -1.08, 1.71, -2.06])  # a lift pose of the weight grasp
    X0 = kinematics.palm_pose(q0, HAND_PRESHAPE)
    d = np.array([0.0, 0.0, 1.0])
    path = shake_path(kinematics, q0, HAND_PRESHAPE, d, 0.1)
    assert path(0.0) == pytest.approx(q0)
    for s in (0.013, 0.05, 0.0975, 0.1):
        X = kinematics.palm_pose(path(s), HAND_PRESHAPE)
        assert np.linalg.norm(X.translation() - (X0.translation() + s * d)) < 5e-4
        assert (X.rotation().inverse() @ X0.rotation()).ToAngleAxis().angle() < 0.01


def test_feedforward_offset_makes_the_pd_apply_the_inverse_dynamics(kinematics):
    # kp δ + kd δ̇ = τ along a trajectory: the in-plant PD then applies τ on the path.
    t = np.linspace(0, 1.0, 501)
    q = np.array([0.5, 1.1, 0.0, -1.5, -1.0, 1.7, -2.0]) + 0.1 * np.sin(2 * np.pi * t)[:, None]
    qd = 0.1 * 2 * np.pi * np.cos(2 * np.pi * t)[:, None] * np.ones(7)
    qdd = -0.1 * (2 * np.pi) ** 2 * np.sin(2 * np.pi * t)[:, None] * np.ones(7)
    kp, kd = np.full(7, 2000.0), np.full(7, 100.0)
    delta, delta_dot, tau = _feedforward_offset(kinematics, q, qd, qdd, HAND_PRESHAPE, t, kp, kd)
    assert np.allclose(kp * delta + kd * delta_dot, tau, atol=1e-9)
    assert np.allclose(np.gradient(delta, t, axis=0)[5:-5], delta_dot[5:-5], atol=2e-3 * np.abs(delta_dot).max())
    assert np.abs(tau).max() > 1.0  # a real inertial load


def test_gait_statistics_from_a_switch_log():
    class Rec:
        t = np.arange(0.0, 3.0, 0.05)
        stability = np.column_stack([np.where(np.arange(0.0, 3.0, 0.05) < 1.2, -60.0, -20.0),
                                     np.zeros(60), np.zeros(60), np.zeros(60)])
        switch_log = [(0.5, "close", "hold", ""), (1.0, "adapt", "gait", "gait index"),
                      (1.4, "gait", "hold", "reached")]

    tips = np.tile(np.array([[0, 0, -0.04], [0.01, 0.0, 0.04], [-0.01, 0.0, 0.04]]), (60, 1, 1))
    target = np.tile([-1.0, 0, 0, 0], (60, 1))
    target[(Rec.t >= 1.0) & (Rec.t <= 1.4)] = [1.0, 0.02, 0.0, 0.04]
    tips[Rec.t > 1.4, 1] = [0.02, 0.0, 0.04]  # the index got to p̂
    stats = gait_statistics(Rec(), {"t": Rec.t, "tips": tips, "gait_target": target})
    assert stats["gait_durations_ms"] == [400.0]
    assert stats["likelihood_improvement"] == [pytest.approx(40.0)]  # -20 after vs -60 before
    assert stats["rest_length_error_m"] == [pytest.approx(0.0, abs=1e-9)]


def test_short_shake_tracks_the_commanded_acceleration_without_nan(kinematics):
    from drake_grasp.adaptation.stability_model import StabilityModel

    profile = ShakeProfile(accelerations=(4.0,), cycles=1)
    r = shake_run("rivella", "gait", 0, axis="vertical", payload=0.02, model=StabilityModel.load(),
                  profile=profile, settle=0.3, kinematics=kinematics)
    assert r.finite
    assert r.reason == "survived" and r.max_acceleration == 4.0 and r.failed_at is None
    assert r.commanded_acc == [4.0]
    assert r.achieved_acc[0] == pytest.approx(4.0, rel=0.05)  # the arm tracks the palm acceleration
    assert max(r.arm["joint_speed_limit_fraction"]) < 1.0  # within the iiwa's joint speed limits
    assert all(np.isfinite(v) for v in r.achieved_acc + r.sampled_peak_acc)


@pytest.mark.parametrize("argv, message", [
    (["--axis", "diagonal"], "unknown shake axis 'diagonal'"),
    (["--cycles", "0"], "cycles must be an integer >= 1"),
    (["--accelerations", "2", "-3"], "accelerations must be finite numbers > 0"),
    (["--payloads", "-0.01"], "payload must be in [0, 0.5] kg"),
    (["--seeds", "0"], "--seeds must be >= 1"),
    (["--objects", "teapot"], "unknown object 'teapot'"),
])
def test_shake_command_bad_input_exits_2(argv, message, capsys, tmp_path):
    assert main(["experiment", "shake", *argv, "--out", str(tmp_path)]) == 2
    assert message in capsys.readouterr().err


def _not_json(name):
    raise ValueError(f"{name} is not standard JSON")


def test_strict_json_writes_null_for_non_finite_numbers():
    from drake_grasp.commands.common import strict_json

    line = strict_json({"a": float("nan"), "b": [1.0, float("inf")], "c": (2, {"d": -float("inf")}), "e": "x"})
    assert json.loads(line, parse_constant=_not_json) == {"a": None, "b": [1.0, None], "c": [2, {"d": None}], "e": "x"}


@pytest.mark.slow
def test_shake_command_one_run(tmp_path, capsys):
    code = main(["experiment", "shake", "--objects", "rivella", "--conditions", "none", "--seeds", "1",
                 "--cycles", "1", "--out", str(tmp_path), "--json"])
    assert code == 0
    out = json.loads(capsys.readouterr().out.strip().splitlines()[-1], parse_constant=_not_json)  # standard JSON
    cell = out["summary"]["horizontal"]["rivella"]["none"]
    assert cell["gait_duration_ms"] is None  # no gait in the run: null, not NaN
    assert cell["n"] == 1 and cell["max_acc_mean"] == 8.0  # rivella survives every level (docs/experiments.md)
    assert cell["achieved_over_commanded"] == pytest.approx(1.0, abs=0.05)
    assert (tmp_path / "shake.png").is_file()
    assert len((tmp_path / "shake_runs.jsonl").read_text().splitlines()) == 1
