"""The flight of an evasive invader and the gains of its autopilot.

Shared by the evasive and the cover-seeking invader (:mod:`.motion`, :mod:`.cover`); this
module registers no part of its own.

:func:`_flee_direction` is the flight course of :class:`~usvhunt.invaders.motion.EvasiveMotion`
(its docstring defines the two strategies); :class:`PIDPair` the surge and heading PID gains
(eqs. (22)–(23)) of the invader's own autopilot; :func:`steered_rates` the rates of the
invader's hull under that autopilot.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Literal, get_args

import numpy as np
from pydantic import ConfigDict

from .._jit import part
from ..control.autopilot import GAIN_PRESETS, PIDGains, pid_track
from ..errors import MAX_SPEED, check_choice, check_instance, check_positive, set_checked
from ..geometry.trig import sincos
from ..hulls.paper import vessel_rates

TUNED_HEADING = GAIN_PRESETS["tuned"].heading
Strategy = Literal["nearest", "gap"]


@dataclass(frozen=True, kw_only=True)
class PIDPair:
    """Surge and heading PID gains of an evasive invader's own autopilot."""

    __pydantic_config__ = ConfigDict(extra="forbid")

    surge: PIDGains = field(default_factory=lambda: PIDGains(kp=12.0, ki=0.7))
    heading: PIDGains = field(default_factory=lambda: TUNED_HEADING)

    def __post_init__(self) -> None:
        check_instance("surge", self.surge, PIDGains)
        check_instance("heading", self.heading, PIDGains)

    def as_row(self) -> list[float]:
        """``[k_pu, k_iu, k_du, k_pψ, k_iψ, k_dψ]``."""
        s, h = self.surge, self.heading
        return [s.kp, s.ki, s.kd, h.kp, h.ki, h.kd]


@part
def _flee_direction(p, hunters, strategy):
    """The flight course [rad]; ``hunters`` (8, N) states (``hunters[0, j]`` = x_j)."""
    xp, yp = p[0], p[1]
    n = hunters.shape[1]
    if strategy == 0.0:
        fx = 0.0
        fy = 0.0
        for j in range(n):
            dx = xp - hunters[0, j]
            dy = yp - hunters[1, j]
            d2 = dx * dx + dy * dy
            w = 1.0 / (d2 * math.sqrt(d2))
            fx += w * dx
            fy += w * dy
        return math.atan2(fy, fx)
    theta = np.empty(n)
    for j in range(n):
        # Insertion sort as the bearings arrive: N is a handful, and numba's general
        # sort (np.sort) would add two quicksort variants, 2.4 s, to the compile time.
        a = math.atan2(hunters[1, j] - yp, hunters[0, j] - xp)
        k = j
        while k > 0 and theta[k - 1] > a:
            theta[k] = theta[k - 1]
            k -= 1
        theta[k] = a
    best = theta[0] + 2.0 * math.pi - theta[n - 1]
    mid = theta[n - 1] + 0.5 * best
    for j in range(n - 1):
        gap = theta[j + 1] - theta[j]
        if gap > best:
            best = gap
            mid = theta[j] + 0.5 * gap
    return mid


def check_flight(motion: Any) -> None:
    """Check the flight fields of an evasive or cover-seeking invader, naming the field.

    ``strategy``, ``max_speed`` [m/s] (kept as a float) and ``gains``.
    """
    check_choice("strategy", motion.strategy, get_args(Strategy))
    set_checked(
        motion, "max_speed", check_positive("max_speed", motion.max_speed, MAX_SPEED, "m/s")
    )
    check_instance("gains", motion.gains, PIDPair)


@part(inline=True)
def steered_rates(p, course, u_ref, row, vessel, dp, out):
    """The invader's hull steered by its own PID to ``course`` [rad] at surge ``u_ref`` [m/s].

    ``p`` (8) the invader's state (x, y, ψ, u, v, r, z_u, z_ψ), ``row[3:9]`` its autopilot
    gains, ``vessel`` its hull row. Writes the state rates into ``dp`` (8) and the signals
    (ẋ, ẏ, ẍ, ÿ, ψ, ẋ, ẏ) into ``out`` (7).
    """
    psi, u, v, r = p[2], p[3], p[4], p[5]
    tau1, tau3, e_u, e_psi = pid_track(
        psi, u, v, r, p[6], p[7], u_ref, 0.0, course, 0.0, row[3:9], vessel, False
    )
    dx, dy, dpsi, du, dv, dr = vessel_rates(psi, u, v, r, tau1, tau3, vessel)
    dp[0], dp[1], dp[2], dp[3], dp[4], dp[5], dp[6], dp[7] = dx, dy, dpsi, du, dv, dr, e_u, e_psi
    s, c = sincos(psi)
    # d/dt R(ψ)(u, v) = R(ψ)(u̇ − r v, v̇ + r u)
    bx = du - r * v
    by = dv + r * u
    out[0] = dx
    out[1] = dy
    out[2] = c * bx - s * by
    out[3] = s * bx + c * by
    out[4] = psi
    out[5] = dx
    out[6] = dy
