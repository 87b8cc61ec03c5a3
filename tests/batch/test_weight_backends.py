"""A small weight experiment gives the same record bytes on serial, process and Ray."""

import pytest

from drake_grasp.batch import BatchOptions, run_batch


@pytest.mark.slow  # about 40 s: two short weight runs per backend, and Ray's start
def test_weight_records_are_identical_on_every_backend(tmp_path):
    from drake_grasp.experiments.weight import weight_items

    items = weight_items(["bottle1"], ["none", "force"], [0], max_time=0.5)
    lines = {}
    for backend, workers in (("serial", 1), ("process", 2), ("ray", 2)):
        report = run_batch(items, options=BatchOptions(backend, workers, results=tmp_path / backend), progress=False)
        assert report.failed == 0, report.failures()
        lines[backend] = sorted((tmp_path / backend / "weight.jsonl").read_text().splitlines())
    assert len(lines["serial"]) == 2
    assert lines["process"] == lines["serial"] and lines["ray"] == lines["serial"]
