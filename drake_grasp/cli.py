"""The ``drake-grasp`` command line (also ``python -m drake_grasp``).

Exit codes: 0 success, 1 the task ran and failed (e.g. the object was dropped),
2 bad input (unknown object, unreadable mesh, bad scenario, unavailable models).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from drake_grasp.errors import DrakeGraspError, InvalidInputError, ModelUnavailableError, PlanningError

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT = 0, 1, 2


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # argparse's own exit code is already 2; keep its text
        self.print_usage(sys.stderr)
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {message}\n")


def _finite_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if value != value or value in (float("inf"), float("-inf")):
        raise argparse.ArgumentTypeError(f"must be finite, got {text!r}")
    return value


def _add_object_args(p: argparse.ArgumentParser) -> None:
    g = p.add_mutually_exclusive_group()
    g.add_argument("--object", help="a built-in object (see `drake-grasp objects`)")
    g.add_argument("--mesh", type=Path, help="a user mesh (.obj, .stl or .ply, metres); needs --mass")
    p.add_argument("--mass", type=_finite_float, help="object mass in kg (required with --mesh)")
    p.add_argument("--scenario", type=Path, help="a scenario YAML file (default: the built-in default)")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="drake-grasp", description=__doc__.splitlines()[0])
    parser.add_argument("--verbose", action="store_true", help="show Drake's log messages")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    demo = sub.add_parser("demo", help="scripted preshape, close, lift by 10 cm, hold for 2 s")
    _add_object_args(demo)
    demo.add_argument("--duration", type=_finite_float, help="hold time after the lift (s, default 2)")
    demo.add_argument("--out", type=Path, default=Path("out"), help="output folder (default out/)")
    demo.add_argument("--no-replay", action="store_true", help="do not record the Meshcat replay")
    demo.add_argument("--json", action="store_true", help="print only the JSON line")
    demo.add_argument("--seed", type=int, default=0, help="random seed (the scripted demo draws none today)")

    objects = sub.add_parser("objects", help="list the built-in objects with size, mass and volume")
    objects.add_argument("--json", action="store_true", help="one JSON object per line")
    return parser


def _scenario_from(args):
    from drake_grasp.station import load_scenario

    overrides = {}
    if getattr(args, "object", None):
        from drake_grasp.objects import get_object

        get_object(args.object)  # raises UnknownNameError listing the valid names
        overrides["object.name"] = args.object
    if getattr(args, "mesh", None) is not None:
        if args.mass is None:
            raise InvalidInputError("--mesh needs --mass KG (the mass of the object, in kg)")
        overrides["object.mesh"] = str(args.mesh)
    if getattr(args, "mass", None) is not None:
        if not args.mass > 0:
            raise InvalidInputError(f"--mass must be > 0 kg, got {args.mass}")
        overrides["object.mass"] = args.mass
    return load_scenario(args.scenario, overrides=overrides)


def _cmd_demo(args) -> int:
    from drake_grasp.tasks.demo import DemoTiming, run_demo

    scenario = _scenario_from(args)
    if scenario.object.mesh:
        from drake_grasp.objects import load_mesh_object

        load_mesh_object(scenario.object.mesh, scenario.object.mass)  # validate before building
    timing = DemoTiming()
    if args.duration is not None:
        if not 0 < args.duration <= 600:
            raise InvalidInputError(f"--duration must be in (0, 600] s, got {args.duration}")
        timing.hold = args.duration
    result = run_demo(scenario, timing=timing, out_dir=args.out, replay=not args.no_replay)
    record = result.to_json()
    print(json.dumps(record))
    if not args.json:
        verdict = "held" if result.held else "NOT held"
        print(
            f"{result.object}: lifted {100 * result.lifted_height_m:.1f} cm, {verdict}; "
            f"{result.realtime_factor:.2f}x real time" + (f"; replay: {result.replay}" if result.replay else ""),
            file=sys.stderr,
        )
    return EXIT_OK if result.held else EXIT_FAILED


def _cmd_objects(args) -> int:
    from drake_grasp.objects import get_object, object_names

    rows = [get_object(n).summary() for n in object_names()]
    if args.json:
        for r in rows:
            print(json.dumps(r))
        return EXIT_OK
    print(f"{'name':<10} {'size x y z (cm)':<22} {'mass (g)':>8} {'volume (ml)':>11} {'parts':>5}")
    for r in rows:
        size = " ".join(f"{100 * s:5.1f}" for s in r["size_m"])
        print(f"{r['name']:<10} {size:<22} {1000 * r['mass_kg']:8.1f} {1e6 * r['volume_m3']:11.1f} {r['num_parts']:5d}")
    return EXIT_OK


COMMANDS = {"demo": _cmd_demo, "objects": _cmd_objects}


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not args.verbose:
        import logging

        import pydrake.common  # noqa: F401  (installs the "drake" logger, synced with C++)

        logging.getLogger("drake").setLevel(logging.WARNING)
    try:
        return COMMANDS[args.command](args)
    except (InvalidInputError, ModelUnavailableError) as exc:
        print(f"drake-grasp {args.command}: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except PlanningError as exc:
        print(f"drake-grasp {args.command}: failed: {exc}", file=sys.stderr)
        return EXIT_FAILED
    except DrakeGraspError as exc:
        print(f"drake-grasp {args.command}: failed: {exc}", file=sys.stderr)
        return EXIT_FAILED


if __name__ == "__main__":
    raise SystemExit(main())
