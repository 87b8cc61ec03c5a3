"""``drake-grasp objects``: the built-in objects with size, mass and volume."""

from __future__ import annotations

import json

NAME = "objects"
HELP = "list the built-in objects with size, mass and volume"


def add_arguments(p) -> None:
    p.add_argument("--json", action="store_true", help="one JSON object per line")


def run(args) -> int:
    from drake_grasp.objects import get_object, object_names

    rows = [_rounded(get_object(n).summary()) for n in object_names()]
    if args.json:
        for r in rows:
            print(json.dumps(r))
        return 0
    print(f"{'name':<10} {'size x y z (cm)':<22} {'mass (g)':>8} {'volume (ml)':>11} {'parts':>5}")
    for r in rows:
        size = " ".join(f"{100 * s:5.1f}" for s in r["size_m"])
        print(f"{r['name']:<10} {size:<22} {1000 * r['mass_kg']:8.1f} {1e6 * r['volume_m3']:11.1f} {r['num_parts']:5d}")
    return 0


def _rounded(value):
    """Floats to 6 significant digits: the meshes are float32-exact (0.066 is stored as
    0.06599999964...), so more digits are noise."""
    if isinstance(value, float):
        return float(f"{value:.6g}")
    if isinstance(value, dict):
        return {k: _rounded(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_rounded(v) for v in value]
    return value
