"""Independent test grasps (new seeds, never used to choose anything): design 3 seed 21, design 4 seed 22."""
import sys
from drake_grasp.adaptation.training import collect

if __name__ == "__main__":
    design, seed, n = int(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3])
    collect(f"out/stability_test_d{design}", grasps=n, seed=seed, workers=2, progress=True, design=design)
