"""Synthesis fixtures: a small reachability table, built once per session (not cached on disk)."""

import pytest


@pytest.fixture(scope="session")
def small_table():
    from drake_grasp.synthesis.reachability import build_reachability_table

    return build_reachability_table(20_000, seed=0)


@pytest.fixture(scope="session")
def full_table():
    """The default 10^6-sample table (built in ~5 s on first use, then loaded from the cache)."""
    from drake_grasp.synthesis.reachability import load_or_build_table

    return load_or_build_table(progress=False)
