"""Maritime Robotics' Otter USV (L = 2 m) reduced to 3-DOF, with its two propellers.

Source of the model and of every number: T. I. Fossen, *Handbook of Marine Craft
Hydrodynamics and Motion Control*, 2nd ed., Wiley 2021 (chapters 3, 4 and 6), as
implemented in his Python Vehicle Simulator (github.com/cybergalactic/PythonVehicleSimulator,
``src/python_vehicle_simulator/vehicles/otter.py`` and ``lib/gnc.py``, package version 1.0.1;
``otter.py`` last changed in commit 61a8f41, read at commit c717e07). The code here is
written anew from those equations; docs/otter.md gives each number with its source.

With ν = (u, v, r) [m/s, m/s, rad/s] the kinetics are

    M ν̇ + C(ν) ν + D(ν) ν = τ,        τ = (τ1, 0, τ3) as the propellers deliver it

- M = M_RB + M_A: rows and columns (surge, sway, yaw) = (1, 2, 6) of Fossen's 6-DOF matrices,
  i.e. heave, roll and pitch held at zero (w = p = q = 0). Port-starboard symmetry makes
  M12 = M13 = 0; M23 = m x_g couples sway and yaw.
- C(ν) = C_RB(ν) + C_A(ν), written from the momenta (p1, p2, p3) = M ν (Kirchhoff's
  equations): C(ν) ν = (−r p2, r p1, u p2 − v p1). C is skew-symmetric, so it does no work;
  it includes the added-mass Munk moment.
- D(ν) ν: linear damping diag(d11, d22, d33), Fossen's quadratic yaw damping
  10 d33 |r| r and the cross-flow drag of strip theory in sway and yaw (integrated exactly).
- Propellers: the commanded (τ1, τ3) is allocated to the two thrusts, each thrust clipped to
  its forward or (weaker) reverse limit, and the clipped thrusts give the applied τ. The
  propeller time constant (0.1 s) is not modelled in the kernels (no state for it):
  :func:`usvhunt.studies.otter_lag.lag_study` measures what that omission changes
  (docs/otter.md).

The kernels compile :func:`kinetics`; the same compiled force functions
(:func:`coriolis_forces`, :func:`damping_forces`, :func:`applied_forces`) serve the tests.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np
from pydantic import ConfigDict

from .._jit import part
from ..control.autopilot import Gains, PIDGains, heading_gains_by_pole_placement
from ..errors import ConfigError, check_finite, check_nonnegative, check_positive, set_checked
from ..parts import VesselModel, register
from .nominal import HullScale
from .paper import VesselParams

#: One knot [m/s] as Fossen's otter.py takes it (Umax = 6 · 0.5144 m/s).
KNOT = 0.5144

#: Hoerner's 2-D cross-flow drag coefficient of a rectangular section against B/(2T)
#: (S. F. Hoerner, *Fluid-Dynamic Drag*, 1965), as digitised in Fossen's ``gnc.Hoerner``.
HOERNER_B_2T = (
    0.0109, 0.1766, 0.3530, 0.4519, 0.4728, 0.4929, 0.4933, 0.5585, 0.6464, 0.8336,
    0.9880, 1.3081, 1.6392, 1.8600, 2.3129, 2.6000, 3.0088, 3.4508, 3.7379, 4.0031,
)  # fmt: skip
HOERNER_CD = (
    1.9661, 1.9657, 1.8976, 1.7872, 1.5837, 1.2786, 1.2108, 1.0836, 0.9986, 0.8796,
    0.8284, 0.7599, 0.6914, 0.6571, 0.6307, 0.5962, 0.5868, 0.5859, 0.5599, 0.5593,
)  # fmt: skip

#: The kinetics' parameter row (:func:`pack`): the entries of M and M⁻¹ (M12 = M13 = 0),
#: damping, cross-flow coefficient ½ρT·C_D [kg/m³·m], hull length [m], propeller lever arm
#: [m] and the thrust limits of one propeller [N] (forward, reverse; both > 0).
ROW = (
    "m11", "m22", "m23", "m33", "i11", "i22", "i23", "i33",
    "d11", "d22", "d33", "d33q", "crossflow", "length", "lever", "thrust_fwd", "thrust_rev",
)  # fmt: skip
_M11, _M22, _M23, _M33, _I11, _I22, _I23, _I33 = range(8)
_D11, _D22, _D33, _D33Q, _CF, _LEN, _LEVER, _TFWD, _TREV = range(8, 17)


@dataclass(frozen=True, kw_only=True)
class OtterParams:
    """The Otter's data as Fossen's ``otter.py`` gives it (defaults: his values).

    Masses [kg], lengths [m] (x forward of the coordinate origin CO, midships at the
    waterline), ratios [-], speeds [m/s], times [s], bollard pulls [kgf, both propellers
    together], thrust coefficients [N·s²/rad², one propeller; thrust = k n|n| for shaft
    speed n in rad/s]. Only what the 3-DOF model needs is here: the roll and pitch radii of
    gyration, vertical positions and heave/roll/pitch damping and restoring terms of the
    6-DOF model are dropped with those degrees of freedom (docs/otter.md).
    """

    __pydantic_config__ = ConfigDict(extra="forbid")

    hull_mass: float = 55.0
    payload_mass: float = 25.0
    hull_cg_x: float = 0.2
    payload_x: float = 0.05
    length: float = 2.0
    #: Yaw radius of gyration of the hull over its length, R66 / L.
    yaw_gyration: float = 0.25
    #: Added masses as fractions: −X_u̇ / m, −Y_v̇ / m (m the hull mass), −N_ṙ / I_z.
    surge_added_mass: float = 0.1
    sway_added_mass: float = 1.5
    yaw_added_mass: float = 1.7
    #: Top speed: the full forward bollard pull balances the linear surge drag there.
    max_speed: float = 6 * KNOT
    sway_time_constant: float = 1.0
    yaw_time_constant: float = 1.0
    #: Quadratic yaw damping over linear: N_|r|r = yaw_quadratic · N_r.
    yaw_quadratic: float = 10.0
    pontoon_beam: float = 0.25
    block_coefficient: float = 0.4
    water_density: float = 1025.0
    gravity: float = 9.81
    #: Distance of each propeller from the centre line (port −, starboard +).
    propeller_offset: float = 0.395
    bollard_forward: float = 24.4
    bollard_reverse: float = 13.6
    k_forward: float = 0.02216 / 2
    k_reverse: float = 0.01289 / 2
    propeller_time_constant: float = 0.1

    def __post_init__(self) -> None:
        signed = {"hull_cg_x", "payload_x"}
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name in signed:
                set_checked(self, f.name, check_finite(f.name, value, 1e3, "m"))
            elif f.name in {"payload_mass", "surge_added_mass", "yaw_quadratic"}:
                set_checked(self, f.name, check_nonnegative(f.name, value))
            else:
                set_checked(self, f.name, check_positive(f.name, value))


# --------------------------------------------------------------------------------------
# Host side: the matrices and coefficients (numpy), computed once per parameter set.


def total_mass(params: OtterParams) -> float:
    """Hull plus payload [kg]."""
    return params.hull_mass + params.payload_mass


def cg_x(params: OtterParams) -> float:
    """Longitudinal centre of gravity of hull and payload [m] (ahead of the CO)."""
    p = params
    return (p.hull_mass * p.hull_cg_x + p.payload_mass * p.payload_x) / total_mass(p)


def yaw_inertia(params: OtterParams) -> float:
    """Fossen's I_z [kg·m²]: ``Ig[2, 2]`` of his otter.py.

    m R66² + m x_g² + m_p x_p² with m the hull mass and x_g the CG of hull *and* payload,
    as published. This already contains parallel-axis terms to the CO, and
    :func:`rigid_body_mass_matrix` adds m_total x_g² once more (Fossen's H-transform of a
    CG-frame matrix); we keep the published value (docs/otter.md gives the size of it).
    """
    p = params
    m = p.hull_mass
    return m * (p.yaw_gyration * p.length) ** 2 + m * cg_x(p) ** 2 + p.payload_mass * p.payload_x**2


def rigid_body_mass_matrix(params: OtterParams) -> np.ndarray:
    """M_RB about the CO, (3, 3) in (surge, sway, yaw) [kg, kg·m, kg·m²].

    Rows/columns 1, 2, 6 of Fossen's H(r_g)ᵀ diag(m I₃, I_g) H(r_g) with r_g = (x_g, 0, z_g):
    [[m, 0, 0], [0, m, m x_g], [0, m x_g, I_z + m x_g²]] (z_g enters only the dropped
    surge–pitch and sway–roll couplings).
    """
    m, xg = total_mass(params), cg_x(params)
    return np.array(
        [[m, 0.0, 0.0], [0.0, m, m * xg], [0.0, m * xg, yaw_inertia(params) + m * xg**2]]
    )


def added_mass_matrix(params: OtterParams) -> np.ndarray:
    """M_A = diag(−X_u̇, −Y_v̇, −N_ṙ), (3, 3) [kg, kg, kg·m²].

    Fossen's "best practice" fractions of the hull mass and of I_z (the heave, roll and
    pitch entries are dropped).
    """
    p = params
    return np.diag(
        [
            p.surge_added_mass * p.hull_mass,
            p.sway_added_mass * p.hull_mass,
            p.yaw_added_mass * yaw_inertia(p),
        ]
    )


def mass_matrix(params: OtterParams) -> np.ndarray:
    """M = M_RB + M_A, (3, 3), symmetric positive definite."""
    return rigid_body_mass_matrix(params) + added_mass_matrix(params)


def linear_damping(params: OtterParams) -> tuple[float, float, float]:
    """(d11, d22, d33) = (−X_u, −Y_v, −N_r) [kg/s, kg/s, kg·m²/s].

    d11 from the top speed (bollard pull = d11 U_max), d22 = M22 / T_sway and
    d33 = M33 / T_yaw from Fossen's time constants (M the diagonal of :func:`mass_matrix`).
    """
    p = params
    m = mass_matrix(p)
    return (
        p.bollard_forward * p.gravity / p.max_speed,
        m[1, 1] / p.sway_time_constant,
        m[2, 2] / p.yaw_time_constant,
    )


def draft(params: OtterParams) -> float:
    """Draft T [m] of the two pontoons: displaced volume / (2 C_b B_pont L)."""
    p = params
    volume = total_mass(p) / p.water_density
    return volume / (2.0 * p.block_coefficient * p.pontoon_beam * p.length)


def crossflow_cd(params: OtterParams) -> float:
    """Hoerner's 2-D drag coefficient at B_pont / (2T) (linear interpolation, as Fossen)."""
    return float(np.interp(params.pontoon_beam / (2.0 * draft(params)), HOERNER_B_2T, HOERNER_CD))


def crossflow_coefficient(params: OtterParams) -> float:
    """½ ρ T C_D [kg/m³ · m]: the cross-flow drag per unit length is this times |w| w.

    One pontoon's draft and section, as in Fossen's ``crossFlowDrag(L, B_pont, T, ν)``.
    """
    p = params
    return 0.5 * p.water_density * draft(p) * crossflow_cd(p)


def thrust_limits(params: OtterParams) -> tuple[float, float]:
    """Largest forward and reverse thrust of one propeller [N] (both > 0).

    Half of each bollard pull: Fossen's n_max = √(½·24.4 g / k_pos) gives
    k_pos n_max² = ½·24.4 g, and likewise in reverse with 13.6 kgf.
    """
    p = params
    return 0.5 * p.bollard_forward * p.gravity, 0.5 * p.bollard_reverse * p.gravity


def pack(params: OtterParams) -> np.ndarray:
    """The kinetics' row (:data:`ROW`), with M⁻¹ computed here once."""
    m = mass_matrix(params)
    inv = np.linalg.inv(m)
    d11, d22, d33 = linear_damping(params)
    fwd, rev = thrust_limits(params)
    row = [
        m[0, 0], m[1, 1], m[1, 2], m[2, 2], inv[0, 0], inv[1, 1], inv[1, 2], inv[2, 2],
        d11, d22, d33, params.yaw_quadratic * d33, crossflow_coefficient(params),
        params.length, params.propeller_offset, fwd, rev,
    ]  # fmt: skip
    return np.array(row, dtype=np.float64)


def coriolis_matrix(params: OtterParams, nu: np.ndarray) -> np.ndarray:
    """C(ν) = C_RB(ν) + C_A(ν), (3, 3), for ν = (u, v, r): see :func:`coriolis_forces`."""
    m = mass_matrix(params)
    p1, p2, _ = momenta(
        float(nu[0]), float(nu[1]), float(nu[2]), m[0, 0], m[1, 1], m[1, 2], m[2, 2]
    )
    return np.array([[0.0, 0.0, -p2], [0.0, 0.0, p1], [p2, -p1, 0.0]])


def nominal(params: OtterParams) -> VesselParams:
    """The diagonal model the autopilot uses: diag(M) and the linear damping.

    Dropped: the sway–yaw inertia coupling M23 = m x_g, the quadratic yaw damping, the
    cross-flow drag and the propeller limits (docs/otter.md).
    """
    m = mass_matrix(params)
    d11, d22, d33 = linear_damping(params)
    return VesselParams(m11=m[0, 0], m22=m[1, 1], m33=m[2, 2], d11=d11, d22=d22, d33=d33)


# --------------------------------------------------------------------------------------
# Compiled: the forces, written once, used by the kernels and the tests.


@part(inline=True)
def momenta(u, v, r, m11, m22, m23, m33):
    """(p1, p2, p3) = M ν [kg·m/s, kg·m/s, kg·m²/s] for M with M12 = M13 = 0."""
    return m11 * u, m22 * v + m23 * r, m23 * v + m33 * r


@part(inline=True)
def coriolis_forces(u, v, r, m11, m22, m23, m33):
    """C(ν) ν [N, N, N·m] (rigid body and added mass) from the momenta p = M ν.

    C(ν) = [[0, 0, −p2], [0, 0, p1], [p2, −p1, 0]], the 3-DOF form of Fossen's ``gnc.m2c``
    applied to M = M_RB + M_A; skew-symmetric for every ν.
    """
    p1, p2, _ = momenta(u, v, r, m11, m22, m23, m33)
    return -r * p2, r * p1, u * p2 - v * p1


@part(inline=True)
def _section_drag(a, b, x0, x1):
    """∫ (|w| w, x |w| w) dx over [x0, x1], w = a + b x of one sign there.

    The integrands are then polynomials of degree 2 and 3, for which Simpson's rule is exact.
    """
    xm = 0.5 * (x0 + x1)
    w0, wm, w1 = a + b * x0, a + b * xm, a + b * x1
    f0, fm, f1 = abs(w0) * w0, abs(wm) * wm, abs(w1) * w1
    h = (x1 - x0) / 6.0
    return h * (f0 + 4.0 * fm + f1), h * (x0 * f0 + 4.0 * xm * fm + x1 * f1)


@part(inline=True)
def crossflow_forces(v, r, coefficient, length):
    """Cross-flow drag (Y, N) [N, N·m] *opposing* the motion, as positive dissipation.

    coefficient · ∫ over x ∈ [−L/2, L/2] of |v + x r| (v + x r) · (1, x) dx, the strip-theory
    integral of Fossen's ``crossFlowDrag`` evaluated exactly (split where v + x r changes
    sign) instead of his 21-point sum.
    """
    half = 0.5 * length
    split = 0.0
    if r != 0.0:
        split = min(max(-v / r, -half), half)
    y0, n0 = _section_drag(v, r, -half, split)
    y1, n1 = _section_drag(v, r, split, half)
    return coefficient * (y0 + y1), coefficient * (n0 + n1)


@part(inline=True)
def damping_forces(u, v, r, d11, d22, d33, d33q, crossflow, length):
    """D(ν) ν [N, N, N·m]: linear, quadratic yaw and cross-flow drag; ν·D(ν)ν ≥ 0."""
    ycf, ncf = crossflow_forces(v, r, crossflow, length)
    return d11 * u, d22 * v + ycf, d33 * r + d33q * abs(r) * r + ncf


@part(inline=True)
def propeller_thrusts(tau1, tau3, lever, thrust_fwd, thrust_rev):
    """Thrusts (port, starboard) [N] for a commanded (τ1 [N], τ3 [N·m]), each clipped.

    τ1 = T1 + T2, τ3 = l (T1 − T2) (port propeller at y = −l), inverted exactly, then
    each thrust limited to [−thrust_rev, thrust_fwd].
    """
    mean = 0.5 * tau1
    diff = 0.5 * tau3 / lever
    t1 = min(max(mean + diff, -thrust_rev), thrust_fwd)
    t2 = min(max(mean - diff, -thrust_rev), thrust_fwd)
    return t1, t2


@part(inline=True)
def applied_forces(tau1, tau3, lever, thrust_fwd, thrust_rev):
    """The (τ1 [N], τ3 [N·m]) the clipped propeller thrusts deliver."""
    t1, t2 = propeller_thrusts(tau1, tau3, lever, thrust_fwd, thrust_rev)
    return t1 + t2, lever * (t1 - t2)


@part(inline=True)
def kinetics(u, v, r, tau1, tau3, row):
    """(u̇, v̇, ṙ) [m/s², m/s², rad/s²] = M⁻¹ (τ − C(ν)ν − D(ν)ν), τ the applied forces.

    ``row`` is :func:`pack`'s row; (τ1, τ3) the autopilot's command.
    """
    t1, t3 = applied_forces(tau1, tau3, row[_LEVER], row[_TFWD], row[_TREV])
    cx, cy, cn = coriolis_forces(u, v, r, row[_M11], row[_M22], row[_M23], row[_M33])
    dx, dy, dn = damping_forces(
        u, v, r, row[_D11], row[_D22], row[_D33], row[_D33Q], row[_CF], row[_LEN]
    )
    fx = t1 - cx - dx
    fy = -cy - dy
    fn = t3 - cn - dn
    return row[_I11] * fx, row[_I22] * fy + row[_I23] * fn, row[_I23] * fy + row[_I33] * fn


# --------------------------------------------------------------------------------------
# Gains designed for this hull.


def surge_gains_by_pole_placement(vessel: VesselParams, *, omega: float, zeta: float) -> PIDGains:
    """PI surge gains placing the poles of m11 u̇ + d11 u = τ1 under τ1 = k_p e + k_i ∫e.

    Characteristic polynomial m11 s² + (d11 + k_p) s + k_i = m11 (s² + 2ζω s + ω²):
    k_p = 2 ζ ω m11 − d11, k_i = m11 ω². ``omega`` [rad/s], ``zeta`` [-].
    """
    check_positive("omega", omega)
    check_positive("zeta", zeta)
    kp = 2.0 * zeta * omega * vessel.m11 - vessel.d11
    if kp < 0:
        raise ConfigError(
            f"omega={omega!r}, zeta={zeta!r}: k_p would be {kp:.4g} < 0 (the open-loop surge "
            f"pole d11/m11 = {vessel.d11 / vessel.m11:.4g} 1/s is already faster)"
        )
    return PIDGains(kp=kp, ki=vessel.m11 * omega**2, kd=0.0)


#: Pole-placement design of the Otter's ``tuned`` preset (docs/otter.md). Heading: ω = 1 rad/s
#: (ten times the paper's hunting gain k = 0.1 1/s; k_p = 51 N·m/rad keeps heading errors up
#: to about 1 rad inside the 52.7 N·m the propellers give at τ1 = 0), ζ = 1, and a small
#: integral pole (0.1 ω) because the kernels' PID has no anti-windup and the propellers
#: saturate in sharp turns. Surge: critically damped at 1 rad/s. k = 0.1 1/s is the paper's;
#: a scenario at the Otter's own scale sets its own k (docs/otter.md uses 0.02 1/s).
TUNED_DESIGN = {
    "k": 0.1,
    "surge": {"omega": 1.0, "zeta": 1.0},
    "heading": {"omega": 1.0, "zeta": 1.0, "ratio": 0.1},
}


def tuned_gains(params: OtterParams | None = None) -> Gains:
    """The ``tuned`` preset for the Otter: :data:`TUNED_DESIGN` on :func:`nominal`."""
    hull = nominal(OtterParams() if params is None else params)
    return Gains(
        k=TUNED_DESIGN["k"],
        surge=surge_gains_by_pole_placement(hull, **TUNED_DESIGN["surge"]),
        heading=heading_gains_by_pole_placement(hull, **TUNED_DESIGN["heading"]),
    )


def loop_poles(vessel: VesselParams, gains: Gains, lag: float = 0.0) -> dict[str, np.ndarray]:
    """Closed-loop poles [1/s] of the linearised surge and heading loops, with a thrust lag.

    Plants m11 u̇ + d11 u = τ1 and m33 ψ̈ + d33 ψ̇ = τ3 (the diagonal model, Munk moment and
    limits left out), the PID of the kernels (derivative on the measurement), and the applied
    force a first-order lag 1/(``lag`` s + 1) of the command (the propeller time constant
    linearised about a turning propeller: T = k n², so Ṫ = (T_c − T)/T_n). Returns
    ``{"surge": roots, "heading": roots}``.
    """
    s_, h = gains.surge, gains.heading
    lag_poly = np.array([lag, 1.0])
    surge = np.polyadd(np.polymul(lag_poly, [vessel.m11, vessel.d11, 0.0]), [s_.kd, s_.kp, s_.ki])
    heading = np.polyadd(
        np.polymul(lag_poly, [vessel.m33, vessel.d33, 0.0, 0.0]), [h.kd, h.kp, h.ki]
    )
    return {
        "surge": np.roots(np.trim_zeros(surge, "f")),
        "heading": np.roots(np.trim_zeros(heading, "f")),
    }


# --------------------------------------------------------------------------------------
# The propellers' steady thrust map (host side: :mod:`usvhunt.studies.otter_lag`).


def shaft_speed_command(thrust: float, params: OtterParams) -> float:
    """The shaft speed n [rad/s] whose steady thrust is ``thrust`` [N] (k_pos or k_neg)."""
    k = params.k_forward if thrust >= 0 else params.k_reverse
    return math.copysign(math.sqrt(abs(thrust) / k), thrust)


def propeller_thrust(n: float, params: OtterParams) -> float:
    """Thrust [N] of one propeller at shaft speed n [rad/s]: k n |n|, k by direction."""
    k = params.k_forward if n > 0 else params.k_reverse
    return k * n * abs(n)


def hull_scale(params: OtterParams) -> HullScale:
    """The Otter's length, top speed and actuator limits (:class:`HullScale`).

    Length and top speed are Fossen's (``L``, ``Umax`` = 6 kn in otter.py); τ1_max is both
    propellers' full forward thrust, τ3_max the moment of one ahead and one astern at the
    lever arm (:func:`thrust_limits`).
    """
    fwd, rev = thrust_limits(params)
    return HullScale(
        length=params.length, top_speed=params.max_speed, tau1_max=2.0 * fwd,
        tau3_max=params.propeller_offset * (fwd + rev),
        source="Fossen's PythonVehicleSimulator otter.py (L, Umax, bollard pulls)",
    )  # fmt: skip


#: The Otter: Fossen's 3-DOF reduction with its propellers' limits (docs/otter.md).
OTTER = register(
    VesselModel(
        "otter", params=OtterParams, kinetics=kinetics, nominal=nominal, pack=pack,
        min_params=len(ROW), builtin=True,
        description="Maritime Robotics Otter USV (2 m), Fossen's model in 3-DOF with "
        "propeller thrust limits",
        gains={"tuned": tuned_gains()}, scale=hull_scale,
    )
)  # fmt: skip
