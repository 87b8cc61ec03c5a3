"""python design7.py OUT_DIR N PART PARTS — probe training data ("design 7", not in the package): as
session 10's design6.py but with the gait spring Γ = 20000 N/m² (gaits that reach p̂) and seeds [61, i]:
weight-experiment runs like design 4 but with the session-10 proactive capacity gait in 70 % of
them (the rest force only), the shipped v9 estimator in the loop, the weight experiment's
escalation (3000 N/m/s after 0.05 s) and bound (1000 N/m), an added mass U(0, 0.2) kg and a
filling of U(0.05, 0.15) kg/s for 8 s of hold; episodes i = PART, PART + PARTS, ... < N, drawn
from numpy.random.default_rng([61, i]), saved as training_data saves them (labels as there)."""
import json
import sys
from pathlib import Path

import dataclasses

import numpy as np

from drake_grasp.adaptation import training_data as td
import drake_grasp.adaptation.experiments as _ex  # the weight experiment's settings of sessions 9-10, on which
_ex.WEIGHT_SUPERVISOR = {"stiffness_rate": 3000.0, "escalate_after": 0.05, "gait_last_resort": 1.5,  # these probes
                         "gait_friction": 0.35}  # ran (session 11 changed the experiment's)
_ex.WEIGHT_GAIT_SEARCH, _ex.WEIGHT_GAIT_GAIN = {}, 2000.0

out, n, part, parts = Path(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4])
folder = out / "episodes"
folder.mkdir(parents=True, exist_ok=True)
(folder / "seed.json").write_text(json.dumps({"seed": 61, "hold_time": 8.0, "design": 7}))
SUP = {"gait_proactive": 0.3, "gait_reactive": False}
SEARCH = {"objective": "capacity", "min_margin": 0.01, "max_move": 0.03}


def params(i):
    rng = np.random.default_rng([61, i])
    return {"design": 7, "object": str(rng.choice(("rivella", "bottle1", "bottle2", "jug", "milk", "spray"))),
            "friction": 1.0, "stiffness": None, "max_stiffness": 1000.0,
            "adaptation": "gait" if rng.random() < 0.7 else "force",
            "added_mass": float(rng.uniform(0.0, 0.2)), "mass_rate": float(rng.uniform(0.05, 0.15)),
            "offset": [float(v) for v in rng.uniform(-0.005, 0.005, 2)], "yaw": float(rng.uniform(-0.1, 0.1)),
            "push": None, "tactile_noise": td.TACTILE_NOISE, "model": "stability_model.npz",
            "supervisor": SUP, "gait_search": SEARCH}


def run(i):
    from drake_grasp.adaptation.episode import run_episode
    from drake_grasp.adaptation.experiments import weight_controller
    from drake_grasp.adaptation.gaiting import gaiting_planner_for
    from drake_grasp.adaptation.stability import StabilityModel
    from drake_grasp.adaptation.tactile import TactileNoise
    from drake_grasp.objects import get_object
    from drake_grasp.station import Scenario
    from drake_grasp.station.scenario import apply_overrides

    p = params(i)
    base = Scenario()
    sc = apply_overrides(base, {"object.name": p["object"], "plant.friction": p["friction"],
                                "object.position": list(np.asarray(base.object.position) + np.r_[p["offset"], 0.0]),
                                "object.yaw": p["yaw"]})
    impedance, settings = weight_controller(p["max_stiffness"], SUP)
    impedance = dataclasses.replace(impedance, gait_gain=20000.0)
    m0 = get_object(p["object"]).mass
    rec = run_episode(sc, duration=8.0, model=StabilityModel.load(None), adaptation=p["adaptation"],
                      supervisor=settings, impedance=impedance,
                      planner_factory=(lambda st: gaiting_planner_for(st, **SEARCH)) if p["adaptation"] == "gait"
                      else None,
                      mass_schedule=lambda t: m0 + p["added_mass"] + p["mass_rate"] * max(t, 0.0),
                      record_period=td.SAMPLE_PERIOD, tactile_noise=TactileNoise(noise=p["tactile_noise"], seed=61_000 + i))
    return td._save_episode(folder, i, p, rec, impedance)


for i in range(part, n, parts):
    if (folder / f"ep_{i:05d}.npz").exists():
        continue
    idx, info = run(i)
    print(i, params(i)["object"], params(i)["adaptation"], info, flush=True)
