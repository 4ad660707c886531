"""Faults: a hunter lost, an actuator degraded, a sensing dropout.

Three faults, each off by default and any of them on together:

- **A hunter lost** (``lost`` = its index) at ``lost_time`` [s], or at a time drawn
  uniformly from ``lost_window`` = [t_a, t_b] with the option's ``seed``. From then on its
  control is cut (τ1 = τ3 = 0, integrators held): it coasts to rest under its own hull's
  damping and stays in the water, a hull the safety filter still avoids. It leaves the
  team: the hunting law and its errors see only the N − 1 hunters left, numbered in their
  old order without it (hunter j > k becomes j − 1), and its own errors are recorded as 0
  (it no longer counts for settling). The slots of an even ring are reassigned to N − 1
  even slots that keep the hunters' order round the ring and close the lost hunter's gap
  symmetrically: with α_k the lost hunter's slot and δ_i = (α_i − α_k) mod 2π = 2π m_i / N
  (m_i ∈ 1 … N − 1) a survivor's offset from it,

      δ'_i = (N δ_i − π) / (N − 1) = 2π (m_i − ½) / (N − 1),

  which spaces the survivors 2π/(N − 1) apart and moves the slots by
  2π (m_i − N/2) / (N (N − 1)), a total of zero: the rotation of the new ring that moves the
  slots least in the squared sense. Laws without slots (``standoff``, ``fixed-time``,
  ``distributed``) space themselves on the hunters they see, as they are. (The distributed
  law's message buffers are indexed by hunter: at the loss the buffers of the hunters after
  k are read as their new neighbour's until fresh messages arrive, one ``period`` plus
  ``delay`` later.)
- **An actuator degraded** on hunter ``degraded``: its surge force scaled by
  ``thrust_scale`` ∈ [0, 1] (a fouled or damaged propeller) and its yaw moment limited to
  ``|τ3| ≤ yaw_limit`` [N·m] (a rudder stuck near amidships, as far as the manoeuvring
  model sees it: a bound on the turning moment). The autopilot is not told: its integrators
  run on (a controller that does not know of the fault winds up).
- **A sensing dropout** on [``dropout[0]``, ``dropout[1]``) [s]: the hunters do not see the
  invader. What they believe of it is ``"hold"``: its last estimate frozen (position at the
  start of the dropout, velocity 0), or ``"coast"``: the last estimate moved on at its
  velocity, p̂ + v̂ (t − t_last). With ``sensing.kind = "kalman"`` the filter takes no fix
  in the dropout and the estimate is the filter's; with perfect sensing it is the invader's
  state at the last evaluation before the dropout (within one RK4 stage, dt/2, of its start).

Metrics (when on): ``fault_lost_hunter``, ``fault_lost_time_s`` (the time used, drawn or
given), ``reformed`` (the run settles on the survivors' ring: the settling criterion holds
from some time to the end, for at least the hold) and ``reform_time_s`` = t_settle − t_lost
(0 when the survivors never left the band, None when they do not re-form).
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

TWO_PI = 2.0 * math.pi
DropoutMode = Literal["hold", "coast"]
#: Slot angles of an even ring agree with 2π m / N to this [rad] (the slot reassignment
#: needs an even ring).
EVEN_TOLERANCE = 1e-9


@dataclass(frozen=True, kw_only=True)
class Faults:
    """The faults of a run (all off by default).

    ``lost``: index of the hunter lost (None: none); ``lost_time`` [s] when, or
    ``lost_window`` [t_a, t_b] [s] to draw it from (uniform, ``seed``). ``degraded``: index
    of the hunter whose actuators are degraded, by ``thrust_scale`` (τ1 factor, 0 … 1) and
    ``yaw_limit`` [N·m] (|τ3| bound; None: no bound). ``dropout`` [start, end) [s] in which
    the invader is not seen, its estimate ``dropout_mode`` ``"hold"`` or ``"coast"``.
    """

    __pydantic_config__ = ConfigDict(extra="forbid")

    lost: int | None = None
    lost_time: float | None = None
    lost_window: tuple[float, float] | None = None
    degraded: int | None = None
    thrust_scale: float = 1.0
    yaw_limit: float | None = None
    dropout: tuple[float, float] | None = None
    dropout_mode: DropoutMode = "hold"
    seed: int = 0

    def __post_init__(self) -> None:
        for name in ("lost", "degraded"):
            if getattr(self, name) is not None:
                set_checked(self, name, check_integer(name, getattr(self, name), 0))
        if self.lost_time is not None:
            set_checked(self, "lost_time", check_nonnegative("lost_time", self.lost_time))
        for name in ("lost_window", "dropout"):
            value = getattr(self, name)
            if value is not None:
                set_checked(self, name, _interval(name, value))
        if self.lost is not None and (self.lost_time is None) == (self.lost_window is None):
            raise ConfigError(
                f"faults.lost = {self.lost!r}: give either lost_time or lost_window "
                f"(got lost_time={self.lost_time!r}, lost_window={self.lost_window!r})",
                field="lost_time",
            )
        if self.lost is None and (self.lost_time is not None or self.lost_window is not None):
            raise ConfigError(
                "faults.lost_time / lost_window given without faults.lost (which hunter)",
                field="lost",
            )
        scale = check_nonnegative("thrust_scale", self.thrust_scale)
        if scale > 1.0:
            raise ConfigError(
                f"thrust_scale must be in [0, 1], got {self.thrust_scale!r}", field="thrust_scale"
            )
        set_checked(self, "thrust_scale", scale)
        if self.yaw_limit is not None:
            set_checked(self, "yaw_limit", check_positive("yaw_limit", self.yaw_limit))
        if self.degraded is None and (self.thrust_scale != 1.0 or self.yaw_limit is not None):
            raise ConfigError(
                "faults.thrust_scale / yaw_limit given without faults.degraded (which hunter)",
                field="degraded",
            )
        set_checked(
            self,
            "dropout_mode",
            check_choice("dropout_mode", self.dropout_mode, get_args(DropoutMode)),
        )
        set_checked(self, "seed", check_integer("seed", self.seed, 0))

    @property
    def active(self) -> bool:
        """True when any fault is set."""
        return self.lost is not None or self.degraded is not None or self.dropout is not None

    def loss_time(self) -> float | None:
        """When the hunter is lost [s]: ``lost_time``, or the seeded draw from ``lost_window``."""
        if self.lost is None:
            return None
        if self.lost_time is not None:
            return self.lost_time
        lo, hi = self.lost_window
        return float(np.random.default_rng(self.seed).uniform(lo, hi))


def _interval(name: str, value) -> tuple[float, float]:
    if not isinstance(value, tuple | list) or len(value) != 2:
        raise ConfigError(f"{name} must be [start, end] in s, got {value!r}", field=name)
    lo = check_nonnegative(f"{name}[0]", value[0])
    hi = check_nonnegative(f"{name}[1]", value[1])
    if hi < lo:
        raise ConfigError(f"{name} = {list(value)!r}: the end is before the start", field=name)
    return (lo, hi)


@part(inline=True)
def _lost(t, env):
    """Index of the hunter lost by time t [s], or −1."""
    k = int(env[AT])
    return k if k >= 0 and t >= env[AT + 1] else -1


@part(inline=True)
def member(t, i, env):
    """``(rank, lost)``: hunter i's index in the team the law sees, and whether it is lost."""
    k = _lost(t, env)
    if k < 0:
        return i, False
    return (i - 1 if i > k else i), i == k


@part(inline=True)
def team(t, others, buf, env):
    """The hunters the law sees, (8, M): ``others`` (8, N) without the lost one (in ``buf``)."""
    k = _lost(t, env)
    m = 0
    for j in range(others.shape[1]):
        if j == k:
            continue
        for c in range(others.shape[0]):
            buf[c, m] = others[c, j]
        m += 1
    return buf[:, :m]


@part(inline=True)
def slot(t, i, alpha_d0, n, env):
    """Hunter i's slot bearing α_d(0) [rad], reassigned to the N − 1 even slots after a loss."""
    k = _lost(t, env)
    if k < 0 or i == k:
        return alpha_d0
    a_k = env[AT + 2]
    d = alpha_d0 - a_k
    d = d - TWO_PI * np.floor(d / TWO_PI)  # δ_i in [0, 2π)
    return a_k + (n * d - math.pi) / (n - 1)


@part(inline=True)
def actuate(t, i, tau1, tau3, z_u, z_psi, env):
    """Hunter i's inputs after the faults: cut when lost, scaled and bounded when degraded.

    Returns ``(τ1 [N], τ3 [N·m], ż_u, ż_ψ)``.
    """
    if _lost(t, env) == i:
        return 0.0, 0.0, 0.0, 0.0
    if i == int(env[AT + 3]):
        bound = env[AT + 5]
        tau1 = env[AT + 4] * tau1
        tau3 = min(max(tau3, -bound), bound)
    return tau1, tau3, z_u, z_psi


@part(inline=True)
def sees(t, env):
    """Whether the invader is seen at t [s] (False in the dropout [start, end))."""
    return not (env[AT + 6] <= t < env[AT + 7])


@part(inline=True)
def recall(t, est, env):
    """What the hunters believe in the dropout: the estimate ``est`` held or coasted.

    ``est`` in the layout of :data:`usvhunt.options.sensing.ESTIMATE` (time, x, v̂x at 0–2;
    y, v̂y at 6–7). Returns (x, y, vx, vy, ax, ay).
    """
    if env[AT + 8] != 0.0:  # coast
        dt = t - est[0]
        return est[1] + est[2] * dt, est[6] + est[7] * dt, est[2], est[7], 0.0, 0.0
    dt = max(env[AT + 6] - est[0], 0.0)  # the estimate at the dropout's start, held
    return est[1] + est[2] * dt, est[6] + est[7] * dt, 0.0, 0.0, 0.0, 0.0


@part(inline=True)
def remember(t, target, est):
    """Keep the believed invader (x, y, vx, vy, ...) at t in ``est`` (perfect sensing)."""
    est[0] = t
    est[1] = target[0]
    est[2] = target[2]
    est[6] = target[1]
    est[7] = target[3]


#: The fault options: off, or the faults of the scenario (which are on is data in the
#: environment row; the parts read every hunter: batches run on the per-scenario kernel).
PARTS = {
    "none": Option("faults", "none", {}),
    "faulty": Option(
        "faults",
        "faulty",
        {
            "member": member,
            "team": team,
            "slot": slot,
            "actuate": actuate,
            "sees": sees,
            "recall": recall,
            "remember": remember,
        },
        lanes=False,
        feature="faults",
    ),
}


def _check(faults: Faults, scenario) -> None:
    n = scenario.n_hunters
    for name in ("lost", "degraded"):
        index = getattr(faults, name)
        if index is not None and index >= n:
            raise ConfigError(
                f"faults.{name} = {index!r}: there are {n} hunters (0 … {n - 1})", field=name
            )
    if faults.active and scenario.hunter_model == "kinematic" and faults.degraded is not None:
        raise ConfigError(
            "faults.degraded: kinematic hunters have no actuators to degrade", field="degraded"
        )
    if faults.lost is None:
        return
    if n < 2:
        raise ConfigError("faults.lost: a team of one hunter has no one left", field="lost")
    slots = scenario.slot_rows()
    if np.ptp(slots[:, 0]) != 0.0:
        raise ConfigError("faults.lost: the slot reassignment needs one ring radius l_d")
    offsets = (slots[:, 1] - slots[faults.lost, 1]) % TWO_PI * n / TWO_PI
    m = np.round(offsets)
    if np.max(np.abs(offsets - m)) > EVEN_TOLERANCE * n or len(set(m % n)) != n:
        raise ConfigError(
            "faults.lost: the slot reassignment needs an even ring (slots 2π/N apart)",
            field="lost",
        )


def _row(faults: Faults, scenario) -> list[float]:
    lost = -1.0 if faults.lost is None else float(faults.lost)
    t_lost = 0.0 if faults.lost is None else faults.loss_time()
    a_lost = 0.0 if faults.lost is None else float(scenario.slot_rows()[faults.lost, 1])
    degraded = -1.0 if faults.degraded is None else float(faults.degraded)
    yaw = math.inf if faults.yaw_limit is None else faults.yaw_limit
    start, end = (0.0, 0.0) if faults.dropout is None else faults.dropout
    coast = 1.0 if faults.dropout_mode == "coast" else 0.0
    return [lost, t_lost, a_lost, degraded, faults.thrust_scale, yaw, start, end, coast]


def _metrics(faults: Faults, scenario, stats) -> dict:
    from ..simulation.metrics import settling_time

    out: dict = {"fault_lost_hunter": faults.lost, "fault_lost_time_s": faults.loss_time()}
    if faults.lost is not None:
        t_lost = out["fault_lost_time_s"]
        settle = settling_time(
            int(stats["last_unsettled_step"]),
            scenario.dt,
            scenario.n_steps,
            hold=scenario.settling.hold,
        )
        out["reformed"] = settle is not None
        out["reform_time_s"] = None if settle is None else max(settle - t_lost, 0.0)
    return out


OPTION = OptionKind(
    name="faults",
    params=Faults,
    parts=PARTS,
    select=lambda faults: "faulty" if faults.active else "none",
    env=(
        "fault_lost",
        "fault_lost_time",
        "fault_lost_slot",
        "fault_degraded",
        "fault_thrust_scale",
        "fault_yaw_limit",
        "fault_dropout_start",
        "fault_dropout_end",
        "fault_dropout_coast",
    ),
    env_row=_row,
    env_infinite=("fault_yaw_limit",),
    units={
        "lost_time": "s",
        "lost_window": "s",
        "yaw_limit": "N m",
        "dropout": "s",
    },
    metrics=_metrics,
    metric_keys={
        "fault_lost_hunter": ("", "int"),
        "fault_lost_time_s": ("s", "float"),
        "reformed": ("", "bool"),
        "reform_time_s": ("s", "float"),
    },
    check=_check,
)
#: Offset of ``fault_lost`` in the environment row (the other entries follow in order).
AT = OPTION.at
