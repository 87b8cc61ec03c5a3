"""CoACD in a child process: ``python coacd_worker.py IN.npz OUT.npz``.

Run by file path (not imported) by :func:`drake_grasp.objects.decompose.coacd_parts`, which
kills it when its time limit passes: ``coacd.run_coacd`` has no time limit of its own and
can run for many minutes on a self-intersecting mesh. The child ignores Ctrl-C (the parent
handles it and ends the child) and imports only numpy and coacd, so it starts in ~0.2 s.

IN.npz holds ``vertices`` (n, 3), ``faces`` (m, 3), ``threshold`` and ``seed``; OUT.npz gets
``part_00000``, ``part_00001``, ... (each a (k, 3) array of a convex part's vertices, m).
"""

import signal
import sys

signal.signal(signal.SIGINT, signal.SIG_IGN)

import coacd  # noqa: E402  (after the signal handler: an import can take a moment)
import numpy as np  # noqa: E402


def main(src: str, dst: str) -> None:
    with np.load(src) as f:
        mesh = coacd.Mesh(f["vertices"], f["faces"])
        threshold, seed = float(f["threshold"]), int(f["seed"])
    coacd.set_log_level("error")
    raw = coacd.run_coacd(mesh, threshold=threshold, seed=seed)
    np.savez(dst, **{f"part_{i:05d}": np.asarray(v, dtype=float) for i, (v, _) in enumerate(raw)})


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
