"""The 3-DOF underactuated surface vessel of paper eqs. (1)–(3).

Kinematics (1): ẋ = u cos ψ − v sin ψ, ẏ = u sin ψ + v cos ψ, ψ̇ = r.
Kinetics (2), diagonal inertia M = diag(m11, m22, m33) and damping D = diag(d11, d22, d33):

    m11 u̇ − m22 v r + d11 u = τ1
    m22 v̇ + m11 u r + d22 v = 0          (no sway actuator)
    m33 ṙ + (m22 − m11) u v + d33 r = τ3

The coupling terms are the Coriolis–centripetal matrix C(ν) of Fossen's handbook; they do
no work, so with τ = 0 the kinetic energy ½(m11u² + m22v² + m33r²) decays at the rate
−(d11u² + d22v² + d33r²).
"""

from __future__ import annotations

import numpy as np

from .._jit import part
from ..geometry.trig import sincos
from ..parts import VesselModel, register

# VesselParams lives in hulls/nominal.py (no import of the parts); named here too.
from .nominal import HullScale, VesselParams

#: The paper's hull at its own scale. The paper gives the model's inertia and damping but
#: no length, speed or actuator limits: the length is CyberShip II's (1.255 m; the
#: parameters are those of a 1:70 model ship of its kind), the limits are those of the
#: ``evasive`` built-in (τ1 = d11 · 1 m/s, so that the top speed under the linear surge
#: drag is 1 m/s, and τ3 = 0.3 N·m), usvhunt's choice.
PAPER_SCALE = HullScale(
    length=1.255, top_speed=1.0, tau1_max=2.436, tau3_max=0.3,
    source="length: CyberShip II's; limits: usvhunt's evasive built-in (the paper gives none)",
)  # fmt: skip


@part(inline=True)
def vessel_rates(
    psi: float, u: float, v: float, r: float, tau1: float, tau3: float, row: np.ndarray
) -> tuple[float, float, float, float, float, float]:
    """Right-hand side of eqs. (1)–(2).

    ``row`` is :meth:`VesselParams.as_array`. Returns (ẋ, ẏ, ψ̇, u̇, v̇, ṙ) in m/s, rad/s,
    m/s², rad/s².
    """
    s, c = sincos(psi)
    du, dv, dr = kinetics(u, v, r, tau1, tau3, row)
    return u * c - v * s, u * s + v * c, r, du, dv, dr


@part(inline=True)
def kinetics(
    u: float, v: float, r: float, tau1: float, tau3: float, row: np.ndarray
) -> tuple[float, float, float]:
    """Eq. (2) alone: (u̇, v̇, ṙ) in m/s², m/s², rad/s² (the kernels reuse cos ψ, sin ψ)."""
    m11, m22, m33, d11, d22, d33 = row[0], row[1], row[2], row[3], row[4], row[5]
    du = (tau1 + m22 * v * r - d11 * u) / m11
    dv = (-m11 * u * r - d22 * v) / m22
    dr = (tau3 - (m22 - m11) * u * v - d33 * r) / m33
    return du, dv, dr


def kinetic_energy(u, v, r, params: VesselParams | None = None):
    """½(m11 u² + m22 v² + m33 r²) in J, elementwise over arrays (the paper's hull by default)."""
    params = VesselParams() if params is None else params
    return 0.5 * (params.m11 * u**2 + params.m22 * v**2 + params.m33 * r**2)


#: The paper's vessel, eqs. (1)–(2): diagonal inertia and linear damping. Its own
#: diagonal model is its nominal one.
PAPER_VESSEL = register(
    VesselModel(
        "paper", params=VesselParams, kinetics=kinetics, nominal=lambda params: params,
        pack=lambda params: params.as_array(), min_params=6, builtin=True,
        scale=lambda params: PAPER_SCALE,
        description="diagonal M and linear D of the paper's section 4 (1:70 model ship)",
    )
)  # fmt: skip
