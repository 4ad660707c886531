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
   limits, the vessel part (eq. (2)), the disturbance and the environmental loads
   (:func:`make_hunter`).

A choice is made by *which part is composed*, never by a flag tested inside the loop. The
options' parts are taken by role (:meth:`~usvhunt.parts.Option.part`), with these
signatures:

- ``flow(t, env) -> (cx, cy, cax, cay)`` (current): V_c [m/s] and dV_c/dt [m/s²];
- ``believe(t, p, iout, est) -> (x, y, vx, vy, ax, ay)``, ``fix(step, t, p, others, est,
  noise, env)`` and ``pose(i, x, y, ψ, est) -> (x̃, ỹ, ψ̃)`` (sensing): what the hunters
  believe of the invader, a measurement folded in, and the own pose a hunter's law and
  autopilot see (limited sensing only);
- ``filter(i, others, ground, vdx, vdy, env) -> (vdx, vdy)`` (safety);
- ``avoid(i, x, y, vdx, vdy, env) -> (vdx, vdy)`` (obstacles): after the safety filter;
  ``watch(step, others, env, stats)`` (obstacles): its metrics, at every step point the
  kernels observe;
- ``member(t, i, env) -> (rank, lost)``, ``team(t, others, buf, env) -> view``,
  ``slot(t, i, α_d(0), N, env) -> α_d(0)``, ``actuate(t, i, τ1, τ3, ż_u, ż_ψ, env)``,
  ``sees(t, env)``, ``recall(t, est, env)`` and ``remember(t, target, est)`` (faults):
  the team the law sees and the hunter's place in it, its slot, its inputs after the
  faults, and what the hunters believe of an invader they do not see;
- ``limit(τ1, τ3, e_u, e_ψ, τ1_max, τ3_max) -> (τ1, τ3, ż_u, ż_ψ, saturated)`` (limits);
- ``rates(t, dist, i) -> (d_u, d_v, d_r, d_ψ)`` (disturbance): added to u̇, v̇, ṙ, ψ̇;
- ``loads(t, i, x, y, ψ, cos ψ, sin ψ, u, v, r, vgx, vgy, env) -> (X, Y, N)``: body-frame
  surge and sway force [N] and yaw moment [N·m] on hunter i from the environment (waves,
  wind, ...). Any option may have one; the loads of every option on are summed and act
  through the hull's diagonal model, u̇ += X/m11, v̇ += Y/m22, ṙ += N/m33 (the
  :data:`~usvhunt.layout.NOMINAL` row). An option with a new kind of effect adds its role
  here, at one call site.
"""

from __future__ import annotations

import math

from .. import _jit
from ..control.autopilot import AutopilotOptions, make_autopilot, pid_track
from ..control.residual import apply_residual
from ..geometry.planar import wrap_angle
from ..geometry.trig import atan2, sincos
from ..options import kinds as option_kinds
from ..options.limits import AT as LIMITS
from ..options.limits import OPTION as LIMITS_OPTION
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


def _residual_control(options: AutopilotOptions):
    """The law's inner loop with ``inputs = (δu, δψ)`` added to its desired speed and course."""
    autopilot = make_autopilot(options)

    def control(
        psi, c, s, u, v, r, z_u, z_psi, vdx, vdy, adx, ady, ug, vg, gains, nominal, inputs, i
    ):  # fmt: skip
        vdx, vdy, adx, ady = apply_residual(vdx, vdy, adx, ady, inputs[i, 0], inputs[i, 1])
        return autopilot(
            psi, c, s, u, v, r, z_u, z_psi, vdx, vdy, adx, ady, ug, vg, gains, nominal
        )  # fmt: skip

    key = f"residual-{options.key}"
    return _jit.part(control, key=key, inline=True)


_CONTROLS = {
    "law": _law_control, "references": _reference_control, "forces": _force_control,
    "residual": _residual_control,
}  # fmt: skip


def make_drive(config: KernelConfig):
    """The inner loop of a dynamic hunter: from V_id to the body accelerations.

    ``drive(t, ψ, cos ψ, sin ψ, u, v, r, z_u, z_ψ, vdx, vdy, adx, ady, current, gains, vessel,
    nominal, inputs, i, env) -> (τ1, τ3, e_u, e_ψ, u_d, v_d, ψ_d, u̇, v̇, ṙ, saturated)``:
    the current compensation, the controller (on the ``nominal`` diagonal model), the
    actuator limits, the actuator faults and the vessel part. ``current`` is (cx, cy, cax,
    cay).
    """
    compensate = config.current == "compensated"
    # The course autopilot reads the ground velocity in body axes; the others never do.
    course = config.autopilot.steer == "course"
    control = _CONTROLS[config.control](config.autopilot)
    limit = config.option("limits").part("limit")
    actuate = config.option("faults").part("actuate")
    faulty = actuate is not None  # build-time: no faults, no code
    kinetics = config.vessel.compiled_kinetics

    def drive(
        t, psi, c, s, u, v, r, z_u, z_psi, vdx, vdy, adx, ady, current, gains, vessel, nominal,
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
        if faulty:  # a lost hunter's inputs cut, a degraded one's scaled and bounded
            tau1, tau3, e_u, e_psi = actuate(t, i, tau1, tau3, e_u, e_psi, env)
        du, dv, dr = kinetics(u, v, r, tau1, tau3, vessel)
        return tau1, tau3, e_u, e_psi, u_d, v_d, psi_d, du, dv, dr, saturated

    return _jit.part(drive, key=config.key, inline=True)


def _add_loads(first, second, key: str):
    """The sum of two ``loads`` parts (X, Y, N), as one part."""

    def loads(t, i, x, y, psi, c, s, u, v, r, vgx, vgy, env):
        x1, y1, n1 = first(t, i, x, y, psi, c, s, u, v, r, vgx, vgy, env)
        x2, y2, n2 = second(t, i, x, y, psi, c, s, u, v, r, vgx, vgy, env)
        return x1 + x2, y1 + y2, n1 + n2

    return _jit.part(loads, key=key, inline=True)


def make_loads(config: KernelConfig):
    """The summed ``loads`` parts of every option on in ``config``, or None if none has one.

    ``loads(t, i, x, y, ψ, cos ψ, sin ψ, u, v, r, vgx, vgy, env) -> (X [N], Y [N], N [N·m])``
    in the body frame of hunter i.
    """
    found = [(o, f) for o in config.options() if (f := o.part("loads")) is not None]
    if not found:
        return None
    total, key = found[0][1], f"loads-{found[0][0].kind}-{found[0][0].name}"
    for option, more in found[1:]:
        key += f"+{option.kind}-{option.name}"
        total = _add_loads(total, more, key)
    return total


def env_width(config: KernelConfig) -> int:
    """How many leading entries of the environment row one hunter's parts read (0: all).

    The lane kernel hands each hunter its lane's row as a tuple of this many scalars (what
    the vectoriser takes): through the slice of the last option that is on, and at least
    through the limits, which :func:`make_drive` always reads. 0 where an option that is
    on has ``loads`` or ``avoid``: their loops index the row at run time, so they get a
    strided view of the whole row instead of a tuple of hundreds of entries.
    """
    if make_loads(config) is not None or config.option("obstacles").part("avoid") is not None:
        return 0
    width = LIMITS_OPTION.at + len(LIMITS_OPTION.env)
    for name, kind in option_kinds().items():
        if getattr(config, name) != kind.off:
            width = max(width, kind.at + len(kind.env))
    return width


@_jit.part(inline=True)
def _whole_team(t, others, buf, env):
    return others


def make_team(config: KernelConfig):
    """``team(t, others, buf, env) -> (8, M)``: the hunters the law sees at t.

    Every hunter (``others`` itself) without faults; with them, the hunters left after a
    loss, copied into the scratch ``buf`` (8, N). Both kernels call it for the law's memory
    (:attr:`~usvhunt.parts.HuntingLaw.sample`), :func:`make_hunter` for the law.
    """
    team = config.option("faults").part("team")
    return _whole_team if team is None else team


def make_hunter(config: KernelConfig):
    """The right-hand side of one hunter, for ``config``; one function for both layouts.

    Signature::

        hunter(t, i, x, y, psi, u, v, r, z_u, z_psi, vgx, vgy, c, s, target, px, py,
               current, l_d, alpha_d0, alpha_rate, others, ground, buf, law, gains, vessel,
               nominal, dist, inputs, env, est)
            -> ((ẋ, ẏ, ψ̇, u̇, v̇, ṙ, ż_u, ż_ψ), (e_l, e_α, u_d, v_d, ψ_d, τ1, τ3), saturated)

    (x … z_ψ) is the hunter's state (:data:`~usvhunt.layout.STATE`), (vgx, vgy) its velocity
    over ground and (c, s) = (cos ψ, sin ψ); ``target`` the believed invader (x, y, vx, vy,
    ax, ay) and (px, py) its true position (the recorded errors are the true ones);
    ``current`` (cx, cy, cax, cay); the slot (l_d, α_d(0), α̇_d); ``others`` (8, N) and
    ``ground`` (4, N) every hunter's state and (vx, vy, cos ψ, sin ψ); ``buf`` (8, N) scratch
    for the team the law sees (:func:`make_team`); the rest are the
    scenario's parameter rows (:class:`~usvhunt.layout.KernelArrays`), ``est`` its estimator
    row (the own pose of limited sensing, :mod:`usvhunt.options.sensing`). It returns the state
    rates, the recorded :data:`~usvhunt.layout.SIGNALS`, and whether an input saturated.
    """
    law = config.law.compiled_velocity
    errors = config.law.compiled_errors
    disturb = config.option("disturbance").part("rates")
    filt = config.option("safety").part("filter")
    avoid = config.option("obstacles").part("avoid")
    avoiding = avoid is not None  # build-time: no obstacles, no code
    faults = config.option("faults")
    member, slot = faults.part("member"), faults.part("slot")
    faulty = member is not None  # build-time: no faults, no code
    team = config.option("faults").part("team")
    pose = config.option("sensing").part("pose")
    posed = pose is not None  # build-time: exact own pose, no code
    loads = make_loads(config)
    loaded = loads is not None  # build-time: no option with loads, no code
    # With perfect sensing the believed invader is the invader: the errors then take the
    # very values the law took, so LLVM computes the range and bearing once for both.
    truth = config.sensing == "truth" and not faulty
    # Build-time: numba prunes the branch of the other hunter model.
    kinematic = config.hunter_model == "kinematic"
    drive = None if kinematic else make_drive(config)

    def hunter(
        t, i, x, y, psi, u, v, r, z_u, z_psi, vgx, vgy, c, s, target, px, py, current,
        l_d, alpha_d0, alpha_rate, others, ground, buf, lawp, gains, vessel, nominal, dist,
        inputs, env, est,
    ):  # fmt: skip
        if posed:  # the law and the autopilot see the measured pose, the dynamics the true one
            x_m, y_m, psi_m = pose(i, x, y, psi, est)
            s_m, c_m = sincos(psi_m)
        else:
            x_m, y_m, psi_m, c_m, s_m = x, y, psi, c, s
        if faulty:  # the team without a lost hunter, and this hunter's place and slot in it
            rank, lost = member(t, i, env)
            alpha_d0 = slot(t, i, alpha_d0, others.shape[1], env)
            crew = team(t, others, buf, env)
        else:
            rank, lost, crew = i, False, others
        a_d = alpha_d0 + alpha_rate * t
        # An ideal hunter has no velocity of its own to feed the law's derivative.
        vx, vy = (0.0, 0.0) if kinematic else (vgx, vgy)
        vdx, vdy, adx, ady = law(
            t, rank, x_m, y_m, vx, vy, target, l_d, a_d, alpha_rate, crew, lawp
        )  # fmt: skip
        # The law's errors (eq. (9) by default), against the true invader.
        ex, ey = (target[0], target[1]) if truth else (px, py)
        e_l, e_a = errors(rank, x, y, ex, ey, l_d, a_d, crew, lawp)
        vdx, vdy = filt(i, others, ground, vdx, vdy, env)
        if avoiding:
            vdx, vdy = avoid(i, x, y, vdx, vdy, env)
        if faulty:
            if lost:  # out of the team: no desire, no error (it does not settle)
                vdx, vdy, adx, ady, e_l, e_a = 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
        if kinematic:
            course = atan2(vdy, vdx)
            # An ideal hunter also points along its motion: first-order alignment, 0.1 s.
            turn = KINEMATIC_TURN_RATE * wrap_angle(course - psi_m)
            if faulty:
                if lost:  # a lost ideal hunter stops where it is
                    course, turn = psi, 0.0
            rates = (vdx, vdy, turn, 0.0, 0.0, 0.0, 0.0, 0.0)
            return rates, (e_l, e_a, math.hypot(vdx, vdy), 0.0, course, 0.0, 0.0), False
        tau1, tau3, e_u, e_psi, u_d, v_d, psi_d, du, dv, dr, saturated = drive(
            t, psi_m, c_m, s_m, u, v, r, z_u, z_psi, vdx, vdy, adx, ady, current, gains, vessel,
            nominal, inputs, i, env,
        )  # fmt: skip
        d_u, d_v, d_r, d_psi = disturb(t, dist, i)
        if loaded:
            fx, fy, fn = loads(t, i, x, y, psi, c, s, u, v, r, vgx, vgy, env)
            du += fx / nominal[0]
            dv += fy / nominal[1]
            dr += fn / nominal[2]
        # Kinematics (1) plus the current: the ground velocity computed once per evaluation.
        rates = (vgx, vgy, r + d_psi, du + d_u, dv + d_v, dr + d_r, e_u, e_psi)
        return rates, (e_l, e_a, u_d, v_d, psi_d, tau1, tau3), saturated

    return _jit.part(hunter, key=config.key, inline=True)


def make_invader(config: KernelConfig):
    """The invader's part of one evaluation, for ``config``; shared by both layouts.

    ``invader(t, p, others, ipar, nominal, env, est, dp, io) -> (target, current)``: writes
    the invader's rates over ground into ``dp`` (8,) and its signals into ``io`` (7,)
    (a motion that reads the environment, :attr:`~usvhunt.parts.InvaderMotion.environment`,
    gets the whole row ``env``, in both layouts)
    (:data:`~usvhunt.layout.INVADER_SIGNALS`, velocity and acceleration over ground);
    returns what the hunters believe of it (x, y, vx, vy, ax, ay) and the current
    (cx, cy, cax, cay) at t. In a sensing dropout (faults) the belief is the estimate ``est``
    held or coasted; with perfect sensing ``est`` keeps the invader last seen.

    A user's invader gets ``dp`` and ``io`` filled with NaN before each call: an entry it
    leaves unwritten is NaN, which the divergence screen stops (never the value a buffer
    held before, which would depend on what ran earlier). The built-ins write every entry
    and get no fill (their code is unchanged).
    """
    rates = config.invader.compiled_rates
    flow = config.option("current").part("flow")
    varying = config.current != "none"
    believe = config.option("sensing").part("believe")
    faults = config.option("faults")
    sees, recall, remember = (faults.part(r) for r in ("sees", "recall", "remember"))
    blinded = sees is not None  # build-time: no faults, no dropout code
    # With perfect sensing the dropout's estimate is the last invader seen, kept in ``est``.
    keep = blinded and config.sensing == "truth"
    fill = not config.invader.builtin  # build-time constant
    sighted = config.invader.environment > 0  # build-time: only such a motion gets the row

    def invader(t, p, others, ipar, nominal, env, est, dp, io):
        if fill:
            for c in range(dp.shape[0]):
                dp[c] = math.nan
            for c in range(io.shape[0]):
                io[c] = math.nan
        if sighted:
            rates(t, p, others, ipar, nominal, dp, io, env)
        else:
            rates(t, p, others, ipar, nominal, dp, io)
        cx, cy, cax, cay = flow(t, env)
        dp[0] += cx
        dp[1] += cy
        io[0] += cx
        io[1] += cy
        if varying:  # build-time constant: no current, no rate to add
            io[2] += cax
            io[3] += cay
        if blinded:
            if not sees(t, env):
                return recall(t, est, env), (cx, cy, cax, cay)
            target = believe(t, p, io, est)
            if keep:
                remember(t, target, est)
            return target, (cx, cy, cax, cay)
        return believe(t, p, io, est), (cx, cy, cax, cay)

    return _jit.part(invader, key=config.key, inline=True)


@_jit.part(inline=True)
def ground_velocity(psi, u, v, cx, cy):
    """(vx, vy, cos ψ, sin ψ): a hunter's velocity over ground in a current (cx, cy), eq. (1).

    The one cos ψ, sin ψ of each hunter per evaluation, shared by every part.
    """
    s, c = sincos(psi)
    return u * c - v * s + cx, u * s + v * c + cy, c, s
