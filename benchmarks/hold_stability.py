"""Does a held object creep or chatter? Measured over a long hold, for several contact settings.

The demo grasps the default object and lifts it; then the commands stay constant for
``--hold`` seconds. Every 10 ms the object's pose in the hand frame is sampled:

* creep: how far the object moved in the hand frame from 0.5 s into the hold to its
  end, and the rate (mm/s) over the last half of the hold (a slow slide shows here);
* chatter: the RMS of the object's velocity relative to the hand (mm/s, from 10 ms
  samples) over the last half of the hold, and the jitter: the RMS of its position
  about a straight-line fit (µm) — a vibrating contact shows in both.

Rows: the default point-contact settings, softer and stiffer point contact, a longer
dissipation time, and hydroelastic contact. Prints a table, writes JSON and a figure.

Usage: ``python benchmarks/hold_stability.py [--hold 6] [--object bottle1] [--out out/bench]``
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

VARIANTS = {
    "default (point, k=3e4, tau=0.01)": {},
    "point, k=1e4": {"plant.point_stiffness": 1.0e4},
    "point, k=1e5": {"plant.point_stiffness": 1.0e5},
    "point, tau=0.1": {"plant.dissipation_time": 0.1},
    "point, lagged": {"plant.discrete_contact_approximation": "lagged"},
    "point, similar": {"plant.discrete_contact_approximation": "similar"},
    "point, 0.5 ms step": {"plant.time_step": 0.0005},
    "hydroelastic": {"plant.contact_model": "hydroelastic"},
}


def measure(overrides: dict, object_name: str, hold: float, dt: float = 0.01) -> dict:
    from pydrake.systems.analysis import Simulator

    from drake_grasp.station import Scenario, make_station
    from drake_grasp.station.kinematics import RobotKinematics
    from drake_grasp.station.scenario import apply_overrides
    from drake_grasp.experiments.station_check import DemoTiming, build_demo_diagram, plan_demo

    scenario = apply_overrides(Scenario(), {"object.name": object_name, **overrides})
    station = make_station(scenario=scenario)
    timing = DemoTiming(hold=hold)
    arm, hand = plan_demo(scenario, station.grasp_object, timing, 0.10, RobotKinematics())
    diagram = build_demo_diagram(station, arm, hand)
    context = diagram.CreateDefaultContext()
    station.set_initial_state(context, iiwa_q=arm.value(0).ravel(), hand_q=hand.value(0).ravel())
    plant, pc = station.plant, station.plant_context(context)
    hand_body = plant.GetBodyByName("hand_root", station.robot.allegro)
    sim = Simulator(diagram, context)
    t_hold = timing.total - hold
    wall = time.perf_counter()
    sim.AdvanceTo(t_hold)
    times, positions = [], []
    for t in np.arange(t_hold, timing.total + 1e-9, dt):
        sim.AdvanceTo(t)
        X = hand_body.EvalPoseInWorld(pc).inverse() @ station.object_body.EvalPoseInWorld(pc)
        times.append(t - t_hold)
        positions.append(X.translation().copy())
    wall = time.perf_counter() - wall
    times, positions = np.array(times), 1000 * np.array(positions)  # mm
    settled = times >= 0.5
    late = times >= hold / 2
    drift = float(np.linalg.norm(positions[-1] - positions[settled][0]))
    late_rate = float(np.linalg.norm(positions[-1] - positions[late][0]) / (times[-1] - times[late][0]))
    vel = np.diff(positions[late], axis=0) / dt
    chatter = float(np.sqrt(np.mean(np.sum(vel**2, axis=1))))
    # Jitter: the spread of the position about a straight-line (creep) fit, in µm.
    tl, pl = times[late], positions[late]
    fit = np.polynomial.polynomial.polyfit(tl, pl, 1)
    resid = pl - np.polynomial.polynomial.polyval(tl, fit).T
    jitter = float(1000 * np.sqrt(np.mean(np.sum(resid**2, axis=1))))
    return dict(
        creep_after_settle_mm=round(drift, 3),
        creep_rate_late_mm_per_s=round(late_rate, 4),
        chatter_rms_mm_per_s=round(chatter, 3),
        jitter_rms_um=round(jitter, 2),
        wall_s=round(wall, 2),
        trace=dict(t=times.tolist(), p_mm=positions.tolist()),
    )


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--hold", type=float, default=6.0)
    ap.add_argument("--object", default="bottle1")
    ap.add_argument("--variants", nargs="*", default=list(VARIANTS), help="subset of the variant names")
    ap.add_argument("--out", type=Path, default=Path("out/bench"))
    args = ap.parse_args(argv)
    import logging

    import pydrake.common  # noqa: F401

    logging.getLogger("drake").setLevel(logging.WARNING)
    rows = {}
    for name in args.variants:
        rows[name] = measure(VARIANTS[name], args.object, args.hold)
        r = rows[name]
        print(f"{name:<34} creep {r['creep_after_settle_mm']:7.3f} mm  late rate {r['creep_rate_late_mm_per_s']:7.4f} mm/s  "
              f"chatter {r['chatter_rms_mm_per_s']:7.3f} mm/s  jitter {r['jitter_rms_um']:7.2f} um  ({r['wall_s']} s wall)", flush=True)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "hold_stability.json").write_text(json.dumps(dict(object=args.object, hold_s=args.hold, rows=rows), indent=1))
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4))
    for name, r in rows.items():
        p = np.array(r["trace"]["p_mm"])
        ax.plot(r["trace"]["t"], np.linalg.norm(p - p[0], axis=1), label=name)
    ax.set_xlabel("time into the hold (s)")
    ax.set_ylabel("object displacement in the hand frame (mm)")
    ax.set_title(f"{args.object}: creep during a constant-command hold")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(args.out / "hold_stability.png", dpi=120)
    print(f"wrote {args.out / 'hold_stability.json'} and hold_stability.png")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
