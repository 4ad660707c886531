"""Composition: the parts of a configuration wired into one hunter's and the invader's loop.

The parts of a :class:`~usvhunt.engine.config.KernelConfig` become the closed loop of one
hunter and of the invader, shared by both kernel layouts.

:func:`make_hunter` gives the right-hand side of one hunter as a function of scalars (its
state, ground velocity, what it believes of the invader, the current, its slot) and of
arrays it only reads (the other hunters, parameter rows). The per-scenario kernel
(:mod:`.rk4`) and the lane kernel (:mod:`.lanes`) call this one function, each with its own
array layout, and store what it returns: the physics and the wiring are written once.

One evaluation, in order:

1. the invader part gives its rates and (v, a, ψ) through the water; the current is added;
   the sensing part gives what the hunters believe of the invader (:func:`make_invader`);
2. per hunter: the hunting law's V_id and V̇_id, the ring errors (eq. (9)), the safety
   filter, the current compensation, the autopilot (or external inputs), the actuator
   limits, the vessel part (eq. (2)) and the disturbance (:func:`make_hunter`).

A choice is made by *which part is composed*, never by a flag tested inside the loop.
"""

from __future__ import annotations

import math

from .. import _jit
from ..control.autopilot import AutopilotOptions, make_autopilot, pid_track
from ..geometry.planar import wrap_angle
from ..geometry.trig import atan2, sincos
from ..layout import LIMITS
from .config import KernelConfig

#: Heading alignment rate of kinematic (ideal-tracking) hunters, 1/s.
KINEMATIC_TURN_RATE = 10.0


def _law_control(options: AutopilotOptions):
    """The paper's inner loop: the autopilot tracks the hunting law's desired velocity."""
    autopilot = make_autopilot(options)

    def control(
        psi, c, s, u, v, r, z_u, z_psi, vdx, vdy, adx, ady, ug, vg, gains, nominal, inputs, i
    ):  # fmt: skip
        return autopilot(
            psi, c, s, u, v, r, z_u, z_psi, vdx, vdy, adx, ady, ug, vg, gains, nominal
        )  # fmt: skip

    key = f"law-{options.key}"
    return _jit.part(control, key=key, inline=True)


def _reference_control(options: AutopilotOptions):
    """PID tracking of external surge and heading references ``inputs = (u_ref, ψ_ref)``."""

    def control(
        psi, c, s, u, v, r, z_u, z_psi, vdx, vdy, adx, ady, ug, vg, gains, nominal, inputs, i
    ):  # fmt: skip
        u_ref, psi_ref = inputs[i, 0], inputs[i, 1]
        tau1, tau3, e_u, e_psi = pid_track(
            psi, u, v, r, z_u, z_psi, u_ref, 0.0, psi_ref, 0.0, gains, nominal, False
        )
        return tau1, tau3, e_u, e_psi, u_ref, 0.0, psi_ref

    return _jit.part(control, key="references", inline=True)


def _force_control(options: AutopilotOptions):
    """External surge force and yaw moment ``inputs = (τ1, τ3)``; integrators stay at 0."""

    def control(
        psi, c, s, u, v, r, z_u, z_psi, vdx, vdy, adx, ady, ug, vg, gains, nominal, inputs, i
    ):  # fmt: skip
        u_d = vdx * c + vdy * s
        v_d = -vdx * s + vdy * c
        return inputs[i, 0], inputs[i, 1], 0.0, 0.0, u_d, v_d, atan2(vdy, vdx)

    return _jit.part(control, key="forces", inline=True)


_CONTROLS = {"law": _law_control, "references": _reference_control, "forces": _force_control}


def make_drive(config: KernelConfig):
    """The inner loop of a dynamic hunter: from V_id to the body accelerations.

    ``drive(ψ, cos ψ, sin ψ, u, v, r, z_u, z_ψ, vdx, vdy, adx, ady, current, gains, vessel,
    nominal, inputs, i, env) -> (τ1, τ3, e_u, e_ψ, u_d, v_d, ψ_d, u̇, v̇, ṙ, saturated)``:
    the current compensation, the controller (on the ``nominal`` diagonal model), the
    actuator limits and the vessel part. ``current`` is (cx, cy, cax, cay).
    """
    compensate = config.current == "compensated"
    # The course autopilot reads the ground velocity in body axes; the others never do.
    course = config.autopilot.steer == "course"
    control = _CONTROLS[config.control](config.autopilot)
    limit = config.option("limits").functions[0]
    kinetics = config.vessel.compiled_kinetics

    def drive(
        psi, c, s, u, v, r, z_u, z_psi, vdx, vdy, adx, ady, current, gains, vessel, nominal,
        inputs, i, env,
    ):  # fmt: skip
        if compensate:  # the autopilot steers through the water: ask for V_id − V_c
            vdx -= current[0]
            vdy -= current[1]
            adx -= current[2]
            ady -= current[3]
        if course:  # build-time constant: (u, v) plus the current in body axes
            ug = u + current[0] * c + current[1] * s
            vg = v - current[0] * s + current[1] * c
        else:
            ug, vg = u, v
        tau1, tau3, e_u, e_psi, u_d, v_d, psi_d = control(
            psi, c, s, u, v, r, z_u, z_psi, vdx, vdy, adx, ady, ug, vg, gains, nominal,
            inputs, i,
        )  # fmt: skip
        tau1, tau3, e_u, e_psi, saturated = limit(
            tau1, tau3, e_u, e_psi, env[LIMITS], env[LIMITS + 1]
        )
        du, dv, dr = kinetics(u, v, r, tau1, tau3, vessel)
        return tau1, tau3, e_u, e_psi, u_d, v_d, psi_d, du, dv, dr, saturated

    return _jit.part(drive, key=config.key, inline=True)


def make_hunter(config: KernelConfig):
    """The right-hand side of one hunter, for ``config``; one function for both layouts.

    Signature::

        hunter(t, i, x, y, psi, u, v, r, z_u, z_psi, vgx, vgy, c, s, target, px, py,
               current, l_d, alpha_d0, alpha_rate, others, ground, law, gains, vessel,
               nominal, dist, inputs, env)
            -> ((ẋ, ẏ, ψ̇, u̇, v̇, ṙ, ż_u, ż_ψ), (e_l, e_α, u_d, v_d, ψ_d, τ1, τ3), saturated)

    (x … z_ψ) is the hunter's state (:data:`~usvhunt.layout.STATE`), (vgx, vgy) its velocity
    over ground and (c, s) = (cos ψ, sin ψ); ``target`` the believed invader (x, y, vx, vy,
    ax, ay) and (px, py) its true position (the recorded errors are the true ones);
    ``current`` (cx, cy, cax, cay); the slot (l_d, α_d(0), α̇_d); ``others`` (8, N) and
    ``ground`` (4, N) every hunter's state and (vx, vy, cos ψ, sin ψ); the rest are the
    scenario's parameter rows (:class:`~usvhunt.layout.KernelArrays`). It returns the state
    rates, the recorded :data:`~usvhunt.layout.SIGNALS`, and whether an input saturated.
    """
    law = config.law.compiled_velocity
    errors = config.law.compiled_errors
    disturb = config.option("disturbance").functions[0]
    filt = config.option("safety").functions[0]
    # With perfect sensing the believed invader is the invader: the errors then take the
    # very values the law took, so LLVM computes the range and bearing once for both.
    truth = config.sensing == "truth"
    # Build-time: numba prunes the branch of the other hunter model.
    kinematic = config.hunter_model == "kinematic"
    drive = None if kinematic else make_drive(config)

    def hunter(
        t, i, x, y, psi, u, v, r, z_u, z_psi, vgx, vgy, c, s, target, px, py, current,
        l_d, alpha_d0, alpha_rate, others, ground, lawp, gains, vessel, nominal, dist,
        inputs, env,
    ):  # fmt: skip
        a_d = alpha_d0 + alpha_rate * t
        # An ideal hunter has no velocity of its own to feed the law's derivative.
        vx, vy = (0.0, 0.0) if kinematic else (vgx, vgy)
        vdx, vdy, adx, ady = law(t, i, x, y, vx, vy, target, l_d, a_d, alpha_rate, others, lawp)
        # The law's errors (eq. (9) by default), against the true invader.
        ex, ey = (target[0], target[1]) if truth else (px, py)
        e_l, e_a = errors(i, x, y, ex, ey, l_d, a_d, others, lawp)
        vdx, vdy = filt(i, others, ground, vdx, vdy, env)
        if kinematic:
            course = atan2(vdy, vdx)
            # An ideal hunter also points along its motion: first-order alignment, 0.1 s.
            turn = KINEMATIC_TURN_RATE * wrap_angle(course - psi)
            rates = (vdx, vdy, turn, 0.0, 0.0, 0.0, 0.0, 0.0)
            return rates, (e_l, e_a, math.hypot(vdx, vdy), 0.0, course, 0.0, 0.0), False
        tau1, tau3, e_u, e_psi, u_d, v_d, psi_d, du, dv, dr, saturated = drive(
            psi, c, s, u, v, r, z_u, z_psi, vdx, vdy, adx, ady, current, gains, vessel,
            nominal, inputs, i, env,
        )  # fmt: skip
        d_u, d_v, d_r, d_psi = disturb(t, dist, i)
        # Kinematics (1) plus the current: the ground velocity computed once per evaluation.
        rates = (vgx, vgy, r + d_psi, du + d_u, dv + d_v, dr + d_r, e_u, e_psi)
        return rates, (e_l, e_a, u_d, v_d, psi_d, tau1, tau3), saturated

    return _jit.part(hunter, key=config.key, inline=True)


def make_invader(config: KernelConfig):
    """The invader's part of one evaluation, for ``config``; shared by both layouts.

    ``invader(t, p, others, ipar, nominal, env, est, dp, io) -> (target, current)``: writes
    the invader's rates over ground into ``dp`` (8,) and its signals into ``io`` (7,)
    (:data:`~usvhunt.layout.INVADER_SIGNALS`, velocity and acceleration over ground);
    returns what the hunters believe of it (x, y, vx, vy, ax, ay) and the current
    (cx, cy, cax, cay) at t.

    A user's invader gets ``dp`` and ``io`` filled with NaN before each call: an entry it
    leaves unwritten is NaN, which the divergence screen stops (never the value a buffer
    held before, which would depend on what ran earlier). The built-ins write every entry
    and get no fill (their code is unchanged).
    """
    rates = config.invader.compiled_rates
    flow = config.option("current").functions[0]
    varying = config.current != "none"
    believe = config.option("sensing").functions[0]
    fill = not config.invader.builtin  # build-time constant

    def invader(t, p, others, ipar, nominal, env, est, dp, io):
        if fill:
            for c in range(dp.shape[0]):
                dp[c] = math.nan
            for c in range(io.shape[0]):
                io[c] = math.nan
        rates(t, p, others, ipar, nominal, dp, io)
        cx, cy, cax, cay = flow(t, env)
        dp[0] += cx
        dp[1] += cy
        io[0] += cx
        io[1] += cy
        if varying:  # build-time constant: no current, no rate to add
            io[2] += cax
            io[3] += cay
        return believe(t, p, io, est), (cx, cy, cax, cay)

    return _jit.part(invader, key=config.key, inline=True)


@_jit.part(inline=True)
def ground_velocity(psi, u, v, cx, cy):
    """(vx, vy, cos ψ, sin ψ): a hunter's velocity over ground in a current (cx, cy), eq. (1).

    The one cos ψ, sin ψ of each hunter per evaluation, shared by every part.
    """
    s, c = sincos(psi)
    return u * c - v * s + cx, u * s + v * c + cy, c, s
