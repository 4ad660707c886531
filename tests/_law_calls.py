"""Calling a compiled hunting law from a test the way the kernels call it."""

from __future__ import annotations

import numpy as np


def states_at(xy: np.ndarray) -> np.ndarray:
    """(N, 8) states at positions ``xy`` (N, 2), at rest."""
    s = np.zeros((len(xy), 8))
    s[:, :2] = xy
    return s


def others_of(states: np.ndarray) -> np.ndarray:
    """(8, N) Fortran-ordered, as the per-scenario kernel passes ``hs.T``."""
    return np.asfortranarray(states.T)


def call_law(velocity, i, states, target, l_d, p, alpha_rate=0.0, vx=0.0, vy=0.0, alpha_d=0.0):
    """``velocity`` (a law's compiled function) for hunter i; ``states`` (N, 8)."""
    x, y = states[i, 0], states[i, 1]
    return velocity(
        0.0, i, x, y, vx, vy, tuple(target), l_d, alpha_d, alpha_rate, others_of(states),
        np.asarray(p),
    )  # fmt: skip
