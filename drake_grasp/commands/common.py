"""Argument helpers shared by the CLI's subcommands."""

from __future__ import annotations

import argparse
from pathlib import Path

from drake_grasp.errors import InvalidInputError


def finite_float(text: str) -> float:
    """argparse type: a finite float."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if value != value or value in (float("inf"), float("-inf")):
        raise argparse.ArgumentTypeError(f"must be finite, got {text!r}")
    return value


def seed(text: str) -> int:
    """argparse type: a random seed, an integer >= 0 (numpy's generators refuse negative ones)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be an integer >= 0, got {value}")
    return value


def add_seed_arg(p: argparse.ArgumentParser, help: str) -> None:
    """--seed N (default 0)."""
    p.add_argument("--seed", type=seed, default=0, help=help)


def output_folder(path: Path, option: str) -> Path:
    """Creates ``path`` (an output folder named by ``option``) now, so that a folder that cannot
    be created fails before any simulation runs; returns it."""
    existing = next((p for p in (path, *path.parents) if p.exists()), None)
    if existing is not None and not existing.is_dir():
        raise InvalidInputError(f"{option} {path}: {existing} is a file, not a folder")
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InvalidInputError(f"{option} {path}: cannot create the folder ({exc.strerror or exc})") from None
    return path


def add_object_args(p: argparse.ArgumentParser) -> None:
    """--object NAME | --mesh FILE --mass KG [--scale S], and --scenario FILE."""
    g = p.add_mutually_exclusive_group()
    g.add_argument("--object", help="a built-in object (see `drake-grasp objects`)")
    g.add_argument("--mesh", type=Path, help="a user mesh (.obj, .stl or .ply, metres); needs --mass")
    p.add_argument("--mass", type=finite_float, help="object mass in kg (required with --mesh)")
    p.add_argument("--scale", type=finite_float,
                   help="factor from the mesh file's units to metres (0.001 for a file in mm; default 1)")
    p.add_argument("--scenario", type=Path, help="a scenario YAML file (default: the built-in default)")


def scenario_from(args):
    """The scenario named by --scenario with --object/--mesh/--mass applied, validated.

    A user mesh is loaded once here, so a bad mesh fails before anything is built.
    """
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
    if getattr(args, "scale", None) is not None:
        if not args.scale > 0:
            raise InvalidInputError(f"--scale must be > 0 (file units to m), got {args.scale}")
        overrides["object.scale"] = args.scale
    scenario = load_scenario(args.scenario, overrides=overrides)
    if scenario.object.mesh:
        from drake_grasp.objects import load_mesh_object

        load_mesh_object(scenario.object.mesh, scenario.object.mass, scale=scenario.object.scale)
    return scenario


def strict_json(value) -> str:
    """``json.dumps`` of ``value`` with every non-finite float (NaN: "no gait in these runs", inf)
    written as ``null``, so the line is standard JSON that any parser reads."""
    import json
    import math

    def clean(v):
        if isinstance(v, float) and not math.isfinite(v):
            return None
        if isinstance(v, dict):
            return {k: clean(x) for k, x in v.items()}
        if isinstance(v, (list, tuple)):
            return [clean(x) for x in v]
        return v

    return json.dumps(clean(value), allow_nan=False)


def add_batch_arguments(p: argparse.ArgumentParser, results_default: str = "the output folder") -> None:
    """--backend, --workers, --address, --results: where a batch job's items run and are kept
    (:class:`drake_grasp.batch.BatchOptions`; docs/batch.md)."""
    g = p.add_argument_group("batch (docs/batch.md)")
    g.add_argument("--backend", choices=["serial", "process", "ray"],
                   help="where the items run: this process, a pool of processes, or Ray (default serial; "
                        "process when --workers > 1)")
    g.add_argument("--workers", type=int, default=1, help="parallel workers: processes or Ray tasks (default 1)")
    g.add_argument("--address", help="ray: an existing cluster's address (e.g. 10.0.0.5:6379; default a local "
                                     "one on 127.0.0.1)")
    g.add_argument("--results", type=Path, help=f"results folder: one record per item, reused by a rerun "
                                                f"(default {results_default})")
    g.add_argument("--retry-failed", action="store_true", help="run again the items recorded as failed")
