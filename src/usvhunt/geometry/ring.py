"""The ring: evenly spaced slots, random starting placements, and slot assignment.

Slots are (l_id, α_id): hunter i belongs at p_p − l_id (cos α_id, sin α_id). By default
hunter i takes slot i; :func:`assign_slots` instead matches hunters to slots so that the
total straight-line distance from each hunter's start to its slot is minimal (the linear
assignment problem, solved exactly by scipy's ``linear_sum_assignment``).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from ..errors import ConfigError, check_finite, check_integer, check_positive

#: The annulus [m] of a sweep's default initial poses and of ``usvhunt speed``'s batch
#: (:func:`random_starts` around the invader's start).
START_R_MIN, START_R_MAX = 1.0, 10.0


def even_slots(n: int, phase: float = 0.0) -> np.ndarray:
    """α_id = phase + 2πi/N for i = 0 … N−1, shape (N,) [rad]."""
    if not isinstance(n, bool) and isinstance(n, int | np.integer) and n < 1:
        raise ConfigError(f"hunters: at least one hunter is required, got {n}")
    n = check_integer("n", n, 1)
    phase = check_finite("phase", phase)
    return phase + 2.0 * math.pi * np.arange(n) / n


def slot_positions(
    invader_xy: tuple[float, float], radii: np.ndarray, angles: np.ndarray
) -> np.ndarray:
    """Earth positions of the slots around the invader, shape (N, 2) [m]."""
    xp, yp = invader_xy
    return np.stack([xp - radii * np.cos(angles), yp - radii * np.sin(angles)], axis=-1)


def assign_slots(starts: np.ndarray, slots: np.ndarray) -> np.ndarray:
    """Permutation ``perm`` minimising Σ_i |starts[i] − slots[perm[i]]|.

    ``starts`` and ``slots`` are (N, 2) positions [m]; hunter i then takes slot perm[i].
    """
    starts = np.asarray(starts, dtype=float)
    slots = np.asarray(slots, dtype=float)
    if starts.ndim != 2 or starts.shape[1] != 2 or slots.shape != starts.shape:
        raise ConfigError(
            f"assign_slots: starts and slots must both be (N, 2), got {starts.shape} "
            f"and {slots.shape}"
        )
    if not (np.all(np.isfinite(starts)) and np.all(np.isfinite(slots))):
        raise ConfigError("assign_slots: starts and slots must be finite")
    cost = np.linalg.norm(starts[:, None, :] - slots[None, :, :], axis=-1)
    # Imported here: scipy.optimize costs 0.3 s at start-up, needed only for assignment.
    from scipy.optimize import linear_sum_assignment

    rows, cols = linear_sum_assignment(cost)
    perm = np.empty_like(cols)
    perm[rows] = cols
    return perm


def random_starts(
    n: int,
    rng: np.random.Generator,
    *,
    center: tuple[float, float] = (0.0, 0.0),
    r_min: float = 4.0,
    r_max: float = 15.0,
    batch: int | None = None,
) -> np.ndarray:
    """Random hunter starts in an annulus around ``center``: x, y [m], ψ [rad] of N hunters.

    The one start-pose sampler of the package (the ring-12 built-ins, a sweep's default
    initial poses, ``usvhunt speed``'s batch). Each hunter's distance from ``center`` is
    ρ ~ U(r_min, r_max) [m] (uniform in distance, not over the annulus' area), its polar
    angle θ ~ U(−π, π) and its heading ψ ~ U(−π, π) [rad], all independent; it starts at
    ``center`` + ρ (cos θ, sin θ). The draws are three calls on ``rng`` in that order (ρ,
    then θ, then ψ), each of N values, or of (B, N) values for ``batch`` = B, so a seed
    reproduces the starts and B = 1 gives the starts of ``batch=None``.

    Returns shape (N, 3), or (B, N, 3) for ``batch`` = B; ``r_min`` > 0 and ``r_max`` ≥
    ``r_min`` [m].
    """
    n = check_integer("n", n, 1)
    shape: tuple[int, ...] = (n,) if batch is None else (check_integer("batch", batch, 1), n)
    r_min = check_positive("r_min", r_min)
    r_max = check_finite("r_max", r_max)
    if len(center) != 2:
        raise ConfigError(f"center must be (x, y), got {center!r}")
    cx, cy = (check_finite(f"center[{i}]", c) for i, c in enumerate(center))
    if r_max < r_min:
        raise ConfigError(f"r_max ({r_max!r}) must be >= r_min ({r_min!r})")
    radius = rng.uniform(r_min, r_max, shape)
    theta = rng.uniform(-math.pi, math.pi, shape)
    psi = rng.uniform(-math.pi, math.pi, shape)
    return np.stack([cx + radius * np.cos(theta), cy + radius * np.sin(theta), psi], axis=-1)


def starts_clear_of(
    distance: Callable[[np.ndarray, np.ndarray], np.ndarray],
    clearance: float,
    n: int,
    rng: np.random.Generator,
    *,
    tries: int = 1000,
    **annulus: Any,
) -> np.ndarray:
    """:func:`random_starts` (N, 3), drawn again until every hunter is ``clearance`` m clear.

    ``distance(x, y)`` the signed distance [m] of the points to what must be kept clear of
    (e.g. :meth:`usvhunt.options.obstacles.Obstacles.signed_distance`); ``annulus`` the
    keywords of :func:`random_starts`. Each try draws a whole set from ``rng``, so a seed
    gives the same starts; after ``tries`` sets none of which is clear, ConfigError.
    """
    clearance = check_finite("clearance", clearance)
    for _ in range(check_integer("tries", tries, 1)):
        starts = random_starts(n, rng, **annulus)
        if np.min(distance(starts[:, 0], starts[:, 1])) > clearance:
            return starts
    raise ConfigError(f"no start {clearance:g} m clear of the obstacles in {tries} draws")
