"""The inner loop: PID control of surge speed and heading, paper eqs. (22)–(23).

The hunting law gives a desired earth-frame velocity V_id. The vessel cannot command sway,
so the autopilot tracks a surge reference and the desired heading ψ_id = atan2(V_idy, V_idx):

    τ1 = k_pu e_u + k_iu ∫e_u + k_du ė_u,      e_u = u_ref − u
    τ3 = k_pψ e_ψ + k_iψ ∫e_ψ + k_dψ (ψ̇_id − r)  or  k_dψ (−r)  (derivative on measurement)
    e_ψ = wrap(ψ_id − ψ)

with the errors taken as *desired − actual*: the printed e = actual − desired with positive
gains is positive feedback (ERRATA 7). The surge reference is either u_id = V_id · (cos ψ, sin ψ)
(the paper) or |V_id| (ERRATA 9); the two agree once the heading has aligned.

The derivative of a reference is computed exactly from the law (no numerical
differentiation). A surge derivative term k_du ė_u involves u̇, which depends on τ1 itself
through eq. (2); the algebraic loop is solved in closed form. Both presets have k_du = 0.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal, get_args

from pydantic import ConfigDict

from .._jit import part
from ..errors import (
    ConfigError,
    check_choice,
    check_positive,
)
from ..geometry.planar import wrap_angle
from ..geometry.trig import atan2
from ..hulls.nominal import VesselParams

# The gains live in control/gains.py; they are named here too, where they used to be.
from .gains import Gains, ModelGains, PIDGains  # noqa: F401

SurgeReference = Literal["u_id", "speed"]
Derivative = Literal["measurement", "error"]
AutopilotKind = Literal["pid", "model"]
Steer = Literal["heading", "course"]

#: Speed [m/s] below which the course autopilot stops trusting the crab angle: β is taken
#: as atan2(v_g, max(u_g, this)), so that a hunter at rest or backing (u_g ≤ 0) does not
#: read a crab angle near ±π from a small sway over ground.
COURSE_MIN_SPEED = 0.05


@dataclass(frozen=True, kw_only=True)
class AutopilotOptions:
    """Build-time choices of the autopilot (each selects compiled code, not a flag).

    ``kind``: ``"pid"`` (the paper's eqs. (22)–(23)) or ``"model"`` (feedback linearisation
    of the surge and yaw dynamics, :func:`model_track`).
    ``surge_reference``: ``"u_id"`` (paper: projection of V_id on the heading) or ``"speed"``
    (|V_id|). ``derivative``: ``"measurement"`` (−k_d r, no kick when ψ_id jumps) or
    ``"error"`` (k_d d/dt(desired − actual)); the model-based autopilot always feeds the
    exact reference derivatives forward.

    ``steer``: ``"heading"`` (the paper: the heading ψ follows the direction of V_id and
    the surge speed through the water its reference) or ``"course"``: the *velocity over
    ground* follows V_id. The course autopilot (Fossen, *Handbook of Marine Craft
    Hydrodynamics and Motion Control*, 2nd ed., Wiley 2021, §12.1 and §12.4; Fossen,
    Pettersen & Galeazzi, "Line-of-sight path following for Dubins paths with adaptive
    sideslip compensation of drift forces", IEEE TCST 23(2), 2015) steers the course χ
    to χ_d = atan2(V_idy, V_idx) through the heading command ψ_d = χ_d − β_c, with the
    crab angle β_c = atan2(v_g, u_g) of the ground velocity in body axes (u_g, v_g) (a
    GNSS course and speed over ground): β_c is the sideslip β = atan2(v, u) in still water
    and adds the drift of a current. The surge loop tracks the ground surge u_g to the
    same reference. With the integrators of the PID autopilot, a steady sideslip or
    current leaves no steady error of the ground velocity (the heading autopilot leaves
    an error of β in course, and of the current in speed).
    """

    __pydantic_config__ = ConfigDict(extra="forbid")

    kind: AutopilotKind = "pid"
    surge_reference: SurgeReference = "u_id"
    derivative: Derivative = "measurement"
    steer: Steer = "heading"

    def __post_init__(self) -> None:
        check_choice("kind", self.kind, get_args(AutopilotKind))
        check_choice("surge_reference", self.surge_reference, get_args(SurgeReference))
        check_choice("derivative", self.derivative, get_args(Derivative))
        check_choice("steer", self.steer, get_args(Steer))

    @property
    def key(self) -> str:
        """The build-time choices as a cache-key fragment (the heading autopilot's as before)."""
        key = f"{self.kind}-{self.surge_reference}-{self.derivative}"
        return key if self.steer == "heading" else f"{key}-{self.steer}"


def heading_gains_by_pole_placement(
    vessel: VesselParams | None = None, *, omega: float, zeta: float, ratio: float
) -> PIDGains:
    """PID heading gains placing the closed-loop poles of the linearised yaw model.

    The yaw model m33 ψ̈ + d33 ψ̇ = τ3 under τ3 = k_p e + k_i ∫e − k_d r has characteristic
    polynomial m33 s³ + (d33 + k_d) s² + k_p s + k_i. Matching it to
    m33 (s + ratio·ω)(s² + 2ζω s + ω²) gives

        k_d = m33 ω (2ζ + ratio) − d33,  k_p = m33 ω² (1 + 2ζ·ratio),  k_i = m33 ratio ω³.

    ``omega`` [rad/s] sets the bandwidth, ``zeta`` the damping of the dominant pair, and
    ``ratio`` puts the integral pole at ratio·ω.
    """
    check_positive("omega", omega)
    check_positive("zeta", zeta)
    check_positive("ratio", ratio)
    vessel = VesselParams() if vessel is None else vessel
    m33, d33 = vessel.m33, vessel.d33
    kd = m33 * omega * (2.0 * zeta + ratio) - d33
    if kd < 0:
        raise ConfigError(
            f"omega={omega!r} is too slow for this hull: k_d would be {kd:.4g} < 0 "
            f"(the open-loop yaw pole d33/m33 = {d33 / m33:.4g} rad/s is already faster)"
        )
    kp = m33 * omega**2 * (1.0 + 2.0 * zeta * ratio)
    ki = m33 * ratio * omega**3
    return PIDGains(kp=kp, ki=ki, kd=kd)


#: Heading-loop design of the ``tuned`` preset. The outer (kinematic) loop has bandwidth
#: k = 0.1 rad/s; a heading loop about 15× faster (ω = 1.5 rad/s) keeps the two time scales
#: apart, ζ = 0.9 avoids heading overshoot (which would swing the sway velocity), and the
#: integral pole at 0.5ω removes the steady heading offset caused by the Munk moment
#: (m22 − m11) u v without slowing the response. See docs/gains.md for the measurements.
TUNED_HEADING_DESIGN = {"omega": 1.5, "zeta": 0.9, "ratio": 0.5}

GAIN_PRESETS: dict[str, Gains] = {
    "paper": Gains(
        k=0.1,
        surge=PIDGains(kp=12.0, ki=0.7, kd=0.0),
        heading=PIDGains(kp=0.1, ki=0.0, kd=5.0),
    ),
    "tuned": Gains(
        k=0.1,
        surge=PIDGains(kp=12.0, ki=0.7, kd=0.0),
        heading=heading_gains_by_pole_placement(**TUNED_HEADING_DESIGN),
    ),
}


def gains_preset(name: str) -> Gains:
    """The named gain preset (``"paper"`` or ``"tuned"``)."""
    try:
        return GAIN_PRESETS[name]
    except (KeyError, TypeError):
        raise ConfigError(
            f"gains: unknown preset {name!r}; choose one of {sorted(GAIN_PRESETS)}"
        ) from None


@part(inline=True)
def pid_track(psi, u, v, r, z_u, z_psi, u_ref, du_ref, psi_ref, dpsi_ref, gains, vessel, on_error):
    """The PID law of eqs. (22)–(23), negative feedback, for given references.

    (ψ, u, v, r, z_u, z_ψ) is one vehicle's state (z: integrator states); ``u_ref`` [m/s] and
    ``psi_ref`` [rad] the references with time derivatives ``du_ref``, ``dpsi_ref`` (used only
    when ``on_error``: derivative on the error rather than on the measurement).
    Returns ``(τ1, τ3, e_u, e_ψ)``, the last two being the integrators' rates.
    """
    e_u = u_ref - u
    e_psi = wrap_angle(psi_ref - psi)
    return pid_errors(e_u, e_psi, u, v, r, z_u, z_psi, du_ref, dpsi_ref, gains, vessel, on_error)


@part(inline=True)
def pid_errors(e_u, e_psi, u, v, r, z_u, z_psi, du_ref, dpsi_ref, gains, vessel, on_error):
    """:func:`pid_track` given the errors e_u = u_ref − u [m/s] and e_ψ ∈ (−π, π] [rad]."""
    m11, m22, d11 = vessel[0], vessel[1], vessel[3]
    kpu, kiu, kdu, kpp, kip, kdp = gains[0], gains[1], gains[2], gains[3], gains[4], gains[5]
    # u̇ = (τ1 + m22 v r − d11 u)/m11, so τ1 = P + k_du (u̇_ref − u̇) solves in closed form.
    free = (m22 * v * r - d11 * u) / m11
    ref = du_ref if on_error else 0.0
    tau1 = (kpu * e_u + kiu * z_u + kdu * (ref - free)) / (1.0 + kdu / m11)
    ref_psi = dpsi_ref if on_error else 0.0
    tau3 = kpp * e_psi + kip * z_psi + kdp * (ref_psi - r)
    return tau1, tau3, e_u, e_psi


@part(inline=True)
def model_track(psi, u, v, r, u_ref, du_ref, psi_ref, dpsi_ref, gains, vessel):
    """Model-based autopilot: feedback linearisation of the surge and yaw rows of eq. (2).

    Cancelling the model's coupling and damping terms,

        τ1 = m11 (u̇_ref + k_u e_u) − m22 v r + d11 u                 ⇒ ė_u = −k_u e_u
        τ3 = m33 (ω² e_ψ + 2ζω (ψ̇_ref − r)) + (m22 − m11) u v + d33 r
                                               ⇒ ë_ψ + 2ζω ė_ψ + ω² e_ψ = ψ̈_ref

    (ψ̈_ref is not fed forward). Returns ``(τ1, τ3, e_u, e_ψ)`` like :func:`pid_track`.
    """
    e_u = u_ref - u
    e_psi = wrap_angle(psi_ref - psi)
    return model_errors(e_u, e_psi, u, v, r, du_ref, dpsi_ref, gains, vessel)


@part(inline=True)
def model_errors(e_u, e_psi, u, v, r, du_ref, dpsi_ref, gains, vessel):
    """:func:`model_track` given the errors e_u [m/s] and e_ψ ∈ (−π, π] [rad]."""
    m11, m22, m33, d11, d33 = vessel[0], vessel[1], vessel[2], vessel[3], vessel[5]
    k_u, omega, zeta = gains[6], gains[7], gains[8]
    tau1 = m11 * (du_ref + k_u * e_u) - m22 * v * r + d11 * u
    tau3 = m33 * (omega * omega * e_psi + 2.0 * zeta * omega * (dpsi_ref - r))
    tau3 += (m22 - m11) * u * v + d33 * r
    return tau1, tau3, e_u, e_psi


def make_autopilot(options: AutopilotOptions):
    """Compile the autopilot that follows a desired earth velocity, for ``options``.

    The returned part has the signature
    ``autopilot(ψ, cos ψ, sin ψ, u, v, r, z_u, z_ψ, vdx, vdy, adx, ady, u_g, v_g, gains,
    vessel) -> (τ1, τ3, e_u, e_ψ, u_d, v_d, ψ_d)`` with (ψ, …, z_ψ) one hunter's state,
    (vdx, vdy) the desired velocity (through the water for the heading autopilot, over
    ground for the course autopilot), (adx, ady) its time derivative, (u_g, v_g) [m/s] the
    hunter's velocity over ground in body axes (read only by ``steer = "course"``),
    ``gains`` :meth:`Gains.as_array` and ``vessel`` :meth:`VesselParams.as_array`. It forms
    the surge and heading references (with their exact derivatives) and calls
    :func:`pid_errors` or :func:`model_errors`.

    The course autopilot's heading error is wrap(χ_d − β_c − ψ) = wrap(atan2(v_d, u_d) −
    β_c) and its surge error u_ref − u_g; ψ̇_d is fed forward as χ̇_d (β̇_c is not), which
    only the ``derivative = "error"`` and model autopilots read.
    """
    use_speed = options.surge_reference == "speed"
    on_error = options.derivative == "error"
    model = options.kind == "model"
    course = options.steer == "course"

    def autopilot(psi, c, s, u, v, r, z_u, z_psi, vdx, vdy, adx, ady, ug, vg, gains, vessel):
        u_d = vdx * c + vdy * s
        v_d = -vdx * s + vdy * c
        speed2 = vdx * vdx + vdy * vdy
        # wrap(ψ_d − ψ) is the angle of V_id seen from the bow: atan2(v_d, u_d), with no
        # separate atan2 for ψ_d and no wrapping.
        e_psi = atan2(v_d, u_d)
        if course:  # build-time constant: compiled away for the heading autopilot
            e_psi = wrap_angle(e_psi - atan2(vg, max(ug, COURSE_MIN_SPEED)))
        psi_d = psi + e_psi
        if use_speed:  # build-time constant: compiled away
            u_ref = math.sqrt(speed2)
            du_ref = (vdx * adx + vdy * ady) / u_ref if u_ref > 0.0 else 0.0
        else:
            u_ref = u_d
            # d/dt (V·h) = V̇·h + V·ḣ with ḣ = r (−sin ψ, cos ψ)
            du_ref = adx * c + ady * s + r * v_d
        dpsi_d = (vdx * ady - vdy * adx) / speed2 if speed2 > 0.0 else 0.0
        e_u = u_ref - ug if course else u_ref - u
        # The heading error is e_ψ itself: wrapping (ψ + e_ψ) − ψ again would only add
        # rounding (and latency).
        if model:
            tau1, tau3, e_u, e_psi = model_errors(
                e_u, e_psi, u, v, r, du_ref, dpsi_d, gains, vessel
            )
        else:
            tau1, tau3, e_u, e_psi = pid_errors(
                e_u, e_psi, u, v, r, z_u, z_psi, du_ref, dpsi_d, gains, vessel, on_error
            )
        return tau1, tau3, e_u, e_psi, u_d, v_d, wrap_angle(psi_d)

    return part(autopilot, key=options.key, inline=True)
