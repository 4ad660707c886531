"""RK4 arithmetic for both layouts: stage points, increments, the batch loops.

The per-scenario layout is (N, 8) per scenario, the lane layout (8, N, L) per block of L
scenarios; every function here does the same floating-point operations in the same order
in both, so both kernels integrate to the same bits.
"""

from __future__ import annotations

from .. import _jit


@_jit.part(inline=True)
def axpy_lanes(out, x, a, y):
    """Out = x + a·y for (8, N, L) arrays; the inner loop over lanes is vectorised."""
    for c in range(out.shape[0]):
        for i in range(out.shape[1]):
            for lane in range(out.shape[2]):
                out[c, i, lane] = x[c, i, lane] + a * y[c, i, lane]


@_jit.part(inline=True)
def rk4_combine_lanes(x, sixth, ks, active):
    """Add (dt/6)(k1 + 2k2 + 2k3 + k4) to the lanes of x (8, N, L) that are still active."""
    for c in range(x.shape[0]):
        for i in range(x.shape[1]):
            for lane in range(x.shape[2]):
                step = increment(
                    sixth, ks[0, c, i, lane], ks[1, c, i, lane], ks[2, c, i, lane],
                    ks[3, c, i, lane],
                )  # fmt: skip
                x[c, i, lane] = x[c, i, lane] + step if active[lane] else x[c, i, lane]


@_jit.part(inline=True)
def axpy(out, x, a, y):
    """Out = x + a·y for (N, 8) arrays, without temporaries."""
    for i in range(out.shape[0]):
        for j in range(out.shape[1]):
            out[i, j] = x[i, j] + a * y[i, j]


@_jit.part(inline=True)
def increment(sixth, k1, k2, k3, k4):
    """The RK4 increment (dt/6)(k1 + 2k2 + 2k3 + k4) of one component."""
    return sixth * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


@_jit.part(inline=True)
def axpy1(out, x, a, y):
    """Out = x + a·y for 1-D arrays, without temporaries."""
    for j in range(out.shape[0]):
        out[j] = x[j] + a * y[j]


@_jit.part(inline=True)
def rk4_combine(x, sixth, ks):
    """Add (dt/6)(k1 + 2k2 + 2k3 + k4) to the (N, 8) x in place; ``ks`` is (4, N, 8)."""
    for i in range(x.shape[0]):
        for j in range(x.shape[1]):
            x[i, j] += increment(sixth, ks[0, i, j], ks[1, i, j], ks[2, i, j], ks[3, i, j])


@_jit.part(inline=True)
def rk4_combine1(x, sixth, ks):
    """Add (dt/6)(k1 + 2k2 + 2k3 + k4) to the 1-D x in place; ``ks`` is (4, n)."""
    for j in range(x.shape[0]):
        x[j] += increment(sixth, ks[0, j], ks[1, j], ks[2, j], ks[3, j])
