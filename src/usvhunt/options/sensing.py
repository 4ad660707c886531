"""Estimating the invader's motion from noisy position fixes: a constant-velocity Kalman filter.

The hunting law needs the invader's position and velocity. With ``kind = "kalman"`` the
hunters only receive position fixes z_k = p_p(t_k) + n_k, n_k ~ N(0, σ² I), every
``period`` seconds, and estimate (p, v) with the discrete white-noise-acceleration model
(Bar-Shalom, Li & Kirubarajan, *Estimation with Applications to Tracking and Navigation*,
2001, §6.2): per axis, with Δ the time since the last fix,

    F = [[1, Δ], [0, 1]],   Q = q [[Δ³/3, Δ²/2], [Δ²/2, Δ]],   H = [1, 0],   R = σ².

Between fixes the law uses the prediction p̂ + v̂ (t − t_k) and v̂ (zero acceleration). The
two axes are independent, so the filter state per axis is (position, velocity, P00, P01,
P11). The measurement noise is drawn in Python from the scenario's seed before the run.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal, get_args

import numpy as np
from pydantic import ConfigDict

from .._jit import part
from ..errors import (
    ConfigError,
    check_choice,
    check_integer,
    check_nonnegative,
    check_positive,
    set_checked,
)
from ..parts import Option
from . import OptionKind

#: Layout of one scenario's estimator row.
ESTIMATE = ("t_fix", "x", "vx", "pxx", "pxv", "pvv", "y", "vy", "pyy", "pyv", "pvv_y")
#: Prior standard deviation of the invader's velocity at the first fix, m/s.
PRIOR_SPEED_STD = 1.0
SensingKind = Literal["truth", "kalman"]


@dataclass(frozen=True, kw_only=True)
class Sensing:
    """How hunters know the invader: ``"truth"`` or ``"kalman"`` (noisy fixes, filtered).

    ``period`` [s] between fixes (a whole number of steps), ``noise`` σ [m] of each fix,
    ``process_noise`` q [m²/s³], ``seed`` of the measurement noise.
    """

    __pydantic_config__ = ConfigDict(extra="forbid")

    kind: SensingKind = "truth"
    period: float = 0.1
    noise: float = 0.0
    process_noise: float = 0.01
    seed: int = 0

    def __post_init__(self) -> None:
        set_checked(self, "kind", check_choice("kind", self.kind, get_args(SensingKind)))
        set_checked(self, "period", check_positive("period", self.period))
        set_checked(self, "noise", check_nonnegative("noise", self.noise))
        set_checked(self, "process_noise", check_positive("process_noise", self.process_noise))
        set_checked(self, "seed", check_integer("seed", self.seed, 0))

    def every(self, dt: float) -> int:
        """Steps between fixes; raises if ``period`` is not a whole number of steps."""
        ratio = self.period / dt
        if not math.isfinite(ratio) or ratio > 2**53:  # round() would overflow or lose steps
            raise ConfigError(
                f"sensing.period ({self.period!r}) is {ratio:.3g} steps dt ({dt!r}): too many"
            )
        m = round(ratio)
        if m < 1 or abs(m * dt - self.period) > 1e-9 * max(1.0, self.period):
            raise ConfigError(
                f"sensing.period ({self.period!r}) must be a whole number of steps dt ({dt!r})"
            )
        return m

    def draw_noise(self, n_steps: int, dt: float, rng: np.random.Generator | None = None):
        """Standard-normal draws for every fix of the run, shape (n_fixes, 2)."""
        rng = np.random.default_rng(self.seed) if rng is None else rng
        return rng.standard_normal((n_steps // self.every(dt) + 1, 2))


@part(inline=True)
def true_invader(t, p, iout, est):
    """Perfect knowledge: (x, y, vx, vy, ax, ay) of the invader itself."""
    return p[0], p[1], iout[0], iout[1], iout[2], iout[3]


@part
def estimated_invader(t, p, iout, est):
    """The filter's prediction at time t: (x̂, ŷ, v̂x, v̂y, 0, 0)."""
    dt = t - est[0]
    return est[1] + est[2] * dt, est[6] + est[7] * dt, est[2], est[7], 0.0, 0.0


@part(inline=True)
def no_fix(step, t, p, est, noise, env):
    """Perfect knowledge needs no measurements."""
    return None


@part
def _axis(est, o, delta, z, q, r):
    # predict
    x, v = est[o] + delta * est[o + 1], est[o + 1]
    p00, p01, p11 = est[o + 2], est[o + 3], est[o + 4]
    # delta³ as a product: the same bits as delta**3, without compiling numba's integer power
    p00 = p00 + 2.0 * delta * p01 + delta * delta * p11 + q * (delta * delta * delta) / 3.0
    p01 = p01 + delta * p11 + 0.5 * q * delta * delta
    p11 = p11 + q * delta
    # update with the fix z
    s = p00 + r
    k0 = p00 / s
    k1 = p01 / s
    innov = z - x
    est[o] = x + k0 * innov
    est[o + 1] = v + k1 * innov
    est[o + 2] = (1.0 - k0) * p00
    est[o + 3] = (1.0 - k0) * p01
    est[o + 4] = p11 - k1 * p01


@part
def kalman_fix(step, t, p, est, noise, env):
    """At a fix step, fold the noisy position into the estimate (first fix initialises)."""
    every = int(env[AT])
    if step % every != 0:
        return None
    k = step // every
    if k > 0 and t <= est[0]:
        return None  # this fix is already in (a run advanced in pieces repeats its first step)
    sigma = env[AT + 1]
    r = max(sigma * sigma, 1e-18)
    zx = p[0] + sigma * noise[k, 0]
    zy = p[1] + sigma * noise[k, 1]
    if k == 0:
        prior = PRIOR_SPEED_STD * PRIOR_SPEED_STD
        est[0] = t
        est[1], est[2], est[3], est[4], est[5] = zx, 0.0, r, 0.0, prior
        est[6], est[7], est[8], est[9], est[10] = zy, 0.0, r, 0.0, prior
        return None
    delta = t - est[0]
    _axis(est, 1, delta, zx, env[AT + 2], r)
    _axis(est, 6, delta, zy, env[AT + 2], r)
    est[0] = t
    return None


def initial_estimate() -> np.ndarray:
    """An estimator row before the first fix (NaN: using it before a fix is an error)."""
    row = np.full(len(ESTIMATE), math.nan)
    return row


#: The sensing options: ``(believe, fix)`` parts. ``believe(t, p, iout, est)`` gives what the
#: hunters believe of the invader (x, y, vx, vy, ax, ay); ``fix(step, t, p, est, noise,
#: env)`` folds a measurement into the estimate at a step point.
PARTS = {
    "truth": Option("sensing", "truth", {"believe": true_invader, "fix": no_fix}),
    "kalman": Option(
        "sensing",
        "kalman",
        {"believe": estimated_invader, "fix": kalman_fix},
        lanes=False,
        feature="sensing",
    ),
}


def _check(sensing: Sensing, scenario) -> None:
    """A fix period that is a whole number of steps and no longer than the run."""
    if sensing.kind != "kalman":
        return
    try:
        sensing.every(scenario.dt)
    except ConfigError as exc:
        raise ConfigError(str(exc)) from None
    if sensing.period > scenario.t_final:
        raise ConfigError(
            f"sensing.period ({sensing.period!r} s) is longer than the run "
            f"(t_final = {scenario.t_final!r} s)"
        )


def _row(sensing: Sensing, scenario) -> list[float]:
    if sensing.kind != "kalman":
        return [0.0, 0.0, 0.0]
    return [sensing.every(scenario.dt), sensing.noise, sensing.process_noise]


def _metrics(sensing: Sensing, scenario, stats) -> dict:
    return {"sensing_noise_m": sensing.noise, "sensing_period_s": sensing.period}


OPTION = OptionKind(
    name="sensing",
    params=Sensing,
    parts=PARTS,
    select=lambda sensing: sensing.kind,
    env=("sense_every", "sense_sigma", "sense_q"),
    env_row=_row,
    units={"period": "s", "noise": "m", "process_noise": "m^2/s^3"},
    metrics=_metrics,
    metric_keys={"sensing_noise_m": ("m", "float"), "sensing_period_s": ("s", "float")},
    check=_check,
)
#: Offset of ``sense_every`` in the environment row (``sense_sigma``, ``sense_q`` follow).
AT = OPTION.at
