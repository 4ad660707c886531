"""Scenarios: everything one run needs, as frozen dataclasses, and their TOML files.

A :class:`Scenario` holds the hunters' initial states and ring slots, the invader, gains,
autopilot options, vessel parameters, disturbance and time grid. Files are TOML, validated
at the boundary by pydantic over these same dataclasses (:func:`scenario_from_dict`), in
strict mode: a number must be a number (``1`` and ``1.0`` both are; ``"0.01"`` and
``false`` are not), a boolean a boolean, an integer an integer. Every error names the field
and the bad value. The Python API checks the same in each dataclass's ``__post_init__``.
:func:`scenario_to_toml` writes a readable file that loads back to an equal scenario.

The built-ins ``paper-constant``, ``paper-sinusoidal`` and ``paper-disturbed`` are the §4
simulations with the printed gains; the others show the options beyond the paper.
"""

from __future__ import annotations

import datetime
import difflib
import json
import math
import tomllib
from dataclasses import MISSING, asdict, dataclass, field, fields, is_dataclass, replace
from pathlib import Path
from typing import Annotated, Any, Literal, get_args

import numpy as np
import pydantic
import tomli_w
from pydantic import ConfigDict, Discriminator, Tag, TypeAdapter

from ..control.autopilot import GAIN_PRESETS, AutopilotOptions, Gains, gains_preset
from ..engine import MIN_RANGE, KernelConfig
from ..engine.config import HunterModel
from ..errors import (
    MAX_ANGLE,
    MAX_COORDINATE,
    MAX_SPEED,
    ConfigError,
    check_choice,
    check_finite,
    check_instance,
    check_integer,
    check_nonnegative,
    check_positive,
    check_str,
    format_duration,
    pydantic_problem,
    set_checked,
)
from ..errors import short_repr as _short
from ..geometry.ring import assign_slots, even_slots, random_starts, slot_positions
from ..hulls.paper import VesselParams
from ..invaders.cover import CoverMotion
from ..invaders.motion import (
    ConstantVelocity,
    EvasiveMotion,
    FunctionVelocity,
    Invader,
    SinusoidalVelocity,
)
from ..layout import SLOT
from ..options import kinds as option_kinds
from ..options.current import Current
from ..options.disturbance import Disturbance
from ..options.faults import Faults
from ..options.limits import Limits
from ..options.obstacles import Obstacles
from ..options.safety import Safety
from ..options.sensing import Sensing
from ..options.waves import Waves
from ..options.wind import Wind
from ..parts import Choice, look_in, resolve

#: Most RK4 steps (t_final / dt) a scenario may have. At the engine's measured ~2.5e6
#: vehicle-steps/s (one thread, docs/performance.md) this is ~2 min for three hunters and
#: ~7 min for twelve; a step count beyond it is refused with the time it would take.
MAX_STEPS = 100_000_000
#: Measured engine throughput used for that estimate [vehicle-steps/s] (B = 1, one thread).
ENGINE_THROUGHPUT = 2.5e6
#: Largest scenario file read [bytes]; a twelve-hunter file is ~3 kB.
MAX_FILE_BYTES = 16 * 2**20

SlotAssignment = Literal["index", "optimal"]

#: ``gains`` in a file: a preset name or a table; chosen by the input's type, so an error
#: is reported against the branch the user meant (a table's fields, or the preset names).
GainsField = Annotated[
    Annotated[Gains, Tag("table")] | Annotated[Literal["paper", "tuned"], Tag("preset")],
    Discriminator(lambda v: "table" if isinstance(v, dict | Gains) else "preset"),
]


@dataclass(frozen=True, kw_only=True)
class Hunter:
    """One hunter: initial pose and body velocities, and its ring slot.

    (x, y) [m], ψ [rad], (u, v) [m/s], r [rad/s]; slot radius ``l_d`` [m] and bearing
    ``alpha_d`` [rad] (direction from the hunter to the invader at the slot). ``alpha_d``
    None spaces all hunters evenly: α_id = ring_phase + 2πi/N. Positions and ``l_d`` are
    limited to ±1e9 m, speeds to ±1e3 m/s and angles to ±1e6 rad (usvhunt.errors).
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
        for name in ("x", "y"):
            set_checked(self, name, check_finite(name, getattr(self, name), MAX_COORDINATE, "m"))
        for name in ("u", "v"):
            set_checked(self, name, check_finite(name, getattr(self, name), MAX_SPEED, "m/s"))
        set_checked(self, "psi", check_finite("psi", self.psi, MAX_ANGLE, "rad"))
        set_checked(self, "r", check_finite("r", self.r))
        set_checked(self, "l_d", check_positive("l_d", self.l_d, MAX_COORDINATE, "m"))
        if self.alpha_d is not None:
            set_checked(self, "alpha_d", check_finite("alpha_d", self.alpha_d, MAX_ANGLE, "rad"))

    def initial_state(self) -> np.ndarray:
        """State row ``[x, y, ψ, u, v, r, 0, 0]`` (integrators start at zero)."""
        return np.array([self.x, self.y, self.psi, self.u, self.v, self.r, 0.0, 0.0])


@dataclass(frozen=True, kw_only=True)
class Settling:
    """When the hunters count as settled, and when the invader counts as captured.

    The *criterion* at time t is max_i |e_l,i| < ``distance`` [m] and
    max_i |e_α,i| < ``bearing`` [rad] over all hunters i (checked at every step).

    - **Settled**: the criterion holds throughout a final interval that reaches the
      end of the run and lasts at least ``hold`` [s]. The *settling time* is the start of
      that final interval: the last entry into the band, after which the criterion holds
      to the end. Entering the band early and leaving it again does not count; a run whose
      final interval in the band is shorter than ``hold`` has not settled.
    - **Captured**: the first time the criterion has held continuously for ``hold`` [s];
      the *capture time* is that instant (the end of the first such interval). A capture
      stands even if the band is left later.

    With ``hold`` = 0, settled means "in the band from the settling time to the end" and
    the capture time is the first step in the band.
    """

    __pydantic_config__ = ConfigDict(extra="forbid")

    distance: float = 0.1
    bearing: float = 0.05
    hold: float = 10.0

    def __post_init__(self) -> None:
        set_checked(self, "distance", check_positive("distance", self.distance))
        set_checked(self, "bearing", check_positive("bearing", self.bearing))
        set_checked(self, "hold", check_nonnegative("hold", self.hold))


def preset_gains(name: str, vessel: Any = None) -> Gains:
    """The gain preset ``name`` for a hull (:data:`~usvhunt.control.autopilot.GAIN_PRESETS`).

    A vessel part may declare its own presets (:attr:`~usvhunt.parts.VesselModel.gains`,
    e.g. a ``tuned`` autopilot designed for that hull); those come first. ``vessel`` is a
    scenario's vessel (:class:`VesselParams`: the paper's hull; a :class:`Choice`), a
    scenario file's ``[vessel]`` table, or None (the paper's hull).
    """
    part = None
    if isinstance(vessel, Choice):
        part = vessel.part
    elif isinstance(vessel, dict) and "kind" in vessel:
        part = resolve("vessel", vessel["kind"])
    own = getattr(part, "gains", {})
    return own[name] if name in own else gains_preset(name)


#: The parts of a scenario and the class each must be (checked in the Python API).
_PART_TYPES: dict[str, type | tuple[type, ...]] = {
    "invader": Invader,
    "gains": Gains,
    "autopilot": AutopilotOptions,
    "law": Choice,
    "vessel": (VesselParams, Choice),
    "settling": Settling,
    # and every option's parameter dataclass (usvhunt.options)
    **{name: kind.params for name, kind in option_kinds().items()},
}


def _with_option_fields(cls: type) -> type:
    """Add one field per option (its parameters, off by default) before ``dataclass``."""
    for name, kind in option_kinds().items():
        cls.__annotations__[name] = kind.params
        setattr(cls, name, field(default_factory=kind.params))
    return cls


@dataclass(frozen=True, kw_only=True)
@_with_option_fields
class Scenario:
    """A complete, validated simulation set-up.

    ``dt`` [s] is the RK4 step, ``t_final`` [s] a whole number of steps, at most
    :data:`MAX_STEPS` of them; every ``record_every``-th step (1 … n_steps) and the last is
    recorded. ``gains`` is a preset name (``"paper"``, ``"tuned"``) or :class:`Gains`; it
    is stored resolved. ``ring_rate`` ω [rad/s] rotates all slots,
    α_id(t) = α_id(0) + ω t (0: the paper's fixed ring). ``hunter_model`` ``"kinematic"``
    replaces vessel and autopilot by ideal velocity tracking. ``slot_assignment``
    ``"optimal"`` matches hunters to slots by least total travel. Every option of
    :mod:`usvhunt.options` is a field of its own name holding its parameters (``current``,
    ``disturbance``, ``limits``, ``safety``, ``sensing``, ...), off by default; with a
    safety radius, no two hunters may start closer than it. ``law`` is the hunting law, a
    :class:`~usvhunt.parts.Choice` of kind ``"law"`` (the paper's by default, its k from
    ``gains``); ``vessel`` the paper's hull (:class:`VesselParams`) or a ``Choice`` of kind
    ``"vessel"``; a user's invader motion is a ``Choice`` of kind ``"invader"`` as
    ``invader.velocity``.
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
    law: Choice = field(default_factory=lambda: Choice("law", "paper"))
    vessel: VesselParams = field(default_factory=VesselParams)
    ring_phase: float = 0.0
    ring_rate: float = 0.0
    hunter_model: HunterModel = "dynamic"
    settling: Settling = field(default_factory=Settling)
    slot_assignment: SlotAssignment = "index"

    def __post_init__(self) -> None:
        self._check_types()
        self._check_time_grid()
        given = [h.alpha_d is not None for h in self.hunters]
        if any(given) and not all(given):
            missing = [i for i, g in enumerate(given) if not g]
            raise ConfigError(
                f"hunters[{missing[0]}].alpha_d: give alpha_d for every hunter or for none "
                f"(none spaces them evenly)"
            )
        chosen = self.option_parts()
        dynamic = [n for n, k in option_kinds().items() if k.dynamic_only and chosen[n] != k.off]
        if self.hunter_model == "kinematic" and dynamic:
            raise ConfigError(
                "hunter_model: 'kinematic' (ideal tracking) has no actuators or hull to drift; "
                f"drop {'/'.join(dynamic)} or use 'dynamic'"
            )
        for i, h in enumerate(self.hunters):
            dist = math.hypot(self.invader.x - h.x, self.invader.y - h.y)
            if dist < 1e3 * MIN_RANGE:
                raise ConfigError(
                    f"hunters[{i}] starts on the invader (x={h.x!r}, y={h.y!r}, distance "
                    f"{dist:.3g} m): its bearing to the invader is undefined"
                )
        for name, kind in option_kinds().items():
            if kind.check is not None:
                kind.check(getattr(self, name), self)

    def _check_types(self) -> None:
        """Every field of the right type (the Python API gets no pydantic), normalised."""
        set_checked(self, "name", check_str("name", self.name))
        set_checked(self, "description", check_str("description", self.description))
        if isinstance(self.gains, str):
            check_instance("vessel", self.vessel, _PART_TYPES["vessel"])
            set_checked(self, "gains", preset_gains(self.gains, self.vessel))
        for name, kind in _PART_TYPES.items():
            check_instance(name, getattr(self, name), kind)
        for name in ("law", "vessel"):
            value = getattr(self, name)
            if isinstance(value, Choice) and value.kind != name:
                raise ConfigError(
                    f"{name}: a Choice of kind {name!r} is needed, got {value.kind!r}", field=name
                )
        hunters = self.hunters
        if isinstance(hunters, Hunter) or not isinstance(hunters, tuple | list):
            raise ConfigError(
                f"hunters must be a tuple of Hunter, got {type(hunters).__name__} {hunters!r}",
                field="hunters",
            )
        for i, h in enumerate(hunters):
            check_instance(f"hunters[{i}]", h, Hunter)
        set_checked(self, "hunters", tuple(hunters))
        if not self.hunters:
            raise ConfigError("hunters: at least one hunter is required, got 0")
        set_checked(
            self, "ring_phase", check_finite("ring_phase", self.ring_phase, MAX_ANGLE, "rad")
        )
        set_checked(self, "ring_rate", check_finite("ring_rate", self.ring_rate))
        check_choice("hunter_model", self.hunter_model, get_args(HunterModel))
        check_choice("slot_assignment", self.slot_assignment, get_args(SlotAssignment))

    def _check_time_grid(self) -> None:
        """dt, t_final a whole number of steps, at most MAX_STEPS; record_every in range."""
        set_checked(self, "dt", check_positive("dt", self.dt))
        set_checked(self, "t_final", check_positive("t_final", self.t_final))
        ratio = self.t_final / self.dt  # may overflow to inf (t_final = 1e300, dt = 1e-300)
        if not ratio <= MAX_STEPS:
            n = self.n_hunters
            seconds = ratio * n / ENGINE_THROUGHPUT
            need = f"about {format_duration(seconds)}" if math.isfinite(seconds) else "forever"
            raise ConfigError(
                f"t_final / dt = {self.t_final!r} / {self.dt!r} = {ratio:.3g} steps, more than "
                f"the maximum of {MAX_STEPS:,} (usvhunt.scenario.MAX_STEPS): at the engine's "
                f"~{ENGINE_THROUGHPUT:.2g} vehicle-steps/s, {n} hunter{'s' * (n != 1)} would "
                f"need {need}; use a larger dt or a shorter t_final"
            )
        n = round(ratio)
        if n < 1 or abs(n * self.dt - self.t_final) > 1e-9 * max(1.0, self.t_final):
            raise ConfigError(
                f"t_final ({self.t_final!r}) must be a whole number of steps dt ({self.dt!r})"
            )
        every = check_integer("record_every", self.record_every, 1, n)
        set_checked(self, "record_every", every)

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
        """The preset name the gains equal (the hull's own presets first), or ``"custom"``."""
        for name, preset in {**GAIN_PRESETS, **self.vessel_choice.part.gains}.items():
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
        """The kernels' environment row (layout.ENV): every option's slice, in order."""
        values = [v for n, k in option_kinds().items() for v in k.row(getattr(self, n), self)]
        return np.array(values, dtype=float)

    def option_parts(self) -> dict[str, str]:
        """The part each option's parameters select, by option name (``"none"`` when off)."""
        return {name: kind.choose(getattr(self, name)) for name, kind in option_kinds().items()}

    @property
    def vessel_choice(self) -> Choice:
        """The vessel part and its parameters (the paper's hull for a :class:`VesselParams`)."""
        if isinstance(self.vessel, Choice):
            return self.vessel
        return Choice("vessel", "paper", self.vessel)

    @property
    def nominal_vessel(self) -> VesselParams:
        """The diagonal model of the hull that the autopilot and an evasive invader use."""
        choice = self.vessel_choice
        return choice.part.nominal_params(choice.params)

    def slot_rows(self) -> np.ndarray:
        """The kernels' slot rows (layout.SLOT) in assignment order, shape (N, 3)."""
        rows = np.empty((self.n_hunters, len(SLOT)))
        rows[:, 0] = [h.l_d for h in self.hunters]
        rows[:, 1] = self.assigned_slots()
        rows[:, 2] = self.ring_rate
        return rows

    def kernel_config(self) -> KernelConfig:
        """Which compiled parts this scenario needs."""
        return KernelConfig(
            hunter_model=self.hunter_model,
            law=self.law.part,
            vessel=self.vessel_choice.part,
            invader=self.invader.motion,
            autopilot=self.autopilot,
            **self.option_parts(),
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
        """Names of the beyond-the-paper options this scenario switches on.

        The parts' features (:attr:`KernelConfig.features`: ``evasive``, ``sensing``,
        ``limits``, ``current``, ``safety``), then ``ring`` for more than three hunters or
        assigned slots.
        """
        out = list(self.kernel_config().features)
        if self.slot_assignment != "index" or self.n_hunters > 3:
            out.append("ring")
        return tuple(out)


_ADAPTER = TypeAdapter(Scenario)
#: pydantic puts the chosen union branch into error locations; users never wrote these.
_UNION_TAGS = {
    "velocity": {"constant", "sinusoidal", "function", "evasive", "cover"},
    "gains": {"table", "preset"},
}
#: The invader velocity kinds a file can give (``function`` needs Python code).
_FILE_VELOCITY_KINDS = ("constant", "sinusoidal", "evasive", "cover")


def _format_loc(loc: tuple) -> str:
    out = ""
    for i, part in enumerate(loc):
        if isinstance(part, int):
            out += f"[{part}]"
        elif i > 0 and part in _UNION_TAGS.get(loc[i - 1], ()):
            continue  # pydantic's discriminated-union tag, not a key the user wrote
        else:
            out += f".{part}" if out else str(part)
    return out


#: The class behind each union tag pydantic puts into an error location.
_TAG_CLASSES: dict[str, type] = {
    "constant": ConstantVelocity,
    "sinusoidal": SinusoidalVelocity,
    "function": FunctionVelocity,
    "evasive": EvasiveMotion,
    "cover": CoverMotion,
    "table": Gains,
}


def _class_at(loc: tuple) -> type | None:
    """The dataclass whose keys the last element of ``loc`` is among (None if unknown)."""
    cls: type | None = Scenario
    for i, part in enumerate(loc[:-1]):
        if isinstance(part, int):
            continue
        if i > 0 and part in _UNION_TAGS.get(loc[i - 1], ()):
            cls = _TAG_CLASSES.get(part)
        elif cls is Scenario and part == "hunters":
            cls = Hunter
        elif cls is not None:
            spec = {f.name: f for f in fields(cls)}.get(part)
            if spec is None:
                return None
            default = spec.default if spec.default_factory is MISSING else spec.default_factory()
            cls = type(default) if is_dataclass(default) else None
    return cls


def _suggest(loc: tuple) -> str:
    """``"; did you mean 'alpha_d'?"`` for a misspelt key, else ``""``."""
    cls = _class_at(loc)
    if cls is None or not loc or not isinstance(loc[-1], str):
        return ""
    close = difflib.get_close_matches(loc[-1], [f.name for f in fields(cls)], n=1, cutoff=0.6)
    return f"; did you mean {close[0]!r}?" if close else ""


def _format_error(err: dict) -> str:
    """One line per pydantic error: ``path: what is wrong (got value)``."""
    where = _format_loc(tuple(err["loc"]))
    kind = err["type"]
    if kind == "union_tag_not_found":
        return f"{where}.kind: required key is missing; choose one of {_FILE_VELOCITY_KINDS}"
    if kind == "union_tag_invalid":
        tag = err.get("ctx", {}).get("tag")
        return f"{where}.kind: unknown kind {tag!r}; choose one of {_FILE_VELOCITY_KINDS}"
    if kind != "value_error":
        where = where or "scenario"
    return pydantic_problem(err, where, hint=_suggest(tuple(err["loc"])))


def _plain(value: Any, where: str) -> Any:
    """``value`` as JSON-ready data (numpy scalars → Python), or ConfigError naming ``where``.

    TOML also has dates and times; no scenario field takes one.
    """
    if isinstance(value, dict):
        out = {}
        for key, item in value.items():
            if not isinstance(key, str):
                raise ConfigError(f"{where or 'scenario'}: key {key!r} is not a string")
            out[key] = _plain(item, f"{where}.{key}" if where else key)
        return out
    if isinstance(value, list | tuple):
        return [_plain(item, f"{where}[{i}]") for i, item in enumerate(value)]
    if value is None or isinstance(value, bool | int | float | str):
        return value
    if isinstance(value, np.bool_):
        return bool(value)
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.floating):
        return float(value)
    if isinstance(value, datetime.date | datetime.time):
        raise ConfigError(f"{where}: a date/time is not a valid value here (got {value!r})")
    raise ConfigError(
        f"{where}: expected a number, string, boolean, table or array, "
        f"got {type(value).__name__} {_short(value)}"
    )


def scenario_from_dict(data: dict[str, Any], *, source: str = "scenario") -> Scenario:
    """Validate a plain dict (as read from TOML) into a :class:`Scenario`, strictly.

    Strict means: a float field takes an int or a float, never a bool or a string; an int
    field takes only an int; a bool field only a bool; a Literal only one of its strings.
    The dict is validated as JSON (pydantic's strict JSON mode accepts tables for
    dataclasses and arrays for tuples, which its strict Python mode does not); inf and NaN
    pass through JSON and are refused by the dataclasses' own checks. Raises
    :class:`ConfigError` naming the field path and value of every problem: one line for
    one problem, else a header line and one indented line per problem.
    """
    try:
        if not isinstance(data, dict):
            raise ConfigError(f"expected a table of scenario keys, got {_short(data)}")
        invader = data.get("invader")
        velocity = invader.get("velocity") if isinstance(invader, dict) else None
        if isinstance(velocity, dict) and velocity.get("kind") == "function":
            raise ConfigError(
                "invader.velocity.kind: 'function' needs a Python callable and cannot be "
                f"given in a file; choose one of {_FILE_VELOCITY_KINDS}"
            )
        data, choices = _split_choices(data)
        try:
            text = json.dumps(_plain(data, ""), allow_nan=True)
        except RecursionError:
            raise ConfigError("arrays or tables nested too deeply") from None
        scenario = _ADAPTER.validate_json(text, strict=True)
        if not choices:
            return scenario
        changes = {k: v for k, v in choices.items() if k != "velocity"}
        if "velocity" in choices:
            changes["invader"] = replace(scenario.invader, velocity=choices["velocity"])
        return replace(scenario, **changes)
    except pydantic.ValidationError as exc:
        lines = [_format_error(e) for e in exc.errors()]
        if len(lines) == 1:  # the usual case: one line, "file: field: problem (got value)"
            raise ConfigError(f"{source}: {lines[0]}") from None
        head = f"{source}: invalid scenario ({len(lines)} problems)\n  "
        raise ConfigError(head + "\n  ".join(lines)) from None
    except ConfigError as exc:  # raised outside pydantic's validators
        raise ConfigError(f"{source}: {exc}") from None


#: Tables that name a part with ``kind``: (path in the file, part kind, kinds that are
#: ordinary dataclass tables validated with the scenario).
_CHOICE_TABLES = (
    (("law",), "law", ()),
    (("vessel",), "vessel", ()),
    (("invader", "velocity"), "invader", (*_FILE_VELOCITY_KINDS, "function")),
)


def _split_choices(data: dict[str, Any]) -> tuple[dict[str, Any], dict[str, Choice]]:
    """Take the part tables out of ``data`` and validate them.

    They are ``[law]``, a ``[vessel]`` with a ``kind``, and a user's ``[invader.velocity]``;
    each is validated with its part's parameter dataclass (strictly, like the rest);
    returns the remaining data and the choices.
    """
    choices: dict[str, Choice] = {}
    data = dict(data)
    for path, kind, plain in _CHOICE_TABLES:
        parent = data
        for key in path[:-1]:
            parent = parent.get(key) if isinstance(parent, dict) else None
        table = parent.get(path[-1]) if isinstance(parent, dict) else None
        if not isinstance(table, dict) or (path != ("law",) and "kind" not in table):
            continue
        if table.get("kind") in plain:
            continue
        where = ".".join(path)
        choices[path[-1]] = _choice_from_table(kind, table, where)
        # copy the parents on the way, so the caller's dict is left as it was
        node = data
        for key in path[:-1]:
            node[key] = dict(node[key])
            node = node[key]
        del node[path[-1]]
    return data, choices


def _choice_from_table(kind: str, table: dict[str, Any], where: str) -> Choice:
    # None is "not given" (TOML has no null; the sweep's base data keeps unset fields)
    rest = {key: value for key, value in table.items() if value is not None}
    ref = rest.pop("kind", "paper")
    if not isinstance(ref, str):
        raise ConfigError(f"{where}.kind must be a string, got {_short(ref)}")
    from ..parts import resolve

    if kind == "invader" and ":" not in ref:
        # the built-in motions are chosen by their velocity tables' kinds in a file
        close = difflib.get_close_matches(ref, _FILE_VELOCITY_KINDS, n=1)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        raise ConfigError(
            f"{where}.kind: unknown kind {ref!r}{hint}; choose one of "
            f"{_FILE_VELOCITY_KINDS} or give your own motion as 'module:attr'"
        )
    try:
        part = resolve(kind, ref)
    except ConfigError as exc:
        raise ConfigError(str(exc).replace(f"{kind}.kind", f"{where}.kind", 1)) from None
    classes = part.params if isinstance(part.params, tuple) else (part.params,)
    names = [f.name for f in fields(classes[0])]
    for key in rest:  # a user's dataclass need not forbid extra keys: refuse them here
        if key not in names:
            close = difflib.get_close_matches(key, names, n=1, cutoff=0.6)
            hint = f"; did you mean {close[0]!r}?" if close else ""
            raise ConfigError(
                f"{where}.{key}: unknown key (value {_short(rest[key])}){hint}; the "
                f"{kind} {ref!r} takes {names}"
            )
    try:
        text = json.dumps(_plain(rest, where), allow_nan=True)
        params = TypeAdapter(classes[0]).validate_json(text, strict=True)
    except pydantic.ValidationError as exc:
        lines = [_format_error({**e, "loc": (*where.split("."), *e["loc"])}) for e in exc.errors()]
        if len(lines) == 1:
            raise ConfigError(lines[0]) from None
        raise ConfigError(f"{where}: {len(lines)} problems\n  " + "\n  ".join(lines)) from None
    return Choice(kind, part, params)


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario TOML file (UTF-8, at most :data:`MAX_FILE_BYTES`).

    Every way of failing to read it (missing, a directory, no permission, too large, not
    UTF-8, not TOML) is a one-line :class:`ConfigError` naming the path. A user's module
    the file names (``kind = "my_laws:spaced"``) is also looked for in the file's folder.
    """
    path = Path(path)
    if path.is_dir():
        raise ConfigError(f"{path}: is a directory, not a scenario file")
    if not path.exists():
        raise ConfigError(f"scenario file not found: {str(path)!r}")
    try:
        with path.open("rb") as handle:
            raw = handle.read(MAX_FILE_BYTES + 1)
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read the scenario file: {exc.strerror or exc}") from None
    if len(raw) > MAX_FILE_BYTES:
        raise ConfigError(f"{path}: larger than {MAX_FILE_BYTES // 2**20} MiB, not a scenario file")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ConfigError(
            f"{path}: not a UTF-8 text file (byte {raw[exc.start]:#04x} at offset {exc.start})"
        ) from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: not valid TOML: {exc}") from None
    except RecursionError:
        raise ConfigError(f"{path}: arrays or tables nested too deeply") from None
    look_in(path.parent)  # a user's module named in the file is found beside it
    return scenario_from_dict(data, source=str(path))


def _drop_none(obj: Any) -> Any:
    if isinstance(obj, dict):
        return {k: _drop_none(v) for k, v in obj.items() if v is not None}
    if isinstance(obj, list | tuple):
        return [_drop_none(v) for v in obj]
    return obj


def scenario_data(obj: Any) -> Any:
    """Nested plain data of a scenario (or any of its dataclasses), None values kept.

    A part :class:`Choice` becomes the table a file gives it (``{"kind": ..., **params}``),
    other dataclasses their fields, tuples lists. Every field is present, so a sweep path
    finds each one (``limits.tau1``, ``hunters[0].alpha_d``).
    """
    if isinstance(obj, Choice):
        return scenario_data(obj.as_dict())
    if is_dataclass(obj) and not isinstance(obj, type):
        return {f.name: scenario_data(getattr(obj, f.name)) for f in fields(obj)}
    if isinstance(obj, dict):
        return {k: scenario_data(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [scenario_data(v) for v in obj]
    return obj


def scenario_to_dict(scenario: Scenario) -> dict[str, Any]:
    """The scenario as plain data (TOML-ready: no None values, gains by preset name).

    Every field is present (defaults included); :func:`scenario_from_dict` reads it back.
    """
    if isinstance(scenario.invader.velocity, FunctionVelocity):
        raise ConfigError(
            "invader.velocity: a FunctionVelocity (Python callable) cannot be written to TOML"
        )
    data = _drop_none(scenario_data(scenario))
    if scenario.gains_label != "custom":
        data["gains"] = scenario.gains_label
    return data


# --- TOML writing ----------------------------------------------------------------------

#: Optional parts left out of :func:`scenario_to_toml` when switched off and at their
#: defaults (they then load back equal); each is named in the file's header comment.
_OPTIONAL_PARTS = ("law", *option_kinds())
#: Hunter fields left out when exactly +0.0: a start at rest.
_REST_FIELDS = ("u", "v", "r")
#: Fields in radians, by (table, key): written with a trailing comment in degrees.
_ANGLES = {
    ("", "ring_phase"),
    ("hunters", "psi"),
    ("hunters", "alpha_d"),
    ("invader", "heading"),
    ("invader.velocity", "phx"),
    ("invader.velocity", "phy"),
    ("settling", "bearing"),
    # and every option's angles (its fields of unit "rad")
    *((n, key) for n, k in option_kinds().items() for key, u in k.units.items() if u == "rad"),
}
#: Units of the other fields, by table: written as a trailing comment.
_UNITS = {
    "": {"dt": "s", "t_final": "s", "ring_rate": "rad/s"},
    "hunters": {
        **dict.fromkeys(("x", "y", "l_d"), "m"),
        **dict.fromkeys(("u", "v"), "m/s"),
        "r": "rad/s",
    },
    "invader": {"x": "m", "y": "m"},
    "invader.velocity": {
        **dict.fromkeys(("vx", "vy", "ax", "ay", "max_speed"), "m/s"),
        **dict.fromkeys(("wx", "wy"), "rad/s"),
    },
    "gains": {"k": "1/s"},
    "gains.model": {"k_u": "1/s", "omega": "rad/s"},
    "vessel": {
        **dict.fromkeys(("m11", "m22"), "kg"),
        "m33": "kg m^2",
        **dict.fromkeys(("d11", "d22"), "kg/s"),
        "d33": "kg m^2/s",
    },
    "settling": {"distance": "m", "hold": "s"},
    # and every option's units (its declaration)
    **{n: {key: u for key, u in k.units.items() if u != "rad"} for n, k in option_kinds().items()},
}


def field_unit(table: str, key: str) -> str | None:
    """The unit of scenario field ``key`` of ``table``, or None where it has none.

    ``table`` is "" for the top level, else e.g. ``"hunters"`` or ``"invader.velocity"``;
    angles are ``"rad"``.
    """
    if (table, key) in _ANGLES:
        return "rad"
    return _UNITS.get(table, {}).get(key)


def _is_off(scenario: Scenario, name: str) -> bool:
    part = getattr(scenario, name)
    if isinstance(part, Choice):  # the paper's law at its defaults
        return part == Choice(part.kind, "paper")
    return part == type(part)()


def _toml_scalar(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int | float):
        return repr(value)  # shortest text that reads back to the same double (or int)
    if isinstance(value, str):
        return tomli_w.dumps({"v": value}).partition(" = ")[2].rstrip("\n")
    if isinstance(value, list):
        return "[" + ", ".join(_toml_scalar(v) for v in value) + "]"
    raise TypeError(f"cannot write {value!r} as a TOML value")


def _toml_line(table: str, key: str, value: Any) -> str:
    """``key = value``, with the value in degrees or its unit as a trailing comment."""
    text = f"{key} = {_toml_scalar(value)}"
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        return text
    if (table, key) in _ANGLES:
        return f"{text}  # {math.degrees(value):.2f} deg"
    unit = _UNITS.get(table, {}).get(key)
    return f"{text}  # {unit}" if unit else text


def _toml_table(lines: list[str], header: str, table: dict[str, Any], array: bool) -> None:
    """Append ``table`` under ``header``: its keys, then its sub-tables; no empty headers."""
    scalars = {k: v for k, v in table.items() if not isinstance(v, dict) and not _is_rows(v)}
    tables = {k: v for k, v in table.items() if isinstance(v, dict) or _is_rows(v)}
    if scalars or array:
        lines.append("")
        lines.append(f"[[{header}]]" if array else f"[{header}]")
        lines.extend(_toml_line(header, k, v) for k, v in scalars.items())
    for key, value in tables.items():
        _toml_value_table(lines, f"{header}.{key}", value)


def _is_rows(value: Any) -> bool:
    return isinstance(value, list) and bool(value) and all(isinstance(v, dict) for v in value)


def _toml_value_table(lines: list[str], header: str, value: Any) -> None:
    if _is_rows(value):
        for row in value:
            _toml_table(lines, header, row, array=True)
    else:
        _toml_table(lines, header, value, array=False)


def _hunter_rows(scenario: Scenario) -> list[dict[str, Any]]:
    rows = []
    for h in scenario.hunters:
        row = _drop_none(asdict(h))
        for name in _REST_FIELDS:
            if row[name] == 0.0 and math.copysign(1.0, row[name]) > 0:
                del row[name]
        rows.append(row)
    return rows


def scenario_to_toml(scenario: Scenario) -> str:
    """A readable TOML text that :func:`load_scenario` reads back to an equal scenario.

    Top-level keys first, then one ``[[hunters]]`` table per hunter and the parts as
    tables. Angles carry a trailing comment in degrees and times, distances and limits
    their unit. Left out, because they load back to the same values: optional parts that
    are off and at their defaults (named in the header comment), hunters' zero initial
    velocities, and a table with no keys of its own (TOML needs no empty parent headers).
    Floats are written as Python's shortest round-trip repr, so every value reads back to
    the same double.
    """
    data = scenario_to_dict(scenario)
    off = [name for name in _OPTIONAL_PARTS if _is_off(scenario, name)]
    for name in off:
        del data[name]
    data["hunters"] = _hunter_rows(scenario)
    lines = [
        f"# usvhunt scenario {scenario.name!r}: SI units, angles in rad (degrees in comments).",
    ]
    if off:
        lines.append(f"# Off (defaults, not written): {', '.join(off)}.")
    lines.append("")
    for key, value in data.items():
        if not isinstance(value, dict) and not _is_rows(value):
            lines.append(_toml_line("", key, value))
    for key, value in data.items():
        if isinstance(value, dict) or _is_rows(value):
            _toml_value_table(lines, key, value)
    return "\n".join(lines) + "\n"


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
            name="bearing-only",
            description="paper-constant (tuned) with limited sensing: each hunter detects the "
            "invader within 30 m and +-90 deg of its bow and measures only its bearing "
            "(sigma 1 deg); GNSS-like own pose (sigma 0.5 m, 1 deg); the team fuses the "
            "bearings in a pseudo-linear Kalman filter cued at t = 0 (sigma 5 m).",
            sensing=Sensing(
                kind="bearing",
                period=0.1,
                range=30.0,
                fov=math.radians(90.0),
                bearing_noise=math.radians(1.0),
                pose_noise=0.5,
                heading_noise=math.radians(1.0),
                cue_noise=5.0,
                seed=1,
            ),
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
        random_ring(
            "lost-hunter",
            "Four hunters on a 5 m ring; hunter 1 is lost at 80 s (it stops and leaves the "
            "team) and the three left re-form on three even slots.",
            4,
            4,
            faults=Faults(lost=1, lost_time=80.0),
            t_final=200.0,
        ),
        replace(
            tuned,
            name="waves",
            description="paper-constant (tuned) in a JONSWAP beam sea, H_s = 0.03 m, T_p = 1 s "
            "(model scale), travelling towards +y: first-order Froude-Krylov loads and mean "
            "drift on each hull.",
            waves=Waves(hs=0.03, tp=1.0, direction=math.pi / 2, seed=7),
        ),
        replace(
            tuned,
            name="wind",
            description="paper-constant (tuned) in a 3 m/s beam wind towards +y with Harris "
            "gusts: wind loads from projected areas and Fossen's small-craft coefficients.",
            wind=Wind(speed=3.0, direction=math.pi / 2, seed=7),
        ),
        replace(
            tuned,
            name="obstacles",
            description="paper-constant (tuned) past an island (a circle 1 m off the invader's "
            "path) and a breakwater (a convex quadrilateral 2 m off it, on the other side): "
            "the ring sweeps over both; a barrier-function filter keeps the hunters 0.5 m clear.",
            obstacles=Obstacles(circles=(ISLAND,), polygons=(BREAKWATER,), margin=0.5),
        ),
        replace(
            tuned,
            name="cover",
            description="The obstacles layout (island and breakwater) with an evasive invader "
            "that seeks cover: it flees through the widest gap at 0.3 m/s, drawn to the lee "
            "of the nearest obstacle as the hunters' centroid sees it, and keeps out of the "
            "obstacles with the hunters' barrier filter.",
            invader=Invader(x=8.0, y=6.0, heading=0.0, velocity=CoverMotion()),
            obstacles=Obstacles(circles=(ISLAND,), polygons=(BREAKWATER,), margin=0.5),
            t_final=200.0,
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


#: The island of ``obstacles``: (x, y, r) [m], its edge 1 m off the invader's path (the line
#: through (8, 6) along (2, 1)), abreast of where the invader is at 50 s.
ISLAND = (16.9, 13.2, 1.5)
#: The breakwater of ``obstacles``: a convex quadrilateral [m] below the path, its corner
#: (21.35, 10.4) 2 m off it, abreast of the invader at 62 s.
BREAKWATER = ((21.85, 8.4), (25.85, 9.4), (24.85, 11.4), (21.35, 10.4))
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
