"""Scenarios: everything one run needs, as frozen dataclasses, and their TOML files.

A :class:`Scenario` holds the hunters' initial states and ring slots, the invader, gains,
autopilot options, vessel parameters, disturbance and time grid. Files are TOML, validated
at the boundary by pydantic over these same dataclasses (:func:`scenario_from_dict`): every
error names the field and the bad value. :func:`scenario_to_toml` writes a file that loads
back to an equal scenario.

The built-ins ``paper-constant``, ``paper-sinusoidal`` and ``paper-disturbed`` are the §4
simulations with the printed gains.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
import pydantic
import tomli_w
from pydantic import ConfigDict, Discriminator, Tag, TypeAdapter

from .actuators import Limits
from .autopilot import GAIN_PRESETS, AutopilotOptions, Gains, gains_preset
from .current import Current
from .disturbance import Disturbance
from .engine import MIN_RANGE, KernelConfig
from .errors import ConfigError, check_finite, check_integer, check_nonnegative, check_positive
from .estimation import Sensing
from .invader import (
    ConstantVelocity,
    EvasiveMotion,
    FunctionVelocity,
    Invader,
    SinusoidalVelocity,
)
from .layout import ENV, SENSE
from .ring import assign_slots, even_slots, random_starts, slot_positions
from .safety import Safety
from .vessel import VesselParams

#: ``gains`` in a file: a preset name or a table; chosen by the input's type, so an error
#: is reported against the branch the user meant.
GainsField = Annotated[
    Annotated[Gains, Tag("table")] | Annotated[Literal["paper", "tuned"], Tag("preset")],
    Discriminator(lambda v: "preset" if isinstance(v, str) else "table"),
]


@dataclass(frozen=True, kw_only=True)
class Hunter:
    """One hunter: initial pose and body velocities, and its ring slot.

    (x, y) [m], ψ [rad], (u, v) [m/s], r [rad/s]; slot radius ``l_d`` [m] and bearing
    ``alpha_d`` [rad] (direction from the hunter to the invader at the slot). ``alpha_d``
    None spaces all hunters evenly: α_id = ring_phase + 2πi/N.
    """

    __pydantic_config__ = ConfigDict(extra="forbid")

    x: float
    y: float
    psi: float = 0.0
    u: float = 0.0
    v: float = 0.0
    r: float = 0.0
    l_d: float = 3.0
    alpha_d: float | None = None

    def __post_init__(self) -> None:
        for name in ("x", "y", "psi", "u", "v", "r"):
            check_finite(name, getattr(self, name))
        check_positive("l_d", self.l_d)
        if self.alpha_d is not None:
            check_finite("alpha_d", self.alpha_d)

    def initial_state(self) -> np.ndarray:
        """State row ``[x, y, ψ, u, v, r, 0, 0]`` (integrators start at zero)."""
        return np.array([self.x, self.y, self.psi, self.u, self.v, self.r, 0.0, 0.0])


@dataclass(frozen=True, kw_only=True)
class Settling:
    """The settling criterion: max|e_l| < ``distance`` [m] and max|e_α| < ``bearing`` [rad].

    The invader counts as *captured* once the criterion has held for ``hold`` [s].
    """

    __pydantic_config__ = ConfigDict(extra="forbid")

    distance: float = 0.1
    bearing: float = 0.05
    hold: float = 10.0

    def __post_init__(self) -> None:
        check_positive("distance", self.distance)
        check_positive("bearing", self.bearing)
        check_nonnegative("hold", self.hold)


@dataclass(frozen=True, kw_only=True)
class Scenario:
    """A complete, validated simulation set-up.

    ``dt`` [s] is the RK4 step, ``t_final`` [s] a whole number of steps; every
    ``record_every``-th step (and the last) is recorded. ``gains`` is a preset name
    (``"paper"``, ``"tuned"``) or :class:`Gains`; it is stored resolved. ``ring_rate`` ω
    [rad/s] rotates all slots, α_id(t) = α_id(0) + ω t (0: the paper's fixed ring).
    ``hunter_model`` ``"kinematic"`` replaces vessel and autopilot by ideal velocity tracking.
    ``slot_assignment`` ``"optimal"`` matches hunters to slots by least total travel.
    ``current``, ``limits``, ``safety`` and ``sensing`` are off by default.
    """

    __pydantic_config__ = ConfigDict(extra="forbid", arbitrary_types_allowed=True)

    name: str = "custom"
    description: str = ""
    dt: float = 0.01
    t_final: float = 100.0
    record_every: int = 1
    hunters: tuple[Hunter, ...] = ()
    invader: Invader = field(default_factory=Invader)
    gains: GainsField = "paper"
    autopilot: AutopilotOptions = field(default_factory=AutopilotOptions)
    vessel: VesselParams = field(default_factory=VesselParams)
    disturbance: Disturbance = field(default_factory=Disturbance)
    ring_phase: float = 0.0
    ring_rate: float = 0.0
    hunter_model: Literal["dynamic", "kinematic"] = "dynamic"
    settling: Settling = field(default_factory=Settling)
    slot_assignment: Literal["index", "optimal"] = "index"
    current: Current = field(default_factory=Current)
    limits: Limits = field(default_factory=Limits)
    safety: Safety = field(default_factory=Safety)
    sensing: Sensing = field(default_factory=Sensing)

    def __post_init__(self) -> None:
        if isinstance(self.gains, str):
            object.__setattr__(self, "gains", gains_preset(self.gains))
        object.__setattr__(self, "hunters", tuple(self.hunters))
        check_positive("dt", self.dt)
        check_positive("t_final", self.t_final)
        n = round(self.t_final / self.dt)
        if n < 1 or abs(n * self.dt - self.t_final) > 1e-9 * max(1.0, self.t_final):
            raise ConfigError(
                f"t_final ({self.t_final!r}) must be a whole number of steps dt ({self.dt!r})"
            )
        check_integer("record_every", self.record_every, 1)
        check_finite("ring_phase", self.ring_phase)
        check_finite("ring_rate", self.ring_rate)
        if not self.hunters:
            raise ConfigError("hunters: at least one hunter is required, got 0")
        given = [h.alpha_d is not None for h in self.hunters]
        if any(given) and not all(given):
            missing = [i for i, g in enumerate(given) if not g]
            raise ConfigError(
                f"hunters[{missing[0]}].alpha_d: give alpha_d for every hunter or for none "
                f"(none spaces them evenly)"
            )
        if self.sensing.kind == "kalman":
            try:
                self.sensing.every(self.dt)
            except ConfigError as exc:
                raise ConfigError(str(exc)) from None
        if self.hunter_model == "kinematic" and (self.limits.active or self.current.active):
            raise ConfigError(
                "hunter_model: 'kinematic' (ideal tracking) has no actuators or hull to drift; "
                "drop limits/current or use 'dynamic'"
            )
        for i, h in enumerate(self.hunters):
            dist = math.hypot(self.invader.x - h.x, self.invader.y - h.y)
            if dist < 1e3 * MIN_RANGE:
                raise ConfigError(
                    f"hunters[{i}] starts on the invader (x={h.x!r}, y={h.y!r}, distance "
                    f"{dist:.3g} m): its bearing to the invader is undefined"
                )

    @property
    def n_steps(self) -> int:
        """Number of RK4 steps, t_final / dt."""
        return round(self.t_final / self.dt)

    @property
    def n_hunters(self) -> int:
        """Number of hunters N."""
        return len(self.hunters)

    @property
    def gains_label(self) -> str:
        """The preset name the gains equal, or ``"custom"``."""
        for name, preset in GAIN_PRESETS.items():
            if self.gains == preset:
                return name
        return "custom"

    def slot_angles(self) -> np.ndarray:
        """α_id(0) of every slot, in hunter order before any assignment [rad], shape (N,)."""
        if self.hunters[0].alpha_d is not None:
            return np.array([h.alpha_d for h in self.hunters], dtype=float)
        return even_slots(self.n_hunters, self.ring_phase)

    def assigned_slots(self) -> np.ndarray:
        """α_id(0) each hunter actually takes: by index, or by least total travel."""
        angles = self.slot_angles()
        if self.slot_assignment == "index":
            return angles
        radii = np.array([h.l_d for h in self.hunters])
        starts = np.array([[h.x, h.y] for h in self.hunters])
        slots = slot_positions((self.invader.x, self.invader.y), radii, angles)
        return angles[assign_slots(starts, slots)]

    def env_row(self) -> np.ndarray:
        """The kernels' environment row (layout.ENV): current, limits, safety, sensing."""
        row = np.zeros(len(ENV))
        row[:SENSE] = [*self.current.as_row(), *self.limits.as_row(), *self.safety.as_row()]
        if self.sensing.kind == "kalman":
            row[SENSE : SENSE + 3] = [
                self.sensing.every(self.dt), self.sensing.noise, self.sensing.process_noise,
            ]  # fmt: skip
        return row

    def kernel_config(self) -> KernelConfig:
        """Which compiled parts this scenario needs."""
        current = "none"
        if self.current.active:
            current = "compensated" if self.current.compensate else "drift"
        return KernelConfig(
            hunter_model=self.hunter_model,
            invader_model=self.invader.model,
            disturbance="multisine" if self.disturbance.active else "none",
            autopilot=self.autopilot,
            current=current,
            limits="saturate" if self.limits.active else "none",
            safety="barrier" if self.safety.active else "none",
            sensing=self.sensing.kind,
        )

    def with_gains(self, gains: Gains | str) -> Scenario:
        """A copy with other gains (preset name or :class:`Gains`)."""
        return replace(self, gains=gains)

    def with_autopilot(self, kind: str) -> Scenario:
        """A copy with the ``"pid"`` or ``"model"`` autopilot."""
        if kind not in ("pid", "model"):
            raise ConfigError(f"autopilot: unknown kind {kind!r}; choose 'pid' or 'model'")
        return replace(self, autopilot=replace(self.autopilot, kind=kind))

    @property
    def features(self) -> tuple[str, ...]:
        """Names of the beyond-the-paper options this scenario switches on."""
        out = []
        if self.invader.model == "evasive":
            out.append("evasive")
        if self.sensing.kind != "truth":
            out.append("sensing")
        if self.limits.active:
            out.append("limits")
        if self.current.active:
            out.append("current")
        if self.safety.active:
            out.append("safety")
        if self.slot_assignment != "index" or self.n_hunters > 3:
            out.append("ring")
        return tuple(out)


_ADAPTER = TypeAdapter(Scenario)
#: pydantic puts the chosen union branch into error locations; users never wrote these.
_UNION_TAGS = {
    "velocity": {"constant", "sinusoidal", "function", "evasive"},
    "gains": {"table", "preset"},
}


def _format_loc(loc: tuple) -> str:
    out = ""
    for i, part in enumerate(loc):
        if isinstance(part, int):
            out += f"[{part}]"
        elif i > 0 and part in _UNION_TAGS.get(loc[i - 1], ()):
            continue  # pydantic's discriminated-union tag, not a key the user wrote
        else:
            out += f".{part}" if out else str(part)
    return out or "scenario"


def _format_error(err: dict) -> str:
    where = _format_loc(tuple(err["loc"]))
    kind = err["type"]
    if kind in ("unexpected_keyword_argument", "extra_forbidden"):
        return f"{where}: unknown key (value {err.get('input')!r})"
    if kind in ("missing_argument", "missing"):
        return f"{where}: required key is missing"
    msg = err["msg"].removeprefix("Value error, ")
    if kind == "value_error":
        return f"{where}: {msg}"
    return f"{where}: {msg} (got {err.get('input')!r})"


def scenario_from_dict(data: dict[str, Any], *, source: str = "scenario") -> Scenario:
    """Validate a plain dict (as read from TOML) into a :class:`Scenario`.

    Raises :class:`ConfigError` listing every problem, each with its field path.
    """
    try:
        return _ADAPTER.validate_python(data)
    except pydantic.ValidationError as exc:
        lines = [_format_error(e) for e in exc.errors()]
        raise ConfigError(f"{source}: invalid scenario\n  " + "\n  ".join(lines)) from None
    except ConfigError as exc:  # raised outside pydantic's validators
        raise ConfigError(f"{source}: {exc}") from None


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario TOML file."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"scenario file not found: {str(path)!r}")
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: not valid TOML: {exc}") from None
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{path}: not a UTF-8 text file: {exc}") from None
    return scenario_from_dict(data, source=str(path))


def _drop_none(obj: Any) -> Any:
    if isinstance(obj, dict):
        return {k: _drop_none(v) for k, v in obj.items() if v is not None}
    if isinstance(obj, list | tuple):
        return [_drop_none(v) for v in obj]
    return obj


def scenario_to_dict(scenario: Scenario) -> dict[str, Any]:
    """The scenario as plain data (TOML-ready: no None values, gains by preset name)."""
    if isinstance(scenario.invader.velocity, FunctionVelocity):
        raise ConfigError(
            "invader.velocity: a FunctionVelocity (Python callable) cannot be written to TOML"
        )
    data = _drop_none(asdict(scenario))
    if scenario.gains_label != "custom":
        data["gains"] = scenario.gains_label
    return data


def scenario_to_toml(scenario: Scenario) -> str:
    """TOML text that :func:`load_scenario` reads back to an equal scenario."""
    data = scenario_to_dict(scenario)
    # Scalars first, then tables, so the file reads top-down like the docs describe it.
    scalars = {k: v for k, v in data.items() if not isinstance(v, dict | list)}
    tables = {k: v for k, v in data.items() if isinstance(v, dict | list)}
    return tomli_w.dumps({**scalars, **tables})


# --------------------------------------------------------------------------------------
# Built-in scenarios: the paper's §4.

#: §4 initial conditions of the three hunters: (x, y, ψ).
PAPER_HUNTERS = (
    (1.0, 7.0, math.atan(4.0)),
    (5.0, 1.0, math.atan(1.0 / 4.0)),
    (2.0, 8.0, math.atan(1.0 / 3.0)),
)
#: §4 slots (ERRATA 12): l_id = 3 m, α_id = (−π/3, −π, π/3).
PAPER_SLOTS = ((3.0, -math.pi / 3.0), (3.0, -math.pi), (3.0, math.pi / 3.0))
#: The disturbance used for ``paper-disturbed``; the paper gives no values (ERRATA 11).
PAPER_DISTURBANCE = Disturbance(u=0.05, v=0.05, r=0.05, psi=0.01, seed=2019)


def _paper(
    name: str, description: str, velocity, disturbance: Disturbance | None = None
) -> Scenario:
    hunters = tuple(
        Hunter(x=x, y=y, psi=psi, l_d=ld, alpha_d=ad)
        for (x, y, psi), (ld, ad) in zip(PAPER_HUNTERS, PAPER_SLOTS, strict=True)
    )
    return Scenario(
        name=name,
        description=description,
        dt=0.01,
        t_final=100.0,
        hunters=hunters,
        # ψ_p is printed as atan(1/5) but V_p points elsewhere; the heading follows the
        # course here, which is what the headings converge to (ERRATA 8).
        invader=Invader(x=8.0, y=6.0, velocity=velocity),
        gains="paper",
        disturbance=Disturbance() if disturbance is None else disturbance,
    )


def _paper_builtins() -> tuple[Scenario, ...]:
    return (
        _paper(
            "paper-constant",
            "Paper §4, Figs. 3-6: three hunters, invader at constant V_p = (0.2, 0.1) m/s.",
            ConstantVelocity(vx=0.2, vy=0.1),
        ),
        _paper(
            "paper-sinusoidal",
            "Paper §4, Figs. 7-10: invader with V_p = (0.5, 0.5 sin(0.01 t)) m/s.",
            SinusoidalVelocity(vx=0.5, ay=0.5, wy=0.01),
        ),
        _paper(
            "paper-disturbed",
            "Paper §4, Figs. 11-12: the sinusoidal case with a bounded multisine "
            "disturbance on u, v, r, psi (amplitudes chosen here; the paper gives none).",
            SinusoidalVelocity(vx=0.5, ay=0.5, wy=0.01),
            PAPER_DISTURBANCE,
        ),
    )


def random_ring(name: str, description: str, n: int, seed: int, **changes: Any) -> Scenario:
    """N hunters placed at random (annulus 4–15 m, any heading) around a drifting invader.

    Slots are spaced evenly on a 5 m ring; tuned gains; 150 s. ``changes`` override fields.
    """
    starts = random_starts(n, np.random.default_rng(seed), r_min=4.0, r_max=15.0)
    hunters = tuple(Hunter(x=float(x), y=float(y), psi=float(psi), l_d=5.0) for x, y, psi in starts)
    fields = {
        "name": name,
        "description": description,
        "t_final": 150.0,
        "hunters": hunters,
        "invader": Invader(velocity=ConstantVelocity(vx=0.2, vy=0.1)),
        "gains": "tuned",
        **changes,
    }
    return Scenario(**fields)


def _beyond_builtins() -> tuple[Scenario, ...]:
    constant = BUILTINS_PAPER["paper-constant"]
    tuned = replace(constant, gains="tuned")
    evasive_starts = random_starts(6, np.random.default_rng(4), r_min=6.0, r_max=10.0)
    return (
        random_ring("ring-12", "Twelve hunters from random starts, slots taken by index.", 12, 12),
        random_ring(
            "ring-12-assigned",
            "ring-12 with slots assigned by least total travel (linear assignment).",
            12,
            12,
            slot_assignment="optimal",
        ),
        replace(
            tuned,
            name="rotating-ring",
            description="The paper's hunters circling the invader: alpha_d(t) = alpha_d(0) "
            "+ 0.05 t, with the feed-forward term and the model-based autopilot.",
            ring_rate=0.05,
            t_final=150.0,
            autopilot=AutopilotOptions(kind="model"),
        ),
        replace(
            tuned,
            name="evasive",
            description="Six speed-limited hunters (1 m/s) against an underactuated invader "
            "fleeing through the widest gap at 0.3 m/s; hunters see it only through a "
            "Kalman filter on 10 Hz position fixes (sigma 0.05 m).",
            hunters=tuple(
                Hunter(x=float(x), y=float(y), psi=float(p), l_d=3.0) for x, y, p in evasive_starts
            ),
            invader=Invader(heading=0.0, velocity=EvasiveMotion(strategy="gap", max_speed=0.3)),
            limits=Limits(tau1=2.436, tau3=0.3),
            sensing=Sensing(kind="kalman", period=0.1, noise=0.05, seed=1),
            t_final=200.0,
        ),
        replace(
            tuned,
            name="noisy-sensing",
            description="paper-constant (tuned) with the invader known only through a Kalman "
            "filter on 10 Hz position fixes with sigma = 0.2 m.",
            sensing=Sensing(kind="kalman", period=0.1, noise=0.2, seed=1),
        ),
        replace(
            tuned,
            name="saturated",
            description="paper-constant (tuned) with |tau1| <= 2 N and |tau3| <= 0.05 N m, "
            "integrators frozen while saturated (anti-windup).",
            limits=Limits(tau1=2.0, tau3=0.05),
        ),
        replace(
            tuned,
            name="current",
            description="paper-constant (tuned) in a 0.13 m/s current (0.1, -0.08) m/s that "
            "the paper's law ignores.",
            current=Current(vx=0.1, vy=-0.08),
        ),
        replace(
            tuned,
            name="current-compensated",
            description="The current scenario with the current fed into the law.",
            current=Current(vx=0.1, vy=-0.08, compensate=True),
        ),
        replace(
            tuned,
            name="crossing",
            description="Four hunters whose slots lie across the invader: the paths cross. "
            "A barrier-function filter keeps them 1 m apart.",
            hunters=CROSSING_HUNTERS,
            invader=Invader(velocity=ConstantVelocity(vx=0.0, vy=0.1)),
            safety=Safety(radius=1.0),
            t_final=120.0,
        ),
    )


#: Starts of ``crossing``: two pairs facing each other, each bound for the far side.
CROSSING_HUNTERS = (
    Hunter(x=-6.0, y=1.0, psi=0.0, l_d=3.0, alpha_d=math.pi - 0.6),
    Hunter(x=-6.0, y=-1.0, psi=0.0, l_d=3.0, alpha_d=math.pi + 0.6),
    Hunter(x=6.0, y=1.0, psi=math.pi, l_d=3.0, alpha_d=-0.6),
    Hunter(x=6.0, y=-1.0, psi=math.pi, l_d=3.0, alpha_d=0.6),
)
BUILTINS_PAPER: dict[str, Scenario] = {s.name: s for s in _paper_builtins()}
BUILTINS: dict[str, Scenario] = {**BUILTINS_PAPER, **{s.name: s for s in _beyond_builtins()}}


def get_scenario(name_or_path: str | Path) -> Scenario:
    """A built-in by name, or a scenario file by path."""
    key = str(name_or_path)
    if key in BUILTINS:
        return BUILTINS[key]
    path = Path(key)
    if path.suffix.lower() == ".toml" or path.exists():
        return load_scenario(path)
    raise ConfigError(
        f"unknown scenario {key!r}: not a built-in ({', '.join(BUILTINS)}) and no such file"
    )
