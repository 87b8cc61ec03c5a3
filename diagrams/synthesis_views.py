"""Pictures of HFTS synthesis: the fingertip space by penalty, the partitions (HFTS Fig. 3), a grasp.

Writes to ``--out``: ``synthesis_views.html`` (standalone Meshcat: point clouds of the
fingertip space coloured by penalty with rejected points in red, the partitions of the
level below the root in distinct colours, and the chosen grasp's contacts, normals and
fingertip spheres), and matplotlib PNGs ``fingertip_space.png``, ``partitions.png``,
``grasp.png``.

    python diagrams/synthesis_views.py --object bottle1 --seed 0 --out out/synthesis
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np


def main(argv=None) -> int:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from drake_grasp.objects import get_object
    from drake_grasp.station import Scenario
    from drake_grasp.station.kinematics import RobotKinematics
    from drake_grasp.station.scenario import apply_overrides
    from drake_grasp.models.allegro import GRASP_FINGERS, JOINT_SLICES, TIP_RADIUS
    from drake_grasp.models.allegro_fk import finger_fk
    from drake_grasp.synthesis.planning import arm_checker, make_planner, synthesize

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--object", default="bottle1")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=Path("out/synthesis"))
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)

    obj = get_object(args.object)
    scenario = apply_overrides(Scenario(), {"object.name": args.object})
    planner = make_planner(obj, scenario=scenario)
    space, hier = planner.space, planner.hierarchy
    result, runs, elapsed = synthesize(planner, np.random.default_rng(args.seed),
                                       arm_check=arm_checker(scenario, RobotKinematics()), max_runs=30)
    cmap = plt.get_cmap("jet")
    level = max(hier.num_levels - 2, 0)
    labels = hier.labels[level]
    part_colours = plt.get_cmap("tab20")(labels % 20)[:, :3]

    # --- matplotlib
    def scatter(ax, pts, colours, title):
        ax.scatter(pts[:, 0], pts[:, 1], pts[:, 2], c=colours, s=2)
        ax.set_title(title)
        ax.set_box_aspect(np.ptp(space.cloud_points, axis=0) + 1e-3)

    fig = plt.figure(figsize=(5, 6))
    ax = fig.add_subplot(projection="3d")
    rej = space.cloud_points[~space.accepted]
    scatter(ax, space.points, cmap((space.penalty - 0.5) / 0.5)[:, :3], f"{obj.name}: fingertip space (penalty)")
    ax.scatter(rej[:, 0], rej[:, 1], rej[:, 2], c="red", s=2)
    fig.savefig(args.out / "fingertip_space.png", dpi=120)
    fig = plt.figure(figsize=(5, 6))
    scatter(fig.add_subplot(projection="3d"), space.points, part_colours, f"{obj.name}: {labels.max() + 1} partitions")
    fig.savefig(args.out / "partitions.png", dpi=120)
    fig = plt.figure(figsize=(5, 6))
    ax = fig.add_subplot(projection="3d")
    scatter(ax, space.points, np.full((len(space.points), 3), 0.75), f"{obj.name}: grasp ({result.reason})")
    if result.success:
        g = result.grasp
        ax.scatter(*g.contacts.T, c=["red", "green", "blue"], s=60)
        ax.quiver(*g.contacts.T, *(-0.03 * g.normals).T, color="k")
    fig.savefig(args.out / "grasp.png", dpi=120)

    # --- Meshcat
    from pydrake.geometry import Rgba, Sphere
    from pydrake.math import RigidTransform

    from drake_grasp.station.replay import aim_camera, start_meshcat

    meshcat = start_meshcat()
    meshcat.SetObject("fingertip_space/units", _cloud(space.points, cmap((space.penalty - 0.5) / 0.5)[:, :3]), 0.003)
    meshcat.SetObject("fingertip_space/rejected", _cloud(rej, np.tile([1.0, 0, 0], (len(rej), 1))), 0.003)
    offset = np.array([0.0, 1.5 * np.ptp(space.cloud_points[:, 1]) + 0.05, 0.0])
    meshcat.SetObject("partitions", _cloud(space.points + offset, part_colours), 0.003)
    if result.success:
        g = result.grasp
        off2 = 2 * offset
        meshcat.SetObject("grasp/surface", _cloud(space.points + off2, np.full((len(space.points), 3), 0.7)), 0.003)
        for k, name in enumerate(GRASP_FINGERS):
            c_H, _ = finger_fk(name, g.hand_q[JOINT_SLICES[name]])
            path = f"grasp/{name}"
            meshcat.SetObject(path, Sphere(TIP_RADIUS), Rgba(*(np.eye(3)[k]), 0.6))
            meshcat.SetTransform(path, RigidTransform(g.R_OH @ c_H + g.p_OH + off2))
    # the clouds stand side by side along y: look at the middle one from far enough to see all
    centre = space.points.mean(axis=0) + (offset if result.success else 0.5 * offset)
    span = float(np.ptp(space.cloud_points[:, 2])) + (2 if result.success else 1) * float(offset[1])
    aim_camera(meshcat, centre, np.array([1.1, 0.0, 0.45]) * span)
    (args.out / "synthesis_views.html").write_text(meshcat.StaticHtml())
    print(json.dumps({"object": obj.name, "runs": runs, "time_s": round(elapsed, 3), **result.to_json()}))
    return 0 if result.success else 1


def _cloud(points: np.ndarray, colours: np.ndarray):
    from pydrake.perception import BaseField, Fields, PointCloud

    cloud = PointCloud(len(points), Fields(BaseField.kXYZs | BaseField.kRGBs))
    cloud.mutable_xyzs()[:] = points.T
    cloud.mutable_rgbs()[:] = (255 * np.clip(colours, 0, 1)).astype(np.uint8).T
    return cloud


if __name__ == "__main__":
    raise SystemExit(main())
