"""The batch layer on the weight experiment: the same records on serial, process and Ray, the
speed-up with 2 workers, the layer's own cost per item, Ray's start-up, resume after a kill, and
what 1,000 weight runs would cost on 1, 16 and 256 cores.

Usage: ``python benchmarks/batch.py [--objects bottle1 rivella] [--seeds 2] [--max-time 4]
[--workers 2] [--out out/bench_batch] [--no-snapshot]``; prints a Markdown table and writes
``batch.json``.

The records are keyed by the package's code version, so the package must not change while this
runs: by default the script copies ``drake_grasp/`` to a temporary folder and runs itself (and its
workers, through ``PYTHONPATH`` and the current folder) from that copy, so an edit in the working tree meanwhile does not
split the runs into two versions.

- **Records**: each backend runs the same items into its own results folder; the record lines
  (``weight.jsonl``, sorted by key) are compared byte for byte.
- **Speed-up**: the batch's wall time, serial over process / ray (Ray's start-up excluded and
  reported on its own). The machine is shared: the 1-minute load average before and after is
  reported next to it, and the *CPU share*, the items' CPU time over their wall time (1: each
  worker had a core to itself; less: other processes took the rest).
- **Overhead per item**: (batch wall time − the sum of the items' own wall times measured inside
  the job) / items, serial; and the same on the ``probe`` job with a tiny item, the layer alone.
- **Resume**: ``drake-grasp experiment weight --backend process`` in a subprocess, SIGINT once half
  the records are written, the same command again; the final records equal the serial run's.
- **Scaling on paper**: T(n cores) = start + ceil(N / n)·t_item + N·t_driver for N = 1,000, with
  t_item the serial item's CPU time, t_driver the driver's cost per record (the larger of the
  probe job's serial and process overheads: IPC, the store's write, the bar) and the Ray start;
  the driver saturates at n* = t_item / t_driver cores.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path


def _load() -> float:
    return os.getloadavg()[0]


def _lines(folder: Path) -> list[str]:
    return sorted((folder / "weight.jsonl").read_text().splitlines())


def _run(backend, workers, items, folder):
    from drake_grasp.batch import BatchOptions, run_batch

    t = time.perf_counter()
    report = run_batch(items, options=BatchOptions(backend, workers, results=folder), progress=False)
    return time.perf_counter() - t, report


def _ray_start(workers: int) -> float:
    os.environ["RAY_USAGE_STATS_ENABLED"] = "0"
    os.environ.setdefault("RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER", "0")
    import logging

    import ray

    from drake_grasp.batch.worker import single_thread_env

    t = time.perf_counter()
    ray.init(num_cpus=workers, _node_ip_address="127.0.0.1", include_dashboard=False, logging_level=logging.ERROR,
             log_to_driver=False, runtime_env={"env_vars": single_thread_env()})
    ray.get(ray.remote(lambda: 1).remote())  # a worker is up
    return time.perf_counter() - t


def _resume(args, out: Path, reference: list[str]) -> dict:
    folder = out / "resume"
    cmd = [sys.executable, "-m", "drake_grasp", "experiment", "weight", "--objects", *args.objects,
           "--seeds", str(args.seeds), "--max-time", str(args.max_time), "--out", str(folder), "--json",
           "--backend", "process", "--workers", str(args.workers)]
    total = len(reference)
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    path = folder / "weight.jsonl"
    while proc.poll() is None and not (path.exists() and len(path.read_text().splitlines()) >= total // 2):
        time.sleep(0.2)
    proc.send_signal(signal.SIGINT)
    err = proc.communicate()[1]
    kept = len(path.read_text().splitlines())
    t = time.perf_counter()
    rerun = subprocess.run(cmd, capture_output=True, text=True)
    return {"interrupted_exit": proc.returncode, "interrupted_message": err.strip().splitlines()[-1] if err else "",
            "kept": kept, "rerun_exit": rerun.returncode, "rerun_s": round(time.perf_counter() - t, 1),
            "final_equal": _lines(folder) == reference, "records": len(_lines(folder))}


def _probe_overhead(workers: int, out: Path) -> dict:
    from drake_grasp.batch import Item

    items = [Item("probe", {"size": 8}, s) for s in range(200)]
    res = {}
    for backend, w in (("serial", 1), ("process", workers)):
        wall, report = _run(backend, w, items, out / f"probe_{backend}")
        inside = sum(t["wall_s"] for t in report.store.timings().values())
        res[backend] = round(1000 * (wall - inside / w) / len(items), 3)  # ms per item
    return res


def _snapshot() -> None:
    """Runs this script again from a copy of the package (see the module docstring)."""
    import shutil
    import tempfile

    import drake_grasp

    folder = Path(tempfile.mkdtemp(prefix="batch_bench_"))
    shutil.copytree(Path(drake_grasp.__file__).parent, folder / "drake_grasp",
                    ignore=shutil.ignore_patterns("__pycache__"))
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(filter(None, [str(folder), os.environ.get("PYTHONPATH")])),
               BATCH_BENCH_SNAPSHOT=str(folder), BATCH_BENCH_CWD=os.getcwd())
    # Run from the copy's folder: `python -m` and Ray's workers put the current folder first on their path.
    code = subprocess.run([sys.executable, str(Path(sys.argv[0]).resolve()), *sys.argv[1:]], env=env,
                          cwd=folder).returncode
    shutil.rmtree(folder, ignore_errors=True)
    raise SystemExit(code)


def main() -> None:
    if "--no-snapshot" not in sys.argv and not os.environ.get("BATCH_BENCH_SNAPSHOT"):
        _snapshot()
    from drake_grasp.experiments.weight import weight_items

    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--no-snapshot", action="store_true", help="run from the working tree as it is")
    ap.add_argument("--objects", nargs="+", default=["bottle1", "rivella"])
    ap.add_argument("--seeds", type=int, default=2)
    ap.add_argument("--max-time", type=float, default=4.0)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", type=Path, default=Path("out/bench_batch"))
    args = ap.parse_args()
    args.out = Path(os.environ.get("BATCH_BENCH_CWD", ".")) / args.out
    import shutil

    shutil.rmtree(args.out, ignore_errors=True)
    items = weight_items(args.objects, ("none", "force", "gait"), range(args.seeds), max_time=args.max_time)
    rows, load = {}, {"before": _load()}
    for backend, w in (("serial", 1), ("process", args.workers), ("ray", args.workers)):
        start = _ray_start(w) if backend == "ray" else 0.0
        l0 = _load()
        wall, report = _run(backend, w, items, args.out / backend)
        timings = report.store.timings()
        inside = sum(timings[r["key"]]["wall_s"] for r in report.records)
        cpu = sum(timings[r["key"]]["cpu_s"] for r in report.records)
        rows[backend] = {"workers": w, "wall_s": round(wall, 2), "start_s": round(start, 2),
                         "item_s_mean": round(inside / len(items), 3), "item_cpu_s_mean": round(cpu / len(items), 3),
                         # the share of a core each worker got while it ran items (< 1: other processes)
                         "cpu_share": round(cpu / inside, 2), "failed": report.failed,
                         "overhead_ms_per_item": round(1000 * (wall - inside / w) / len(items), 1),
                         "load_1min": [round(l0, 2), round(_load(), 2)]}
        if backend == "ray":
            import ray

            ray.shutdown()
    reference = _lines(args.out / "serial")
    for backend, row in rows.items():
        row["records_identical"] = _lines(args.out / backend) == reference
        row["speedup"] = round(rows["serial"]["wall_s"] / row["wall_s"], 2)
    probe = _probe_overhead(args.workers, args.out)
    resume = _resume(args, args.out, reference)
    load["after"] = _load()
    # On paper: 1,000 items of this protocol on n cores = start-up + waves x item + the driver's
    # per-item cost (it handles every record in turn: IPC, the store's write, the bar).
    t_item = rows["serial"]["item_cpu_s_mean"]  # CPU time: what a core of its own would take
    t_driver = max(probe.values()) / 1000
    paper = {n: round((rows["ray"]["start_s"] if n > 1 else 0.0) + math.ceil(1000 / n) * t_item + 1000 * t_driver, 1)
             for n in (1, 16, 256)}
    import drake_grasp
    from drake_grasp.batch import code_version

    result = {"items": len(items), "code_version": code_version(), "package": str(Path(drake_grasp.__file__).parent),
              "rows": rows, "probe_overhead_ms_per_item": probe, "resume": resume,
              "load_1min": load, "cores": os.cpu_count(), "scaling_1000_runs_s": paper,
              "t_item_s": t_item, "t_driver_s": t_driver,
              "driver_limit_cores": int(t_item / t_driver) if t_driver > 0 else None}
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "batch.json").write_text(json.dumps(result, indent=1))
    print(f"{len(items)} weight runs ({len(args.objects)} objects x 3 conditions x {args.seeds} seeds, "
          f"max_time {args.max_time} s), {os.cpu_count()} cores, load {load['before']:.2f} -> {load['after']:.2f}\n")
    print("| backend | workers | wall (s) | speed-up | start-up (s) | item wall (s) | item CPU (s) | CPU share | "
          "overhead (ms/item) | records identical | failed | load 1 min |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for b, r in rows.items():
        print(f"| {b} | {r['workers']} | {r['wall_s']} | {r['speedup']} | {r['start_s']} | {r['item_s_mean']} | "
              f"{r['item_cpu_s_mean']} | {r['cpu_share']} | {r['overhead_ms_per_item']} | {r['records_identical']} | "
              f"{r['failed']} | {r['load_1min']} |")
    print(f"\nprobe job (the layer alone), ms per item: {probe}")
    print(f"resume: {resume}")
    print(f"1,000 runs of this protocol ({t_item:.2f} s CPU each; driver {1000 * t_driver:.2f} ms per record), "
          f"s on 1 / 16 / 256 cores: {paper}; the driver saturates at {result['driver_limit_cores']} cores")


if __name__ == "__main__":
    main()
