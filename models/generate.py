"""Writes the SDF files the package ships (``drake_grasp/models/{iiwa14,allegro_right,table}/``).

The numbers live in the package (``drake_grasp/models/iiwa.py``, ``allegro.py``,
``table.py``) and the writer is :mod:`drake_grasp.models.sdf`; run
``python models/generate.py`` after changing a number (``--out DIR`` writes elsewhere).
``tests/models`` checks that the shipped files are what this script writes.
"""

from __future__ import annotations

import argparse

from drake_grasp.models.sdf import MODELS_DIR, write_sdf_files


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default=str(MODELS_DIR), help="folder to write into (default: the package's)")
    for path in write_sdf_files(parser.parse_args(argv).out):
        print("wrote", path)


if __name__ == "__main__":
    main()
