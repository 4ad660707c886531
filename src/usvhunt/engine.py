"""The compiled closed loop: parts composed into one RK4 kernel over (batch, vehicle) arrays.

:func:`build_kernel` takes a :class:`KernelConfig` — which invader model, hunter model,
disturbance and autopilot variant — and composes the matching compiled parts into

- ``deriv``: the right-hand side of one scenario (callable from Python, e.g. by solve_ivp);
- ``run_serial`` / ``run_parallel``: fixed-step RK4 over a whole batch, the second with
  ``prange`` over scenarios. They are two functions because numba keys its disk cache on
  the function, not on ``parallel=``: one function compiled both ways silently runs serial.

A choice is made by *which part is composed*, never by a flag tested inside the loop.
Kernels are cached in memory per configuration and on disk by numba (see ``_jit.py``).

Array layout (all float64, C order; B scenarios, N hunters):

================  ==================  ======================================================
array             shape               content
================  ==================  ======================================================
``hunters``       (B, N, 8)           :data:`STATE` per hunter; integrated in place
``invader``       (B, 8)              :data:`STATE` of the invader; integrated in place
``vessel``        (B, 6)              m11, m22, m33, d11, d22, d33
``slots``         (B, N, 2)           l_id [m], α_id(0) [rad]
``law``           (B, 2)              k [1/s], ring rate ω [rad/s] (α_id(t) = α_id(0) + ω t)
``gains``         (B, 6)              k_pu, k_iu, k_du, k_pψ, k_iψ, k_dψ
``invader_par``   (B, P)              the invader model's parameter row
``disturbance``   (B, N, 4, M, 3)     amplitude, ω, φ per channel and component
``inputs``        (B, N, 2)           external inputs held over a call (for custom parts)
``tol``           (2,)                settling thresholds on max|e_l| [m], max|e_α| [rad]
``rec_hunters``   (R, B, N, 8)        recorded states (R = 0: record nothing)
``rec_invader``   (R, B, 5)           recorded :data:`INVADER_RECORD`
``rec_signals``   (R, B, N, 7)        recorded :data:`SIGNALS`
``stats``         (B, 3)              min hunter separation [m], peak |τ1|, peak |τ3|
``status``        (B, 4)              :data:`STATUS` fields (int64)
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
from .autopilot import AutopilotOptions, make_pid_autopilot, pid_track
from .disturbance import multisine_disturbance, no_disturbance
from .geometry import body_to_earth
from .hunting_law import desired_velocity
from .invader import harmonic_rates, sampled_rates
from .vessel import vessel_rates

#: State components of every vehicle; z_u and z_ψ are the autopilot's integrator states.
STATE = ("x", "y", "psi", "u", "v", "r", "z_u", "z_psi")
#: Per-hunter signals recorded beside the state: hunting errors, desired body velocity and
#: heading, inputs.
SIGNALS = ("e_l", "e_alpha", "u_d", "v_d", "psi_d", "tau1", "tau3")
#: Invader signals computed at every evaluation: earth-frame velocity, acceleration, heading.
INVADER_SIGNALS = ("vx", "vy", "ax", "ay", "psi")
#: What is recorded of the invader: position, heading, earth-frame velocity.
INVADER_RECORD = ("x", "y", "psi", "vx", "vy")
#: Fields of the integer ``status`` array.
STATUS = ("code", "fail_step", "fail_vehicle", "last_unsettled_step")
#: Status codes.
OK, DIVERGED, ON_INVADER = 0, 1, 2
#: A hunter whose speed or yaw rate exceeds this (m/s, rad/s) is reported as diverged.
DIVERGENCE_BOUND = 1.0e3
#: A hunter closer than this (m) to the invader makes the bearing undefined (ERRATA 3).
MIN_RANGE = 1.0e-9
N_STATE, N_SIGNALS, N_INPUTS = len(STATE), len(SIGNALS), 2


@dataclass(frozen=True, kw_only=True)
class KernelConfig:
    """Build-time composition of the closed loop.

    ``hunter_model``: ``"dynamic"`` (eqs. (1)–(3) with the PID autopilot) or ``"kinematic"``
    (ideal velocity tracking: ṗ_i = V_id, the setting of Theorem 1).
    ``invader_model``: ``"harmonic"`` (constant or sinusoidal) or ``"sampled"`` (a function).
    ``disturbance``: ``"none"`` or ``"multisine"``.
    ``control``: ``"law"`` (the hunting law drives the autopilot), or an external controller
    through the ``inputs`` array: ``"forces"`` (inputs are τ1 [N], τ3 [N·m]) or
    ``"references"`` (inputs are the surge [m/s] and heading [rad] references of the PID).
    The hunting errors are computed and recorded in every case.
    """

    def __post_init__(self) -> None:
        if self.hunter_model == "kinematic" and self.control != "law":
            raise ValueError(f"control={self.control!r} needs hunter_model='dynamic'")

    hunter_model: Literal["dynamic", "kinematic"] = "dynamic"
    control: Literal["law", "forces", "references"] = "law"
    invader_model: Literal["harmonic", "sampled"] = "harmonic"
    disturbance: Literal["none", "multisine"] = "none"
    autopilot: AutopilotOptions = field(default_factory=AutopilotOptions)

    @property
    def key(self) -> str:
        """A string naming every option, used to key the on-disk cache."""
        a = self.autopilot
        return "-".join(
            (
                self.hunter_model,
                self.control,
                self.invader_model,
                self.disturbance,
                a.surge_reference,
                a.derivative,
            )
        )


class Kernel(NamedTuple):
    """The compiled functions of one :class:`KernelConfig`."""

    config: KernelConfig
    deriv: Any
    run_serial: Any
    run_parallel: Any


_INVADERS = {"harmonic": harmonic_rates, "sampled": sampled_rates}


def _law_control(options: AutopilotOptions):
    """The paper's inner loop: PID tracking of the hunting law's desired velocity."""
    pid = make_pid_autopilot(options)

    def control(h, vdx, vdy, adx, ady, gains, vessel, inputs):
        return pid(h, vdx, vdy, adx, ady, gains, vessel)

    return _jit.part(control, key=f"law-{options.surge_reference}-{options.derivative}")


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
_DISTURBANCES = {"none": no_disturbance, "multisine": multisine_disturbance}


def _make_hunter(config: KernelConfig):
    """Compose the per-hunter right-hand side for ``config``.

    Signature: ``hunter(t, h, p, iout, slot, law, gains, vessel, dist, inputs, dh, sig)``
    writes dh/dt (8,) and the recorded signals (7,) of one hunter.
    """
    disturb = _DISTURBANCES[config.disturbance]

    if config.hunter_model == "kinematic":

        def hunter(t, h, p, iout, slot, law, gains, vessel, dist, inputs, dh, sig):
            k, omega = law[0], law[1]
            # The derivative of V_id (third and fourth outputs) is only used by an autopilot.
            vdx, vdy, _, _, e_l, e_a, _ = desired_velocity(
                p[0], p[1], iout[0], iout[1], iout[2], iout[3], h[0], h[1], 0.0, 0.0,
                slot[0], slot[1] + omega * t, omega, k,
            )  # fmt: skip
            dh[:] = 0.0
            dh[0] = vdx
            dh[1] = vdy
            sig[0], sig[1], sig[2], sig[3] = e_l, e_a, math.hypot(vdx, vdy), 0.0
            sig[4], sig[5], sig[6] = math.atan2(vdy, vdx), 0.0, 0.0

        return hunter

    control = _CONTROLS[config.control](config.autopilot)

    def hunter(t, h, p, iout, slot, law, gains, vessel, dist, inputs, dh, sig):
        k, omega = law[0], law[1]
        vx, vy = body_to_earth(h[3], h[4], h[2])
        vdx, vdy, adx, ady, e_l, e_a, _ = desired_velocity(
            p[0], p[1], iout[0], iout[1], iout[2], iout[3], h[0], h[1], vx, vy,
            slot[0], slot[1] + omega * t, omega, k,
        )  # fmt: skip
        tau1, tau3, e_u, e_psi, u_d, v_d, psi_d = control(
            h, vdx, vdy, adx, ady, gains, vessel, inputs
        )
        dx, dy, dpsi, du, dv, dr = vessel_rates(h[2], h[3], h[4], h[5], tau1, tau3, vessel)
        d_u, d_v, d_r, d_psi = disturb(t, dist)
        dh[0] = dx
        dh[1] = dy
        dh[2] = dpsi + d_psi
        dh[3] = du + d_u
        dh[4] = dv + d_v
        dh[5] = dr + d_r
        dh[6] = e_u
        dh[7] = e_psi
        sig[0], sig[1], sig[2], sig[3] = e_l, e_a, u_d, v_d
        sig[4], sig[5], sig[6] = psi_d, tau1, tau3

    return hunter


@cache
def build_kernel(config: KernelConfig = KernelConfig()) -> Kernel:
    """Compose and compile the closed loop for ``config`` (memoised per configuration)."""
    invader_rates = _INVADERS[config.invader_model]
    key = config.key
    hunter = _jit.part(_make_hunter(config), key=key)

    def deriv(t, hs, p, vessel, slots, law, gains, ipar, dist, inputs, dhs, dp, sig, iout):
        invader_rates(t, p, hs, ipar, dp, iout)
        for i in range(hs.shape[0]):
            hunter(
                t, hs[i], p, iout, slots[i], law, gains, vessel, dist[i], inputs[i],
                dhs[i], sig[i],
            )  # fmt: skip

    deriv = _jit.kernel(deriv, key=key)

    def run_one(
        b, hunters, invader, vessel, slots, law, gains, ipar, dist, inputs,
        step0, n_steps, dt, record_every, tol,
        rec_hunters, rec_invader, rec_signals, stats, status,
    ):  # fmt: skip
        hs = hunters[b]
        p = invader[b]
        n = hs.shape[0]
        args = (vessel[b], slots[b], law[b], gains[b], ipar[b], dist[b], inputs[b])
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
        n_rec = rec_hunters.shape[0]
        half = 0.5 * dt
        for s in range(n_steps + 1):
            t = (step0 + s) * dt
            deriv(t, hs, p, *args, k1, q1, sig, iout)
            _observe(step0 + s, hs, sig, tol, stats[b], status[b])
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
            h_tmp[:] = hs + half * k1
            p_tmp[:] = p + half * q1
            deriv(t + half, h_tmp, p_tmp, *args, k2, q2, sig, iout)
            h_tmp[:] = hs + half * k2
            p_tmp[:] = p + half * q2
            deriv(t + half, h_tmp, p_tmp, *args, k3, q3, sig, iout)
            h_tmp[:] = hs + dt * k3
            p_tmp[:] = p + dt * q3
            deriv(t + dt, h_tmp, p_tmp, *args, k4, q4, sig, iout)
            hs += (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
            p += (dt / 6.0) * (q1 + 2.0 * q2 + 2.0 * q3 + q4)
            code, vehicle = _check(hs, p)
            if code != OK:
                status[b, 0] = code
                status[b, 1] = step0 + s + 1
                status[b, 2] = vehicle
                break

    run_one = _jit.part(run_one, key=key)

    def run_serial(
        hunters, invader, vessel, slots, law, gains, ipar, dist, inputs,
        step0, n_steps, dt, record_every, tol,
        rec_hunters, rec_invader, rec_signals, stats, status,
    ):  # fmt: skip
        for b in range(hunters.shape[0]):
            run_one(
                b, hunters, invader, vessel, slots, law, gains, ipar, dist, inputs,
                step0, n_steps, dt, record_every, tol,
                rec_hunters, rec_invader, rec_signals, stats, status,
            )  # fmt: skip

    def run_parallel(
        hunters, invader, vessel, slots, law, gains, ipar, dist, inputs,
        step0, n_steps, dt, record_every, tol,
        rec_hunters, rec_invader, rec_signals, stats, status,
    ):  # fmt: skip
        for b in numba.prange(hunters.shape[0]):
            run_one(
                b, hunters, invader, vessel, slots, law, gains, ipar, dist, inputs,
                step0, n_steps, dt, record_every, tol,
                rec_hunters, rec_invader, rec_signals, stats, status,
            )  # fmt: skip

    return Kernel(
        config=config,
        deriv=deriv,
        run_serial=_jit.kernel(run_serial, key=key),
        run_parallel=_jit.kernel(run_parallel, key=key, parallel=True),
    )


@_jit.part
def _observe(step, hs, sig, tol, stats, status):
    """Online metrics at a step point: separation, peak inputs, settling bookkeeping."""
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
    if not settled:
        status[3] = step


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
    if not (math.isfinite(p[0]) and math.isfinite(p[1])):
        return DIVERGED, -1
    return OK, 0
