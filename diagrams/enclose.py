"""One enclose in the station: a Meshcat replay of the minimum-momentum run and a figure of
the master fingertip speed vs time for the three profiles (same duration, same contact).

    python diagrams/enclose.py --out out/enclose [--scenario FILE] [--object cylinder]
        [--preshape cylindrical] [--duration 0.5]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from drake_grasp.enclose.hand_plan import PRESHAPE_TYPES, PROFILES  # noqa: E402


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("out/enclose"))
    parser.add_argument("--scenario", type=Path, help="a scenario YAML file (default: the built-in default)")
    parser.add_argument("--object", default="cylinder")
    parser.add_argument("--preshape", choices=PRESHAPE_TYPES, default="cylindrical")
    parser.add_argument("--duration", type=float, default=0.5)
    args = parser.parse_args(argv)

    from drake_grasp.station import load_scenario, make_station
    from drake_grasp.station.kinematics import RobotKinematics
    from drake_grasp.station.replay import frame_hand, start_meshcat
    from drake_grasp.experiments.enclose import enclose_setup, run_enclose

    scenario = load_scenario(args.scenario, overrides={"object.name": args.object})
    kin = RobotKinematics(scenario.models)
    setup = enclose_setup(make_station(scenario=scenario), kin, args.preshape)
    args.out.mkdir(parents=True, exist_ok=True)
    fig, (ax, axf) = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
    for profile in PROFILES:
        rec = {}
        meshcat = start_meshcat() if profile == "min_momentum" else None
        if meshcat is not None:
            frame_hand(meshcat, scenario.object.position)
        trial = run_enclose(scenario, preshape=args.preshape, profile=profile, duration=args.duration, kin=kin,
                            setup=setup, record=rec, meshcat=meshcat,
                            replay_path=args.out / "enclose.html" if meshcat else None)
        label = f"{profile}: {1e3 * trial.momentum:.2f} g m/s at contact" if trial.touched else f"{profile}: no contact"
        (line,) = ax.plot(rec["t"], rec["tip_speed"], label=label)
        axf.plot(rec["t"], rec["force"], color=line.get_color())
        if trial.touched:
            ax.axvline(trial.t_contact, color=line.get_color(), lw=0.8, ls=":")
        if trial.replay:
            print(f"replay: {trial.replay}")
    ax.set_ylabel("index fingertip speed (m/s)")
    ax.set_title(f"enclose, {args.preshape} grasp of {args.object}, T = {args.duration} s (dotted: first contact)")
    ax.legend(fontsize=8)
    axf.set_ylabel("contact force, index distal link (N)")
    axf.set_xlabel("time (s)")
    fig.tight_layout()
    path = args.out / "enclose_tip_speed.png"
    fig.savefig(path, dpi=120)
    print(f"figure: {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
