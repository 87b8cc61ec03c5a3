"""The batch layer: keys, resume, failures, the same records on every backend, a clean stop."""

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from drake_grasp.batch import BatchOptions, Item, code_version, item_key, read_records, run_batch
from drake_grasp.errors import InvalidInputError


def _items(n=4, **config):
    return [Item("probe", {"size": 32, "repeat": 3, **config}, s) for s in range(n)]


def test_the_key_names_code_config_and_seed_only():
    a = Item("probe", {"size": 8, "repeat": 1}, 3)
    assert item_key(a) == item_key(Item("probe", {"repeat": 1, "size": 8}, 3, keep=True))  # order, keep: same
    assert len({item_key(a), item_key(Item("probe", {"size": 9, "repeat": 1}, 3)),
                item_key(Item("probe", {"size": 8, "repeat": 1}, 4)), item_key(a, code="other")}) == 4
    assert len(code_version()) == 12


@pytest.mark.parametrize("make, message", [
    (lambda: Item("probe", {"x": object()}, 0), "not plain JSON"),
    (lambda: Item("probe", {}, -1), "seed must be an integer >= 0"),
    (lambda: BatchOptions("dask").validate(), "unknown batch backend 'dask'"),
    (lambda: BatchOptions("process", 0).validate(), "--workers must be in"),
    (lambda: BatchOptions("process", 2, address="10.0.0.1:6379").validate(), "needs --backend ray"),
])
def test_bad_options_are_invalid_input(make, message):
    with pytest.raises(InvalidInputError, match=message):
        make()


def test_an_unknown_job_is_a_failed_record_naming_the_valid_ones():
    r = run_batch([Item("nothing", {}, 0)], progress=False)
    assert r.failed == 1 and "unknown batch job 'nothing'; valid: probe, shake" in r.records[0]["error"]
    r = run_batch([Item("no_such_module:f", {}, 0)], progress=False)
    assert "cannot import no_such_module:f" in r.records[0]["error"]
    with pytest.raises(InvalidInputError, match="a batch runs one job"):
        run_batch([Item("probe", {}, 0), Item("nothing", {}, 0)])


def test_records_resume_and_a_failing_item_does_not_stop_the_batch(tmp_path):
    items = _items(3) + [Item("probe", {"fail": True}, 9)]
    first = run_batch(items, options=BatchOptions(results=tmp_path), progress=False)
    assert (first.ran, first.skipped, first.failed) == (4, 0, 1)
    assert first.records[-1]["status"] == "failed" and "asked to fail" in first.records[-1]["error"]
    assert [r["seed"] for r in first.records] == [0, 1, 2, 9]
    again = run_batch(items + _items(4)[3:], options=BatchOptions(results=tmp_path), progress=False)
    assert (again.ran, again.skipped) == (1, 4)  # only the new seed runs
    assert again.records[:4] == first.records
    retried = run_batch(items, options=BatchOptions(results=tmp_path, retry_failed=True), progress=False)
    assert retried.ran == 1  # the failed one only
    # a partial last line (a killed writer) is skipped, and the next record starts on its own line
    path = tmp_path / "probe.jsonl"
    path.write_text(path.read_text() + '{"key": "cut')
    run_batch(_items(6), options=BatchOptions(results=tmp_path), progress=False)
    assert len(read_records(path)) == 7 and path.read_text().count("\n") == len(path.read_text().splitlines())


def test_kept_arrays_are_saved_and_make_an_item_done(tmp_path):
    item = Item("probe", {"size": 16}, 1, keep=True)
    r = run_batch([item], options=BatchOptions(results=tmp_path), progress=False)
    m = r.store.arrays(item, r.records[0]["key"])["matrix"]
    assert m.shape == (16, 16) and np.trace(m) == pytest.approx(r.records[0]["result"]["trace"])
    assert run_batch([item], options=BatchOptions(results=tmp_path), progress=False).ran == 0
    (tmp_path / "probe.arrays" / f"{r.records[0]['key']}.npz").unlink()
    assert run_batch([item], options=BatchOptions(results=tmp_path), progress=False).ran == 1  # arrays missing


def test_process_backend_gives_the_serial_records_and_survives_a_dying_worker(tmp_path):
    items = _items(4) + [Item("probe", {"die": True}, 7)]
    serial = run_batch(items[:4], options=BatchOptions(results=tmp_path / "s"), progress=False)
    proc = run_batch(items, options=BatchOptions("process", 2, results=tmp_path / "p"), progress=False)
    assert proc.records[:4] == serial.records[:4]
    assert [json.dumps(r, sort_keys=True) for r in proc.records[:4]] == [
        json.dumps(r, sort_keys=True) for r in serial.records]
    assert proc.records[4]["status"] == "failed" and "died" in proc.records[4]["error"]
    timing = proc.store.timings()[proc.records[0]["key"]]
    assert timing["omp_threads"] == "1" and timing["backend"] == "process" and timing["pid"] != os.getpid()


def test_ray_backend_gives_the_serial_records_on_a_local_cluster(tmp_path):  # ~8 s, most of it Ray's start
    items = _items(3) + [Item("probe", {"fail": True}, 5)]
    serial = run_batch(items, options=BatchOptions(results=tmp_path / "s"), progress=False)
    ray_run = run_batch(items, options=BatchOptions("ray", 2, results=tmp_path / "r"), progress=False)
    assert ray_run.records == serial.records
    assert os.environ.get("RAY_USAGE_STATS_ENABLED") == "0"
    assert os.environ.get("RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER") == "0"  # a local cluster binds to 127.0.0.1
    timing = ray_run.store.timings()[ray_run.records[0]["key"]]
    assert timing["omp_threads"] == "1" and timing["backend"] == "ray"


SCRIPT = """
import sys
from drake_grasp.batch import BatchInterrupted, BatchOptions, Item, run_batch
if __name__ == "__main__":
    items = [Item("probe", {"size": 300, "repeat": 400}, s) for s in range(40)]
    try:
        run_batch(items, options=BatchOptions(sys.argv[2], int(sys.argv[3]), results=sys.argv[1]), progress=False)
    except BatchInterrupted as exc:
        print(exc, file=sys.stderr)
        sys.exit(130)
"""


@pytest.mark.parametrize("backend, workers", [("serial", 1), ("process", 2)])
def test_ctrl_c_stops_cleanly_keeping_what_is_done(tmp_path, backend, workers):
    script = tmp_path / "run.py"
    script.write_text(SCRIPT)
    # SIGINT back to its default in the child (a background job inherits it ignored)
    proc = subprocess.Popen([sys.executable, str(script), str(tmp_path / "r"), backend, str(workers)],
                            stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    path = tmp_path / "r" / "probe.jsonl"
    deadline = time.time() + 120
    while time.time() < deadline and not (path.exists() and len(path.read_text().splitlines()) >= 2):
        time.sleep(0.05)
    proc.send_signal(signal.SIGINT)
    err = proc.communicate(timeout=60)[1]
    assert proc.returncode == 130
    assert "Traceback" not in err and "interrupted:" in err and "of 40 items done" in err
    done = read_records(path)
    assert 2 <= len(done) < 40 and all(r["status"] == "ok" for r in done.values())
