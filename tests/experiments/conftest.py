"""Shared helpers of the adaptation tests."""

import json

import numpy as np
import pytest


def _write_fake_episode(folder, i, rng, drop):
    """An episode whose tactile load grows toward a drop (or stays low and is held)."""
    t = np.arange(0.05, 6.0, 0.05)
    hold = 1.0
    K = np.tile(rng.uniform(150, 600) * np.array([1, 1 / 6, 1 / 6]), (len(t), 1))
    L = np.tile([0.058, 0.041, 0.036], (len(t), 1)) + rng.normal(0, 5e-4, (len(t), 3))
    load = np.clip((t - hold) / 4.0, 0, None) * (1.0 if drop else 0.15)
    S = np.outer(1.0 + load, np.ones(57)) + rng.normal(0, 0.02, (len(t), 57))
    S[:, :19] += 3 * np.outer(load, np.linspace(0, 1, 19))
    drop_time = 4.5 if drop else np.nan
    np.savez(folder / f"ep_{i:05d}.npz", t=t, K=K, L=L, S=S, mass=np.ones(len(t)), hold_start=hold,
             drop_time=drop_time, finite=True, params=json.dumps({}))


@pytest.fixture(scope="session")
def fake_episode():
    """A writer of synthetic cached episodes (see :func:`_write_fake_episode`)."""
    return _write_fake_episode
