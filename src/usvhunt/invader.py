"""Invader motion models (paper eq. (3) and §4).

The paper prescribes the invader's *earth-frame* velocity V_p(t); its position is the
integral, and its heading follows its course atan2(V_py, V_px) unless a fixed heading is
given (ERRATA 8, 11). Three models:

- :class:`ConstantVelocity` — V_p = (vx, vy);
- :class:`SinusoidalVelocity` — each component ``mean + amplitude·sin(ω t + phase)``;
- :class:`FunctionVelocity` — any Python function of time, sampled on the RK4 stage grid
  (every dt/2) before the kernel runs and interpolated linearly in between.

Each model packs itself into a flat parameter row; the matching compiled part evaluates it.
All parts share the signature ``rates(t, p, hunters, params, dp, out)``: ``p`` is the
invader state row (layout of :data:`usvhunt.engine.STATE`), ``hunters`` the hunters' states
(unused by prescribed models, there for reactive ones), ``dp`` receives dp/dt, and ``out``
receives ``[vx, vy, ax, ay, ψ]`` (earth velocity m/s, acceleration m/s², heading rad).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Annotated, Literal

import numpy as np
from pydantic import ConfigDict, Field

from ._jit import part
from .errors import ConfigError, check_finite


@dataclass(frozen=True, kw_only=True)
class ConstantVelocity:
    """Constant earth-frame velocity (vx, vy) in m/s."""

    __pydantic_config__ = ConfigDict(extra="forbid")

    kind: Literal["constant"] = "constant"
    vx: float = 0.0
    vy: float = 0.0

    def __post_init__(self) -> None:
        check_finite("vx", self.vx)
        check_finite("vy", self.vy)


@dataclass(frozen=True, kw_only=True)
class SinusoidalVelocity:
    """V_p(t) = (vx + ax sin(ωx t + φx), vy + ay sin(ωy t + φy)), m/s, rad/s, rad.

    The paper's §4 case is ``vx=0.5, ay=0.5, wy=0.01`` (V_py = 0.5 sin(0.01 t)).
    """

    __pydantic_config__ = ConfigDict(extra="forbid")

    kind: Literal["sinusoidal"] = "sinusoidal"
    vx: float = 0.0
    vy: float = 0.0
    ax: float = 0.0
    ay: float = 0.0
    wx: float = 0.0
    wy: float = 0.0
    phx: float = 0.0
    phy: float = 0.0

    def __post_init__(self) -> None:
        for name in ("vx", "vy", "ax", "ay", "wx", "wy", "phx", "phy"):
            check_finite(name, getattr(self, name))


@dataclass(frozen=True, kw_only=True)
class FunctionVelocity:
    """V_p(t) = ``function(t)``, any Python callable returning (vx, vy) in m/s.

    Python API only (a scenario file cannot hold code). ``label`` names it in outputs.
    """

    function: Callable[[float], tuple[float, float]]
    kind: Literal["function"] = "function"
    label: str = "function"

    def __post_init__(self) -> None:
        if not callable(self.function):
            raise ConfigError(f"function must be callable, got {self.function!r}")


VelocityModel = Annotated[
    ConstantVelocity | SinusoidalVelocity | FunctionVelocity, Field(discriminator="kind")
]


@dataclass(frozen=True, kw_only=True)
class Invader:
    """The invader: initial position (x, y) in m, velocity model, optional fixed heading.

    ``heading`` None (the default) makes the heading follow the course; a number fixes it.
    """

    __pydantic_config__ = ConfigDict(extra="forbid", arbitrary_types_allowed=True)

    x: float = 0.0
    y: float = 0.0
    velocity: VelocityModel = ConstantVelocity()
    heading: float | None = None

    def __post_init__(self) -> None:
        check_finite("x", self.x)
        check_finite("y", self.y)
        if self.heading is not None:
            check_finite("heading", self.heading)

    @property
    def model(self) -> str:
        """Name of the compiled part that evaluates this invader."""
        return "sampled" if isinstance(self.velocity, FunctionVelocity) else "harmonic"

    def params(self, dt: float, n_steps: int) -> np.ndarray:
        """The flat parameter row of the compiled part (``dt``, ``n_steps`` for sampling)."""
        heading = math.nan if self.heading is None else float(self.heading)
        vel = self.velocity
        if isinstance(vel, ConstantVelocity):
            return np.array([heading, vel.vx, 0.0, 0.0, 0.0, vel.vy, 0.0, 0.0, 0.0])
        if isinstance(vel, SinusoidalVelocity):
            return np.array(
                [heading, vel.vx, vel.ax, vel.wx, vel.phx, vel.vy, vel.ay, vel.wy, vel.phy]
            )
        return np.concatenate([[heading, 0.5 * dt], sample_velocity(vel, dt, n_steps).ravel()])

    def initial_state(self) -> np.ndarray:
        """Invader state row ``[x, y, ψ, u, v, r, 0, 0]`` (body velocities unused here)."""
        state = np.zeros(8)
        state[0], state[1] = self.x, self.y
        return state


def sample_velocity(model: FunctionVelocity, dt: float, n_steps: int) -> np.ndarray:
    """Evaluate ``model.function`` at t = j·dt/2, j = 0 … 2·n_steps; shape (2·n_steps+1, 2)."""
    times = 0.5 * dt * np.arange(2 * n_steps + 1)
    out = np.empty((times.size, 2))
    for j, t in enumerate(times):
        try:
            value = np.asarray(model.function(float(t)), dtype=float)
        except Exception as exc:
            raise ConfigError(
                f"invader.velocity.function({t:g}) raised {type(exc).__name__}: {exc}"
            ) from exc
        if value.shape != (2,) or not np.all(np.isfinite(value)):
            raise ConfigError(
                f"invader.velocity.function({t:g}) must return two finite numbers (vx, vy), "
                f"got {value!r}"
            )
        out[j] = value
    return out


@part
def harmonic_rates(t, p, hunters, params, dp, out):
    """Constant or sinusoidal prescribed velocity; ``params`` from :meth:`Invader.params`."""
    phase_x = params[3] * t + params[4]
    phase_y = params[7] * t + params[8]
    vx = params[1] + params[2] * math.sin(phase_x)
    vy = params[5] + params[6] * math.sin(phase_y)
    ax = params[2] * params[3] * math.cos(phase_x)
    ay = params[6] * params[7] * math.cos(phase_y)
    _prescribed(vx, vy, ax, ay, params[0], dp, out)


@part
def sampled_rates(t, p, hunters, params, dp, out):
    """Velocity table sampled every h = dt/2 (``params = [heading, h, v0x, v0y, v1x, …]``)."""
    h = params[1]
    n = (params.size - 2) // 2
    pos = t / h
    j = min(max(math.floor(pos), 0), n - 2)
    frac = pos - j
    base = 2 + 2 * j
    v0x, v0y = params[base], params[base + 1]
    v1x, v1y = params[base + 2], params[base + 3]
    ax = (v1x - v0x) / h
    ay = (v1y - v0y) / h
    _prescribed(v0x + frac * (v1x - v0x), v0y + frac * (v1y - v0y), ax, ay, params[0], dp, out)


@part
def _prescribed(vx, vy, ax, ay, heading, dp, out):
    dp[:] = 0.0
    dp[0] = vx
    dp[1] = vy
    out[0] = vx
    out[1] = vy
    out[2] = ax
    out[3] = ay
    out[4] = math.atan2(vy, vx) if math.isnan(heading) else heading
