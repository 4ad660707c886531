"""The compiled closed loop: parts composed into one RK4 kernel over (batch, vehicle) arrays.

:func:`build_kernel` takes a :class:`KernelConfig` — which invader model, hunter model,
controller, autopilot, disturbance, current, actuator limits, safety filter and sensing —
and composes the matching compiled parts into

- ``deriv``: the right-hand side of one scenario (callable from Python, e.g. by solve_ivp);
- ``run_serial`` / ``run_parallel``: fixed-step RK4 over a whole batch, the second with
  ``prange`` over scenarios. They are two functions because numba keys its disk cache on
  the function, not on ``parallel=``: one function compiled both ways silently runs serial.

A choice is made by *which part is composed*, never by a flag tested inside the loop.
Kernels are cached in memory per configuration and on disk by numba (see ``_jit.py``).

One evaluation of ``deriv`` at time t:

1. the invader part gives its rates and (v, a, ψ) through the water; the current is added;
2. the sensing part gives what the hunters believe of the invader (truth or the filter's
   prediction);
3. per hunter: ground velocity, the hunting law's V_id and V̇_id (eq. (17), earth form),
   the safety filter, the current compensation, the autopilot (or external inputs), the
   actuator limits, the vessel model (eqs. (1)–(2)) and the disturbance.

Array layout (float64, C order; B scenarios, N hunters; names in :mod:`usvhunt.layout`):

================  ==================  ======================================================
array             shape               content
================  ==================  ======================================================
``hunters``       (B, N, 8)           :data:`STATE` per hunter; integrated in place
``invader``       (B, 8)              :data:`STATE` of the invader; integrated in place
``vessel``        (B, 6)              m11, m22, m33, d11, d22, d33
``slots``         (B, N, 2)           l_id [m], α_id(0) [rad]
``law``           (B, 2)              k [1/s], ring rate ω [rad/s] (α_id(t) = α_id(0) + ω t)
``gains``         (B, 9)              :data:`GAINS`
``invader_par``   (B, P)              the invader model's parameter row
``disturbance``   (B, N, 4, M, 3)     amplitude, ω, φ per channel and component
``inputs``        (B, N, 2)           external inputs (``control`` "forces"/"references")
``env``           (B, 13)             :data:`ENV`: current, limits, safety, sensing
``estimate``      (B, 11)             the invader estimate (``estimation.ESTIMATE``)
``noise``         (B, K, 2)           standard-normal draws of the position fixes
``tol``           (3,)                :data:`TOL`
``rec_hunters``   (R, B, N, 8)        recorded states (R = 0: record nothing)
``rec_invader``   (R, B, 5)           recorded :data:`INVADER_RECORD`
``rec_signals``   (R, B, N, 7)        recorded :data:`SIGNALS`
``stats``         (B, 5)              :data:`STATS`
``status``        (B, 6)              :data:`STATUS` (int64)
================  ==================  ======================================================

``stats`` and ``status`` accumulate across calls, so a run can be advanced in pieces.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cache
from typing import Any, Literal, NamedTuple

import numba
import numpy as np

from . import _jit
from .actuators import no_limits, saturate
from .autopilot import AutopilotOptions, make_autopilot, pid_track
from .current import no_current, uniform_current
from .disturbance import multisine_disturbance, no_disturbance
from .estimation import estimated_invader, kalman_fix, no_fix, true_invader
from .geometry import range_bearing, wrap_angle
from .hunting_law import desired_velocity, hunting_errors
from .invader import evasive_rates, harmonic_rates, sampled_rates
from .layout import (
    ENV,
    GAINS,
    INVADER_RECORD,
    INVADER_SIGNALS,
    SIGNALS,
    STATE,
    STATS,
    STATUS,
    TOL,
)
from .safety import barrier_filter, no_safety
from .vessel import kinetics

__all__ = [
    "ENV", "GAINS", "INVADER_RECORD", "INVADER_SIGNALS", "SIGNALS", "STATE", "STATS",
    "STATUS", "TOL", "Kernel", "KernelConfig", "build_kernel",
]  # fmt: skip

#: Status codes.
OK, DIVERGED, ON_INVADER = 0, 1, 2
#: A hunter whose speed or yaw rate exceeds this (m/s, rad/s) is reported as diverged.
DIVERGENCE_BOUND = 1.0e3
#: A hunter closer than this (m) to the invader makes the bearing undefined (ERRATA 3).
MIN_RANGE = 1.0e-9
N_STATE, N_SIGNALS, N_INPUTS, N_ENV = len(STATE), len(SIGNALS), 2, len(ENV)
#: Heading alignment rate of kinematic (ideal-tracking) hunters, 1/s.
KINEMATIC_TURN_RATE = 10.0


@dataclass(frozen=True, kw_only=True)
class KernelConfig:
    """Build-time composition of the closed loop.

    ``hunter_model``: ``"dynamic"`` (eqs. (1)–(3) with an autopilot) or ``"kinematic"``
    (ideal velocity tracking: ṗ_i = V_id, the setting of Theorem 1).
    ``control``: ``"law"`` (the hunting law drives the autopilot), or an external controller
    through the ``inputs`` array: ``"forces"`` (inputs are τ1 [N], τ3 [N·m]) or
    ``"references"`` (inputs are the surge [m/s] and heading [rad] references of the PID).
    The hunting errors are computed and recorded in every case.
    ``invader_model``: ``"harmonic"`` (constant or sinusoidal), ``"sampled"`` (a function)
    or ``"evasive"`` (a fleeing vessel).
    ``disturbance``: ``"none"`` or ``"multisine"``. ``current``: ``"none"``, ``"drift"``
    (every vessel drifts; the law ignores it) or ``"compensated"`` (the law subtracts it).
    ``limits``: ``"none"`` or ``"saturate"``. ``safety``: ``"none"`` or ``"barrier"``.
    ``sensing``: ``"truth"`` or ``"kalman"``.
    """

    hunter_model: Literal["dynamic", "kinematic"] = "dynamic"
    control: Literal["law", "forces", "references"] = "law"
    invader_model: Literal["harmonic", "sampled", "evasive"] = "harmonic"
    disturbance: Literal["none", "multisine"] = "none"
    autopilot: AutopilotOptions = field(default_factory=AutopilotOptions)
    current: Literal["none", "drift", "compensated"] = "none"
    limits: Literal["none", "saturate"] = "none"
    safety: Literal["none", "barrier"] = "none"
    sensing: Literal["truth", "kalman"] = "truth"

    def __post_init__(self) -> None:
        if self.hunter_model == "kinematic" and self.control != "law":
            raise ValueError(f"control={self.control!r} needs hunter_model='dynamic'")

    @property
    def key(self) -> str:
        """A string naming every option, used to key the on-disk cache."""
        a = self.autopilot
        return "-".join(
            (
                self.hunter_model, self.control, self.invader_model, self.disturbance,
                a.kind, a.surge_reference, a.derivative, self.current, self.limits,
                self.safety, self.sensing,
            )
        )  # fmt: skip


class Kernel(NamedTuple):
    """The compiled functions of one :class:`KernelConfig`."""

    config: KernelConfig
    deriv: Any
    run_serial: Any
    run_parallel: Any


_INVADERS = {"harmonic": harmonic_rates, "sampled": sampled_rates, "evasive": evasive_rates}
_DISTURBANCES = {"none": no_disturbance, "multisine": multisine_disturbance}
_CURRENTS = {"none": no_current, "drift": uniform_current, "compensated": uniform_current}
_LIMITS = {"none": no_limits, "saturate": saturate}
_SAFETY = {"none": no_safety, "barrier": barrier_filter}
_SENSING = {"truth": (true_invader, no_fix), "kalman": (estimated_invader, kalman_fix)}


def _law_control(options: AutopilotOptions):
    """The paper's inner loop: the autopilot tracks the hunting law's desired velocity."""
    autopilot = make_autopilot(options)

    def control(psi, c, s, u, v, r, z_u, z_psi, vdx, vdy, adx, ady, gains, vessel, inputs, i):
        return autopilot(psi, c, s, u, v, r, z_u, z_psi, vdx, vdy, adx, ady, gains, vessel)

    key = f"law-{options.kind}-{options.surge_reference}-{options.derivative}"
    return _jit.part(control, key=key)


def _reference_control(options: AutopilotOptions):
    """PID tracking of external surge and heading references ``inputs = (u_ref, ψ_ref)``."""

    def control(psi, c, s, u, v, r, z_u, z_psi, vdx, vdy, adx, ady, gains, vessel, inputs, i):
        u_ref, psi_ref = inputs[i, 0], inputs[i, 1]
        tau1, tau3, e_u, e_psi = pid_track(
            psi, u, v, r, z_u, z_psi, u_ref, 0.0, psi_ref, 0.0, gains, vessel, False
        )
        return tau1, tau3, e_u, e_psi, u_ref, 0.0, psi_ref

    return _jit.part(control, key="references")


def _force_control(options: AutopilotOptions):
    """External surge force and yaw moment ``inputs = (τ1, τ3)``; integrators stay at 0."""

    def control(psi, c, s, u, v, r, z_u, z_psi, vdx, vdy, adx, ady, gains, vessel, inputs, i):
        u_d = vdx * c + vdy * s
        v_d = -vdx * s + vdy * c
        return inputs[i, 0], inputs[i, 1], 0.0, 0.0, u_d, v_d, math.atan2(vdy, vdx)

    return _jit.part(control, key="forces")


_CONTROLS = {"law": _law_control, "references": _reference_control, "forces": _force_control}


def _make_hunter(config: KernelConfig):
    """Compose the per-hunter right-hand side for ``config``.

    Signature: ``hunter(t, i, hs, vg, cx, cy, inv, p, slots, law, gains, vessel, dist, inputs,
    env, dhs, sig) -> saturated`` writes row i of dhs (dh/dt) and of sig (the recorded
    signals); (cx, cy) is the current at t, evaluated once per evaluation by ``deriv``.
    Whole arrays and an index are passed, not row views: views cost reference counting.
    ``vg`` (N, 4) holds every hunter's ground velocity and cos ψ, sin ψ; ``inv`` is what
    the hunters believe of the invader (x, y, vx, vy, ax, ay) and ``p`` its true state.
    """
    disturb = _DISTURBANCES[config.disturbance]
    compensate = config.current == "compensated"
    estimated = config.sensing != "truth"
    limit = _LIMITS[config.limits]
    safety = _SAFETY[config.safety]

    if config.hunter_model == "kinematic":

        def hunter(
            t, i, hs, vg, cx, cy, inv, p, slots, law, gains, vessel, dist, inputs, env, dhs, sig
        ):
            k, omega = law[0], law[1]
            x, y, l_d, a_d = hs[i, 0], hs[i, 1], slots[i, 0], slots[i, 1] + omega * t
            # The derivative of V_id (third and fourth outputs) is only used by an autopilot.
            vdx, vdy, _, _, e_l, e_a, _ = desired_velocity(
                inv[0], inv[1], inv[2], inv[3], inv[4], inv[5], x, y, 0.0, 0.0,
                l_d, a_d, omega, k,
            )  # fmt: skip
            vdx, vdy = safety(i, hs, vg, vdx, vdy, env)
            if estimated:
                dist_i, alpha, _, _ = range_bearing(x, y, p[0], p[1])
                e_l, e_a = hunting_errors(dist_i, alpha, l_d, a_d)
            for c in range(N_STATE):
                dhs[i, c] = 0.0
            dhs[i, 0] = vdx
            dhs[i, 1] = vdy
            course = math.atan2(vdy, vdx)
            # An ideal hunter also points along its motion: first-order alignment, 0.1 s.
            dhs[i, 2] = KINEMATIC_TURN_RATE * wrap_angle(course - hs[i, 2])
            sig[i, 0], sig[i, 1], sig[i, 2], sig[i, 3] = e_l, e_a, math.hypot(vdx, vdy), 0.0
            sig[i, 4], sig[i, 5], sig[i, 6] = course, 0.0, 0.0
            return False

        return hunter

    control = _CONTROLS[config.control](config.autopilot)

    def hunter(
        t, i, hs, vg, cx, cy, inv, p, slots, law, gains, vessel, dist, inputs, env, dhs, sig
    ):
        k, omega = law[0], law[1]
        x, y, psi, u, v, r = hs[i, 0], hs[i, 1], hs[i, 2], hs[i, 3], hs[i, 4], hs[i, 5]
        l_d, a_d = slots[i, 0], slots[i, 1] + omega * t
        vdx, vdy, adx, ady, e_l, e_a, _ = desired_velocity(
            inv[0], inv[1], inv[2], inv[3], inv[4], inv[5], x, y, vg[i, 0], vg[i, 1],
            l_d, a_d, omega, k,
        )  # fmt: skip
        vdx, vdy = safety(i, hs, vg, vdx, vdy, env)
        if estimated:  # build-time constant; record the true errors, not the believed ones
            dist_i, alpha, _, _ = range_bearing(x, y, p[0], p[1])
            e_l, e_a = hunting_errors(dist_i, alpha, l_d, a_d)
        if compensate:  # the autopilot steers through the water: ask for V_id − V_c
            vdx -= cx
            vdy -= cy
        c, s = vg[i, 2], vg[i, 3]
        tau1, tau3, e_u, e_psi, u_d, v_d, psi_d = control(
            psi, c, s, u, v, r, hs[i, 6], hs[i, 7], vdx, vdy, adx, ady, gains, vessel, inputs, i
        )
        tau1, tau3, e_u, e_psi, saturated = limit(tau1, tau3, e_u, e_psi, env)
        du, dv, dr = kinetics(u, v, r, tau1, tau3, vessel)
        d_u, d_v, d_r, d_psi = disturb(t, dist, i)
        # Kinematics (1) plus the current: the ground velocity computed once in ``deriv``.
        dhs[i, 0] = vg[i, 0]
        dhs[i, 1] = vg[i, 1]
        dhs[i, 2] = r + d_psi
        dhs[i, 3] = du + d_u
        dhs[i, 4] = dv + d_v
        dhs[i, 5] = dr + d_r
        dhs[i, 6] = e_u
        dhs[i, 7] = e_psi
        sig[i, 0], sig[i, 1], sig[i, 2], sig[i, 3] = e_l, e_a, u_d, v_d
        sig[i, 4], sig[i, 5], sig[i, 6] = psi_d, tau1, tau3
        return saturated

    return hunter


@cache
def build_kernel(config: KernelConfig = KernelConfig()) -> Kernel:
    """Compose and compile the closed loop for ``config`` (memoised per configuration)."""
    key = config.key
    invader_rates = _INVADERS[config.invader_model]
    current = _CURRENTS[config.current]
    believe, fix = _SENSING[config.sensing]
    hunter = _jit.part(_make_hunter(config), key=key)

    def deriv(
        t, hs, p, vessel, slots, law, gains, ipar, dist, inputs, env, est,
        dhs, dp, sig, iout, vg,
    ):  # fmt: skip
        """Rates of one scenario; returns whether any hunter's input is saturated."""
        invader_rates(t, p, hs, ipar, vessel, dp, iout)
        cx, cy = current(t, env)
        dp[0] += cx
        dp[1] += cy
        iout[0] += cx
        iout[1] += cy
        inv = believe(t, p, iout, est)
        for i in range(hs.shape[0]):
            # The one cos ψ, sin ψ of each hunter per evaluation, shared by every part.
            c = math.cos(hs[i, 2])
            s = math.sin(hs[i, 2])
            vg[i, 0] = hs[i, 3] * c - hs[i, 4] * s + cx
            vg[i, 1] = hs[i, 3] * s + hs[i, 4] * c + cy
            vg[i, 2] = c
            vg[i, 3] = s
        saturated = False
        for i in range(hs.shape[0]):
            if hunter(
                t, i, hs, vg, cx, cy, inv, p, slots, law, gains, vessel, dist, inputs, env,
                dhs, sig,
            ):  # fmt: skip
                saturated = True
        return saturated

    deriv = _jit.kernel(deriv, key=key)

    def run_one(
        b, hunters, invader, vessel, slots, law, gains, ipar, dist, inputs, env, estimate,
        noise, step0, n_steps, dt, record_every, tol,
        rec_hunters, rec_invader, rec_signals, stats, status,
    ):  # fmt: skip
        hs = hunters[b]
        p = invader[b]
        est = estimate[b]
        n = hs.shape[0]
        vb, sb, lb, gb, ib, db, ub, eb = (
            vessel[b],
            slots[b],
            law[b],
            gains[b],
            ipar[b],
            dist[b],
            inputs[b],
            env[b],
        )
        nb = noise[b]
        stats_b = stats[b]
        status_b = status[b]
        ks = np.empty((4, n, N_STATE))
        qs = np.empty((4, p.shape[0]))
        h_tmp = np.empty_like(hs)
        p_tmp = np.empty_like(p)
        sig = np.empty((n, N_SIGNALS))
        iout = np.empty(len(INVADER_SIGNALS))
        vg = np.empty((n, 4))
        n_rec = rec_hunters.shape[0]
        half = 0.5 * dt
        for s in range(n_steps + 1):
            step = step0 + s
            t = step * dt
            fix(step, t, p, est, nb, eb)
            saturated = deriv(
                t, hs, p, vb, sb, lb, gb, ib, db, ub, eb, est, ks[0], qs[0], sig, iout, vg
            )
            _observe(step, hs, sig, saturated, tol, stats_b, status_b)
            if n_rec > 0 and (s % record_every == 0 or s == n_steps):
                r = s // record_every if s % record_every == 0 else n_rec - 1
                _record(r, b, hs, p, iout, sig, rec_hunters, rec_invader, rec_signals)
            if s == n_steps:
                break
            # Stages 2-4 share one call site, which keeps the compiled code (and the
            # compile time) small: LLVM inlines deriv once per call site.
            for stage in range(1, 4):
                c = half if stage < 3 else dt
                _axpy(h_tmp, hs, c, ks[stage - 1])
                _axpy1(p_tmp, p, c, qs[stage - 1])
                deriv(
                    t + c, h_tmp, p_tmp, vb, sb, lb, gb, ib, db, ub, eb, est,
                    ks[stage], qs[stage], sig, iout, vg,
                )  # fmt: skip
            _path(dt / 6.0, ks, stats_b)
            _rk4_combine(hs, dt / 6.0, ks)
            _rk4_combine1(p, dt / 6.0, qs)
            code, vehicle = _check(hs, p)
            if code != OK:
                status[b, 0] = code
                status[b, 1] = step + 1
                status[b, 2] = vehicle
                break

    run_one = _jit.part(run_one, key=key)

    def run_serial(
        hunters, invader, vessel, slots, law, gains, ipar, dist, inputs, env, estimate, noise,
        step0, n_steps, dt, record_every, tol,
        rec_hunters, rec_invader, rec_signals, stats, status,
    ):  # fmt: skip
        for b in range(hunters.shape[0]):
            run_one(
                b, hunters, invader, vessel, slots, law, gains, ipar, dist, inputs, env,
                estimate, noise, step0, n_steps, dt, record_every, tol,
                rec_hunters, rec_invader, rec_signals, stats, status,
            )  # fmt: skip

    def run_parallel(
        hunters, invader, vessel, slots, law, gains, ipar, dist, inputs, env, estimate, noise,
        step0, n_steps, dt, record_every, tol,
        rec_hunters, rec_invader, rec_signals, stats, status,
    ):  # fmt: skip
        for b in numba.prange(hunters.shape[0]):
            run_one(
                b, hunters, invader, vessel, slots, law, gains, ipar, dist, inputs, env,
                estimate, noise, step0, n_steps, dt, record_every, tol,
                rec_hunters, rec_invader, rec_signals, stats, status,
            )  # fmt: skip

    return Kernel(
        config=config,
        deriv=deriv,
        run_serial=_jit.kernel(run_serial, key=key),
        run_parallel=_jit.kernel(run_parallel, key=key, parallel=True),
    )


@_jit.part
def _axpy(out, x, a, y):
    """Out = x + a·y for (N, 8) arrays, without temporaries."""
    for i in range(out.shape[0]):
        for j in range(out.shape[1]):
            out[i, j] = x[i, j] + a * y[i, j]


@_jit.part
def _axpy1(out, x, a, y):
    """Out = x + a·y for 1-D arrays, without temporaries."""
    for j in range(out.shape[0]):
        out[j] = x[j] + a * y[j]


@_jit.part
def _rk4_combine(x, sixth, ks):
    """Add (dt/6)(k1 + 2k2 + 2k3 + k4) to the (N, 8) x in place; ``ks`` is (4, N, 8)."""
    for i in range(x.shape[0]):
        for j in range(x.shape[1]):
            x[i, j] += sixth * (ks[0, i, j] + 2.0 * ks[1, i, j] + 2.0 * ks[2, i, j] + ks[3, i, j])


@_jit.part
def _rk4_combine1(x, sixth, ks):
    """Add (dt/6)(k1 + 2k2 + 2k3 + k4) to the 1-D x in place; ``ks`` is (4, n)."""
    for j in range(x.shape[0]):
        x[j] += sixth * (ks[0, j] + 2.0 * ks[1, j] + 2.0 * ks[2, j] + ks[3, j])


@_jit.part
def _record(r, b, hs, p, iout, sig, rec_hunters, rec_invader, rec_signals):
    """Copy one sample into the record arrays (explicit loops: no shape-checked setitem)."""
    for i in range(hs.shape[0]):
        for j in range(hs.shape[1]):
            rec_hunters[r, b, i, j] = hs[i, j]
        for j in range(sig.shape[1]):
            rec_signals[r, b, i, j] = sig[i, j]
    rec_invader[r, b, 0] = p[0]
    rec_invader[r, b, 1] = p[1]
    rec_invader[r, b, 2] = iout[4]
    rec_invader[r, b, 3] = iout[0]
    rec_invader[r, b, 4] = iout[1]


@_jit.part
def _path(sixth, ks, stats):
    """Add this RK4 step's displacement of every hunter to the total path length [m]."""
    total = 0.0
    for i in range(ks.shape[1]):
        dx = sixth * (ks[0, i, 0] + 2.0 * ks[1, i, 0] + 2.0 * ks[2, i, 0] + ks[3, i, 0])
        dy = sixth * (ks[0, i, 1] + 2.0 * ks[1, i, 1] + 2.0 * ks[2, i, 1] + ks[3, i, 1])
        total += math.hypot(dx, dy)
    stats[3] += total


@_jit.part
def _observe(step, hs, sig, saturated, tol, stats, status):
    """Online metrics at a step point: separation, peak inputs, settling and capture."""
    n = hs.shape[0]
    closest2 = stats[0] * stats[0]
    for i in range(n):
        for j in range(i + 1, n):
            dx = hs[i, 0] - hs[j, 0]
            dy = hs[i, 1] - hs[j, 1]
            closest2 = min(closest2, dx * dx + dy * dy)
    stats[0] = math.sqrt(closest2)
    settled = True
    for i in range(n):
        stats[1] = max(stats[1], abs(sig[i, 5]))
        stats[2] = max(stats[2], abs(sig[i, 6]))
        if not (abs(sig[i, 0]) < tol[0] and abs(sig[i, 1]) < tol[1]):
            settled = False
    if saturated:
        stats[4] += 1.0
    if not settled:
        status[3] = step
        status[4] = -1
    else:
        if status[4] < 0:
            status[4] = step
        if status[5] < 0 and step - status[4] >= tol[2]:
            status[5] = step


@_jit.part
def _check(hs, p):
    """(code, vehicle) after a step: non-finite or runaway state, or a hunter on the invader."""
    for i in range(hs.shape[0]):
        for c in range(hs.shape[1]):
            if not math.isfinite(hs[i, c]):
                return DIVERGED, i
        if max(abs(hs[i, 3]), abs(hs[i, 4]), abs(hs[i, 5])) > DIVERGENCE_BOUND:
            return DIVERGED, i
        dx = p[0] - hs[i, 0]
        dy = p[1] - hs[i, 1]
        if dx * dx + dy * dy < MIN_RANGE * MIN_RANGE:  # l < MIN_RANGE without a hypot call
            return ON_INVADER, i
    for c in range(p.shape[0]):
        if not math.isfinite(p[c]):
            return DIVERGED, -1
    return OK, 0
