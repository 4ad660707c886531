"""The cooperative hunting law: the desired velocity (13)/(17), and B (11)/(16).

Each hunter i regulates its range l_i and bearing α_i to the invader (eq. (4)) to a desired
radius l_id and slot α_id. With E_i = (e_l, e_α) = (l_i − l_id, wrap(α_i − α_id)) and the
corrected error dynamics Ė_i = F_i + B_i U_i, the law U_i = B_i⁻¹(−F_i − k E_i) (Theorem 1)
gives, in the body frame (eq. (17) with ERRATA 4),

    u_id = u_p cos(ψ_p−ψ_i) − v_p sin(ψ_p−ψ_i) + k e_l cos(ψ_i−α_i) + k e_α l_i sin(ψ_i−α_i)
    v_id = u_p sin(ψ_p−ψ_i) + v_p cos(ψ_p−ψ_i) − k e_l sin(ψ_i−α_i) + k e_α l_i cos(ψ_i−α_i)

and in the earth frame (ERRATA 5), independent of the hunter's heading,

    V_id = V_p + k e_l (cos α_i, sin α_i) + k l_i e_α (−sin α_i, cos α_i).

With ideal tracking (hunter velocity = V_id) the errors obey Ė = −kE exactly. The errors (9)
themselves are :mod:`usvhunt.laws.slots` (every law's default).

A rotating ring α_id(t) = α_id(0) + ω t (circumnavigation) is covered by the feed-forward
term −ω l_i (−sin α_i, cos α_i), which keeps Ė = −kE exact; ω = 0 is the paper's law.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pydantic import ConfigDict

from .._jit import part
from ..errors import check_positive, set_checked
from ..geometry.planar import range_bearing
from ..parts import HuntingLaw, register
from .slots import hunting_errors


@part(inline=True)
def desired_velocity(
    xp: float,
    yp: float,
    vpx: float,
    vpy: float,
    apx: float,
    apy: float,
    x: float,
    y: float,
    vx: float,
    vy: float,
    l_d: float,
    alpha_d: float,
    alpha_rate: float,
    k: float,
) -> tuple[float, float, float, float, float, float, float]:
    """Earth-frame desired velocity V_id of one hunter and its time derivative.

    Inputs: invader position (xp, yp) [m], velocity (vpx, vpy) [m/s] and acceleration
    (apx, apy) [m/s²]; hunter position (x, y) [m] and earth-frame velocity (vx, vy) [m/s];
    slot (l_d [m], α_d [rad], α̇_d [rad/s]); gain k [1/s].

    Returns ``(Vx, Vy, V̇x, V̇y, e_l, e_α, l)``. The derivative is exact along the
    trajectory given the actual hunter velocity; the autopilot uses it for its
    feed-forward and derivative-on-error terms. At l = 0 everything is NaN.
    """
    dist, alpha, c, s = range_bearing(x, y, xp, yp)
    e_l, e_a = hunting_errors(dist, alpha, l_d, alpha_d)
    # Tangential command l (k e_α − ω): the ω term is the rotating-ring feed-forward.
    g = dist * (k * e_a - alpha_rate)
    vdx = vpx + k * e_l * c - g * s
    vdy = vpy + k * e_l * s + g * c
    # Derivative along the actual motion: w is the invader's velocity relative to the hunter.
    wx = vpx - vx
    wy = vpy - vy
    dl = wx * c + wy * s
    dalpha = (-wx * s + wy * c) / dist
    dg = dl * (k * e_a - alpha_rate) + dist * k * (dalpha - alpha_rate)
    # d/dt (cos α, sin α) = α̇ (−sin α, cos α); d/dt (−sin α, cos α) = −α̇ (cos α, sin α).
    adx = apx + k * dl * c - k * e_l * dalpha * s - dg * s - g * dalpha * c
    ady = apy + k * dl * s + k * e_l * dalpha * c + dg * c - g * dalpha * s
    return vdx, vdy, adx, ady, e_l, e_a, dist


@part
def desired_velocity_body(
    up: float,
    vp: float,
    psi_p: float,
    psi: float,
    dist: float,
    alpha: float,
    e_l: float,
    e_a: float,
    k: float,
) -> tuple[float, float]:
    """Eq. (17) as corrected in ERRATA 4: desired surge and sway ``(u_id, v_id)`` in m/s.

    ``(up, vp, psi_p)`` are the invader's body velocities and heading, ``psi`` the hunter's
    heading, ``dist`` = l_i = l_id + e_l and ``alpha`` = α_i. The kernels use the equivalent
    earth-frame form :func:`desired_velocity`; tests check that the two agree.
    """
    dpp = psi_p - psi
    dpa = psi - alpha
    u_d = (
        up * math.cos(dpp)
        - vp * math.sin(dpp)
        + k * e_l * math.cos(dpa)
        + k * e_a * dist * math.sin(dpa)
    )
    v_d = (
        up * math.sin(dpp)
        + vp * math.cos(dpp)
        - k * e_l * math.sin(dpa)
        + k * e_a * dist * math.cos(dpa)
    )
    return u_d, v_d


def input_matrix(dist: float, psi: float, alpha: float) -> np.ndarray:
    """B_i of eq. (11) (with l_id + e_l = l_i): maps hunter (u, v) to (ė_l, ė_α).

    det B_i = 1/l_i, so B_i is invertible for every l_i > 0 (ERRATA 3).
    """
    a = psi - alpha
    return np.array(
        [[-math.cos(a), math.sin(a)], [-math.sin(a) / dist, -math.cos(a) / dist]],
    )


def input_matrix_inverse(dist: float, psi: float, alpha: float) -> np.ndarray:
    """B_i⁻¹ in closed form, eq. (16)."""
    a = psi - alpha
    return np.array(
        [[-math.cos(a), -dist * math.sin(a)], [math.sin(a), -dist * math.cos(a)]],
    )


def drift_vector(dist: float, alpha: float, up: float, vp: float, psi_p: float) -> np.ndarray:
    """F_i of eq. (11): the invader's contribution to (ė_l, ė_α), from its body velocities."""
    a = psi_p - alpha
    return np.array(
        [
            up * math.cos(a) - vp * math.sin(a),
            (up * math.sin(a) + vp * math.cos(a)) / dist,
        ]
    )


@part(inline=True)
def paper_velocity(t, i, x, y, vx, vy, target, l_d, alpha_d, alpha_rate, others, row):
    """The paper's law as a :class:`~usvhunt.parts.HuntingLaw`: V_id and V̇_id of eq. (17).

    ``row = [k]``; see :func:`desired_velocity`. It looks at no other hunter.
    """
    vdx, vdy, adx, ady, _, _, _ = desired_velocity(
        target[0], target[1], target[2], target[3], target[4], target[5], x, y, vx, vy,
        l_d, alpha_d, alpha_rate, row[0],
    )  # fmt: skip
    return vdx, vdy, adx, ady


@dataclass(frozen=True, kw_only=True)
class PaperLawParams:
    """The paper's law: gain ``k`` [1/s] of Ė = −kE.

    None takes the scenario's ``gains.k`` (the paper's gain sets give k beside the
    autopilot's PID gains).
    """

    __pydantic_config__ = ConfigDict(extra="forbid")

    k: float | None = None

    def __post_init__(self) -> None:
        if self.k is not None:
            set_checked(self, "k", check_positive("k", self.k))


def _pack_paper(params: PaperLawParams, gains) -> np.ndarray:
    return np.array([gains.k if params.k is None else params.k])


#: The paper's hunting law, eq. (17) in its earth form (with the rotating-ring term).
PAPER_LAW = register(
    HuntingLaw(
        "paper", params=PaperLawParams, velocity=paper_velocity, pack=_pack_paper,
        min_params=1, builtin=True,
        description="Lyapunov law of Theorem 1, eq. (17): E decays as e^(-kt)",
    )
)  # fmt: skip
