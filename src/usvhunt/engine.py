"""The compiled closed loop: parts composed into one RK4 kernel over (batch, vehicle) arrays.

:func:`build_kernel` takes a :class:`KernelConfig` — which invader model, hunter model,
controller, autopilot, disturbance, current, actuator limits, safety filter and sensing —
and composes the matching compiled parts into

- ``deriv``: the right-hand side of one scenario (callable from Python, e.g. by solve_ivp);
- ``run_serial`` / ``run_parallel``: fixed-step RK4 over a whole batch, the second with
  ``prange`` over scenarios. They are two functions because numba keys its disk cache on
  the function, not on ``parallel=``: one function compiled both ways silently runs serial.
- ``run_lanes_serial`` / ``run_lanes_parallel``: the same integration, with the hunters of
  blocks of :data:`LANES` scenarios laid out as structures of arrays so that the
  right-hand side is vectorised across scenarios (:func:`_build_lanes`); the same results
  to the bit, 2–3× faster for batches (``docs/performance.md``). Only for the
  configurations of :func:`lanes_supported` (None otherwise).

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

The batch kernels take ``(hunters, invader, vessel, slots, law, gains, invader_par,
disturbance, inputs, env, estimate, noise, step0, n_steps, dt, rec0, record_every,
rec_end, observe_first, tol, rec_hunters, rec_invader, rec_signals, stats, status)``
and integrate steps ``step0`` … ``step0 + n_steps`` (int) of width ``dt`` [s]. Samples
are recorded at the absolute steps ``rec0 + j·record_every`` and at ``rec_end``
(R rows, one per sample of ``rec0`` … ``rec_end``), so a run split into calls records
what one call records. ``observe_first`` = 0 says that the first step point was
observed (metrics) by the previous call, so that each point counts once.

``stats`` and ``status`` accumulate across calls, so a run can be advanced in pieces: a
scenario whose ``status`` code is not OK is skipped (its run stopped where it failed),
and the results are the same to the bit however a run is split
(``tests/test_kernel_safety.py``). Every entry point checks the sizes of its arguments
against this layout before it indexes them (:func:`_make_validators`).

The divergence screen after every step (:func:`_check`) covers every hunter model and
the invader: a non-finite state, a position beyond :data:`POSITION_BOUND` or a speed
beyond :data:`DIVERGENCE_BOUND` stops the scenario with ``DIVERGED`` and the vehicle
(−1: the invader); a hunter within :data:`MIN_RANGE` of the invader with ``ON_INVADER``.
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
from .errors import ConfigError
from .estimation import ESTIMATE, estimated_invader, kalman_fix, no_fix, true_invader
from .geometry import range_bearing, wrap_angle
from .hunting_law import desired_velocity, hunting_errors
from .invader import evasive_rates, harmonic_rates, sampled_rates
from .layout import (
    ENV,
    GAINS,
    INVADER_RECORD,
    INVADER_SIGNALS,
    LIMITS,
    SENSE,
    SIGNALS,
    STATE,
    STATS,
    STATUS,
    TOL,
)
from .safety import barrier_filter, no_safety
from .trig import atan2, sincos
from .vessel import kinetics

__all__ = [
    "ENV", "GAINS", "INVADER_RECORD", "INVADER_SIGNALS", "SIGNALS", "STATE", "STATS",
    "STATUS", "TOL", "Kernel", "KernelConfig", "build_kernel",
]  # fmt: skip

#: Status codes.
OK, DIVERGED, ON_INVADER = 0, 1, 2
#: Speed bound of the divergence screen: a vehicle (a hunter of either model, or the
#: invader) whose ground velocity |ẋ| or |ẏ| [m/s], body velocity |u|, |v| [m/s] or yaw
#: rate |r| [rad/s] exceeds this is reported as diverged. No surface vessel comes near it.
DIVERGENCE_BOUND = 1.0e3
#: Position bound of the divergence screen [m]: a vehicle with |x| or |y| beyond it (a
#: million kilometres, 25 times the Earth's circumference) is reported as diverged. At
#: this magnitude a float64 position still resolves 10⁻⁶ m.
POSITION_BOUND = 1.0e9
#: The largest absolute step index a kernel accepts (step0 + n_steps), far beyond any run
#: that :func:`usvhunt.simulation.check_run_size` lets through; keeps the int64 step
#: arithmetic of the kernels from overflowing.
MAX_STEP = 2**62
#: A hunter closer than this (m) to the invader makes the bearing undefined
#: (docs/errata.md, 3).
MIN_RANGE = 1.0e-9
N_STATE, N_SIGNALS, N_INPUTS, N_ENV = len(STATE), len(SIGNALS), 2, len(ENV)
N_INVADER_SIGNALS = len(INVADER_SIGNALS)
N_INVADER_RECORD, N_GAINS, N_ESTIMATE, N_STATS, N_STATUS = (
    len(INVADER_RECORD), len(GAINS), len(ESTIMATE), len(STATS), len(STATUS),
)  # fmt: skip
#: Vessel parameters per row (m11, m22, m33, d11, d22, d33) and ``tol`` entries.
N_VESSEL, N_TOL = 6, len(TOL)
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
    #: The lane kernels (same signature as ``run_serial``), or None where the
    #: configuration has none (:func:`lanes_supported`).
    run_lanes_serial: Any = None
    run_lanes_parallel: Any = None


_INVADERS = {"harmonic": harmonic_rates, "sampled": sampled_rates, "evasive": evasive_rates}
#: The shortest parameter row each invader part reads (:meth:`Invader.params`): the
#: harmonic and evasive rows have 9 entries; a sampled row is [heading, h] followed by at
#: least two velocity samples (its index is clamped into the table).
MIN_INVADER_PARAMS = {"harmonic": 9, "sampled": 6, "evasive": 9}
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
    return _jit.part(control, key=key, inline=True)


def _reference_control(options: AutopilotOptions):
    """PID tracking of external surge and heading references ``inputs = (u_ref, ψ_ref)``."""

    def control(psi, c, s, u, v, r, z_u, z_psi, vdx, vdy, adx, ady, gains, vessel, inputs, i):
        u_ref, psi_ref = inputs[i, 0], inputs[i, 1]
        tau1, tau3, e_u, e_psi = pid_track(
            psi, u, v, r, z_u, z_psi, u_ref, 0.0, psi_ref, 0.0, gains, vessel, False
        )
        return tau1, tau3, e_u, e_psi, u_ref, 0.0, psi_ref

    return _jit.part(control, key="references", inline=True)


def _force_control(options: AutopilotOptions):
    """External surge force and yaw moment ``inputs = (τ1, τ3)``; integrators stay at 0."""

    def control(psi, c, s, u, v, r, z_u, z_psi, vdx, vdy, adx, ady, gains, vessel, inputs, i):
        u_d = vdx * c + vdy * s
        v_d = -vdx * s + vdy * c
        return inputs[i, 0], inputs[i, 1], 0.0, 0.0, u_d, v_d, atan2(vdy, vdx)

    return _jit.part(control, key="forces", inline=True)


_CONTROLS = {"law": _law_control, "references": _reference_control, "forces": _force_control}


def _make_hunter(config: KernelConfig):
    """Compose the per-hunter right-hand side for ``config``.

    Signature: ``hunter(t, i, hs, vg, cx, cy, cax, cay, inv, p, slots, law, gains, vessel,
    dist, inputs, env, dhs, sig) -> saturated`` writes row i of dhs (dh/dt) and of sig (the recorded
    signals); (cx, cy) is the current at t and (cax, cay) its rate, evaluated once per
    evaluation by ``deriv``.
    Whole arrays and an index are passed, not row views: views cost reference counting.
    ``vg`` (N, 4) holds every hunter's ground velocity and cos ψ, sin ψ; ``inv`` is what
    the hunters believe of the invader (x, y, vx, vy, ax, ay) and ``p`` its true state.
    """
    disturb = _DISTURBANCES[config.disturbance]
    estimated = config.sensing != "truth"
    safety = _SAFETY[config.safety]

    if config.hunter_model == "kinematic":

        def hunter(
            t, i, hs, vg, cx, cy, cax, cay, inv, p, slots, law, gains, vessel, dist, inputs,
            env, dhs, sig,
        ):  # fmt: skip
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
            course = atan2(vdy, vdx)
            # An ideal hunter also points along its motion: first-order alignment, 0.1 s.
            dhs[i, 2] = KINEMATIC_TURN_RATE * wrap_angle(course - hs[i, 2])
            sig[i, 0], sig[i, 1], sig[i, 2], sig[i, 3] = e_l, e_a, math.hypot(vdx, vdy), 0.0
            sig[i, 4], sig[i, 5], sig[i, 6] = course, 0.0, 0.0
            return False

        return hunter

    drive = _make_drive(config)

    def hunter(
        t, i, hs, vg, cx, cy, cax, cay, inv, p, slots, law, gains, vessel, dist, inputs,
        env, dhs, sig,
    ):  # fmt: skip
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
        tau1, tau3, e_u, e_psi, u_d, v_d, psi_d, du, dv, dr, saturated = drive(
            psi, vg[i, 2], vg[i, 3], u, v, r, hs[i, 6], hs[i, 7], vdx, vdy, adx, ady, cx, cy,
            cax, cay, gains, vessel, inputs, i, env[LIMITS], env[LIMITS + 1],
        )  # fmt: skip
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


def _make_drive(config: KernelConfig):
    """Compose the inner loop of a dynamic hunter: from V_id to the body accelerations.

    Signature: ``drive(ψ, cos ψ, sin ψ, u, v, r, z_u, z_ψ, vdx, vdy, adx, ady, cx, cy, cax, cay,
    gains, vessel, inputs, i, τ1_max, τ3_max) -> (τ1, τ3, e_u, e_ψ, u_d, v_d, ψ_d, u̇, v̇,
    ṙ, saturated)``: the current compensation, the controller, the actuator limits and
    eq. (2). Shared by the per-scenario and the lane kernels, so both step the same law.
    ``gains`` and ``vessel`` may be arrays or tuples (constant indices only).
    """
    compensate = config.current == "compensated"
    control = _CONTROLS[config.control](config.autopilot)
    limit = _LIMITS[config.limits]

    def drive(
        psi, c, s, u, v, r, z_u, z_psi, vdx, vdy, adx, ady, cx, cy, cax, cay, gains, vessel,
        inputs, i, tau1_max, tau3_max,
    ):  # fmt: skip
        if compensate:  # the autopilot steers through the water: ask for V_id − V_c
            vdx -= cx
            vdy -= cy
            adx -= cax
            ady -= cay
        tau1, tau3, e_u, e_psi, u_d, v_d, psi_d = control(
            psi, c, s, u, v, r, z_u, z_psi, vdx, vdy, adx, ady, gains, vessel, inputs, i
        )
        tau1, tau3, e_u, e_psi, saturated = limit(tau1, tau3, e_u, e_psi, tau1_max, tau3_max)
        du, dv, dr = kinetics(u, v, r, tau1, tau3, vessel)
        return tau1, tau3, e_u, e_psi, u_d, v_d, psi_d, du, dv, dr, saturated

    return _jit.part(drive, key=config.key, inline=True)


def _make_validators(config: KernelConfig):
    """The argument checks of the kernel entry points of ``config``: ``(run, deriv)``.

    The parts index their arrays without bounds checks (a checked index costs a branch in
    the hot loop, and numba's setitem checks are off). These two functions, called once per
    entry-point call before any loop, check every size an index can reach, so that no
    argument passed from Python can make a kernel read or write out of bounds: they raise
    :class:`~usvhunt.errors.ConfigError` naming the argument. Values (finiteness, ranges)
    are the business of :mod:`usvhunt.simulation`, which checks them before calling.
    """
    n_par = MIN_INVADER_PARAMS[config.invader_model]
    kalman = config.sensing == "kalman"

    def run(
        hunters, invader, vessel, slots, law, gains, ipar, dist, inputs, env, estimate, noise,
        step0, n_steps, dt, rec0, record_every, rec_end, observe_first, tol,
        rec_hunters, rec_invader, rec_signals, stats, status,
    ):  # fmt: skip
        b, n = hunters.shape[0], hunters.shape[1]
        if hunters.shape[2] != N_STATE:
            raise ConfigError("kernel: hunters must have shape (B, N, 8)")
        if invader.shape[0] != b or invader.shape[1] != N_STATE:
            raise ConfigError("kernel: invader must have shape (B, 8)")
        if vessel.shape[0] != b or vessel.shape[1] != N_VESSEL:
            raise ConfigError("kernel: vessel must have shape (B, 6)")
        if slots.shape[0] != b or slots.shape[1] != n or slots.shape[2] != 2:
            raise ConfigError("kernel: slots must have shape (B, N, 2)")
        if law.shape[0] != b or law.shape[1] != 2:
            raise ConfigError("kernel: law must have shape (B, 2)")
        if gains.shape[0] != b or gains.shape[1] != N_GAINS:
            raise ConfigError("kernel: gains must have shape (B, 9)")
        if ipar.shape[0] != b or ipar.shape[1] < n_par:
            raise ConfigError("kernel: invader_par is shorter than the invader model's row")
        if dist.shape[0] != b or dist.shape[1] != n or dist.shape[2] != 4 or dist.shape[4] != 3:
            raise ConfigError("kernel: disturbance must have shape (B, N, 4, M, 3)")
        if inputs.shape[0] != b or inputs.shape[1] != n or inputs.shape[2] != N_INPUTS:
            raise ConfigError("kernel: inputs must have shape (B, N, 2)")
        if env.shape[0] != b or env.shape[1] != N_ENV:
            raise ConfigError("kernel: env must have shape (B, 13)")
        if estimate.shape[0] != b or estimate.shape[1] != N_ESTIMATE:
            raise ConfigError("kernel: estimate must have shape (B, 11)")
        if noise.shape[0] != b or noise.shape[2] != 2:
            raise ConfigError("kernel: noise must have shape (B, K, 2)")
        if tol.shape[0] != N_TOL:
            raise ConfigError("kernel: tol must have shape (3,)")
        if stats.shape[0] != b or stats.shape[1] != N_STATS:
            raise ConfigError("kernel: stats must have shape (B, 5)")
        if status.shape[0] != b or status.shape[1] != N_STATUS:
            raise ConfigError("kernel: status must have shape (B, 6)")
        if step0 < 0 or n_steps < 0 or n_steps > MAX_STEP - step0:
            raise ConfigError("kernel: step0 and n_steps must be >= 0, step0 + n_steps <= 2**62")
        if not (dt > 0.0 and math.isfinite(dt)):
            raise ConfigError("kernel: dt must be finite and > 0")
        if record_every < 1:
            raise ConfigError("kernel: record_every must be >= 1")
        if rec0 > step0 or rec_end < step0 + n_steps or rec_end > MAX_STEP:
            raise ConfigError("kernel: the record span must hold the steps of the call")
        n_rec = rec_hunters.shape[0]
        span = rec_end - rec0
        rows = span // record_every + 1 + (1 if span % record_every != 0 else 0)
        if n_rec != 0 and n_rec != rows:
            raise ConfigError("kernel: rec_hunters must have one row per recorded step or none")
        if rec_invader.shape[0] != n_rec or rec_signals.shape[0] != n_rec:
            raise ConfigError("kernel: the record arrays must have the same number of rows")
        if n_rec > 0 and (
            rec_hunters.shape[1] != b or rec_hunters.shape[2] != n
            or rec_hunters.shape[3] != N_STATE
        ):  # fmt: skip
            raise ConfigError("kernel: rec_hunters must have shape (R, B, N, 8)")
        if n_rec > 0 and (rec_invader.shape[1] != b or rec_invader.shape[2] != N_INVADER_RECORD):
            raise ConfigError("kernel: rec_invader must have shape (R, B, 5)")
        if n_rec > 0 and (
            rec_signals.shape[1] != b or rec_signals.shape[2] != n
            or rec_signals.shape[3] != N_SIGNALS
        ):  # fmt: skip
            raise ConfigError("kernel: rec_signals must have shape (R, B, N, 7)")
        if kalman:
            last = step0 + n_steps
            for k in range(b):
                every = env[k, SENSE]
                if not (every >= 1.0 and every <= MAX_STEP):
                    raise ConfigError("kernel: env sense_every must be in [1, 2**62]")
                if noise.shape[1] <= last // int(every):
                    raise ConfigError("kernel: noise has fewer fixes than the steps need")

    def deriv(
        t, hs, p, vessel, slots, law, gains, ipar, dist, inputs, env, est, dhs, dp, sig, iout, vg
    ):
        n = hs.shape[0]
        if hs.shape[1] != N_STATE or p.shape[0] != N_STATE:
            raise ConfigError("deriv: hs must have shape (N, 8) and p shape (8,)")
        if (
            vessel.shape[0] != N_VESSEL or slots.shape[0] != n or slots.shape[1] != 2
            or law.shape[0] != 2 or gains.shape[0] != N_GAINS or ipar.shape[0] < n_par
            or dist.shape[0] != n or dist.shape[1] != 4 or dist.shape[3] != 3
            or inputs.shape[0] != n or inputs.shape[1] != N_INPUTS or env.shape[0] != N_ENV
            or est.shape[0] != N_ESTIMATE
        ):  # fmt: skip
            raise ConfigError("deriv: an input array does not match the layout in engine.py")
        if (
            dhs.shape[0] != n or dhs.shape[1] != N_STATE or dp.shape[0] != N_STATE
            or sig.shape[0] != n or sig.shape[1] != N_SIGNALS
            or iout.shape[0] != N_INVADER_SIGNALS or vg.shape[0] != n or vg.shape[1] != 4
        ):  # fmt: skip
            raise ConfigError("deriv: an output buffer does not match the layout in engine.py")

    key = "validate-" + config.key
    return _jit.part(run, key=key), _jit.part(deriv, key=key)


@cache
def build_kernel(config: KernelConfig = KernelConfig()) -> Kernel:
    """Compose and compile the closed loop for ``config`` (memoised per configuration)."""
    key = config.key
    invader_rates = _INVADERS[config.invader_model]
    current = _CURRENTS[config.current]
    varying = config.current != "none"
    believe, fix = _SENSING[config.sensing]
    hunter = _jit.part(_make_hunter(config), key=key, inline=True)

    def deriv(
        t, hs, p, vessel, slots, law, gains, ipar, dist, inputs, env, est,
        dhs, dp, sig, iout, vg,
    ):  # fmt: skip
        """Rates of one scenario; returns whether any hunter's input is saturated."""
        invader_rates(t, p, hs, ipar, vessel, dp, iout)
        cx, cy, cax, cay = current(t, env)
        dp[0] += cx
        dp[1] += cy
        iout[0] += cx
        iout[1] += cy
        if varying:  # build-time constant: no current, no rate to add
            iout[2] += cax
            iout[3] += cay
        inv = believe(t, p, iout, est)
        for i in range(hs.shape[0]):
            # The one cos ψ, sin ψ of each hunter per evaluation, shared by every part.
            s, c = sincos(hs[i, 2])
            vg[i, 0] = hs[i, 3] * c - hs[i, 4] * s + cx
            vg[i, 1] = hs[i, 3] * s + hs[i, 4] * c + cy
            vg[i, 2] = c
            vg[i, 3] = s
        saturated = False
        for i in range(hs.shape[0]):
            if hunter(
                t, i, hs, vg, cx, cy, cax, cay, inv, p, slots, law, gains, vessel, dist, inputs,
                env, dhs, sig,
            ):  # fmt: skip
                saturated = True
        return saturated

    rates = _jit.part(deriv, key=key, inline=True)
    check_run, check_deriv = _make_validators(config)

    def deriv_entry(
        t, hs, p, vessel, slots, law, gains, ipar, dist, inputs, env, est,
        dhs, dp, sig, iout, vg,
    ):  # fmt: skip
        # The entry point for Python callers (solve_ivp): the parts index the arrays
        # without bounds checks, so their sizes are checked here, once per call.
        check_deriv(
            t, hs, p, vessel, slots, law, gains, ipar, dist, inputs, env, est, dhs, dp, sig,
            iout, vg,
        )  # fmt: skip
        return rates(
            t, hs, p, vessel, slots, law, gains, ipar, dist, inputs, env, est, dhs, dp, sig,
            iout, vg,
        )  # fmt: skip

    deriv_entry.__doc__ = deriv.__doc__
    deriv = _jit.kernel(deriv_entry, key=key)

    def run_one(
        b, hunters, invader, vessel, slots, law, gains, ipar, dist, inputs, env, estimate,
        noise, step0, n_steps, dt, rec0, record_every, rec_end, observe_first, tol,
        rec_hunters, rec_invader, rec_signals, stats, status,
    ):  # fmt: skip
        if status[b, 0] != OK:
            return  # failed in an earlier call: the run stopped there, as in one call
        # Every array below is borrowed (no reference count, see _jit.borrow): the parts
        # are separate functions, and counting references at each call cost half the time.
        borrow = _jit.borrow
        hs, p, est = borrow(hunters[b]), borrow(invader[b]), borrow(estimate[b])
        vb, sb, lb, gb = borrow(vessel[b]), borrow(slots[b]), borrow(law[b]), borrow(gains[b])
        ib, db, ub, eb = borrow(ipar[b]), borrow(dist[b]), borrow(inputs[b]), borrow(env[b])
        nb, stats_b, status_b = borrow(noise[b]), borrow(stats[b]), borrow(status[b])
        rec_h, rec_i, rec_s = borrow(rec_hunters), borrow(rec_invader), borrow(rec_signals)
        n = hs.shape[0]
        # Scratch owned here, borrowed below, kept alive by the use after the loop.
        own = (
            np.empty((4, n, N_STATE)), np.empty((4, p.shape[0])), np.empty((n, N_STATE)),
            np.empty(p.shape[0]), np.empty((n, N_SIGNALS)), np.empty(len(INVADER_SIGNALS)),
            np.empty((n, 4)),
        )  # fmt: skip
        ks, qs, h_tmp = borrow(own[0]), borrow(own[1]), borrow(own[2])
        p_tmp, sig, iout, vg = borrow(own[3]), borrow(own[4]), borrow(own[5]), borrow(own[6])
        n_rec = rec_hunters.shape[0]
        half = 0.5 * dt
        for s in range(n_steps + 1):
            step = step0 + s
            t = step * dt
            fix(step, t, p, est, nb, eb)
            # The four RK4 stages share one call site of the right-hand side, which is
            # inlined there (once: compile time stays small).
            for stage in range(4):
                c = 0.0 if stage == 0 else (half if stage < 3 else dt)
                if stage > 0:
                    _axpy(h_tmp, hs, c, ks[stage - 1])
                    _axpy1(p_tmp, p, c, qs[stage - 1])
                saturated = rates(
                    t + c, hs if stage == 0 else h_tmp, p if stage == 0 else p_tmp,
                    vb, sb, lb, gb, ib, db, ub, eb, est, ks[stage], qs[stage], sig, iout, vg,
                )  # fmt: skip
                if stage == 0:
                    # A call that continues a run starts at the step point its
                    # predecessor ended on, and observed: each point counts once.
                    if s > 0 or observe_first != 0:
                        _observe(step, hs, sig, saturated, tol, stats_b, status_b)
                    r = _record_row(step, rec0, record_every, rec_end, n_rec)
                    if r >= 0:
                        _record(r, b, hs, p, iout, sig, rec_h, rec_i, rec_s)
                    if s == n_steps:
                        break
            if s == n_steps:
                break
            _path(dt / 6.0, ks, stats_b)
            _rk4_combine(hs, dt / 6.0, ks)
            _rk4_combine1(p, dt / 6.0, qs)
            code, vehicle = _check(hs, p, ks, qs)
            if code != OK:
                status_b[0] = code
                status_b[1] = step + 1
                status_b[2] = vehicle
                break
        _jit.keep_alive(own)

    run_one = _jit.part(run_one, key=key)

    run_serial, run_parallel = _batch_loops(run_one, _one_per_scenario, check_run, key)
    lanes = _build_lanes(config, check_run) if lanes_supported(config) else (None, None)
    return Kernel(
        config=config,
        deriv=deriv,
        run_serial=run_serial,
        run_parallel=run_parallel,
        run_lanes_serial=lanes[0],
        run_lanes_parallel=lanes[1],
    )


def lanes_supported(config: KernelConfig) -> bool:
    """Whether ``config`` has a lane kernel (hunters vectorised across scenarios).

    The parts that look at other hunters or at per-hunter tables (the safety filter,
    disturbances, the evasive invader, the Kalman filter, external inputs) run in the
    per-scenario kernel only; so do kinematic hunters.
    """
    return (
        config.hunter_model == "dynamic"
        and config.control == "law"
        and config.invader_model in ("harmonic", "sampled")
        and config.disturbance == "none"
        and config.safety == "none"
        and config.sensing == "truth"
    )


#: Scenarios per block of the lane kernel: a block's working set (≈ 2 kB per scenario
#: with 3 hunters) stays in the L2 cache, and blocks are what threads share out.
LANES = 64


def _build_lanes(config: KernelConfig, check):
    """The lane kernels of ``config``: same signature and results as ``run_serial``.

    Scenarios are taken in blocks of :data:`LANES`; a block's hunters are copied into
    structure-of-arrays work arrays (component, hunter, lane), so that the inner loop of
    every right-hand-side evaluation runs over the block's scenarios with unit stride and
    LLVM vectorises it (the polynomial sin/cos/atan2 of :mod:`usvhunt.trig` make that
    possible). The RK4 arithmetic and the per-step metrics (``_observe_lanes``,
    ``_path_lanes``, and ``_screen_lanes`` before the exact ``_check``) run across lanes
    likewise. The invader (once per scenario and evaluation), the recording and the
    settling bookkeeping are the per-scenario kernel's parts, on rows of the block.
    Operations and their order are those of ``run_serial``, with no fast-math, so the
    results are the same to the bit (``tests/test_lanes.py``).
    """
    key = "lanes-" + config.key
    invader_rates = _INVADERS[config.invader_model]
    current = _CURRENTS[config.current]
    varying = config.current != "none"
    believe = _SENSING[config.sensing][0]
    drive = _make_drive(config)

    def lane_deriv(t, b0, xs, ps, vs, ss, ws, gs, es, ipar, vessel, env, est, ks, qs, sg, io):
        """Rates of the block's hunters ``xs`` (8, N, L) and invaders ``ps`` (L, n_p)."""
        n, n_lanes = xs.shape[1], xs.shape[2]
        # The invader once per scenario, into the believed-invader rows of ``ws``.
        for lane in range(n_lanes):
            b = b0 + lane
            invader_rates(t, ps[lane], xs, ipar[b], vessel[b], qs[lane], io[lane])
            cx, cy, cax, cay = current(t, env[b])
            qs[lane, 0] += cx
            qs[lane, 1] += cy
            io[lane, 0] += cx
            io[lane, 1] += cy
            if varying:  # build-time constant, as in ``deriv``
                io[lane, 2] += cax
                io[lane, 3] += cay
            inv = believe(t, ps[lane], io[lane], est[b])
            for j in range(6):
                ws[2 + j, lane] = inv[j]
            ws[8, lane] = cx
            ws[9, lane] = cy
            ws[10, lane] = cax
            ws[11, lane] = cay
        for i in range(n):
            for lane in range(n_lanes):  # the vectorised loop
                x, y, psi = xs[0, i, lane], xs[1, i, lane], xs[2, i, lane]
                u, v, r = xs[3, i, lane], xs[4, i, lane], xs[5, i, lane]
                cx, cy, cax, cay = ws[8, lane], ws[9, lane], ws[10, lane], ws[11, lane]
                sn, cs = sincos(psi)
                vgx = u * cs - v * sn + cx
                vgy = u * sn + v * cs + cy
                k, omega = ws[0, lane], ws[1, lane]
                vdx, vdy, adx, ady, e_l, e_a, _ = desired_velocity(
                    ws[2, lane], ws[3, lane], ws[4, lane], ws[5, lane], ws[6, lane],
                    ws[7, lane], x, y, vgx, vgy, ss[0, i, lane], ss[1, i, lane] + omega * t,
                    omega, k,
                )  # fmt: skip
                gains = (
                    gs[0, lane], gs[1, lane], gs[2, lane], gs[3, lane], gs[4, lane],
                    gs[5, lane], gs[6, lane], gs[7, lane], gs[8, lane],
                )  # fmt: skip
                hull = (
                    vs[0, lane], vs[1, lane], vs[2, lane], vs[3, lane], vs[4, lane],
                    vs[5, lane],
                )  # fmt: skip
                tau1, tau3, e_u, e_psi, u_d, v_d, psi_d, du, dv, dr, saturated = drive(
                    psi, cs, sn, u, v, r, xs[6, i, lane], xs[7, i, lane], vdx, vdy, adx, ady,
                    cx, cy, cax, cay, gains, hull, 0, i, es[0, lane], es[1, lane],
                )  # fmt: skip
                ks[0, i, lane] = vgx
                ks[1, i, lane] = vgy
                ks[2, i, lane] = r
                ks[3, i, lane] = du
                ks[4, i, lane] = dv
                ks[5, i, lane] = dr
                ks[6, i, lane] = e_u
                ks[7, i, lane] = e_psi
                sg[0, i, lane] = e_l
                sg[1, i, lane] = e_a
                sg[2, i, lane] = u_d
                sg[3, i, lane] = v_d
                sg[4, i, lane] = psi_d
                sg[5, i, lane] = tau1
                sg[6, i, lane] = tau3
                sg[7, i, lane] = 1.0 if saturated else 0.0

    lane_deriv = _jit.part(lane_deriv, key=key)

    def run_block(
        blk, hunters, invader, vessel, slots, law, gains, ipar, dist, inputs, env, estimate,
        noise, step0, n_steps, dt, rec0, record_every, rec_end, observe_first, tol,
        rec_hunters, rec_invader, rec_signals, stats, status,
    ):  # fmt: skip
        borrow = _jit.borrow
        b0 = blk * LANES
        n_lanes = min(LANES, hunters.shape[0] - b0)
        alive = 0
        for lane in range(n_lanes):
            if status[b0 + lane, 0] == OK:
                alive += 1
        if alive == 0:
            return  # every scenario of the block failed in an earlier call
        n, n_p = hunters.shape[1], invader.shape[1]
        own = (
            np.empty((N_STATE, n, n_lanes)), np.empty((N_STATE, n, n_lanes)),
            np.empty((4, N_STATE, n, n_lanes)), np.empty((N_SIGNALS + 1, n, n_lanes)),
            np.empty((n_lanes, n_p)), np.empty((n_lanes, n_p)), np.empty((4, n_lanes, n_p)),
            np.empty((n_lanes, len(INVADER_SIGNALS))), np.empty((6, n_lanes)),
            np.empty((2, n, n_lanes)), np.empty((12, n_lanes)), np.empty((9, n_lanes)),
            np.empty((2, n_lanes)), np.empty((n, N_STATE)), np.empty((n, N_SIGNALS)),
            np.empty((5, n_lanes)), np.ones(n_lanes, dtype=np.bool_),
        )  # fmt: skip
        xs, xt, ks, sg = borrow(own[0]), borrow(own[1]), borrow(own[2]), borrow(own[3])
        ps, pt, qs, io = borrow(own[4]), borrow(own[5]), borrow(own[6]), borrow(own[7])
        vs, ss, ws, gs = borrow(own[8]), borrow(own[9]), borrow(own[10]), borrow(own[11])
        es, hrow, srow, acc = borrow(own[12]), borrow(own[13]), borrow(own[14]), borrow(own[15])
        active = borrow(own[16])
        hun, inv_in, st, stt = borrow(hunters), borrow(invader), borrow(stats), borrow(status)
        vb, ib, eb, xb = borrow(vessel), borrow(ipar), borrow(env), borrow(estimate)
        rec_h, rec_i, rec_s = borrow(rec_hunters), borrow(rec_invader), borrow(rec_signals)
        # Structure of arrays: component, hunter, lane.
        for lane in range(n_lanes):
            b = b0 + lane
            for i in range(n):
                for c in range(N_STATE):
                    xs[c, i, lane] = hun[b, i, c]
                ss[0, i, lane] = slots[b, i, 0]
                ss[1, i, lane] = slots[b, i, 1]
            for c in range(n_p):
                ps[lane, c] = inv_in[b, c]
            for c in range(6):
                vs[c, lane] = vb[b, c]
            for c in range(9):
                gs[c, lane] = gains[b, c]
            ws[0, lane] = law[b, 0]
            ws[1, lane] = law[b, 1]
            es[0, lane] = eb[b, LIMITS]
            es[1, lane] = eb[b, LIMITS + 1]
        for lane in range(n_lanes):
            active[lane] = stt[b0 + lane, 0] == OK
        n_rec = rec_hunters.shape[0]
        half = 0.5 * dt
        sixth = dt / 6.0
        for s in range(n_steps + 1):
            step = step0 + s
            t = step * dt
            lane_deriv(t, b0, xs, ps, vs, ss, ws, gs, es, ib, vb, eb, xb, ks[0], qs[0], sg, io)
            if s > 0 or observe_first != 0:
                _observe_lanes(step, xs, sg, tol, st, stt, b0, active, acc)
            r = _record_row(step, rec0, record_every, rec_end, n_rec)
            for lane in range(n_lanes):
                if r >= 0 and active[lane]:
                    _gather(xs, sg, lane, hrow, srow)
                    _record(r, b0 + lane, hrow, ps[lane], io[lane], srow, rec_h, rec_i, rec_s)
            if s == n_steps:
                break
            for stage in range(1, 4):
                c = half if stage < 3 else dt
                _axpy_lanes(xt, xs, c, ks[stage - 1])
                _axpy(pt, ps, c, qs[stage - 1])
                lane_deriv(
                    t + c, b0, xt, pt, vs, ss, ws, gs, es, ib, vb, eb, xb, ks[stage],
                    qs[stage], sg, io,
                )  # fmt: skip
            _path_lanes(sixth, ks, st, b0, active, acc[0])
            _rk4_combine_lanes(xs, sixth, ks, active)
            for lane in range(n_lanes):
                if active[lane]:
                    for c in range(n_p):
                        ps[lane, c] += _increment(
                            sixth, qs[0, lane, c], qs[1, lane, c], qs[2, lane, c], qs[3, lane, c]
                        )
            _screen_lanes(xs, ps, ks, qs, acc[1])
            for lane in range(n_lanes):
                if not active[lane] or acc[1, lane] == 0.0:
                    continue
                code, vehicle = _check_lane(xs, ps, ks, qs, lane)
                if code != OK:
                    stt[b0 + lane, 0] = code
                    stt[b0 + lane, 1] = step + 1
                    stt[b0 + lane, 2] = vehicle
                    active[lane] = False
                    alive -= 1
            if alive == 0:
                break
        for lane in range(n_lanes):
            b = b0 + lane
            for i in range(n):
                for c in range(N_STATE):
                    hun[b, i, c] = xs[c, i, lane]
            for c in range(n_p):
                inv_in[b, c] = ps[lane, c]
        _jit.keep_alive(own)

    run_block = _jit.part(run_block, key=key)

    return _batch_loops(run_block, _blocks, check, key)


def _batch_loops(body, units, check, key: str):
    """Compile the serial and the ``prange`` batch loops around ``body``.

    ``body(u, hunters, …, status)`` integrates work unit u (a scenario, or a block of
    lanes) of the batch; ``units(B)`` is the number of units of a batch of B scenarios;
    ``check`` (from :func:`_make_validators`) checks the arguments first.
    Returns ``(serial, parallel)``, both with the signature of ``run_serial``.
    """

    def serial(
        hunters, invader, vessel, slots, law, gains, ipar, dist, inputs, env, estimate, noise,
        step0, n_steps, dt, rec0, record_every, rec_end, observe_first, tol,
        rec_hunters, rec_invader, rec_signals, stats, status,
    ):  # fmt: skip
        check(
            hunters, invader, vessel, slots, law, gains, ipar, dist, inputs, env, estimate,
            noise, step0, n_steps, dt, rec0, record_every, rec_end, observe_first, tol,
            rec_hunters, rec_invader, rec_signals, stats, status,
        )  # fmt: skip
        for u in range(units(hunters.shape[0])):
            body(
                u, hunters, invader, vessel, slots, law, gains, ipar, dist, inputs, env,
                estimate, noise, step0, n_steps, dt, rec0, record_every, rec_end,
                observe_first, tol, rec_hunters, rec_invader, rec_signals, stats, status,
            )  # fmt: skip

    def parallel(
        hunters, invader, vessel, slots, law, gains, ipar, dist, inputs, env, estimate, noise,
        step0, n_steps, dt, rec0, record_every, rec_end, observe_first, tol,
        rec_hunters, rec_invader, rec_signals, stats, status,
    ):  # fmt: skip
        check(
            hunters, invader, vessel, slots, law, gains, ipar, dist, inputs, env, estimate,
            noise, step0, n_steps, dt, rec0, record_every, rec_end, observe_first, tol,
            rec_hunters, rec_invader, rec_signals, stats, status,
        )  # fmt: skip
        for u in numba.prange(units(hunters.shape[0])):
            body(
                u, hunters, invader, vessel, slots, law, gains, ipar, dist, inputs, env,
                estimate, noise, step0, n_steps, dt, rec0, record_every, rec_end,
                observe_first, tol, rec_hunters, rec_invader, rec_signals, stats, status,
            )  # fmt: skip

    return _jit.kernel(serial, key=key), _jit.kernel(parallel, key=key, parallel=True)


@_jit.part(inline=True)
def _one_per_scenario(batch):
    """Work units of the per-scenario kernel: one per scenario."""
    return batch


@_jit.part(inline=True)
def _blocks(batch):
    """Work units of the lane kernel: blocks of LANES scenarios, the last one partial."""
    return (batch + LANES - 1) // LANES


@_jit.part(inline=True)
def _gather(xs, sg, lane, hrow, srow):
    """Copy one lane's hunters into rows: ``hrow`` (N, 8) states, ``srow`` (N, 7) signals."""
    for i in range(xs.shape[1]):
        for c in range(N_STATE):
            hrow[i, c] = xs[c, i, lane]
        for c in range(N_SIGNALS):
            srow[i, c] = sg[c, i, lane]


@_jit.part(inline=True)
def _axpy_lanes(out, x, a, y):
    """Out = x + a·y for (8, N, L) arrays; the inner loop over lanes is vectorised."""
    for c in range(out.shape[0]):
        for i in range(out.shape[1]):
            for lane in range(out.shape[2]):
                out[c, i, lane] = x[c, i, lane] + a * y[c, i, lane]


@_jit.part(inline=True)
def _rk4_combine_lanes(x, sixth, ks, active):
    """Add (dt/6)(k1 + 2k2 + 2k3 + k4) to the lanes of x (8, N, L) that are still active."""
    for c in range(x.shape[0]):
        for i in range(x.shape[1]):
            for lane in range(x.shape[2]):
                step = _increment(
                    sixth, ks[0, c, i, lane], ks[1, c, i, lane], ks[2, c, i, lane],
                    ks[3, c, i, lane],
                )  # fmt: skip
                x[c, i, lane] = x[c, i, lane] + step if active[lane] else x[c, i, lane]


@_jit.part(inline=True)
def _axpy(out, x, a, y):
    """Out = x + a·y for (N, 8) arrays, without temporaries."""
    for i in range(out.shape[0]):
        for j in range(out.shape[1]):
            out[i, j] = x[i, j] + a * y[i, j]


@_jit.part(inline=True)
def _axpy1(out, x, a, y):
    """Out = x + a·y for 1-D arrays, without temporaries."""
    for j in range(out.shape[0]):
        out[j] = x[j] + a * y[j]


@_jit.part(inline=True)
def _increment(sixth, k1, k2, k3, k4):
    """The RK4 increment (dt/6)(k1 + 2k2 + 2k3 + k4) of one component."""
    return sixth * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


@_jit.part(inline=True)
def _rk4_combine(x, sixth, ks):
    """Add (dt/6)(k1 + 2k2 + 2k3 + k4) to the (N, 8) x in place; ``ks`` is (4, N, 8)."""
    for i in range(x.shape[0]):
        for j in range(x.shape[1]):
            x[i, j] += _increment(sixth, ks[0, i, j], ks[1, i, j], ks[2, i, j], ks[3, i, j])


@_jit.part(inline=True)
def _rk4_combine1(x, sixth, ks):
    """Add (dt/6)(k1 + 2k2 + 2k3 + k4) to the 1-D x in place; ``ks`` is (4, n)."""
    for j in range(x.shape[0]):
        x[j] += _increment(sixth, ks[0, j], ks[1, j], ks[2, j], ks[3, j])


@_jit.part(inline=True)
def _record(r, b, hs, p, iout, sig, rec_hunters, rec_invader, rec_signals):
    """Copy one sample into the record arrays (explicit loops: no shape-checked setitem)."""
    for i in range(hs.shape[0]):
        for j in range(hs.shape[1]):
            rec_hunters[r, b, i, j] = hs[i, j]
        for j in range(sig.shape[1]):
            rec_signals[r, b, i, j] = sig[i, j]
    rec_invader[r, b, 0] = p[0]
    rec_invader[r, b, 1] = p[1]
    # ψ of a prescribed invader that follows its course is NaN until here (invader.py):
    # its atan2 would otherwise be taken at every evaluation, only to be recorded.
    psi = iout[4]
    rec_invader[r, b, 2] = atan2(iout[6], iout[5]) if math.isnan(psi) else psi
    rec_invader[r, b, 3] = iout[0]
    rec_invader[r, b, 4] = iout[1]


@_jit.part(inline=True)
def _path(sixth, ks, stats):
    """Add this RK4 step's displacement of every hunter to the total path length [m]."""
    total = 0.0
    for i in range(ks.shape[1]):
        dx = _increment(sixth, ks[0, i, 0], ks[1, i, 0], ks[2, i, 0], ks[3, i, 0])
        dy = _increment(sixth, ks[0, i, 1], ks[1, i, 1], ks[2, i, 1], ks[3, i, 1])
        total += math.sqrt(dx * dx + dy * dy)
    stats[3] += total


@_jit.part(inline=True)
def _path_lanes(sixth, ks, stats, b0, active, acc):
    """:func:`_path` for the lanes of a block (``ks`` (4, 8, N, L), ``acc`` (L,) scratch)."""
    for lane in range(ks.shape[3]):
        acc[lane] = 0.0
    for i in range(ks.shape[2]):
        for lane in range(ks.shape[3]):
            dx = _increment(sixth, ks[0, 0, i, lane], ks[1, 0, i, lane], ks[2, 0, i, lane],
                            ks[3, 0, i, lane])  # fmt: skip
            dy = _increment(sixth, ks[0, 1, i, lane], ks[1, 1, i, lane], ks[2, 1, i, lane],
                            ks[3, 1, i, lane])  # fmt: skip
            acc[lane] += math.sqrt(dx * dx + dy * dy)
    for lane in range(ks.shape[3]):
        if active[lane]:
            stats[b0 + lane, 3] += acc[lane]


@_jit.part(inline=True)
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
    _settle(step, settled, saturated, tol, stats, status)


@_jit.part(inline=True)
def _settle(step, settled, saturated, tol, stats, status):
    """The settling and capture bookkeeping of :func:`_observe` for one scenario."""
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


@_jit.part(inline=True)
def _observe_lanes(step, xs, sg, tol, stats, status, b0, active, acc):
    """:func:`_observe` for the lanes of a block, the same operations in the same order.

    ``xs`` (8, N, L) states, ``sg`` (8, N, L) signals and saturation flags, ``acc``
    (5, L) scratch; the accumulations run across lanes (vectorised), the settling
    bookkeeping per active lane.
    """
    n, n_lanes = xs.shape[1], xs.shape[2]
    for lane in range(n_lanes):
        acc[0, lane] = stats[b0 + lane, 0] * stats[b0 + lane, 0]
        acc[1, lane] = stats[b0 + lane, 1]
        acc[2, lane] = stats[b0 + lane, 2]
        acc[3, lane] = 1.0
        acc[4, lane] = 0.0
    for i in range(n):
        for j in range(i + 1, n):
            for lane in range(n_lanes):
                dx = xs[0, i, lane] - xs[0, j, lane]
                dy = xs[1, i, lane] - xs[1, j, lane]
                acc[0, lane] = min(acc[0, lane], dx * dx + dy * dy)
    for i in range(n):
        for lane in range(n_lanes):
            acc[1, lane] = max(acc[1, lane], abs(sg[5, i, lane]))
            acc[2, lane] = max(acc[2, lane], abs(sg[6, i, lane]))
            ok = abs(sg[0, i, lane]) < tol[0] and abs(sg[1, i, lane]) < tol[1]
            acc[3, lane] = acc[3, lane] if ok else 0.0
            acc[4, lane] = 1.0 if sg[N_SIGNALS, i, lane] != 0.0 else acc[4, lane]
    for lane in range(n_lanes):
        if active[lane]:
            b = b0 + lane
            stats[b, 0] = math.sqrt(acc[0, lane])
            stats[b, 1] = acc[1, lane]
            stats[b, 2] = acc[2, lane]
            _settle(step, acc[3, lane] != 0.0, acc[4, lane] != 0.0, tol, stats[b], status[b])


@_jit.part(inline=True)
def _record_row(step, rec0, record_every, rec_end, n_rec):
    """The record row of step point ``step``, or −1 for a point that is not recorded.

    Rows are every ``record_every``-th step from ``rec0`` and the last step ``rec_end``
    (:func:`usvhunt.simulation.record_steps`), in absolute steps, so a run advanced in
    several calls records the same samples as one call. The entry point checks that
    ``rec0`` ≤ ``step`` ≤ ``rec_end`` and the number of rows.
    """
    if n_rec == 0:
        return -1
    rel = step - rec0
    if rel % record_every == 0:
        return rel // record_every
    return n_rec - 1 if step == rec_end else -1


@_jit.part(inline=True)
def _runaway(x, y, u, v, r, vx, vy):
    """Whether a vehicle is beyond POSITION_BOUND or faster than DIVERGENCE_BOUND."""
    return (
        max(abs(x), abs(y)) > POSITION_BOUND
        or max(abs(u), abs(v), abs(r), abs(vx), abs(vy)) > DIVERGENCE_BOUND
    )


@_jit.part(inline=True)
def _screen_lanes(xs, ps, ks, qs, flags):
    """Flag the lanes (``flags`` (L,), 1.0) in which :func:`_check_lane` could find a failure.

    A cheap test across lanes (vectorised): any non-finite or runaway state (hunter or
    invader; ``ks``/``qs`` hold the step's RK4 stages, the first of which is the velocity
    at the step's start) or a hunter within MIN_RANGE of the invader; the flagged lanes
    then get the exact check.
    """
    n, n_lanes = xs.shape[1], xs.shape[2]
    for lane in range(n_lanes):
        sound = _sound(
            ps[lane, 0], ps[lane, 1], ps[lane, 2], ps[lane, 3], ps[lane, 4], ps[lane, 5],
            ps[lane, 6], ps[lane, 7], qs[0, lane, 0], qs[0, lane, 1],
        )  # fmt: skip
        flags[lane] = 0.0 if sound else 1.0
    for i in range(n):
        for lane in range(n_lanes):
            # Sums, not maxima: a NaN or inf anywhere makes its sum fail the test, and a
            # sum within the bound has every term within it (a lane flagged by a sum over
            # the bound with every term inside is cleared by the exact check).
            far = abs(xs[0, i, lane]) + abs(xs[1, i, lane])
            fast = (
                abs(xs[3, i, lane]) + abs(xs[4, i, lane]) + abs(xs[5, i, lane])
                + abs(ks[0, 0, i, lane]) + abs(ks[0, 1, i, lane])
            )  # fmt: skip
            rest = abs(xs[2, i, lane]) + abs(xs[6, i, lane]) + abs(xs[7, i, lane])
            dx = ps[lane, 0] - xs[0, i, lane]
            dy = ps[lane, 1] - xs[1, i, lane]
            sound = (
                (far <= POSITION_BOUND) & (fast <= DIVERGENCE_BOUND) & (rest < math.inf)
                & (dx * dx + dy * dy >= MIN_RANGE * MIN_RANGE)
            )  # fmt: skip
            flags[lane] = flags[lane] if sound else 1.0


@_jit.part(inline=True)
def _sound(x, y, psi, u, v, r, z_u, z_psi, vx, vy):
    """Whether a vehicle is finite and within the bounds (NaN compares false: not sound).

    Branch-free (``&``), the common case of :func:`_check` in a few vector compares.
    """
    inside = (abs(x) <= POSITION_BOUND) & (abs(y) <= POSITION_BOUND)
    slow = (abs(u) <= DIVERGENCE_BOUND) & (abs(v) <= DIVERGENCE_BOUND)
    slow = slow & (abs(r) <= DIVERGENCE_BOUND) & (abs(vx) <= DIVERGENCE_BOUND)
    slow = slow & (abs(vy) <= DIVERGENCE_BOUND)
    finite = (abs(psi) < math.inf) & (abs(z_u) < math.inf) & (abs(z_psi) < math.inf)
    return inside & slow & finite


@_jit.part(inline=True)
def _check(hs, p, ks, qs):
    """:func:`_check_exact` after a step, with a fast path for the common sound state."""
    ok = _sound(p[0], p[1], p[2], p[3], p[4], p[5], p[6], p[7], qs[0, 0], qs[0, 1])
    for i in range(hs.shape[0]):
        ok = ok & _sound(
            hs[i, 0], hs[i, 1], hs[i, 2], hs[i, 3], hs[i, 4], hs[i, 5], hs[i, 6], hs[i, 7],
            ks[0, i, 0], ks[0, i, 1],
        )  # fmt: skip
        dx = p[0] - hs[i, 0]
        dy = p[1] - hs[i, 1]
        ok = ok & (dx * dx + dy * dy >= MIN_RANGE * MIN_RANGE)
    if ok:
        return OK, 0
    return _check_exact(hs, p, ks, qs)


@_jit.part
def _check_exact(hs, p, ks, qs):
    """(code, vehicle) after a step: the divergence screen of one scenario.

    ``hs`` (N, 8) and ``p`` (8,) are the states after the step; ``ks`` (4, N, 8) and
    ``qs`` (4, 8) the step's RK4 stages, the first of which holds every vehicle's
    ground velocity at the step's start (for a kinematic hunter its only velocity).
    In this order, so that the vehicle named is the one that ran away first:

    1. the invader beyond POSITION_BOUND or faster than DIVERGENCE_BOUND (DIVERGED, −1):
       hunters chasing it run away with it, and its own motion cannot run away because
       of the hunters (a prescribed invader ignores them, an evasive one takes only a
       direction from them);
    2. a non-finite hunter state (DIVERGED, hunter);
    3. a non-finite invader state (DIVERGED, −1) — after 2, as an evasive invader turns
       non-finite with the hunters it flees;
    4. a hunter beyond POSITION_BOUND or faster than DIVERGENCE_BOUND (DIVERGED,
       hunter), or within MIN_RANGE of the invader (ON_INVADER, hunter).

    (OK, 0) otherwise. Comparisons with NaN are false, so 1 and 4 pass NaN to 2 and 3.
    """
    if _runaway(p[0], p[1], p[3], p[4], p[5], qs[0, 0], qs[0, 1]):
        return DIVERGED, -1
    for i in range(hs.shape[0]):
        for c in range(hs.shape[1]):
            if not math.isfinite(hs[i, c]):
                return DIVERGED, i
    for c in range(p.shape[0]):
        if not math.isfinite(p[c]):
            return DIVERGED, -1
    for i in range(hs.shape[0]):
        if _runaway(hs[i, 0], hs[i, 1], hs[i, 3], hs[i, 4], hs[i, 5], ks[0, i, 0], ks[0, i, 1]):
            return DIVERGED, i
        dx = p[0] - hs[i, 0]
        dy = p[1] - hs[i, 1]
        if dx * dx + dy * dy < MIN_RANGE * MIN_RANGE:  # l < MIN_RANGE without a hypot call
            return ON_INVADER, i
    return OK, 0


@_jit.part(inline=True)
def _check_lane(xs, ps, ks, qs, lane):
    """:func:`_check` for one lane of a block: the same tests in the same order.

    ``xs`` (8, N, L), ``ps`` (L, n_p), ``ks`` (4, 8, N, L), ``qs`` (4, L, n_p).
    """
    n = xs.shape[1]
    if _runaway(
        ps[lane, 0], ps[lane, 1], ps[lane, 3], ps[lane, 4], ps[lane, 5],
        qs[0, lane, 0], qs[0, lane, 1],
    ):  # fmt: skip
        return DIVERGED, -1
    for i in range(n):
        for c in range(N_STATE):
            if not math.isfinite(xs[c, i, lane]):
                return DIVERGED, i
    for c in range(ps.shape[1]):
        if not math.isfinite(ps[lane, c]):
            return DIVERGED, -1
    for i in range(n):
        if _runaway(
            xs[0, i, lane], xs[1, i, lane], xs[3, i, lane], xs[4, i, lane], xs[5, i, lane],
            ks[0, 0, i, lane], ks[0, 1, i, lane],
        ):  # fmt: skip
            return DIVERGED, i
        dx = ps[lane, 0] - xs[0, i, lane]
        dy = ps[lane, 1] - xs[1, i, lane]
        if dx * dx + dy * dy < MIN_RANGE * MIN_RANGE:
            return ON_INVADER, i
    return OK, 0
