"""Observers: what the kernels record and accumulate at every step point, both layouts.

Recording (:func:`record`, rows by :func:`record_row`), the online metrics (closest
separation, peak inputs, settling and capture bookkeeping, the score window:
:func:`observe`, :func:`settle`, :func:`score`) and the path length (:func:`path`). The
``*_lanes`` variants do the same operations in the same order across the lanes of a block
(vectorised), so both kernels give the same numbers to the bit.
"""

from __future__ import annotations

import math

from .. import _jit
from ..geometry.trig import atan2
from ..layout import N_SIGNALS, N_STATE
from .integrate import increment


@_jit.part(inline=True)
def gather(xs, sg, lane, hrow, srow):
    """Copy one lane's hunters into rows: ``hrow`` (N, 8) states, ``srow`` (N, 7) signals."""
    for i in range(xs.shape[1]):
        for c in range(N_STATE):
            hrow[i, c] = xs[c, i, lane]
        for c in range(N_SIGNALS):
            srow[i, c] = sg[c, i, lane]


@_jit.part(inline=True)
def record(r, b, hs, p, iout, sig, rec_hunters, rec_invader, rec_signals):
    """Copy one sample into the record arrays (explicit loops: no shape-checked setitem)."""
    for i in range(hs.shape[0]):
        for j in range(hs.shape[1]):
            rec_hunters[r, b, i, j] = hs[i, j]
        for j in range(sig.shape[1]):
            rec_signals[r, b, i, j] = sig[i, j]
    rec_invader[r, b, 0] = p[0]
    rec_invader[r, b, 1] = p[1]
    # ψ of a prescribed invader that follows its course is NaN until here (invaders/motion.py):
    # its atan2 would otherwise be taken at every evaluation, only to be recorded.
    psi = iout[4]
    rec_invader[r, b, 2] = atan2(iout[6], iout[5]) if math.isnan(psi) else psi
    rec_invader[r, b, 3] = iout[0]
    rec_invader[r, b, 4] = iout[1]


@_jit.part(inline=True)
def path_lanes(sixth, ks, stats, b0, active, acc):
    """:func:`path` for the lanes of a block (``ks`` (4, 8, N, L), ``acc`` (L,) scratch)."""
    for lane in range(ks.shape[3]):
        acc[lane] = 0.0
    for i in range(ks.shape[2]):
        for lane in range(ks.shape[3]):
            dx = increment(sixth, ks[0, 0, i, lane], ks[1, 0, i, lane], ks[2, 0, i, lane],
                            ks[3, 0, i, lane])  # fmt: skip
            dy = increment(sixth, ks[0, 1, i, lane], ks[1, 1, i, lane], ks[2, 1, i, lane],
                            ks[3, 1, i, lane])  # fmt: skip
            acc[lane] += math.sqrt(dx * dx + dy * dy)
    for lane in range(ks.shape[3]):
        if active[lane]:
            stats[b0 + lane, 3] += acc[lane]


@_jit.part(inline=True)
def settle(step, settled, saturated, tol, stats, status):
    """The settling and capture bookkeeping of :func:`observe` for one scenario."""
    if saturated:
        stats[4] += 1.0
    if not settled:
        status[3] = step
        status[4] = -1
    else:
        if status[4] < 0:
            status[4] = step
        if status[5] < 0 and step - status[4] >= tol[2]:
            status[5] = step


@_jit.part(inline=True)
def score(settled, sq_distance, sq_bearing, stats):
    """Add one step point of the score window to its sums (:data:`~usvhunt.layout.STATS`).

    Called from the step ``tol[3]`` on (the first point of the last 30 s,
    :data:`usvhunt.simulation.metrics.SCORE_WINDOW_S`): the points counted, the points at
    which every hunter is in the settling band, and Σ e_l², Σ e_α² over the hunters
    (``sq_distance``, ``sq_bearing``: this point's sums, taken only in the window). The
    metrics divide them (:func:`usvhunt.simulation.metrics.score_metrics`).
    """
    stats[6] += 1.0
    if settled:
        stats[7] += 1.0
    stats[8] += sq_distance
    stats[9] += sq_bearing


@_jit.part(inline=True)
def observe_lanes(step, xs, sg, tol, stats, status, b0, active, acc):
    """:func:`observe` for the lanes of a block, the same operations in the same order.

    ``xs`` (8, N, L) states, ``sg`` (8, N, L) signals and saturation flags, ``acc``
    (8, L) scratch; the accumulations run across lanes (vectorised), the settling
    bookkeeping per active lane.
    """
    n, n_lanes = xs.shape[1], xs.shape[2]
    for lane in range(n_lanes):
        acc[0, lane] = stats[b0 + lane, 0] * stats[b0 + lane, 0]
        acc[1, lane] = stats[b0 + lane, 1]
        acc[2, lane] = stats[b0 + lane, 2]
        acc[3, lane] = 1.0
        acc[4, lane] = 0.0
        acc[5, lane] = 0.0
    for i in range(n):
        for j in range(i + 1, n):
            for lane in range(n_lanes):
                dx = xs[0, i, lane] - xs[0, j, lane]
                dy = xs[1, i, lane] - xs[1, j, lane]
                acc[0, lane] = min(acc[0, lane], dx * dx + dy * dy)
    for i in range(n):
        for lane in range(n_lanes):
            acc[1, lane] = max(acc[1, lane], abs(sg[5, i, lane]))
            acc[2, lane] = max(acc[2, lane], abs(sg[6, i, lane]))
            acc[5, lane] += sg[5, i, lane] * sg[5, i, lane] + sg[6, i, lane] * sg[6, i, lane]
            ok = abs(sg[0, i, lane]) < tol[0] and abs(sg[1, i, lane]) < tol[1]
            acc[3, lane] = acc[3, lane] if ok else 0.0
            acc[4, lane] = 1.0 if sg[N_SIGNALS, i, lane] != 0.0 else acc[4, lane]
    window = step >= tol[3]  # the score window: its sums only there (they cost a step)
    if window:
        for lane in range(n_lanes):
            acc[6, lane] = 0.0
            acc[7, lane] = 0.0
        for i in range(n):
            for lane in range(n_lanes):
                acc[6, lane] += sg[0, i, lane] * sg[0, i, lane]
                acc[7, lane] += sg[1, i, lane] * sg[1, i, lane]
    for lane in range(n_lanes):
        if active[lane]:
            b = b0 + lane
            stats[b, 0] = math.sqrt(acc[0, lane])
            stats[b, 1] = acc[1, lane]
            stats[b, 2] = acc[2, lane]
            stats[b, 5] += 0.5 * acc[5, lane] if step == 0 else acc[5, lane]
            settle(step, acc[3, lane] != 0.0, acc[4, lane] != 0.0, tol, stats[b], status[b])
            if window:
                score(acc[3, lane] != 0.0, acc[6, lane], acc[7, lane], stats[b])


@_jit.part(inline=True)
def record_row(step, rec0, record_every, rec_end, n_rec):
    """The record row of step point ``step``, or −1 for a point that is not recorded.

    Rows are every ``record_every``-th step from ``rec0`` and the last step ``rec_end``
    (:func:`usvhunt.simulation.record_steps`), in absolute steps, so a run advanced in
    several calls records the same samples as one call. The entry point checks that
    ``rec0`` ≤ ``step`` ≤ ``rec_end`` and the number of rows.
    """
    if n_rec == 0:
        return -1
    rel = step - rec0
    if rel % record_every == 0:
        return rel // record_every
    return n_rec - 1 if step == rec_end else -1


@_jit.part(inline=True)
def path(sixth, ks, stats):
    """Add this RK4 step's displacement of every hunter to the total path length [m]."""
    total = 0.0
    for i in range(ks.shape[1]):
        dx = increment(sixth, ks[0, i, 0], ks[1, i, 0], ks[2, i, 0], ks[3, i, 0])
        dy = increment(sixth, ks[0, i, 1], ks[1, i, 1], ks[2, i, 1], ks[3, i, 1])
        total += math.sqrt(dx * dx + dy * dy)
    stats[3] += total


@_jit.part(inline=True)
def observe(step, hs, sig, saturated, tol, stats, status):
    """Online metrics at a step point: separation, peak inputs, effort, settling, capture.

    And the score window's sums (:func:`score`).

    The effort sum adds Σ_i (τ1² + τ3²) of this step point, half of it at t = 0
    (:data:`~usvhunt.layout.STATS`; :func:`usvhunt.simulation.metrics.control_effort` takes half of
    the last point off: the trapezoid rule of ∫ Σ_i (τ1² + τ3²) dt).
    """
    n = hs.shape[0]
    closest2 = stats[0] * stats[0]
    for i in range(n):
        for j in range(i + 1, n):
            dx = hs[i, 0] - hs[j, 0]
            dy = hs[i, 1] - hs[j, 1]
            closest2 = min(closest2, dx * dx + dy * dy)
    stats[0] = math.sqrt(closest2)
    settled = True
    effort = 0.0
    for i in range(n):
        stats[1] = max(stats[1], abs(sig[i, 5]))
        stats[2] = max(stats[2], abs(sig[i, 6]))
        effort += sig[i, 5] * sig[i, 5] + sig[i, 6] * sig[i, 6]
        if not (abs(sig[i, 0]) < tol[0] and abs(sig[i, 1]) < tol[1]):
            settled = False
    stats[5] += 0.5 * effort if step == 0 else effort  # the trapezoid's half weight at t = 0
    settle(step, settled, saturated, tol, stats, status)
    if step >= tol[3]:  # the score window: its sums only there (they cost a step)
        sq_distance = 0.0
        sq_bearing = 0.0
        for i in range(n):
            sq_distance += sig[i, 0] * sig[i, 0]
            sq_bearing += sig[i, 1] * sig[i, 1]
        score(settled, sq_distance, sq_bearing, stats)
