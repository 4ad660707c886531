"""The lane kernel: blocks of scenarios whose hunters are laid out across lanes.

Scenarios are integrated in blocks of :data:`LANES`. A block's hunters are copied into
structure-of-arrays work arrays (component, hunter, lane), so that the loops of every
right-hand-side evaluation run over the block's scenarios with unit stride and LLVM
vectorises them where the parts allow (the polynomial sin/cos/atan2 of :mod:`usvhunt.geometry.trig`
make that possible). The invader (once per scenario and evaluation), the recording and the
settling bookkeeping run per lane. The right-hand side is the composed one of
:mod:`.compose`, as in the per-scenario kernel (:mod:`.rk4`); operations and their order
are the same and there is no fast-math, so both give the same results to the bit
(``tests/test_lanes.py``). The block size is a build-time constant (1 compiles to scalar
loops; the package builds it for :data:`LANES`).
"""

from __future__ import annotations

from functools import cache

import numba
import numpy as np

from .. import _jit
from ..layout import (
    N_ENV,
    N_GAINS,
    N_INVADER_SIGNALS,
    N_NOMINAL,
    N_SIGNALS,
    N_SLOT,
    N_STATE,
    KernelArrays,
)
from .compose import ground_velocity, make_hunter, make_invader
from .config import KernelConfig
from .integrate import axpy, axpy_lanes, increment, rk4_combine_lanes
from .observe import gather, observe_lanes, path_lanes, record, record_row
from .screen import OK, check_exact, screen_lanes

#: Scenarios per block: a block's working set (≈ 2 kB per scenario with 3 hunters) stays in
#: the L2 cache, and blocks are what threads share out. LLVM guards the vectorised loop
#: with run-time checks that its arrays do not overlap and runs it only for trip counts
#: that repay them: with 64 lanes the scalar fallback ran (measured: 0.9e6 vehicle-steps/s,
#: no faster than the per-scenario kernel), with 128 the vector loop (3.5e6), with 256
#: 3.2e6 (docs/performance.md).
LANES = 128
#: Rows of the per-lane scratch ``ws``: the believed invader (6) and the current (4).
_WS = 10


def make_block_rates(config: KernelConfig):
    """The right-hand side of a block of lanes, for ``config``.

    ``rates(t, b0, xs, ps, ipar, nominal, env, estimate, dist, inputs, *soa, ks, qs, sg,
    io)``: hunters ``xs`` (8, N, L) and
    invaders ``ps`` (L, n_p) of scenarios b0 … b0 + L − 1 → hunter rates ``ks`` (8, N, L),
    signals and saturation flags ``sg`` (8, N, L), invader rates ``qs`` (L, n_p) and
    signals ``io`` (L, 7). ``soa`` holds the block's parameter rows across lanes.
    """
    invader = make_invader(config)
    hunter = make_hunter(config)
    # Parameter rows as tuples of scalars (what the vectoriser takes); a user part, whose
    # row width the kernel does not know, reads a strided view instead.
    # (A law with memory reads beyond its parameters: a view too.)
    law = config.law
    law_row = lane_row(law.min_params if law.builtin and law.sample is None else 0)
    vessel_row = lane_row(config.vessel.min_params if config.vessel.builtin else 0)
    gains_row, nominal_row, env_row = lane_row(N_GAINS), lane_row(N_NOMINAL), lane_row(N_ENV)

    def rates(
        t, b0, xs, ps, ipar, nominal, env, estimate, dist, inputs, ws, gv, ss, lp, gs, vs, ns,
        es, ks, qs, sg, io,
    ):  # fmt: skip
        n, n_lanes = xs.shape[1], xs.shape[2]
        for lane in range(n_lanes):  # the invader once per scenario
            b = b0 + lane
            target, cur = invader(
                t, ps[lane], xs[:, :, lane], ipar[b], nominal[b], env[b], estimate[b], qs[lane],
                io[lane],
            )  # fmt: skip
            ws[0, lane], ws[1, lane], ws[2, lane] = target[0], target[1], target[2]
            ws[3, lane], ws[4, lane], ws[5, lane] = target[3], target[4], target[5]
            ws[6, lane], ws[7, lane], ws[8, lane], ws[9, lane] = cur[0], cur[1], cur[2], cur[3]
        for i in range(n):  # every hunter's ground velocity first: the safety filter reads them
            for lane in range(n_lanes):
                gv[0, i, lane], gv[1, i, lane], gv[2, i, lane], gv[3, i, lane] = ground_velocity(
                    xs[2, i, lane], xs[3, i, lane], xs[4, i, lane], ws[6, lane], ws[7, lane]
                )
        for i in range(n):
            for lane in range(n_lanes):  # the vectorised loop
                b = b0 + lane
                rate, sig, saturated = hunter(
                    t, i, xs[0, i, lane], xs[1, i, lane], xs[2, i, lane], xs[3, i, lane],
                    xs[4, i, lane], xs[5, i, lane], xs[6, i, lane], xs[7, i, lane],
                    gv[0, i, lane], gv[1, i, lane], gv[2, i, lane], gv[3, i, lane],
                    (ws[0, lane], ws[1, lane], ws[2, lane], ws[3, lane], ws[4, lane],
                     ws[5, lane]),
                    ps[lane, 0], ps[lane, 1], (ws[6, lane], ws[7, lane], ws[8, lane], ws[9, lane]),
                    ss[0, i, lane], ss[1, i, lane], ss[2, i, lane], xs[:, :, lane],
                    gv[:, :, lane], law_row(lp, lane), gains_row(gs, lane),
                    vessel_row(vs, lane), nominal_row(ns, lane), dist[b], inputs[b],
                    env_row(es, lane),
                )  # fmt: skip
                _store(ks, sg, i, lane, rate, sig, saturated)

    return _jit.part(rates, key=config.key)


@cache
def lane_row(width: int):
    """A compiled ``row(a, lane)``: column ``lane`` of ``a`` (W, L) as ``width`` scalars.

    The tuple is what the vectoriser takes; ``width`` 0 (a user part's row, whose width the
    kernel does not know) gives a strided 1-D view instead.
    """
    if width == 0:
        return _lane_view
    items = ", ".join(f"a[{k}, lane]" for k in range(width))
    namespace = {"__name__": __name__}
    exec(f"def row(a, lane):\n    return ({items},)\n", namespace)  # generated: W loads
    return _jit.part(namespace["row"], key=f"width{width}", inline=True)


@_jit.part(inline=True)
def _lane_view(a, lane):
    return a[:, lane]


@_jit.part(inline=True)
def _store(ks, sg, i, lane, rate, sig, saturated):
    """One hunter's rates ``ks`` and signals ``sg`` (with the saturation flag) at one lane."""
    for c in range(N_STATE):
        ks[c, i, lane] = rate[c]
    for c in range(N_SIGNALS):
        sg[c, i, lane] = sig[c]
    sg[N_SIGNALS, i, lane] = 1.0 if saturated else 0.0


@_jit.part(inline=True)
def _transpose_rows(dst, src, b0, n_lanes):
    """``dst[c, lane] = src[b0 + lane, c]``: a block's parameter rows across lanes."""
    for lane in range(n_lanes):
        for c in range(dst.shape[0]):
            dst[c, lane] = src[b0 + lane, c]


@_jit.part
def load_block(arrays, b0, n_lanes, xs, ss, ps, soa):
    """Copy scenarios b0 … b0 + n_lanes − 1 into the block's work arrays."""
    _, _, _, lp, gs, vs, ns, es = soa
    n, n_p = arrays.hunters.shape[1], arrays.invader.shape[1]
    for lane in range(n_lanes):
        b = b0 + lane
        for i in range(n):
            for c in range(N_STATE):
                xs[c, i, lane] = arrays.hunters[b, i, c]
            for c in range(N_SLOT):
                ss[c, i, lane] = arrays.slots[b, i, c]
        for c in range(n_p):
            ps[lane, c] = arrays.invader[b, c]
    _transpose_rows(lp, arrays.law, b0, n_lanes)
    _transpose_rows(gs, arrays.gains, b0, n_lanes)
    _transpose_rows(vs, arrays.vessel, b0, n_lanes)
    _transpose_rows(ns, arrays.nominal, b0, n_lanes)
    _transpose_rows(es, arrays.env, b0, n_lanes)


@_jit.part
def store_block(arrays, b0, xs, ps, lp):
    """Copy the block's states and law rows back into ``arrays``.

    The law rows carry a law's memory (:class:`~usvhunt.parts.HuntingLaw`) to the next call.
    """
    n, n_lanes, n_p = xs.shape[1], xs.shape[2], ps.shape[1]
    for lane in range(n_lanes):
        b = b0 + lane
        for i in range(n):
            for c in range(N_STATE):
                arrays.hunters[b, i, c] = xs[c, i, lane]
        for c in range(n_p):
            arrays.invader[b, c] = ps[lane, c]
        for c in range(lp.shape[0]):
            arrays.law[b, c] = lp[c, lane]


def _scratch(arrays, n_lanes):
    """The per-block parameter rows across lanes, as ``rates`` unpacks them."""
    n = arrays.hunters.shape[1]
    return (
        np.empty((_WS, n_lanes)), np.empty((4, n, n_lanes)), np.empty((N_SLOT, n, n_lanes)),
        np.empty((arrays.law.shape[1], n_lanes)), np.empty((N_GAINS, n_lanes)),
        np.empty((arrays.vessel.shape[1], n_lanes)), np.empty((N_NOMINAL, n_lanes)),
        np.empty((N_ENV, n_lanes)),
    )  # fmt: skip


scratch = _jit.part(_scratch, inline=True)


def make_run_block(config: KernelConfig, block: int):
    """``(run_block, body)``: ``run_block(blk, arrays, span, tol, records, stats, status)``.

    RK4 over block ``blk`` of ``block`` scenarios of the batch (the last one may hold
    fewer); ``block`` is a build-time constant. ``run_block`` is the part the parallel
    entry point calls, ``body`` the same function for the serial one to inline
    (:func:`usvhunt._jit.body`).
    """
    rates = make_block_rates(config)
    fix = config.option("sensing").functions[1]
    law_sample = config.law.compiled_sample
    memory = config.law.sample is not None  # build-time: no call for a law without memory

    def run_block(blk, arrays, span, tol, records, stats, status):
        borrow = _jit.borrow
        b0 = blk * block
        n_lanes = min(block, arrays.hunters.shape[0] - b0)
        alive = 0
        for lane in range(n_lanes):
            if status[b0 + lane, 0] == OK:
                alive += 1
        if alive == 0:
            return  # every scenario of the block failed in an earlier call
        n, n_p = arrays.hunters.shape[1], arrays.invader.shape[1]
        # Scratch owned here, borrowed below (no reference counts in the loop: _jit.borrow),
        # kept alive by the use after the loop.
        own = (
            np.empty((N_STATE, n, n_lanes)), np.empty((N_STATE, n, n_lanes)),
            np.empty((4, N_STATE, n, n_lanes)), np.empty((N_SIGNALS + 1, n, n_lanes)),
            np.empty((n_lanes, n_p)), np.empty((n_lanes, n_p)), np.empty((4, n_lanes, n_p)),
            np.empty((n_lanes, N_INVADER_SIGNALS)), np.empty((n, N_STATE)),
            np.empty((n, N_SIGNALS)), np.empty((8, n_lanes)), np.ones(n_lanes, dtype=np.bool_),
        )  # fmt: skip
        rows = scratch(arrays, n_lanes)
        xs, xt, ks, sg = borrow(own[0]), borrow(own[1]), borrow(own[2]), borrow(own[3])
        ps, pt, qs, io = borrow(own[4]), borrow(own[5]), borrow(own[6]), borrow(own[7])
        hrow, srow, acc, active = borrow(own[8]), borrow(own[9]), borrow(own[10]), borrow(own[11])
        soa = (
            borrow(rows[0]), borrow(rows[1]), borrow(rows[2]), borrow(rows[3]),
            borrow(rows[4]), borrow(rows[5]), borrow(rows[6]), borrow(rows[7]),
        )  # fmt: skip
        a = _borrow_all(arrays)
        st, stt = borrow(stats), borrow(status)
        rec_h, rec_i = borrow(records.hunters), borrow(records.invader)
        rec_s = borrow(records.signals)
        ss, lp = soa[2], soa[3]
        load_block(a, b0, n_lanes, xs, ss, ps, soa)
        for lane in range(n_lanes):
            active[lane] = stt[b0 + lane, 0] == OK
        step0, n_steps, dt = span.step0, span.n_steps, span.dt
        n_rec = rec_h.shape[0]
        half = 0.5 * dt
        sixth = dt / 6.0
        for s in range(n_steps + 1):
            step = step0 + s
            t = step * dt
            for lane in range(n_lanes):
                b = b0 + lane
                fix(step, t, ps[lane], a.estimate[b], a.noise[b], a.env[b])
                if memory:  # the law's memory: in the block's copy of its rows (rates reads it)
                    law_sample(step, t, xs[:, :, lane], lp[:, lane])
            # Two call sites of the right-hand side, the step point and then the three inner
            # stages (``rates`` is not inlined, so the second costs no compile time).
            rates(
                t, b0, xs, ps, a.invader_par, a.nominal, a.env, a.estimate, a.disturbance,
                a.inputs, *soa, ks[0], qs[0], sg, io,
            )  # fmt: skip
            # A call that continues a run starts at the step point its predecessor ended
            # on, and observed: each point counts once.
            if s > 0 or span.observe_first != 0:
                observe_lanes(step, xs, sg, tol, st, stt, b0, active, acc)
            r = record_row(step, span.rec0, span.record_every, span.rec_end, n_rec)
            for lane in range(n_lanes):
                if r >= 0 and active[lane]:
                    gather(xs, sg, lane, hrow, srow)
                    record(r, b0 + lane, hrow, ps[lane], io[lane], srow, rec_h, rec_i, rec_s)
            if s == n_steps:
                break
            for stage in range(1, 4):
                c = half if stage < 3 else dt
                axpy_lanes(xt, xs, c, ks[stage - 1])
                axpy(pt, ps, c, qs[stage - 1])
                rates(
                    t + c, b0, xt, pt, a.invader_par, a.nominal, a.env, a.estimate,
                    a.disturbance, a.inputs, *soa, ks[stage], qs[stage], sg, io,
                )  # fmt: skip
            path_lanes(sixth, ks, st, b0, active, acc[0])
            rk4_combine_lanes(xs, sixth, ks, active)
            for lane in range(n_lanes):
                if active[lane]:
                    for c in range(n_p):
                        ps[lane, c] += increment(
                            sixth, qs[0, lane, c], qs[1, lane, c], qs[2, lane, c], qs[3, lane, c]
                        )
            screen_lanes(xs, ps, ks, qs, acc[1])
            for lane in range(n_lanes):
                if not active[lane] or acc[1, lane] == 0.0:
                    continue
                code, vehicle = check_exact(xs[:, :, lane], ps[lane], ks[0, :, :, lane],
                                            qs[0, lane])  # fmt: skip
                if code != OK:
                    stt[b0 + lane, 0] = code
                    stt[b0 + lane, 1] = step + 1
                    stt[b0 + lane, 2] = vehicle
                    active[lane] = False
                    alive -= 1
            if alive == 0:
                break
        store_block(a, b0, xs, ps, lp)
        _jit.keep_alive(own)
        _jit.keep_alive(rows)

    key = f"{config.key}-block{block}"
    return _jit.part(run_block, key=key), _jit.body(run_block, key=key)


@_jit.part(inline=True)
def _borrow_all(arrays):
    """``arrays`` with every member borrowed (no reference counting, see _jit.borrow)."""
    b = _jit.borrow
    return KernelArrays(
        b(arrays.hunters), b(arrays.invader), b(arrays.vessel), b(arrays.nominal),
        b(arrays.slots), b(arrays.law), b(arrays.gains), b(arrays.invader_par),
        b(arrays.disturbance), b(arrays.inputs), b(arrays.env), b(arrays.estimate),
        b(arrays.noise),
    )  # fmt: skip


def make_entry_points(config: KernelConfig, block: int):
    """Compile ``(run_lanes_serial, run_lanes_parallel)`` for ``config``, blocks of ``block``.

    Unchecked, as those of :func:`.rk4.make_entry_points`.
    """
    run_block, block_body = make_run_block(config, block)
    key = f"{config.key}-block{block}"

    def serial(arrays, span, tol, records, stats, status):
        for blk in range((arrays.hunters.shape[0] + block - 1) // block):
            block_body(blk, arrays, span, tol, records, stats, status)  # inlined: _jit.body

    def parallel(arrays, span, tol, records, stats, status):
        for blk in numba.prange((arrays.hunters.shape[0] + block - 1) // block):
            run_block(blk, arrays, span, tol, records, stats, status)

    return (
        _jit.kernel(serial, key=key),
        _jit.kernel(parallel, key=key, parallel=True),
    )
