"""Independent test grasps (new seeds, never used to choose anything).

python gen_test.py DESIGN SEED N [OUT]: session 6 used design 3 seed 21 and design 4 seed 22
(OUT default out/stability_test_d{DESIGN}); session 7's second set design 3 seed 23 and
design 4 seed 24 (OUT out/stability_test2_d{DESIGN})."""
import sys
from drake_grasp.adaptation.training import collect

if __name__ == "__main__":
    design, seed, n = int(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3])
    out = sys.argv[4] if len(sys.argv) > 4 else f"out/stability_test_d{design}"
    collect(out, grasps=n, seed=seed, workers=2, progress=True, design=design)
