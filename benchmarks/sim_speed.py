"""Real-time factor of the station with a closed grasp, side by side in one run.

Four configurations over the same simulated interval, each measured ``--repeats``
times (median reported):

* ``plant`` / ``station`` — a bare MultibodyPlant + SceneGraph with the same arm,
  hand, table and object (fixed inputs, no gravity compensation, no guards) versus the
  full station diagram (gravity compensation, input guards, trajectory sources);
* ``point`` / ``hydroelastic`` contact.

Every run starts from the same state: the demo's grasp, already closed around the
object and lifted (the state is taken from a demo run at the start of the hold), so
the timing covers a held object with active contacts, not free motion.

Usage: ``python benchmarks/sim_speed.py [--seconds 2] [--repeats 3] [--out out/bench]``
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from pathlib import Path

import numpy as np


def _held_state(scenario):
    """Runs the demo to the start of its hold; returns (station, x_held, q_arm, q_hand)."""
    from pydrake.systems.analysis import Simulator

    from drake_grasp.station import make_station
    from drake_grasp.station.kinematics import RobotKinematics
    from drake_grasp.experiments.station_check import DemoTiming, build_demo_diagram, plan_demo

    station = make_station(scenario=scenario)
    timing = DemoTiming()
    arm, hand = plan_demo(scenario, station.grasp_object, timing, 0.10, RobotKinematics())
    t_hold = timing.total - timing.hold
    diagram = build_demo_diagram(station, arm, hand)
    context = diagram.CreateDefaultContext()
    station.set_initial_state(context, iiwa_q=arm.value(0).ravel(), hand_q=hand.value(0).ravel())
    Simulator(diagram, context).AdvanceTo(t_hold)
    x_held = station.plant.GetPositionsAndVelocities(station.plant_context(context))
    return station, x_held, arm.value(t_hold).ravel(), hand.value(t_hold).ravel()


def _station_run(scenario, x_held, q_arm, q_hand):
    """The full station diagram, commands held constant at the hold's values."""
    from drake_grasp.station import make_station
    from drake_grasp.station.trajectories import constant_trajectory
    from drake_grasp.experiments.station_check import build_demo_diagram

    station = make_station(scenario=scenario)
    diagram = build_demo_diagram(station, constant_trajectory(q_arm), constant_trajectory(q_hand))
    context = diagram.CreateDefaultContext()
    plant = station.plant
    plant.SetPositionsAndVelocities(station.plant_context(context), x_held)
    return diagram, context, plant, station.plant_context(context), station.object_body


def _plant_run(scenario, grasp_object, x_held, q_arm, q_hand):
    """The same plant (models, contact settings, PD gains) alone, with fixed inputs
    (gravity compensation as a constant torque)."""
    import tempfile

    from pydrake.systems.framework import DiagramBuilder

    from drake_grasp.station.station import add_station_plant

    builder = DiagramBuilder()
    plant, _, robot, obj, _ = add_station_plant(builder, scenario, grasp_object, Path(tempfile.mkdtemp()))
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    pc = plant.GetMyContextFromRoot(context)
    plant.SetPositionsAndVelocities(pc, x_held)
    plant.get_desired_state_input_port(robot.iiwa).FixValue(pc, np.r_[q_arm, np.zeros(7)])
    plant.get_desired_state_input_port(robot.allegro).FixValue(pc, np.r_[q_hand, np.zeros(16)])
    tau = -plant.CalcGravityGeneralizedForces(pc)
    plant.get_actuation_input_port().FixValue(pc, plant.MakeActuationMatrix().T @ tau)
    body = plant.GetBodyByName(grasp_object.name, obj)
    return diagram, context, plant, pc, body


def _time(diagram, context, seconds: float) -> float:
    from pydrake.systems.analysis import Simulator

    sim = Simulator(diagram, context)
    sim.Initialize()
    start = time.perf_counter()
    sim.AdvanceTo(context.get_time() + seconds)
    return time.perf_counter() - start


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=2.0, help="simulated time per run (s)")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--out", type=Path, default=Path("out/bench"))
    ap.add_argument("--contacts", nargs="+", default=["point", "hydroelastic"], choices=["point", "hydroelastic"])
    args = ap.parse_args(argv)
    import os

    load_before = os.getloadavg()[0]
    import logging

    import pydrake.common  # noqa: F401

    logging.getLogger("drake").setLevel(logging.WARNING)
    rows = []
    from drake_grasp.station import Scenario
    from drake_grasp.station.scenario import apply_overrides

    for contact in args.contacts:
        scenario = apply_overrides(Scenario(), {"plant.contact_model": contact})
        station, x_held, q_arm, q_hand = _held_state(scenario)
        walls = {"plant": [], "station": []}
        drops = {"plant": [], "station": []}
        for _ in range(args.repeats):  # interleaved, so both see the same machine load
            for kind in ("plant", "station"):
                if kind == "station":
                    diagram, context, plant, pc, body = _station_run(scenario, x_held, q_arm, q_hand)
                else:
                    diagram, context, plant, pc, body = _plant_run(scenario, station.grasp_object, x_held, q_arm, q_hand)
                z0 = body.EvalPoseInWorld(pc).translation()[2]
                walls[kind].append(_time(diagram, context, args.seconds))
                drops[kind].append(z0 - body.EvalPoseInWorld(pc).translation()[2])
        for kind in ("plant", "station"):
            wall = float(np.median(walls[kind]))
            rows.append(
                dict(
                    contact=contact,
                    diagram=kind,
                    sim_s=args.seconds,
                    wall_s=round(wall, 3),
                    realtime_factor=round(args.seconds / wall, 3),
                    object_drop_mm=round(1000 * float(np.max(drops[kind])), 3),
                    wall_s_each=[round(w, 3) for w in walls[kind]],
                )
            )
            print(rows[-1], flush=True)
    base = next(r for r in rows if r["contact"] == "point" and r["diagram"] == "plant")["wall_s"]
    for r in rows:
        r["wall_vs_point_plant"] = round(r["wall_s"] / base, 3)
    print(f"\n1-min load average before/after: {load_before:.2f} / {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
    print(f"{'contact':<13} {'diagram':<8} {'wall (s)':>8} {'RTF':>7} {'x point plant':>13} {'drop (mm)':>9}")
    for r in rows:
        print(
            f"{r['contact']:<13} {r['diagram']:<8} {r['wall_s']:8.3f} {r['realtime_factor']:7.2f} "
            f"{r['wall_vs_point_plant']:13.2f} {r['object_drop_mm']:9.3f}"
        )
    args.out.mkdir(parents=True, exist_ok=True)
    record = dict(
        benchmark="sim_speed",
        machine=dict(processor=platform.processor() or platform.machine(), python=platform.python_version()),
        target="point contact station >= 2x real time",
        load_average_1min=dict(before=round(load_before, 2), after=round(os.getloadavg()[0], 2), cores=os.cpu_count()),
        rows=rows,
    )
    (args.out / "sim_speed.json").write_text(json.dumps(record, indent=2))
    print(f"\nwrote {args.out / 'sim_speed.json'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
