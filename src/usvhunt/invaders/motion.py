"""Invader motion models (paper eq. (3) and §4).

The paper prescribes the invader's *earth-frame* velocity V_p(t); its position is the
integral, and its heading follows its course atan2(V_py, V_px) unless a fixed heading is
given (ERRATA 8, 11). Three models:

- :class:`ConstantVelocity` — V_p = (vx, vy);
- :class:`SinusoidalVelocity` — each component ``mean + amplitude·sin(ω t + phase)``;
- :class:`FunctionVelocity` — any Python function of time, sampled on the RK4 stage grid
  (every dt/2) before the kernel runs and interpolated linearly in between;
- :class:`EvasiveMotion` — not prescribed: a real underactuated vessel (eqs. (2)–(3), same
  model as the hunters) with its own PID autopilot that flees from the hunters at a
  limited speed (:func:`evasive_rates`);
- :class:`~usvhunt.invaders.cover.CoverMotion` — the evasive vessel drawn to the lee of
  the nearest obstacle and kept out of the obstacles (:mod:`usvhunt.invaders.cover`).

Each model packs itself into a flat parameter row; the matching compiled part evaluates it.
Each is an :class:`~usvhunt.parts.InvaderMotion` part with the signature ``rates(t, p,
others, row, nominal, dp, out)``: ``p`` is the invader state row (layout
:data:`usvhunt.layout.STATE`), ``row`` its parameter row, ``others`` the hunters' states (8,
N) (used by the evasive model), ``nominal`` the hunters' diagonal vessel model, ``dp``
receives dp/dt, and ``out`` receives ``[vx, vy, ax, ay, ψ, vx, vy]`` (velocity m/s and
acceleration m/s² through the water, heading rad; the engine adds any ocean current). A
user's motion is a part of the same kind, given as ``invader.velocity = Choice("invader",
...)`` (or ``kind = "module:attr"`` in a file).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import ConfigDict, Field

from .._jit import part
from ..errors import (
    MAX_ANGLE,
    MAX_COORDINATE,
    MAX_SPEED,
    ConfigError,
    check_choice,
    check_finite,
    check_instance,
    check_integer,
    check_positive,
    check_str,
    set_checked,
)
from ..geometry.trig import sincos
from ..parts import Choice, InvaderMotion, register
from .cover import COVER, CoverMotion
from .flight import PIDPair, Strategy, _flee_direction, check_flight, steered_rates


@dataclass(frozen=True, kw_only=True)
class ConstantVelocity:
    """Constant earth-frame velocity (vx, vy) in m/s."""

    __pydantic_config__ = ConfigDict(extra="forbid")

    kind: Literal["constant"] = "constant"
    vx: float = 0.0
    vy: float = 0.0

    def __post_init__(self) -> None:
        check_choice("kind", self.kind, ("constant",))
        for name in ("vx", "vy"):
            set_checked(self, name, check_finite(name, getattr(self, name), MAX_SPEED, "m/s"))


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
        check_choice("kind", self.kind, ("sinusoidal",))
        for name in ("vx", "vy", "ax", "ay"):
            set_checked(self, name, check_finite(name, getattr(self, name), MAX_SPEED, "m/s"))
        for name in ("wx", "wy"):
            set_checked(self, name, check_finite(name, getattr(self, name)))
        for name in ("phx", "phy"):
            set_checked(self, name, check_finite(name, getattr(self, name), MAX_ANGLE, "rad"))


@dataclass(frozen=True, kw_only=True)
class FunctionVelocity:
    """V_p(t) = ``function(t)``, any Python callable returning (vx, vy) in m/s.

    Python API only (a scenario file cannot hold code). ``label`` names it in outputs.
    """

    function: Callable[[float], tuple[float, float]]
    kind: Literal["function"] = "function"
    label: str = "function"

    def __post_init__(self) -> None:
        check_choice("kind", self.kind, ("function",))
        if not callable(self.function):
            raise ConfigError(f"function must be callable, got {self.function!r}", field="function")
        check_str("label", self.label)


@dataclass(frozen=True, kw_only=True)
class EvasiveMotion:
    """A fleeing invader: an underactuated vessel steering away from the hunters.

    ``strategy``: ``"nearest"`` flees along Σ_j (p_p − p_j)/|p_p − p_j|³ (away from the
    nearest hunters, inverse-square weighted); ``"gap"`` heads for the bisector of the widest
    angular gap between hunters as seen from the invader. ``max_speed`` [m/s] is its surge
    reference; ``gains`` its own autopilot (PID, eqs. (22)–(23)).
    """

    __pydantic_config__ = ConfigDict(extra="forbid")

    kind: Literal["evasive"] = "evasive"
    strategy: Strategy = "gap"
    max_speed: float = 0.3
    gains: PIDPair = field(default_factory=lambda: PIDPair())

    def __post_init__(self) -> None:
        check_choice("kind", self.kind, ("evasive",))
        check_flight(self)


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
        for name in ("x", "y"):
            set_checked(self, name, check_finite(name, getattr(self, name), MAX_COORDINATE, "m"))
        models = (
            ConstantVelocity, SinusoidalVelocity, FunctionVelocity, EvasiveMotion, CoverMotion,
            Choice,
        )  # fmt: skip
        check_instance("velocity", self.velocity, models)
        if isinstance(self.velocity, Choice) and self.velocity.kind != "invader":
            raise ConfigError(
                f"velocity: a Choice of kind 'invader' is needed, got {self.velocity.kind!r}",
                field="velocity",
            )
        if self.heading is not None:
            set_checked(self, "heading", check_finite("heading", self.heading, MAX_ANGLE, "rad"))

    @property
    def motion(self) -> InvaderMotion:
        """The part that moves this invader."""
        if isinstance(self.velocity, Choice):
            return self.velocity.part
        return _MOTION_OF[type(self.velocity)]

    @property
    def model(self) -> str:
        """Name of the part that moves this invader (``module:attr`` for a user's)."""
        from ..parts import reference

        return reference(self.motion)

    def params(self, dt: float, n_steps: int) -> np.ndarray:
        """The flat parameter row of the compiled part (``dt``, ``n_steps`` for sampling)."""
        from ..parts import pack_row

        heading = math.nan if self.heading is None else float(self.heading)
        vel = self.velocity
        params = vel.params if isinstance(vel, Choice) else vel
        row = pack_row(self.motion, params, heading, dt, n_steps)
        if row.size < self.motion.min_params:
            raise ConfigError(
                f"invader {self.model!r}: pack gave {row.size} parameters, fewer than its "
                f"min_params = {self.motion.min_params}"
            )
        return row

    def initial_state(self) -> np.ndarray:
        """Invader state row ``[x, y, ψ, u, v, r, 0, 0]``.

        A prescribed invader uses only x, y. An evasive one starts at rest with heading
        ``heading`` (0 if None).
        """
        state = np.zeros(8)
        state[0], state[1] = self.x, self.y
        if self.heading is not None:
            state[2] = self.heading
        return state


def scaled_velocity(velocity: Any, speed: float, rate: float = 1.0) -> Any:
    """An invader velocity model with its speeds × ``speed`` and frequencies × ``rate``.

    Constant and sinusoidal velocities scale their velocities and amplitudes (and the
    sinusoid's angular frequencies by ``rate``), an evasive or cover-seeking invader its
    top speed; a
    velocity given as a function cannot be scaled (ConfigError). The benchmark's hull
    scales and the environments' per-episode invader speed both use it.
    """
    if isinstance(velocity, ConstantVelocity):
        return replace(velocity, vx=velocity.vx * speed, vy=velocity.vy * speed)
    if isinstance(velocity, SinusoidalVelocity):
        return replace(
            velocity, vx=velocity.vx * speed, vy=velocity.vy * speed, ax=velocity.ax * speed,
            ay=velocity.ay * speed, wx=velocity.wx * rate, wy=velocity.wy * rate,
        )  # fmt: skip
    if isinstance(velocity, EvasiveMotion | CoverMotion):
        return replace(velocity, max_speed=velocity.max_speed * speed)
    raise ConfigError(f"cannot scale the speeds of the invader motion {velocity!r}")


def sample_velocity(model: FunctionVelocity, dt: float, n_steps: int) -> np.ndarray:
    """Evaluate ``model.function`` at t = j·dt/2, j = 0 … 2·n_steps; shape (2·n_steps+1, 2)."""
    dt = check_positive("dt", dt)
    n_steps = check_integer("n_steps", n_steps, 1)
    times = 0.5 * dt * np.arange(2 * n_steps + 1)
    out = np.empty((times.size, 2))
    for j, t in enumerate(times):
        try:
            value = np.asarray(model.function(float(t)), dtype=float)
        except Exception as exc:
            raise ConfigError(
                f"invader.velocity.function({t:g}) raised {type(exc).__name__}: {exc}"
            ) from exc
        if value.shape != (2,) or not np.all(np.abs(value) <= MAX_SPEED):
            raise ConfigError(
                f"invader.velocity.function({t:g}) must return two finite numbers (vx, vy) "
                f"within ±{MAX_SPEED:g} m/s, got {value!r}"
            )
        out[j] = value
    return out


@part(inline=True)
def harmonic_rates(t, p, hunters, row, vessel, dp, out):
    """Constant or sinusoidal prescribed velocity; ``row`` from :meth:`Invader.params`.

    A zero-amplitude component skips its sine and cosine (a constant-velocity invader then
    costs no trigonometric call).
    """
    vx, vy, ax, ay = row[1], row[5], 0.0, 0.0
    if row[2] != 0.0:
        phase_x = row[3] * t + row[4]
        sin_x, cos_x = sincos(phase_x)
        vx += row[2] * sin_x
        ax = row[2] * row[3] * cos_x
    if row[6] != 0.0:
        phase_y = row[7] * t + row[8]
        sin_y, cos_y = sincos(phase_y)
        vy += row[6] * sin_y
        ay = row[6] * row[7] * cos_y
    _prescribed(vx, vy, ax, ay, row[0], dp, out)


@part(inline=True)
def sampled_rates(t, p, hunters, row, vessel, dp, out):
    """Velocity table sampled every h = dt/2 (``row = [heading, h, v0x, v0y, v1x, …]``)."""
    h = row[1]
    n = (row.size - 2) // 2
    pos = t / h
    j = min(max(math.floor(pos), 0), n - 2)
    frac = pos - j
    base = 2 + 2 * j
    v0x, v0y = row[base], row[base + 1]
    v1x, v1y = row[base + 2], row[base + 3]
    ax = (v1x - v0x) / h
    ay = (v1y - v0y) / h
    _prescribed(v0x + frac * (v1x - v0x), v0y + frac * (v1y - v0y), ax, ay, row[0], dp, out)


@part(inline=True)
def _prescribed(vx, vy, ax, ay, heading, dp, out):
    for c in range(dp.shape[0]):  # a loop, not dp[:] = 0 (a shape-checked setitem)
        dp[c] = 0.0
    dp[0] = vx
    dp[1] = vy
    out[0] = vx
    out[1] = vy
    out[2] = ax
    out[3] = ay
    out[4] = heading  # NaN: along the course, resolved only where recorded (engine._record)
    out[5] = vx
    out[6] = vy


@part
def evasive_rates(t, p, hunters, row, vessel, dp, out):
    """An underactuated invader fleeing at ``row[2]`` m/s (see :class:`EvasiveMotion`).

    ``row = [unused, strategy (0 nearest, 1 gap), max_speed, k_pu, k_iu, k_du, k_pψ,
    k_iψ, k_dψ]``. Its autopilot is the hunters' PID (:func:`pid_track`).
    """
    course = _flee_direction(p, hunters, row[1])
    steered_rates(p, course, row[2], row, vessel, dp, out)


def _pack_harmonic(vel, heading: float, dt: float, n_steps: int) -> np.ndarray:
    if isinstance(vel, ConstantVelocity):
        return np.array([heading, vel.vx, 0.0, 0.0, 0.0, vel.vy, 0.0, 0.0, 0.0])
    return np.array([heading, vel.vx, vel.ax, vel.wx, vel.phx, vel.vy, vel.ay, vel.wy, vel.phy])


def _pack_sampled(vel: FunctionVelocity, heading: float, dt: float, n_steps: int) -> np.ndarray:
    return np.concatenate([[heading, 0.5 * dt], sample_velocity(vel, dt, n_steps).ravel()])


def _pack_evasive(vel: EvasiveMotion, heading: float, dt: float, n_steps: int) -> np.ndarray:
    strategy = 0.0 if vel.strategy == "nearest" else 1.0
    return np.array([heading, strategy, vel.max_speed, *vel.gains.as_row()])


#: The built-in motions. Their rows: harmonic and evasive 9 entries; a sampled row is
#: [heading, h] and at least two velocity samples (its index is clamped into the table).
HARMONIC = register(
    InvaderMotion(
        "harmonic", params=(ConstantVelocity, SinusoidalVelocity), rates=harmonic_rates,
        pack=_pack_harmonic, min_params=9, builtin=True,
        description="constant or sinusoidal prescribed velocity (paper section 4)",
    )
)  # fmt: skip
SAMPLED = register(
    InvaderMotion(
        "sampled", params=FunctionVelocity, rates=sampled_rates, pack=_pack_sampled,
        min_params=6, builtin=True, description="a Python function of time, sampled",
    )
)  # fmt: skip
EVASIVE = register(
    InvaderMotion(
        "evasive", params=EvasiveMotion, rates=evasive_rates, pack=_pack_evasive,
        min_params=9, lanes=False, feature="evasive", builtin=True,
        description="an underactuated vessel fleeing the hunters",
    )
)  # fmt: skip
VelocityModel = Annotated[
    ConstantVelocity | SinusoidalVelocity | FunctionVelocity | EvasiveMotion | CoverMotion,
    Field(discriminator="kind"),
]
_MOTION_OF = {
    ConstantVelocity: HARMONIC, SinusoidalVelocity: HARMONIC, FunctionVelocity: SAMPLED,
    EvasiveMotion: EVASIVE, CoverMotion: COVER,
}  # fmt: skip
