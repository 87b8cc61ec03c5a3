"""The package's layers, read from the imports of every module (ast).

objects -> station -> phases -> pipeline -> experiments -> commands / CLI. A module may
import its own layer and the layers below it, never one above; the phases do not import
one another, except where :data:`PHASE_IMPORTS` says so. No module imports another
module's ``_private`` name.
"""

from __future__ import annotations

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "drake_grasp"

# Lower number: lower layer. The package's root modules (errors, paths) are the base.
LAYERS = {
    "errors": 0, "paths": 0, "typed_yaml": 0, "models": 0,
    "objects": 1,
    "station": 2,
    "reach": 3, "synthesis": 3, "enclose": 3, "adaptation": 3, "mapping": 3, "criteria": 3,
    "pipeline": 4,
    "experiments": 5, "batch": 5,
    "commands": 6, "cli": 6, "__main__": 6, "__init__": 6,
}
PHASES = {name for name, level in LAYERS.items() if level == 3}
# A phase may use another phase's public API only where the data flow asks for it.
PHASE_IMPORTS = {
    ("adaptation", "synthesis"),  # finger gaiting searches the HFTS hierarchy (HFTS Alg. 2)
}


def _module_name(path: Path, package: Path) -> str:
    parts = path.relative_to(package.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _layer(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "__init__"


def _imports(path: Path, package: Path):
    """(imported module, imported name or None) for every drake_grasp import in ``path``."""
    module = _module_name(path, package)
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
        if isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name.startswith("drake_grasp"):
                    yield alias.name, None
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            if target.startswith("drake_grasp"):
                for alias in node.names:
                    yield target, alias.name


def upward_imports(package: Path = PACKAGE) -> list[str]:
    """Every import of a higher layer, or of a sibling phase not in :data:`PHASE_IMPORTS`."""
    bad = []
    for path in sorted(package.rglob("*.py")):
        module = _module_name(path, package)
        here = _layer(module)
        for target, _ in _imports(path, package):
            there = _layer(target)
            if there == here or target == "drake_grasp" or there not in LAYERS:
                continue
            if LAYERS[there] > LAYERS[here]:
                bad.append(f"{module} imports {target} (layer {there} is above {here})")
            elif here in PHASES and there in PHASES and (here, there) not in PHASE_IMPORTS:
                bad.append(f"{module} imports {target} (phase {here} uses phase {there})")
    return bad


def private_imports(package: Path = PACKAGE) -> list[str]:
    """Every ``from other_module import _name``."""
    bad = []
    for path in sorted(package.rglob("*.py")):
        module = _module_name(path, package)
        for target, name in _imports(path, package):
            dunder = name is not None and name.startswith("__") and name.endswith("__")
            if name is not None and name.startswith("_") and not dunder and target != module:
                bad.append(f"{module} imports {target}.{name}")
    return bad


def test_every_package_folder_has_a_layer():
    folders = {p.name for p in PACKAGE.iterdir() if p.is_dir() and (p / "__init__.py").exists()}
    files = {p.stem for p in PACKAGE.glob("*.py")}
    missing = sorted((folders | files) - set(LAYERS))
    assert not missing, f"give these a layer in tests/test_layers.py: {missing}"


def test_no_module_imports_a_layer_above_it_or_a_sibling_phase():
    bad = upward_imports()
    assert not bad, "\n".join(bad)


def test_no_module_imports_another_modules_private_names():
    bad = private_imports()
    assert not bad, "\n".join(bad)


def test_the_checks_catch_a_planted_bad_import(tmp_path):
    fake = tmp_path / "drake_grasp"
    (fake / "station").mkdir(parents=True)
    (fake / "station" / "__init__.py").write_text("")
    (fake / "station" / "bad.py").write_text(
        "from drake_grasp.pipeline import run\nfrom drake_grasp.objects.catalog import _build\n"
        "from . import _own_package_private\nfrom drake_grasp.reach import field\n"
    )
    (fake / "reach").mkdir()
    (fake / "reach" / "__init__.py").write_text("from drake_grasp.enclose import knots\n")
    assert upward_imports(fake) == [
        "drake_grasp.reach imports drake_grasp.enclose (phase reach uses phase enclose)",
        "drake_grasp.station.bad imports drake_grasp.pipeline (layer pipeline is above station)",
        "drake_grasp.station.bad imports drake_grasp.reach (layer reach is above station)",
    ]
    assert private_imports(fake) == [
        "drake_grasp.station.bad imports drake_grasp.objects.catalog._build",
        "drake_grasp.station.bad imports drake_grasp.station._own_package_private",
    ]
