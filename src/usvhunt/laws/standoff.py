"""A coordinated standoff law with phase balancing: a ring around the target, no slots.

Every hunter i steers, in the target's frame, by a Lyapunov guidance vector field whose
radial part is the contraction of Frew, Lawrence & Morris's field (the standoff circle of
radius l_d) and whose tangential part spaces the hunters by their neighbours' angles around
the target, the phase balancing of circular-formation control. With r_i = p_i − p_T the
hunter's position relative to the target, ρ_i = |r_i|, θ_i its polar angle (seen from the
target), e_ρ = (cos θ_i, sin θ_i) and e_θ = (−sin θ_i, cos θ_i), the commanded velocity
over ground is

    V_id = V_T + f(ρ_i) e_ρ + ρ_i Ω_i e_θ,
    f(ρ) = −k l_d (ρ² − l_d²) / (ρ² + l_d²),
    Ω_i = ω + (k_phase / 2) (g_i⁺ − g_i⁻),

with V_T the target's velocity, ω the ring's rotation rate (the scenario's ``ring_rate``),
g_i⁺ the angle from θ_i counter-clockwise to the next hunter and g_i⁻ the angle clockwise
back to the previous one. Each hunter moves towards the middle of its two neighbours; no
hunter has a slot, and the hunters' numbering enters only to order two hunters at exactly
the same angle.
The errors the engine records and settles on are :func:`spacing_errors` (distance to the
ring, offset from the middle of the two neighbours), not the slot errors of eq. (9).

Under ideal tracking (ṙ_i = V_id − V_T, Theorem 1's setting) the two parts decouple
(``docs/laws.md`` has the derivations):

- ρ̇_i = f(ρ_i): V = (ρ² − l_d²)² is the guidance field's Lyapunov function
  (V̇ = −4 k l_d ρ (ρ² − l_d²)² / (ρ² + l_d²) ≤ 0), ρ_i → l_d monotonically from any ρ_i(0) > 0
  at a speed never above k l_d, along the implicit closed form :func:`radial_clock`;
- the gaps g = (g_1 … g_N) obey ġ = −(k_phase / 2) L g with L the Laplacian of the N-cycle:
  the cyclic order never changes and every gap tends to 2π/N, exponentially at the rate
  :func:`phase_rate` = k_phase (1 − cos(2π/N)), from any start.

Sources: E. W. Frew, D. A. Lawrence, S. Morris, "Coordinated standoff tracking of moving
targets using Lyapunov guidance vector fields", J. Guidance, Control, and Dynamics 31(2),
2008 (the field's contraction term and its Lyapunov function (r² − r_d²)², the field
expressed relative to a moving target, phase keeping by speed changes); R. Sepulchre,
D. A. Paley, N. E. Leonard, "Stabilization of planar collective motion: all-to-all
communication", IEEE Trans. Automatic Control 52(5), 2007 (phase balancing of a circular
formation, the splay state as the minimum of a phase potential); J. A. Marshall,
M. E. Broucke, B. A. Francis, "Formations of vehicles in cyclic pursuit", IEEE Trans.
Automatic Control 49(11), 2004 (the circulant, cycle-graph analysis used for the gaps).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pydantic import ConfigDict

from .._jit import part
from ..errors import ConfigError, check_nonnegative, check_positive, set_checked
from ..geometry.planar import TWO_PI
from ..geometry.trig import atan2, sincos
from ..parts import HuntingLaw, register


@part(inline=True)
def neighbour_gaps(i, xt, yt, theta, others):
    """The angular gaps from hunter ``i`` to its neighbours around the target.

    ``(xt, yt)`` [m] is the target, ``theta`` [rad] hunter i's polar angle seen from it,
    ``others`` (8, N) every hunter's state (:data:`usvhunt.layout.STATE`). Returns
    ``(ahead, behind, j_next, j_prev)``: the counter-clockwise angle [rad] to the next
    hunter and the clockwise angle back to the previous one, each in [0, 2π] (2π for a lone
    hunter), and their indices (``i`` itself when alone). Hunters at exactly the same angle
    are ordered by index (the lower one behind), so the order is the same for everyone.
    """
    ahead = TWO_PI
    behind = TWO_PI
    j_next = i
    j_prev = i
    for j in range(others.shape[1]):
        if j == i:
            continue
        d = atan2(others[1, j] - yt, others[0, j] - xt) - theta
        d = d - TWO_PI * np.floor(d / TWO_PI)  # in [0, 2π]: counter-clockwise from i to j
        if d == 0.0 and j < i:
            d = TWO_PI  # a tie: the lower index is just behind
        if d < ahead:
            ahead = d
            j_next = j
        if TWO_PI - d < behind:
            behind = TWO_PI - d
            j_prev = j
    return ahead, behind, j_next, j_prev


@part(inline=True)
def polar_rate(j, xt, yt, vtx, vty, others):
    """θ̇_j [rad/s] of hunter j around the target, from its recorded pose and body velocity.

    The ground velocity R(ψ_j)(u_j, v_j) leaves out a current the law does not know of.
    """
    s, c = sincos(others[2, j])
    wx = others[3, j] * c - others[4, j] * s - vtx
    wy = others[3, j] * s + others[4, j] * c - vty
    rx = others[0, j] - xt
    ry = others[1, j] - yt
    return (rx * wy - ry * wx) / (rx * rx + ry * ry)


@part(inline=True)
def ring_frame(i, x, y, xt, yt, others):
    """Hunter ``i`` at (x, y) [m] in the polar frame of the target at (xt, yt).

    Returns ``(ρ, cos θ, sin θ, ahead, behind, j_next, j_prev)``: its range [m], the
    direction of e_ρ, and its neighbours' gaps and indices (:func:`neighbour_gaps`). Shared
    by the slot-free laws (this one and :mod:`usvhunt.laws.fixed_time`).
    """
    rx = x - xt
    ry = y - yt
    rho = math.sqrt(rx * rx + ry * ry)
    c = rx / rho
    s = ry / rho
    theta = atan2(ry, rx)
    ahead, behind, j_next, j_prev = neighbour_gaps(i, xt, yt, theta, others)
    return rho, c, s, ahead, behind, j_next, j_prev


@part(inline=True)
def ring_motion(i, vx, vy, target, rho, c, s, j_next, j_prev, others):
    """How hunter ``i`` and its neighbours move in the target's polar frame.

    From the hunter's velocity over ground (vx, vy) [m/s] and the neighbours' recorded
    states: ``(ρ̇, θ̇, θ̇_next, θ̇_prev)`` [m/s, rad/s] (a lone hunter is its own neighbour).
    """
    xt, yt, vtx, vty = target[0], target[1], target[2], target[3]
    wx = vx - vtx
    wy = vy - vty
    drho = wx * c + wy * s
    dtheta = (-wx * s + wy * c) / rho
    d_next = dtheta if j_next == i else polar_rate(j_next, xt, yt, vtx, vty, others)
    d_prev = dtheta if j_prev == i else polar_rate(j_prev, xt, yt, vtx, vty, others)
    return drho, dtheta, d_next, d_prev


@part(inline=True)
def polar_field(target, c, s, f, g, df, dg, dtheta):
    """V_id = V_T + f e_ρ + g e_θ and its rate, from f, g [m/s] and their rates.

    Along the motion e_ρ̇ = θ̇ e_θ and e_θ̇ = −θ̇ e_ρ. Returns ``(vdx, vdy, adx, ady)``.
    """
    vdx = target[2] + f * c - g * s
    vdy = target[3] + f * s + g * c
    adx = target[4] + df * c - f * dtheta * s - dg * s - g * dtheta * c
    ady = target[5] + df * s + f * dtheta * c + dg * c - g * dtheta * s
    return vdx, vdy, adx, ady


@part(inline=True)
def standoff_velocity(t, i, x, y, vx, vy, target, l_d, alpha_d, alpha_rate, others, row):
    """The standoff law as a :class:`~usvhunt.parts.HuntingLaw`: V_id and V̇_id.

    ``row = [k, k_phase]`` (1/s, 1/s); ``alpha_rate`` is the ring's rotation rate ω
    [rad/s]; ``alpha_d`` is not used (no slots). V̇_id is exact along the motion given the
    hunter's velocity over ground (vx, vy) and, for the neighbours' terms, their body
    velocities in ``others``. At ρ = 0 the result is NaN (the engine stops a hunter there).
    """
    k = row[0]
    k_phase = row[1]
    rho, c, s, ahead, behind, j_next, j_prev = ring_frame(i, x, y, target[0], target[1], others)
    omega = alpha_rate + 0.5 * k_phase * (ahead - behind)
    # Radial contraction of the guidance field: ≈ −k (ρ − l_d) near the ring, −k l_d far out.
    rho2 = rho * rho
    l2 = l_d * l_d
    den = rho2 + l2
    f = -k * l_d * (rho2 - l2) / den
    g = rho * omega
    drho, dtheta, d_next, d_prev = ring_motion(i, vx, vy, target, rho, c, s, j_next, j_prev,
                                               others)  # fmt: skip
    domega = 0.5 * k_phase * (d_next - 2.0 * dtheta + d_prev)
    df = -4.0 * k * l_d * l2 * rho / (den * den) * drho
    dg = drho * omega + rho * domega
    return polar_field(target, c, s, f, g, df, dg, dtheta)


@part(inline=True)
def spacing_errors(i, x, y, px, py, l_d, alpha_d, others, row):
    """The slot-free hunting errors of hunter ``i``: ``(e_l, e_α)`` [m, rad].

    e_l = ρ_i − l_d, the distance to the ring around the invader at (px, py); e_α =
    (g_i⁻ − g_i⁺)/2, the hunter's angle around the invader less the middle of its two
    neighbours' (actual − desired, as eq. (9)). Both vanish on every hunter exactly when
    the ring is even at radius l_d, so the engine's settling criterion (max|e_l|,
    max|e_α|) judges a law without slots. ``alpha_d`` and ``row`` are not read. The
    :class:`~usvhunt.parts.HuntingLaw` ``errors`` of this law and of the fixed-time law.
    """
    rx = x - px
    ry = y - py
    ahead, behind, _, _ = neighbour_gaps(i, px, py, atan2(ry, rx), others)
    return math.sqrt(rx * rx + ry * ry) - l_d, 0.5 * (behind - ahead)


@dataclass(frozen=True, kw_only=True)
class StandoffLawParams:
    """The standoff law's gains.

    ``k`` [1/s]: the radial gain near the ring (ρ̇ ≈ −k (ρ − l_d)); far from the ring the
    hunter closes at most at k·l_d [m/s] relative to the target. None takes the scenario's
    ``gains.k``, so that both laws have the same linearisation about the ring.
    ``k_phase`` [1/s]: the gain of the neighbour-spacing term; the gaps' slowest mode
    decays at k_phase (1 − cos(2π/N)) (:func:`phase_rate`). 0 switches spacing off.
    """

    __pydantic_config__ = ConfigDict(extra="forbid")

    k: float | None = None
    k_phase: float = 0.2

    def __post_init__(self) -> None:
        if self.k is not None:
            set_checked(self, "k", check_positive("k", self.k))
        set_checked(self, "k_phase", check_nonnegative("k_phase", self.k_phase))


def _pack_standoff(params: StandoffLawParams, gains) -> np.ndarray:
    return np.array([gains.k if params.k is None else params.k, params.k_phase])


#: The coordinated standoff law with phase balancing (no pre-assigned slots). Its loops
#: over the neighbours do not vectorise across lanes (no faster on the lane kernel:
#: docs/performance.md, "How the kernels are fast"), so batches run on the per-scenario
#: kernel.
STANDOFF_LAW = register(
    HuntingLaw(
        "standoff", params=StandoffLawParams, velocity=standoff_velocity, pack=_pack_standoff,
        errors=spacing_errors, min_params=2, builtin=True, lanes=False,
        description="Lyapunov standoff field, hunters spaced by their neighbours' angles",
    )
)  # fmt: skip


def phase_rate(n: int, k_phase: float) -> float:
    """The rate [1/s] at which the gaps' error decays under ideal tracking (slowest mode).

    ġ = −(k_phase/2) L g on the N-cycle; L's eigenvalues are 2 − 2 cos(2πm/N), so the
    slowest nonzero one (m = 1) gives k_phase (1 − cos(2π/N)). N = 1 has no gap: 0.
    """
    if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 1:
        raise ConfigError(f"n must be an integer >= 1, got {n!r}")
    k_phase = check_nonnegative("k_phase", k_phase)
    return 0.0 if n == 1 else k_phase * (1.0 - math.cos(TWO_PI / n))


def radial_clock(rho: np.ndarray | float, l_d: float) -> np.ndarray:
    """F(ρ) = ρ + l_d ln|(ρ − l_d)/(ρ + l_d)| [m]: ρ̇ = f(ρ) gives F(ρ(t)) = F(ρ(0)) − k l_d t.

    The implicit closed form of the radial motion (dF/dρ = (ρ² + l_d²)/(ρ² − l_d²) =
    −k l_d / f(ρ)); ρ stays on the side of l_d it starts on (F → −∞ at l_d).
    """
    rho = np.asarray(rho, dtype=float)
    l_d = check_positive("l_d", l_d)
    with np.errstate(divide="ignore"):
        return rho + l_d * np.log(np.abs((rho - l_d) / (rho + l_d)))


def ring_errors(
    hunters: np.ndarray, invader: np.ndarray, l_d: np.ndarray | float
) -> tuple[np.ndarray, np.ndarray]:
    """Slot-free ring errors: distance errors and the spacing error of each sample.

    ``hunters`` (..., N, ≥2) positions in the first two columns [m], ``invader``
    (..., ≥2) the target's position [m], ``l_d`` the radius (scalar or (N,)) [m]. Returns
    ``(|ρ_i − l_d|`` (..., N) [m], ``max_i |g_i − 2π/N|`` (...) [rad]``) with the gaps g
    of :func:`usvhunt.simulation.metrics.ring_spacing` (a single hunter has spacing error 0).
    """
    from ..simulation.metrics import ring_spacing

    x, y = hunters[..., 0], hunters[..., 1]
    xp, yp = invader[..., 0], invader[..., 1]
    dist = np.abs(np.hypot(x - xp[..., None], y - yp[..., None]) - l_d)
    n = x.shape[-1]
    gaps = ring_spacing(x, y, xp, yp)
    return dist, np.abs(gaps - TWO_PI / n).max(axis=-1)


def ring_settling_time(
    time: np.ndarray,
    distance_error: np.ndarray,
    spacing_error: np.ndarray,
    *,
    distance: float,
    spacing: float,
    hold: float,
) -> float | None:
    """When the slot-free criterion last began to hold, if it then held ``hold`` s [s].

    The criterion at a sample is max_i ``distance_error`` < ``distance`` [m] and
    ``spacing_error`` < ``spacing`` [rad] (shapes (T, N) and (T,), from
    :func:`ring_errors`, at the recorded ``time`` (T,) [s]). Like
    :func:`usvhunt.simulation.metrics.settling_time`, only the final interval in the band counts;
    None if it is shorter than ``hold`` or the last sample is outside the band. Judged on
    the recorded samples (every step when ``record_every`` = 1, as the kernel judges).
    """
    ok = (distance_error.max(axis=-1) < distance) & (spacing_error < spacing)
    if not ok[-1]:
        return None
    bad = np.flatnonzero(~ok)
    start = 0 if bad.size == 0 else bad[-1] + 1
    if time[-1] - time[start] < hold - 1e-9:
        return None
    return float(time[start])
