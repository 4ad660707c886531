"""CyberShip II: NTNU's 1:70 model of a supply ship, 3 DOF, with nonlinear damping.

The manoeuvring model of Skjetne, Fossen & Kokotović, "Adaptive maneuvering, with
experiments, for a model ship in a marine control laboratory", Automatica 41(2), 289–298
(2005), identified in towing tests and described with its numbers in Skjetne, Smogeli &
Fossen, "A nonlinear ship manoeuvering model: Identification and adaptive control with
experiments for a model ship", Modeling, Identification and Control 25(1), 3–27 (2004)
(the same parameter set; below "Skjetne et al.")::

    M ν̇ + C(ν) ν + D(ν) ν = τ,     ν = (u, v, r),  τ = (τ1, 0, τ3)

    M = [[m − X_u̇, 0, 0], [0, m − Y_v̇, m x_g − Y_ṙ], [0, m x_g − N_v̇, I_z − N_ṙ]]

    C(ν) = C_RB(ν) + C_A(ν) = [[0, 0, c13], [0, 0, c23], [−c13, −c23, 0]]
        c13 = −m (x_g r + v) + Y_v̇ v + ½ (N_v̇ + Y_ṙ) r,   c23 = (m − X_u̇) u

    D(ν) = [[d11, 0, 0], [0, d22, d23], [0, d32, d33]]
        d11 = −X_u − X_|u|u |u| − X_uuu u²
        d22 = −Y_v − Y_|v|v |v| − Y_|r|v |r|,   d23 = −Y_r − Y_|v|r |v| − Y_|r|r |r|
        d32 = −N_v − N_|v|v |v| − N_|r|v |r|,   d33 = −N_r − N_|v|r |v| − N_|r|r |r|

C(ν) is skew-symmetric for any ν (νᵀC(ν)ν = 0); the added-mass part C_A is Fossen's
(Handbook of Marine Craft Hydrodynamics and Motion Control, Wiley 2011, §6.4), whose
½(N_v̇ + Y_ṙ) r term Skjetne et al. write as Y_ṙ r: the two agree here, Y_ṙ = N_v̇ = 0.

Sources of the numbers (:class:`CyberShip2Params`, every field): Skjetne et al. (2004,
2005). The papers' tables were not available to us; the values are those that independent
public implementations transcribe identically, all citing Skjetne et al. (2004): the
repository NTNU-TTO/colav-simulator, ``colav_simulator/core/models.py`` (commit 02db1d0,
``CyberShip2Params``: every number, nonlinear damping included) and CommonOcean's
``vesselmodels/parameters_vessel_3.py`` (H. Krasowski, 2022: m, I_z, x_g, added mass and
linear damping). docs/cybership2.md lists them with the transcriptions that differ.

x_g: Skjetne et al. give x_g = 0.046 m (the centre of gravity 4.6 cm forward of the
body-frame origin). The MSS GNC toolbox's ``initCS2.m`` (D. A. Sveen, 2003, "The
CybershipII 3DOF linear DP model", in Fossen & Perez's Marine Systems Simulator) has
x_g = 0.0425 m, which is its XG = 0.67 m from the aft point less half its LOA = 1.255 m,
together with another, linear, damping set (X_u = −2, Y_v = −7, Y_r = −0.1, N_r = −0.5)
for dynamic positioning. We use **0.046 m**: it belongs to the identification whose
nonlinear damping we use, and taking x_g from the DP model would pair numbers from two
models. The difference, 0.083 kg·m in m x_g (7.6 %), moves the critical speed of course
stability from 0.03065 to 0.03062 m/s.

Not dissipative everywhere: the sway–yaw block of D is not positive definite near ν = 0
(its symmetric part has determinant 0.88965·1.9 − 3.609² < 0), so some small sway/yaw
velocities *gain* kinetic energy with τ = 0 (:func:`non_dissipative_radius`), and the hull
is course-unstable in straight-line motion above 0.031 m/s
(:func:`sway_yaw_linearisation`, :func:`critical_speed`). See docs/cybership2.md.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np
from pydantic import ConfigDict

from .._jit import part
from ..control.autopilot import Gains, PIDGains
from ..errors import ConfigError, check_finite, check_positive, set_checked
from ..parts import VesselModel, register
from .nominal import HullScale
from .paper import VesselParams


@dataclass(frozen=True, kw_only=True)
class CyberShip2Params:
    """Rigid-body, added-mass and damping parameters of CyberShip II (SI units).

    Hydrodynamic derivatives in Fossen's notation, PEP 8 spelling: ``x_udot`` is X_u̇,
    ``y_absv_r`` is Y_|v|r (the sway force per |v|·r), and so on. Units: m [kg], i_z
    [kg·m²], x_g [m]; added mass X_u̇, Y_v̇ [kg], Y_ṙ, N_v̇ [kg·m], N_ṙ [kg·m²]; linear
    damping X_u, Y_v [kg/s], Y_r, N_v [kg·m/s], N_r [kg·m²/s]; X_|u|u, Y_|v|v [kg/m],
    X_uuu [kg·s/m²], and the other quadratic terms accordingly (force or moment per
    product of two velocities). Defaults: Skjetne, Smogeli & Fossen (2004), the model of
    Skjetne, Fossen & Kokotović (2005); x_g = 0.046 m (not 0.0425 m, see the module
    docstring).

    The damping derivatives are not checked for sign: the identified ones are not
    dissipative at every ν (that is a property of the model, documented, not an error).
    The mass matrix must be positive definite (symmetric part) or ConfigError.
    """

    __pydantic_config__ = ConfigDict(extra="forbid")

    m: float = 23.8
    i_z: float = 1.76
    x_g: float = 0.046
    x_udot: float = -2.0
    y_vdot: float = -10.0
    y_rdot: float = 0.0
    n_vdot: float = 0.0
    n_rdot: float = -1.0
    x_u: float = -0.72253
    x_absu_u: float = -1.32742
    x_uuu: float = -5.86643
    y_v: float = -0.88965
    y_absv_v: float = -36.47287
    y_absr_v: float = -0.805
    y_r: float = -7.25
    y_absv_r: float = -0.845
    y_absr_r: float = -3.45
    n_v: float = 0.0313
    n_absv_v: float = 3.95645
    n_absr_v: float = 0.13
    n_r: float = -1.9
    n_absv_r: float = 0.08
    n_absr_r: float = -0.75

    def __post_init__(self) -> None:
        for f in fields(self):
            check = check_positive if f.name in ("m", "i_z") else check_finite
            set_checked(self, f.name, check(f.name, getattr(self, f.name)))
        mass = mass_matrix(self)
        smallest = float(np.linalg.eigvalsh(0.5 * (mass + mass.T)).min())
        if mass[0, 0] <= 0.0 or smallest <= 0.0:
            raise ConfigError(
                f"x_udot, y_vdot, y_rdot, n_vdot, n_rdot: the mass matrix M = {mass.tolist()} "
                f"must be positive definite (smallest eigenvalue of its symmetric part "
                f"{smallest:.4g}); the added-mass derivatives are usually ≤ 0"
            )


def mass_matrix(params: CyberShip2Params) -> np.ndarray:
    """M = M_RB + M_A (3, 3) [kg, kg·m, kg·m²], Skjetne et al.'s eq. for 3 DOF."""
    p = params
    return np.array(
        [
            [p.m - p.x_udot, 0.0, 0.0],
            [0.0, p.m - p.y_vdot, p.m * p.x_g - p.y_rdot],
            [0.0, p.m * p.x_g - p.n_vdot, p.i_z - p.n_rdot],
        ]
    )


# The parameter row of the compiled functions (pack): M⁻¹'s five non-zero entries (surge
# is decoupled from sway and yaw in M), then what C(ν) and D(ν) read. Computing M⁻¹ once
# here keeps a 2×2 solve out of every right-hand side.
MINV_UU, MINV_VV, MINV_VR, MINV_RV, MINV_RR = 0, 1, 2, 3, 4
M, X_G, X_UDOT, Y_VDOT, Y_RDOT, N_VDOT = 5, 6, 7, 8, 9, 10
X_U, X_ABSU_U, X_UUU = 11, 12, 13
Y_V, Y_ABSV_V, Y_ABSR_V, Y_R, Y_ABSV_R, Y_ABSR_R = 14, 15, 16, 17, 18, 19
N_V, N_ABSV_V, N_ABSR_V, N_R, N_ABSV_R, N_ABSR_R = 20, 21, 22, 23, 24, 25
#: Length of the row :func:`pack` builds.
ROW_LENGTH = 26

#: The fields packed after M⁻¹, in row order (from ``M`` on).
_PACKED = (
    "m", "x_g", "x_udot", "y_vdot", "y_rdot", "n_vdot",
    "x_u", "x_absu_u", "x_uuu",
    "y_v", "y_absv_v", "y_absr_v", "y_r", "y_absv_r", "y_absr_r",
    "n_v", "n_absv_v", "n_absr_v", "n_r", "n_absv_r", "n_absr_r",
)  # fmt: skip


def pack(params: CyberShip2Params) -> np.ndarray:
    """The parameter row (:data:`ROW_LENGTH`,) the compiled functions read."""
    inv = np.linalg.inv(mass_matrix(params))
    head = [inv[0, 0], inv[1, 1], inv[1, 2], inv[2, 1], inv[2, 2]]
    row = np.array(head + [getattr(params, name) for name in _PACKED], dtype=np.float64)
    assert row.shape == (ROW_LENGTH,)
    return row


@part(inline=True)
def coriolis(u: float, v: float, r: float, row: np.ndarray) -> tuple[float, float, float]:
    """C(ν)ν = (C_RB(ν) + C_A(ν)) ν [N, N, N·m]; ``row`` the row of :func:`pack`."""
    c13 = -row[M] * (row[X_G] * r + v) + row[Y_VDOT] * v + 0.5 * (row[N_VDOT] + row[Y_RDOT]) * r
    c23 = (row[M] - row[X_UDOT]) * u
    return c13 * r, c23 * r, -c13 * u - c23 * v


@part(inline=True)
def damping(u: float, v: float, r: float, row: np.ndarray) -> tuple[float, float, float]:
    """D(ν)ν [N, N, N·m], the identified nonlinear damping; ``row`` the row of :func:`pack`."""
    au, av, ar = abs(u), abs(v), abs(r)
    d11 = -row[X_U] - row[X_ABSU_U] * au - row[X_UUU] * u * u
    d22 = -row[Y_V] - row[Y_ABSV_V] * av - row[Y_ABSR_V] * ar
    d23 = -row[Y_R] - row[Y_ABSV_R] * av - row[Y_ABSR_R] * ar
    d32 = -row[N_V] - row[N_ABSV_V] * av - row[N_ABSR_V] * ar
    d33 = -row[N_R] - row[N_ABSV_R] * av - row[N_ABSR_R] * ar
    return d11 * u, d22 * v + d23 * r, d32 * v + d33 * r


@part(inline=True)
def kinetics(
    u: float, v: float, r: float, tau1: float, tau3: float, row: np.ndarray
) -> tuple[float, float, float]:
    """ν̇ = M⁻¹(τ − C(ν)ν − D(ν)ν) with τ = (τ1, 0, τ3): (u̇, v̇, ṙ) [m/s², m/s², rad/s²]."""
    c1, c2, c3 = coriolis(u, v, r, row)
    d1, d2, d3 = damping(u, v, r, row)
    g1 = tau1 - c1 - d1
    g2 = -c2 - d2
    g3 = tau3 - c3 - d3
    return (
        row[MINV_UU] * g1,
        row[MINV_VV] * g2 + row[MINV_VR] * g3,
        row[MINV_RV] * g2 + row[MINV_RR] * g3,
    )


def nominal(params: CyberShip2Params) -> VesselParams:
    """The diagonal model the autopilots' model terms use: diag(M) and D(0)'s diagonal.

    m11 = m − X_u̇, m22 = m − Y_v̇, m33 = I_z − N_ṙ; d11 = −X_u, d22 = −Y_v, d33 = −N_r.
    Dropped: the inertia coupling m x_g (m23, m32), the off-diagonal damping (d23, d32,
    which make the hull course-unstable) and every nonlinear damping term (the linear
    limit ν → 0: at u = 0.22 m/s the surge drag is in fact 1.8 times d11·u). The defaults
    give m11 = 25.8, m22 = 33.8, m33 = 2.76, d11 = 0.72253, d22 = 0.88965, d33 = 1.9.
    """
    return VesselParams(
        m11=params.m - params.x_udot,
        m22=params.m - params.y_vdot,
        m33=params.i_z - params.n_rdot,
        d11=-params.x_u,
        d22=-params.y_v,
        d33=-params.n_r,
    )


def kinetic_energy(u: float, v: float, r: float, params: CyberShip2Params) -> float:
    """½ νᵀ M ν [J] (M symmetric when Y_ṙ = N_v̇, as for the defaults)."""
    nu = np.array([u, v, r])
    return float(0.5 * nu @ mass_matrix(params) @ nu)


def surge_drag_slope(params: CyberShip2Params, u0: float) -> float:
    """d/du (d11(u) u) at u0 ≥ 0 [kg/s]: the surge damping linearised at speed u0.

    −X_u − 2 X_|u|u u0 − 3 X_uuu u0² (the surge row of D(ν)ν with v = r = 0).
    """
    u0 = check_finite("u0", u0)
    return -params.x_u - 2.0 * params.x_absu_u * abs(u0) - 3.0 * params.x_uuu * u0 * u0


def steady_surge_speed(params: CyberShip2Params, tau1: float) -> float:
    """The straight-line speed [m/s] that thrust ``tau1`` [N] holds (v = r = 0, τ3 = 0).

    The real root of the damping polynomial −X_uuu u³ − X_|u|u |u| u − X_u u = τ1 with the
    sign of τ1 (unique while the surge drag rises with |u|, as for the defaults).
    """
    tau1 = check_finite("tau1", tau1)
    sign = 1.0 if tau1 >= 0 else -1.0
    roots = np.roots([-params.x_uuu, -params.x_absu_u, -params.x_u, -abs(tau1)])
    real = [float(z.real) for z in roots if abs(z.imag) < 1e-9 * (1.0 + abs(z)) and z.real >= 0]
    if len(real) != 1:
        raise ConfigError(f"tau1={tau1!r}: the surge damping polynomial has roots {roots}")
    return sign * real[0]


def sway_yaw_linearisation(params: CyberShip2Params, u0: float) -> tuple[np.ndarray, np.ndarray]:
    """(M_s, N_s): the sway–yaw dynamics M_s (v̇, ṙ) = −N_s (v, r) linearised at (u0, 0, 0).

    M_s is M's sway–yaw block; N_s (2, 2) = D(0)'s block plus the linear part of C(ν)ν::

        N_s = [[−Y_v,                  (m − X_u̇) u0 − Y_r            ],
               [(X_u̇ − Y_v̇) u0 − N_v,  (m x_g − ½(N_v̇ + Y_ṙ)) u0 − N_r]]

    (the |v|, |r| terms of D(ν) contribute nothing to first order). The eigenvalues of
    −M_s⁻¹ N_s [1/s] decide course stability: one > 0 is a course-unstable hull.
    """
    p = params
    u0 = check_finite("u0", u0)
    mass = mass_matrix(p)[1:, 1:]
    munk = (p.x_udot - p.y_vdot) * u0  # the Munk moment per unit v
    n_s = np.array(
        [
            [-p.y_v, (p.m - p.x_udot) * u0 - p.y_r],
            [munk - p.n_v, (p.m * p.x_g - 0.5 * (p.n_vdot + p.y_rdot)) * u0 - p.n_r],
        ]
    )
    return mass, n_s


def course_eigenvalues(params: CyberShip2Params, u0: float) -> np.ndarray:
    """Eigenvalues [1/s] of the linearised sway–yaw dynamics at surge speed u0 [m/s]."""
    mass, n_s = sway_yaw_linearisation(params, u0)
    return np.linalg.eigvals(-np.linalg.solve(mass, n_s))


def critical_speed(params: CyberShip2Params) -> float:
    """The smallest u0 > 0 [m/s] at which det N_s(u0) = 0 (course stability is lost).

    det N_s is quadratic in u0 (:func:`sway_yaw_linearisation`); with M_s positive definite
    a real eigenvalue crosses zero there. ``math.inf`` if det N_s stays positive.
    """
    at = [sway_yaw_linearisation(params, u)[1] for u in (0.0, 1.0, -1.0)]
    d0, d1, dm = (float(np.linalg.det(n)) for n in at)
    a, b = 0.5 * (d1 + dm) - d0, 0.5 * (d1 - dm)  # det = a u² + b u + d0
    roots = np.roots([a, b, d0]) if abs(a) > 0 else np.array([-d0 / b])
    positive = [float(z.real) for z in roots if abs(z.imag) < 1e-12 and z.real > 0]
    return min(positive) if positive else math.inf


def non_dissipative_radius(params: CyberShip2Params, theta: float) -> float:
    """How far along (v, r) = ρ (cos θ, sin θ) [m/s, rad/s] the hull gains energy at u = 0.

    With u = 0, νᵀD(ν)ν = ρ² q2(θ) + ρ³ q3(θ): every entry of D is affine in |v| and
    |r|. So νᵀD(ν)ν < 0 (energy grows with τ = 0, d/dt ½νᵀMν = −νᵀD(ν)ν) exactly for
    0 < ρ < −q2/q3 when q2 < 0. Returns that bound (0.0 where the direction is
    dissipative, ``math.inf`` if no cubic term bounds it). q2, q3 come from the compiled
    :func:`damping` at ρ = 1 and 2, so the physics is written once. Any u ≠ 0 adds
    d11(u) u² > 0 and shrinks the region.
    """
    row = pack(params)
    c, s = math.cos(theta), math.sin(theta)

    def power(rho: float) -> float:
        _, f2, f3 = damping(0.0, rho * c, rho * s, row)
        return rho * c * f2 + rho * s * f3

    p1, p2 = power(1.0), power(2.0)
    q3 = p2 / 4.0 - p1
    q2 = p1 - q3
    if q2 >= 0.0:
        return 0.0
    return -q2 / q3 if q3 > 0.0 else math.inf


#: Design of the ``tuned`` preset (:func:`tuned_gains`). ``surge_speed`` [m/s] is the
#: invader's speed in paper-constant, |(0.2, 0.1)| m/s, which the hunters hold on the ring;
#: ``surge_omega`` = 1 rad/s is ten times the hunting gain k = 0.1 1/s; the heading loop has
#: the paper hull's tuned ζ = 0.9 and ratio 0.5, with ω = 2 rad/s (not 1.5) so that the
#: coupled sway–yaw–heading loop stays stable up to 1.61 m/s, above the peak surge speeds
#: of the hunters in paper-constant (1.24 m/s) and paper-sinusoidal (1.46 m/s); with
#: ω = 1.5 it is lost at 1.17 m/s (:func:`heading_loop_eigenvalues`, docs/cybership2.md).
TUNED_DESIGN = {
    "surge_speed": math.hypot(0.2, 0.1),
    "surge_omega": 1.0,
    "heading_omega": 2.0,
    "zeta": 0.9,
    "ratio": 0.5,
}


def tuned_gains(
    params: CyberShip2Params | None = None,
    *,
    surge_speed: float = TUNED_DESIGN["surge_speed"],
    surge_omega: float = TUNED_DESIGN["surge_omega"],
    heading_omega: float = TUNED_DESIGN["heading_omega"],
    zeta: float = TUNED_DESIGN["zeta"],
    ratio: float = TUNED_DESIGN["ratio"],
    k: float = 0.1,
) -> Gains:
    """Gains by pole placement on the linearised surge and yaw dynamics (``tuned``).

    Surge: m11 u̇ + d_u u = τ1, linearised at ``surge_speed`` [m/s] (d_u =
    :func:`surge_drag_slope`), under PI control: m11 s² + (d_u + k_pu) s + k_iu matched to
    m11 (s² + 2ζω_u s + ω_u²), so k_pu = 2ζω_u m11 − d_u and k_iu = m11 ω_u²
    (``surge_omega`` ω_u [rad/s]).

    Heading: the yaw row m33 ṙ + d33 r = τ3 of :func:`nominal` under
    τ3 = k_p e + k_i ∫e − k_d r, matched to m33 (s + ρω)(s² + 2ζω s + ω²)
    (:func:`usvhunt.control.autopilot.heading_gains_by_pole_placement`; ``heading_omega`` ω
    [rad/s], ``ratio`` ρ). The sway coupling, which makes this hull course-unstable, is
    left out of the design and checked afterwards with :func:`heading_loop_eigenvalues`.
    ``k`` [1/s] is the hunting gain (the paper's).
    """
    from ..control.autopilot import heading_gains_by_pole_placement

    params = CyberShip2Params() if params is None else params
    check_positive("surge_speed", surge_speed)
    check_positive("surge_omega", surge_omega)
    check_positive("zeta", zeta)
    m11 = nominal(params).m11
    d_u = surge_drag_slope(params, surge_speed)
    kpu = 2.0 * zeta * surge_omega * m11 - d_u
    if kpu < 0:
        raise ConfigError(
            f"surge_omega={surge_omega!r} is too slow for this hull: k_pu would be {kpu:.4g} < 0",
            field="surge_omega",
        )
    surge = PIDGains(kp=kpu, ki=m11 * surge_omega**2, kd=0.0)
    heading = heading_gains_by_pole_placement(
        nominal(params), omega=heading_omega, zeta=zeta, ratio=ratio
    )
    return Gains(k=k, surge=surge, heading=heading)


def heading_loop_eigenvalues(params: CyberShip2Params, heading: PIDGains, u0: float) -> np.ndarray:
    """Eigenvalues [1/s] of the heading loop on the coupled sway–yaw dynamics at speed u0.

    States (v, r, ψ, ∫e_ψ): M_s (v̇, ṙ) = −N_s (v, r) + (0, τ3)
    (:func:`sway_yaw_linearisation`), ψ̇ = r, and the autopilot's
    τ3 = k_p e_ψ + k_i ∫e_ψ − k_d r with e_ψ = −ψ (a constant reference). All real parts
    < 0: the loop holds a heading at surge speed u0 [m/s].
    """
    mass, n_s = sway_yaw_linearisation(params, u0)
    inv = np.linalg.inv(mass)
    a = np.zeros((4, 4))
    a[:2, :2] = -inv @ n_s
    a[:2, :] += np.outer(inv[:, 1], [0.0, -heading.kd, -heading.kp, heading.ki])
    a[2, 1] = 1.0
    a[3, 2] = -1.0
    return np.linalg.eigvals(a)


#: CyberShip II's size, top speed and actuator limits: CommonOcean's
#: ``vesselmodels/parameters_vessel_3.py`` (H. Krasowski, 2022, citing Skjetne, Smogeli &
#: Fossen 2004 and Wondergem et al., IEEE TCST 19(2), 2011): length 1.255 m, maximum
#: velocity 1 m/s, surge force at most 2 N, yaw moment at most 1.5 N·m.
CYBERSHIP2_SCALE = HullScale(
    length=1.255, top_speed=1.0, tau1_max=2.0, tau3_max=1.5,
    source="CommonOcean vesselmodels/parameters_vessel_3.py (Skjetne et al. 2004)",
)  # fmt: skip

#: CyberShip II as a vessel part (``"cybership2"``), with its ``tuned`` gains.
CYBERSHIP2 = register(
    VesselModel(
        "cybership2", params=CyberShip2Params, kinetics=kinetics, nominal=nominal, pack=pack,
        min_params=ROW_LENGTH, builtin=True, gains={"tuned": tuned_gains()},
        scale=lambda params: CYBERSHIP2_SCALE,
        description="NTNU CyberShip II (1:70 supply ship), nonlinear damping, Skjetne et al. 2005",
    )
)  # fmt: skip
