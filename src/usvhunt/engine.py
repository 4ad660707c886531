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
from .geometry import body_to_earth, range_bearing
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
from .vessel import vessel_rates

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

    def control(h, vdx, vdy, adx, ady, gains, vessel, inputs):
        return autopilot(h, vdx, vdy, adx, ady, gains, vessel)

    key = f"law-{options.kind}-{options.surge_reference}-{options.derivative}"
    return _jit.part(control, key=key)


def _reference_control(options: AutopilotOptions):
    """PID tracking of external surge and heading references ``inputs = (u_ref, ψ_ref)``."""

    def control(h, vdx, vdy, adx, ady, gains, vessel, inputs):
        tau1, tau3, e_u, e_psi = pid_track(h, inputs[0], 0.0, inputs[1], 0.0, gains, vessel, False)
        return tau1, tau3, e_u, e_psi, inputs[0], 0.0, inputs[1]

    return _jit.part(control, key="references")


def _force_control(options: AutopilotOptions):
    """External surge force and yaw moment ``inputs = (τ1, τ3)``; integrators stay at 0."""

    def control(h, vdx, vdy, adx, ady, gains, vessel, inputs):
        c = math.cos(h[2])
        s = math.sin(h[2])
        u_d = vdx * c + vdy * s
        v_d = -vdx * s + vdy * c
        return inputs[0], inputs[1], 0.0, 0.0, u_d, v_d, math.atan2(vdy, vdx)

    return _jit.part(control, key="forces")


_CONTROLS = {"law": _law_control, "references": _reference_control, "forces": _force_control}


def _make_hunter(config: KernelConfig):
    """Compose the per-hunter right-hand side for ``config``.

    Signature: ``hunter(t, i, hs, vg, inv, p, slot, law, gains, vessel, dist, inputs, env,
    dh, sig) -> saturated`` writes dh/dt (8,) and the recorded signals (7,) of hunter i.
    ``vg`` (N, 2) are all hunters' ground velocities, ``inv`` what the hunters believe of the
    invader (x, y, vx, vy, ax, ay) and ``p`` the invader's true state.
    """
    disturb = _DISTURBANCES[config.disturbance]
    current = _CURRENTS[config.current]
    compensate = config.current == "compensated"
    estimated = config.sensing != "truth"
    limit = _LIMITS[config.limits]
    safety = _SAFETY[config.safety]

    if config.hunter_model == "kinematic":

        def hunter(t, i, hs, vg, inv, p, slot, law, gains, vessel, dist, inputs, env, dh, sig):
            k, omega = law[0], law[1]
            h = hs[i]
            # The derivative of V_id (third and fourth outputs) is only used by an autopilot.
            vdx, vdy, _, _, e_l, e_a, _ = desired_velocity(
                inv[0], inv[1], inv[2], inv[3], inv[4], inv[5], h[0], h[1], 0.0, 0.0,
                slot[0], slot[1] + omega * t, omega, k,
            )  # fmt: skip
            vdx, vdy = safety(i, hs, vg[:, 0], vg[:, 1], vdx, vdy, env)
            if estimated:
                dist_i, alpha, _, _ = range_bearing(h[0], h[1], p[0], p[1])
                e_l, e_a = hunting_errors(dist_i, alpha, slot[0], slot[1] + omega * t)
            dh[:] = 0.0
            dh[0] = vdx
            dh[1] = vdy
            sig[0], sig[1], sig[2], sig[3] = e_l, e_a, math.hypot(vdx, vdy), 0.0
            sig[4], sig[5], sig[6] = math.atan2(vdy, vdx), 0.0, 0.0
            return False

        return hunter

    control = _CONTROLS[config.control](config.autopilot)

    def hunter(t, i, hs, vg, inv, p, slot, law, gains, vessel, dist, inputs, env, dh, sig):
        k, omega = law[0], law[1]
        h = hs[i]
        vdx, vdy, adx, ady, e_l, e_a, _ = desired_velocity(
            inv[0], inv[1], inv[2], inv[3], inv[4], inv[5], h[0], h[1], vg[i, 0], vg[i, 1],
            slot[0], slot[1] + omega * t, omega, k,
        )  # fmt: skip
        vdx, vdy = safety(i, hs, vg[:, 0], vg[:, 1], vdx, vdy, env)
        if estimated:  # build-time constant; record the true errors, not the believed ones
            dist_i, alpha, _, _ = range_bearing(h[0], h[1], p[0], p[1])
            e_l, e_a = hunting_errors(dist_i, alpha, slot[0], slot[1] + omega * t)
        cx, cy = current(t, env)
        if compensate:  # the autopilot steers through the water: ask for V_id − V_c
            vdx -= cx
            vdy -= cy
        tau1, tau3, e_u, e_psi, u_d, v_d, psi_d = control(
            h, vdx, vdy, adx, ady, gains, vessel, inputs
        )
        tau1, tau3, e_u, e_psi, saturated = limit(tau1, tau3, e_u, e_psi, env)
        dx, dy, dpsi, du, dv, dr = vessel_rates(h[2], h[3], h[4], h[5], tau1, tau3, vessel)
        d_u, d_v, d_r, d_psi = disturb(t, dist)
        dh[0] = dx + cx
        dh[1] = dy + cy
        dh[2] = dpsi + d_psi
        dh[3] = du + d_u
        dh[4] = dv + d_v
        dh[5] = dr + d_r
        dh[6] = e_u
        dh[7] = e_psi
        sig[0], sig[1], sig[2], sig[3] = e_l, e_a, u_d, v_d
        sig[4], sig[5], sig[6] = psi_d, tau1, tau3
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
            gx, gy = body_to_earth(hs[i, 3], hs[i, 4], hs[i, 2])
            vg[i, 0] = gx + cx
            vg[i, 1] = gy + cy
        saturated = False
        for i in range(hs.shape[0]):
            if hunter(
                t, i, hs, vg, inv, p, slots[i], law, gains, vessel, dist[i], inputs[i], env,
                dhs[i], sig[i],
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
        args = (vessel[b], slots[b], law[b], gains[b], ipar[b], dist[b], inputs[b], env[b], est)
        k1 = np.empty_like(hs)
        k2 = np.empty_like(hs)
        k3 = np.empty_like(hs)
        k4 = np.empty_like(hs)
        q1 = np.empty_like(p)
        q2 = np.empty_like(p)
        q3 = np.empty_like(p)
        q4 = np.empty_like(p)
        h_tmp = np.empty_like(hs)
        p_tmp = np.empty_like(p)
        sig = np.empty((n, N_SIGNALS))
        iout = np.empty(len(INVADER_SIGNALS))
        vg = np.empty((n, 2))
        n_rec = rec_hunters.shape[0]
        half = 0.5 * dt
        sixth = dt / 6.0
        for s in range(n_steps + 1):
            step = step0 + s
            t = step * dt
            fix(step, t, p, est, noise[b], env[b])
            saturated = deriv(t, hs, p, *args, k1, q1, sig, iout, vg)
            _observe(step, hs, sig, saturated, tol, stats[b], status[b])
            if n_rec > 0 and (s % record_every == 0 or s == n_steps):
                r = s // record_every if s % record_every == 0 else n_rec - 1
                rec_hunters[r, b] = hs
                rec_invader[r, b, 0] = p[0]
                rec_invader[r, b, 1] = p[1]
                rec_invader[r, b, 2] = iout[4]
                rec_invader[r, b, 3] = iout[0]
                rec_invader[r, b, 4] = iout[1]
                rec_signals[r, b] = sig
            if s == n_steps:
                break
            _axpy(h_tmp, hs, half, k1)
            _axpy(p_tmp, p, half, q1)
            deriv(t + half, h_tmp, p_tmp, *args, k2, q2, sig, iout, vg)
            _axpy(h_tmp, hs, half, k2)
            _axpy(p_tmp, p, half, q2)
            deriv(t + half, h_tmp, p_tmp, *args, k3, q3, sig, iout, vg)
            _axpy(h_tmp, hs, dt, k3)
            _axpy(p_tmp, p, dt, q3)
            deriv(t + dt, h_tmp, p_tmp, *args, k4, q4, sig, iout, vg)
            _path(sixth, k1, k2, k3, k4, stats[b])
            _rk4_combine(hs, sixth, k1, k2, k3, k4)
            _rk4_combine(p, sixth, q1, q2, q3, q4)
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
    """Out = x + a·y, elementwise, without temporaries (1-D or 2-D arrays)."""
    fo = out.reshape(-1)
    fx = x.reshape(-1)
    fy = y.reshape(-1)
    for j in range(fo.size):
        fo[j] = fx[j] + a * fy[j]


@_jit.part
def _rk4_combine(x, sixth, k1, k2, k3, k4):
    """X += (dt/6)(k1 + 2k2 + 2k3 + k4), in place."""
    fx = x.reshape(-1)
    f1 = k1.reshape(-1)
    f2 = k2.reshape(-1)
    f3 = k3.reshape(-1)
    f4 = k4.reshape(-1)
    for j in range(fx.size):
        fx[j] += sixth * (f1[j] + 2.0 * f2[j] + 2.0 * f3[j] + f4[j])


@_jit.part
def _path(sixth, k1, k2, k3, k4, stats):
    """Add this RK4 step's displacement of every hunter to the total path length [m]."""
    total = 0.0
    for i in range(k1.shape[0]):
        dx = sixth * (k1[i, 0] + 2.0 * k2[i, 0] + 2.0 * k3[i, 0] + k4[i, 0])
        dy = sixth * (k1[i, 1] + 2.0 * k2[i, 1] + 2.0 * k3[i, 1] + k4[i, 1])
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
        if math.hypot(p[0] - hs[i, 0], p[1] - hs[i, 1]) < MIN_RANGE:
            return ON_INVADER, i
    for c in range(p.shape[0]):
        if not math.isfinite(p[c]):
            return DIVERGED, -1
    return OK, 0
