"""Ocean current: a uniform earth-frame flow that drifts every vessel.

Relative-velocity model (Fossen, *Handbook of Marine Craft Hydrodynamics and Motion
Control*, 2011, §10.3): with an irrotational current V_c the kinetics (2) hold for the
velocity relative to the water ν_r = (u_r, v_r, r), and the kinematics become

    η̇ = R(ψ) ν_r + (V_cx, V_cy, 0).

usvhunt's body velocities u, v are therefore *through the water*; the ground velocity adds
V_c. A slowly varying current V_c(t) = V_c0 + A sin(ω t + φ) (per axis amplitude, common
ω) is allowed; the inertial term M ν̇_c is neglected, which is the usual assumption for
currents that change slowly against the vessel dynamics.

The paper's law commands a ground velocity V_id but the autopilot steers the water-relative
velocity, so a current leaves a steady error. With ``compensate = true`` the current enters
the law like the invader's velocity: the autopilot tracks V_id − V_c.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from pydantic import ConfigDict

from .._jit import part
from ..errors import MAX_ANGLE, MAX_SPEED, check_bool, check_finite, check_nonnegative, set_checked
from ..parts import Option
from . import OptionKind


@dataclass(frozen=True, kw_only=True)
class Current:
    """V_c(t) = (vx + ax sin(ω t + φ), vy + ay sin(ω t + φ)) in m/s; ω [rad/s], φ [rad].

    ``compensate`` feeds V_c into the hunting law (hunters then know the current).
    """

    __pydantic_config__ = ConfigDict(extra="forbid")

    vx: float = 0.0
    vy: float = 0.0
    ax: float = 0.0
    ay: float = 0.0
    omega: float = 0.0
    phase: float = 0.0
    compensate: bool = False

    def __post_init__(self) -> None:
        for name in ("vx", "vy", "ax", "ay"):
            set_checked(self, name, check_finite(name, getattr(self, name), MAX_SPEED, "m/s"))
        set_checked(self, "phase", check_finite("phase", self.phase, MAX_ANGLE, "rad"))
        set_checked(self, "omega", check_nonnegative("omega", self.omega))
        set_checked(self, "compensate", check_bool("compensate", self.compensate))

    @property
    def active(self) -> bool:
        """True when the current is not identically zero."""
        return any(getattr(self, n) != 0 for n in ("vx", "vy", "ax", "ay"))

    def as_row(self) -> list[float]:
        """``[vx, vy, ax, ay, ω, φ]`` as the kernels take it."""
        return [self.vx, self.vy, self.ax, self.ay, self.omega, self.phase]


@part(inline=True)
def uniform_current(t, env):
    """V_c(t) [m/s] and its rate dV_c/dt [m/s²] from the environment row (``current_*``).

    V_c = (vx, vy) + (ax, ay) sin(ω t + φ), so dV_c/dt = (ax, ay) ω cos(ω t + φ). The rate
    belongs in the invader's acceleration over ground (and, compensated, is taken out of
    the desired acceleration through the water), or V̇_id misses it.
    """
    c = AT
    if env[c + 2] == 0.0 and env[c + 3] == 0.0:
        # Steady (or no) current: the same values without the sine and cosine, so that
        # still water costs nothing in this general part (it serves "none" too).
        return env[c], env[c + 1], 0.0, 0.0
    phase = env[c + 4] * t + env[c + 5]
    s = math.sin(phase)
    rate = env[c + 4] * math.cos(phase)
    return (
        env[c] + env[c + 2] * s, env[c + 1] + env[c + 3] * s,
        env[c + 2] * rate, env[c + 3] * rate,
    )  # fmt: skip


#: The current options: still water; a current every vessel drifts in that the law
#: ignores (``drift``); or one the law compensates (``compensated``).
PARTS = {
    # Still water runs in the drift kernel with a zero current (measured: no cost).
    "none": Option("current", "none", {}, covered_by="drift"),
    "drift": Option("current", "drift", {"flow": uniform_current}, feature="current"),
    "compensated": Option("current", "compensated", {"flow": uniform_current}, feature="current"),
}


def _select(current: Current) -> str:
    if not current.active:
        return "none"
    return "compensated" if current.compensate else "drift"


OPTION = OptionKind(
    name="current",
    params=Current,
    parts=PARTS,
    select=_select,
    env=tuple(f"current_{n}" for n in ("vx", "vy", "ax", "ay", "omega", "phase")),
    env_row=lambda current, scenario: current.as_row(),
    units={**dict.fromkeys(("vx", "vy", "ax", "ay"), "m/s"), "omega": "rad/s", "phase": "rad"},
    metrics=lambda current, scenario, stats: {"current_compensated": current.compensate},
    metric_keys={"current_compensated": ("", "bool")},
    dynamic_only=True,
)
#: Offset of ``current_vx`` in the environment row.
AT = OPTION.at
