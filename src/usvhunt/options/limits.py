"""Actuator limits: saturation of the surge force and yaw moment, with anti-windup.

τ1 is clipped to [−τ1_max, τ1_max] and τ3 to [−τ3_max, τ3_max]. While an input is
saturated and its error would drive it further into the limit, that loop's integrator is
frozen (conditional integration, Åström & Hägglund, *Advanced PID Control*, 2006, §3.5),
so the integral does not wind up during long saturation. Rate limits are not modelled.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from pydantic import ConfigDict

from .._jit import part
from ..errors import check_positive, set_checked
from ..parts import Option
from . import OptionKind


@dataclass(frozen=True, kw_only=True)
class Limits:
    """Magnitude limits ``tau1`` [N] and ``tau3`` [N·m]; None leaves that input free."""

    __pydantic_config__ = ConfigDict(extra="forbid")

    tau1: float | None = None
    tau3: float | None = None

    def __post_init__(self) -> None:
        for name in ("tau1", "tau3"):
            if getattr(self, name) is not None:
                set_checked(self, name, check_positive(name, getattr(self, name)))

    @property
    def active(self) -> bool:
        """True when either input is limited."""
        return self.tau1 is not None or self.tau3 is not None

    def as_row(self) -> list[float]:
        """``[τ1_max, τ3_max]`` with ∞ for an unlimited input."""
        return [math.inf if v is None else float(v) for v in (self.tau1, self.tau3)]


@part(inline=True)
def no_limits(tau1, tau3, e_u, e_psi, tau1_max, tau3_max):
    """Unlimited actuators: inputs and integrator rates pass through; never saturated."""
    return tau1, tau3, e_u, e_psi, False


@part(inline=True)
def _clip(tau, limit, err):
    if tau > limit:
        return limit, (0.0 if err > 0.0 else err), True
    if tau < -limit:
        return -limit, (0.0 if err < 0.0 else err), True
    return tau, err, False


@part(inline=True)
def saturate(tau1, tau3, e_u, e_psi, tau1_max, tau3_max):
    """Clip (τ1, τ3) to ±(τ1_max [N], τ3_max [N·m]); freeze an integrator pushing into a limit.

    Returns ``(τ1, τ3, ż_u, ż_ψ, saturated)``.
    """
    t1, zu, s1 = _clip(tau1, tau1_max, e_u)
    t3, zp, s3 = _clip(tau3, tau3_max, e_psi)
    return t1, t3, zu, zp, s1 or s3


#: The actuator options: unlimited, or saturated with anti-windup.
PARTS = {
    "none": Option("limits", "none", {"limit": no_limits}),
    "saturate": Option("limits", "saturate", {"limit": saturate}, feature="limits"),
}


def _metrics(limits: Limits, scenario, stats) -> dict:
    return {
        "saturated_fraction": int(stats["saturated_steps"]) / (scenario.n_steps + 1),
        "tau1_limit_N": limits.tau1,
        "tau3_limit_Nm": limits.tau3,
    }


OPTION = OptionKind(
    name="limits",
    params=Limits,
    parts=PARTS,
    select=lambda limits: "saturate" if limits.active else "none",
    env=("tau1_max", "tau3_max"),
    env_row=lambda limits, scenario: limits.as_row(),
    env_infinite=("tau1_max", "tau3_max"),  # an unlimited input
    units={"tau1": "N", "tau3": "N m"},
    metrics=_metrics,
    metric_keys={
        "saturated_fraction": ("", "float"),
        "tau1_limit_N": ("N", "float"),
        "tau3_limit_Nm": ("N m", "float"),
    },
    dynamic_only=True,
)
#: Offset of ``tau1_max`` in the environment row (``tau3_max`` follows).
AT = OPTION.at
