"""Every notebook runs top to bottom with a short horizon (``running_as_notebook = False``).

The cells run in this process (no Jupyter kernel needed), in order, in one namespace.
"""

import json
from pathlib import Path

import pytest

NOTEBOOKS = sorted((Path(__file__).resolve().parents[1] / "notebooks").glob("*.ipynb"))


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_notebook_runs(path, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    cells = [c for c in json.loads(path.read_text())["cells"] if c["cell_type"] == "code"]
    assert cells, f"{path.name} has no code cells"
    namespace = {"__name__": "__notebook__"}
    for i, cell in enumerate(cells):
        source = "".join(cell["source"])
        source = source.replace("running_as_notebook = True", "running_as_notebook = False")
        exec(compile(source, f"{path.name}[cell {i}]", "exec"), namespace)
