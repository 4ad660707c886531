"""A fixed-time encirclement law: the standoff law's two parts with fractional powers.

The structure is that of :mod:`usvhunt.laws.standoff` (target frame, no slots, hunters
spaced by their neighbours' angles), with power-law feedback that makes both the range
and the spacing converge in a time bounded whatever the start (fixed time). With
ρ_i, θ_i, e_ρ, e_θ, g_i⁺, g_i⁻ as there, ε_i = (ρ_i − l_d)/l_d, ḡ = 2π/N and
sig(s)^a = |s|^a sign(s):

    V_id = V_T + f(ε_i) e_ρ + ρ_i Ω_i e_θ,
    f(ε) = −k l_d (sig(ε)^(1−c) + sig(ε)^(1+c)),
    Ω_i = ω + ψ(g_i⁺ − ḡ) − ψ(g_i⁻ − ḡ),   ψ(s) = (k_phase/2) (sig(s)^(1−c) + sig(s)^(1+c)),

with the power c ∈ (0, 1). Under ideal tracking (``docs/laws.md`` has the derivations):

- ε̇ = −k (sig(ε)^(1−c) + sig(ε)^(1+c)) is solved in closed form by
  arctan|ε(t)|^c = arctan|ε(0)|^c − k c t: the range reaches l_d exactly at
  T_ρ = arctan(|ε(0)|^c)/(k c) < π/(2 k c), from any start (:func:`radial_settling_time`);
- V = ½ Σ_k (x_k − x̄)² over the hunters' angular deviations from an even ring obeys
  V̇ = −Σ_k h_k ψ(h_k) ≤ −α V^(1−c/2) − β V^(1+c/2) (h_k = g_k − ḡ), so the gaps are
  exactly 2π/N after at most (2/c)(1/α + 1/β) (:func:`phase_settling_bound`).

ψ acts on each gap separately, the per-edge form of finite-time consensus; as c → 0 the
spacing term becomes the standoff law's with k_phase doubled, the range term −2k(ρ − l_d).

Sources: A. Polyakov, "Nonlinear feedback design for fixed-time stabilization of linear
control problems", IEEE Trans. Automatic Control 57(8), 2012 (Lemma 1: V̇ ≤ −αV^p − βV^q
with p < 1 < q gives a settling time ≤ 1/(α(1−p)) + 1/(β(q−1))); L. Wang, F. Xiao,
"Finite-time consensus problems for networks of dynamic agents", IEEE Trans. Automatic
Control 55(4), 2010 (per-edge sig(·)^a consensus and its Lyapunov function); the standoff
law's sources for the rest (:mod:`usvhunt.laws.standoff`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pydantic import ConfigDict

from .._jit import part
from ..errors import ConfigError, check_finite, check_nonnegative, check_positive, set_checked
from ..geometry.planar import TWO_PI
from ..parts import HuntingLaw, register
from .standoff import polar_field, ring_frame, ring_motion, spacing_errors

#: Below this |ε| (fraction of l_d) or |h| [rad] the rate of the non-Lipschitz term
#: |s|^(1−c) is taken at this value: its exact derivative (1−c)|s|^(−c) ṡ is unbounded at
#: s = 0 along any motion that does not stop there (a hull's tracking error). Only the
#: autopilot's feed-forward V̇_id sees this; V_id is exact.
RATE_FLOOR = 1e-3


@part(inline=True)
def power_feedback(s, c):
    """sig(s)^(1−c) + sig(s)^(1+c) and its slope (1−c)|s|^(−c) + (1+c)|s|^c (floored)."""
    a = abs(s)
    value = math.copysign(a ** (1.0 - c) + a ** (1.0 + c), s)
    af = max(a, RATE_FLOOR)
    slope = (1.0 - c) * af ** (-c) + (1.0 + c) * a**c
    return value, slope


@part(inline=True)
def fixed_time_velocity(t, i, x, y, vx, vy, target, l_d, alpha_d, alpha_rate, others, row):
    """The fixed-time law as a :class:`~usvhunt.parts.HuntingLaw`: V_id and V̇_id.

    ``row = [k, k_phase, c]`` (1/s, 1/s, power); ``alpha_rate`` is the ring's rotation rate
    ω [rad/s]; ``alpha_d`` is not used (no slots). V̇_id is the derivative along the
    motion (hunter's velocity over ground, neighbours' body velocities), except that the
    slopes of the |s|^(1−c) terms are floored at :data:`RATE_FLOOR`.
    """
    k = row[0]
    k_phase = row[1]
    c_pow = row[2]
    n = others.shape[1]
    g_bar = TWO_PI / n
    rho, c, s, ahead, behind, j_next, j_prev = ring_frame(i, x, y, target[0], target[1], others)
    psi_a, slope_a = power_feedback(ahead - g_bar, c_pow)
    psi_b, slope_b = power_feedback(behind - g_bar, c_pow)
    omega = alpha_rate + 0.5 * k_phase * (psi_a - psi_b)
    phi, slope_r = power_feedback((rho - l_d) / l_d, c_pow)
    f = -k * l_d * phi
    g = rho * omega
    drho, dtheta, d_next, d_prev = ring_motion(i, vx, vy, target, rho, c, s, j_next, j_prev,
                                               others)  # fmt: skip
    # ahead = θ_next − θ_i and behind = θ_i − θ_prev (mod 2π) change at these rates
    domega = 0.5 * k_phase * (slope_a * (d_next - dtheta) - slope_b * (dtheta - d_prev))
    df = -k * slope_r * drho
    dg = drho * omega + rho * domega
    return polar_field(target, c, s, f, g, df, dg, dtheta)


@dataclass(frozen=True, kw_only=True)
class FixedTimeLawParams:
    """The fixed-time law's gains and power.

    ``k`` [1/s]: radial gain (None: the scenario's ``gains.k``); the range settles within
    π/(2 k c) from any start. ``k_phase`` [1/s]: gain of the spacing term (0: off).
    ``power`` c, strictly between 0 and 1: the exponents are 1 − c and 1 + c. The default
    0.25 trades a longer bound (×2 against 0.5) for less chattering on a real hull: the
    gain near the ring grows as |ε|^(−c) (docs/laws.md, measured on paper-sinusoidal).
    """

    __pydantic_config__ = ConfigDict(extra="forbid")

    k: float | None = None
    k_phase: float = 0.2
    power: float = 0.25

    def __post_init__(self) -> None:
        if self.k is not None:
            set_checked(self, "k", check_positive("k", self.k))
        set_checked(self, "k_phase", check_nonnegative("k_phase", self.k_phase))
        power = check_finite("power", self.power)
        if not 0.0 < power < 1.0:
            raise ConfigError(f"power must be in (0, 1), got {self.power!r}", field="power")
        set_checked(self, "power", power)


def _pack_fixed_time(params: FixedTimeLawParams, gains) -> np.ndarray:
    return np.array([gains.k if params.k is None else params.k, params.k_phase, params.power])


#: The fixed-time encirclement law (no pre-assigned slots); per-scenario kernel only, as
#: the standoff law (its neighbour loop does not vectorise across lanes), and judged by the
#: standoff law's slot-free errors.
FIXED_TIME_LAW = register(
    HuntingLaw(
        "fixed-time", params=FixedTimeLawParams, velocity=fixed_time_velocity,
        pack=_pack_fixed_time, errors=spacing_errors, min_params=3, builtin=True, lanes=False,
        description="fixed-time range and spacing, hunters spaced by their neighbours",
    )
)  # fmt: skip


def radial_settling_time(rho0: float, l_d: float, k: float, power: float) -> float:
    """T_ρ = arctan(|ε0|^c)/(k c) [s], ε0 = (ρ0 − l_d)/l_d: when ρ reaches l_d exactly.

    Under ideal tracking; < π/(2 k c) for every start (the fixed-time bound).
    """
    eps = abs(check_nonnegative("rho0", rho0) - l_d) / check_positive("l_d", l_d)
    return math.atan(eps**power) / (check_positive("k", k) * power)


def phase_settling_bound(n: int, k_phase: float, power: float) -> float:
    """Upper bound [s] on when every gap is exactly 2π/N, from any start (ideal tracking).

    From V̇ ≤ −α V^p − β V^q with p = 1 − c/2, q = 1 + c/2, α = (k_phase/2) (2λ₂)^p,
    β = (k_phase/2) N^(1−q) (2λ₂)^q and λ₂ = 2 − 2 cos(2π/N) (Polyakov's Lemma 1):
    1/(α(1 − p)) + 1/(β(q − 1)). 0 for a lone hunter; inf with k_phase = 0.
    """
    if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 1:
        raise ConfigError(f"n must be an integer >= 1, got {n!r}")
    if n == 1:
        return 0.0
    k_phase = check_nonnegative("k_phase", k_phase)
    if k_phase == 0.0:
        return math.inf
    lam = 2.0 - 2.0 * math.cos(TWO_PI / n)
    p, q = 1.0 - power / 2.0, 1.0 + power / 2.0
    alpha = 0.5 * k_phase * (2.0 * lam) ** p
    beta = 0.5 * k_phase * n ** (1.0 - q) * (2.0 * lam) ** q
    return 1.0 / (alpha * (1.0 - p)) + 1.0 / (beta * (q - 1.0))
