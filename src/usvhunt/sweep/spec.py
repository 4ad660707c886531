"""The sweep spec: its pydantic schema, reading it, and the path language of its fields.

A :class:`SweepSpec` is a TOML file validated by pydantic (strict types: a TOML number is a
number, a boolean a boolean) or is built by :func:`spec_for_scenario` from a scenario and a
run count. Its ``overrides`` and ``parameters`` name scenario fields by *path*:
``gains.heading.kp``, ``invader.velocity.vx``, ``hunters[0].x``, ``hunters[*].psi`` (one
value per hunter); :func:`set_path` and :func:`merge_overrides` apply them to a scenario's
plain data (the JSON-ready ``asdict`` of a :class:`~usvhunt.scenario.Scenario`), refusing
unknown fields with a message that names the path and the fields there.
"""

from __future__ import annotations

import copy
import json
import math
import re
import tomllib
from dataclasses import asdict
from pathlib import Path
from typing import Annotated, Any, Literal

import pydantic
from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from ..errors import ConfigError, pydantic_problem
from ..geometry.ring import START_R_MAX, START_R_MIN
from ..invaders.motion import FunctionVelocity
from ..parts import look_in
from ..scenario import BUILTINS, get_scenario, preset_gains, scenario_data

#: Default radii [m] of the initial-pose annulus around the invader's start.
DEFAULT_R_MIN, DEFAULT_R_MAX = START_R_MIN, START_R_MAX


class _Model(BaseModel):
    # strict: a number is a number and a boolean a boolean (TOML `true` is not 1, "3" not 3);
    # an integer is still accepted where a float is expected.
    model_config = ConfigDict(extra="forbid", frozen=True, strict=True)


#: A finite float (pydantic rejects inf and nan and names the field).
Finite = Annotated[float, Field(allow_inf_nan=False)]


class Uniform(_Model):
    """U(low, high): a float drawn uniformly."""

    dist: Literal["uniform"]
    low: Finite
    high: Finite

    @model_validator(mode="after")
    def _order(self) -> Uniform:
        if self.high < self.low:
            raise ValueError(f"high ({self.high!r}) must be >= low ({self.low!r})")
        return self


class Normal(_Model):
    """N(mean, std²): a float drawn from a normal distribution."""

    dist: Literal["normal"]
    mean: Finite
    std: Annotated[float, Field(ge=0.0, allow_inf_nan=False)]


Value = bool | int | float | str


def column_kind(value: Any) -> str:
    """The table column kind of one value: ``"string"``, ``"bool"``, ``"int"`` or ``"float"``."""
    if isinstance(value, str):
        return "string"
    if isinstance(value, bool):
        return "bool"
    if isinstance(value, int):
        return "int"
    return "float"


def value_kind(value: Any) -> str:
    """``"number"`` (int or float), ``"boolean"`` or ``"string"``: what a list may not mix."""
    kind = column_kind(value)
    return {"int": "number", "float": "number", "bool": "boolean"}.get(kind, kind)


def _check_values(values: list) -> list:
    """The values of a ``choice`` or ``grid``: one kind, finite; mixed int/float → floats."""
    if not values:
        raise ValueError("values must not be empty")
    kinds = {value_kind(v) for v in values}
    if len(kinds) > 1:
        raise ValueError(f"values must be all numbers, all booleans or all strings, got {values!r}")
    for v in values:
        if isinstance(v, float) and not math.isfinite(v):
            raise ValueError(f"values must be finite, got {v!r}")
    if {column_kind(v) for v in values} == {"int", "float"}:
        return [float(v) for v in values]  # [1, 0.5] are numbers of one float field
    return values


class _ValueList(_Model):
    values: list[Value]

    @field_validator("values")
    @classmethod
    def _values(cls, values: list) -> list:
        return _check_values(values)


class OneOf(_ValueList):
    """One of ``values``, each with equal probability (``dist = "choice"`` in a spec file).

    Not :class:`usvhunt.parts.Choice`, which is a scenario's choice of a part.
    """

    dist: Literal["choice"]


class Grid(_ValueList):
    """Every one of ``values``: the sweep runs the Cartesian product of all grids."""

    dist: Literal["grid"]


Parameter = Annotated[Uniform | Normal | OneOf | Grid, Field(discriminator="dist")]


class InitialPoses(_Model):
    """The default randomisation of the hunters' initial poses.

    ``kind = "disc"``: :func:`usvhunt.geometry.ring.random_starts` around the invader's start, the
    distance ρ ~ U(r_min, r_max) [m] (uniform in distance), polar angle and heading
    ~ U(−π, π) [rad], at rest. ``kind = "none"``: keep the base scenario's initial states.
    """

    kind: Literal["disc", "none"] = "disc"
    r_min: Annotated[float, Field(gt=0.0, allow_inf_nan=False)] = DEFAULT_R_MIN
    r_max: Finite = DEFAULT_R_MAX

    @model_validator(mode="after")
    def _radii(self) -> InitialPoses:
        if self.r_max < self.r_min:
            raise ValueError(f"r_max ({self.r_max!r}) must be >= r_min ({self.r_min!r})")
        return self


class SweepSpec(_Model):
    """A Monte Carlo sweep over one base scenario.

    ``base``: a built-in scenario name or a scenario TOML path (relative to the spec file).
    ``runs``: runs per grid point (the total is ``runs`` × the product of the grid sizes).
    ``seed``: root of every run's :class:`numpy.random.SeedSequence`.
    ``paired``: common random numbers (the default): run ``k`` of every grid point meets the
    same draws (starts, parameter draws, disturbance, sensing noise), so grid points are
    compared pair by pair; ``false`` gives every run draws of its own.
    ``reference``: grid parameter → value of the reference in the paired comparisons
    (summary.json ``comparisons``): every other grid point is compared with the point that
    has the reference's values and its own values of the other grid parameters. By default
    ``{"law.kind" = "paper"}`` where the grid runs over laws including the paper's, else the
    first value of the first grid parameter.
    ``overrides``: fixed changes to the base, by field path (``"t_final" = 20.0``,
    ``"gains.k" = 0.2``) or as nested tables (merged into the base; a table with a ``kind``
    key, such as ``invader.velocity``, replaces the base's table).
    ``parameters``: field path → distribution (``uniform``, ``normal``, ``choice``) or
    ``grid``. Paths name any scenario field: ``gains.heading.kp``, ``invader.velocity.vx``,
    ``disturbance.u``, ``hunters[0].x``, ``hunters[*].psi`` (one draw per hunter), and the
    special ``n_hunters`` (integer ``choice`` or ``grid``; the hunters are then spaced
    evenly, each a copy of base hunter ``i mod N_base``, and placed by ``initial``).
    """

    base: str
    runs: int = Field(ge=1)
    seed: int = Field(ge=0)
    paired: bool = True
    reference: dict[str, Any] = Field(default_factory=dict)
    initial: InitialPoses = InitialPoses()
    overrides: dict[str, Any] = Field(default_factory=dict)
    parameters: dict[str, Parameter] = Field(default_factory=dict)

    @property
    def grid_names(self) -> list[str]:
        """Names of the grid parameters, in spec order (the first varies slowest)."""
        return [k for k, p in self.parameters.items() if isinstance(p, Grid)]

    @property
    def grid_points(self) -> int:
        """Number of grid points (1 without grids)."""
        return math.prod(len(p.values) for p in self.parameters.values() if isinstance(p, Grid))

    @property
    def total_runs(self) -> int:
        """Total number of runs: ``runs`` × :attr:`grid_points`."""
        return self.runs * self.grid_points


def format_loc(loc: tuple) -> str:
    """A pydantic error location as the path a user wrote (``parameters['gains.k'].high``)."""
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        elif part in ("uniform", "normal", "choice", "grid"):
            continue  # discriminator tag
        elif isinstance(part, str) and ("." in part or "[" in part):
            out += f"[{part!r}]"
        else:
            out += f".{part}" if out else str(part)
    return out or "spec"


def spec_from_dict(data: dict[str, Any], *, source: str = "sweep spec") -> SweepSpec:
    """Validate plain data (as read from TOML) into a :class:`SweepSpec`.

    Raises :class:`ConfigError` naming every bad field and its value.
    """
    try:
        return SweepSpec.model_validate(data)
    except pydantic.ValidationError as exc:
        lines = [pydantic_problem(err, format_loc(tuple(err["loc"]))) for err in exc.errors()]
        raise ConfigError(f"{source}: invalid sweep spec: " + "; ".join(lines)) from None


def is_spec_file(path: str | Path) -> bool:
    """True if ``path`` is a TOML file with a top-level ``base`` key (a sweep spec)."""
    path = Path(path)
    if path.suffix.lower() != ".toml" or not path.is_file():
        return False
    return "base" in _read_toml(path)


def _read_toml(path: Path) -> dict[str, Any]:
    try:
        return tomllib.loads(path.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: not valid TOML: {exc}") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{path}: cannot read: {exc}") from None


def load_spec(path: str | Path) -> tuple[SweepSpec, dict[str, Any]]:
    """Read a spec file; return the spec and its base scenario as plain data.

    A user's module the spec names is also looked for in the spec file's folder (and one
    the base scenario names, in the base file's).
    """
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"sweep spec file not found: {str(path)!r}")
    look_in(path.parent)
    spec = spec_from_dict(_read_toml(path), source=str(path))
    base = spec.base
    if base not in BUILTINS and not Path(base).is_absolute():
        base = str(path.parent / base)
    return spec, base_scenario_data(base)


def spec_for_scenario(
    scenario: str | Path, *, runs: int, seed: int
) -> tuple[SweepSpec, dict[str, Any]]:
    """The spec of a sweep without a spec file: ``scenario`` with the default initial poses."""
    spec = spec_from_dict({"base": str(scenario), "runs": runs, "seed": seed}, source="sweep")
    return spec, base_scenario_data(scenario)


def with_choices(
    spec: SweepSpec, *, gains: str | None = None, autopilot: str | None = None
) -> SweepSpec:
    """``spec`` with the command line's ``--gains`` preset and ``--autopilot`` kind.

    They become fixed overrides and win over the spec's: ``gains`` replaces its
    ``overrides.gains`` (its ``gains.*`` keys still apply on top of the preset) and
    ``autopilot`` sets ``autopilot.kind`` after its overrides.
    """
    overrides = dict(spec.overrides)
    if gains is not None:
        overrides.pop("gains", None)
        overrides = {"gains": gains, **overrides}
    if autopilot is not None:
        if autopilot not in ("pid", "model"):
            raise ConfigError(f"autopilot: unknown kind {autopilot!r}; choose 'pid' or 'model'")
        overrides.pop("autopilot.kind", None)
        overrides["autopilot.kind"] = autopilot
    return spec_from_dict({**spec.model_dump(), "overrides": overrides})


def base_scenario_data(name_or_path: str | Path) -> dict[str, Any]:
    """The scenario (built-in name or TOML file) as JSON-ready plain data.

    Every field is present, None-valued ones included (``limits.tau1``, ``hunters[0].alpha_d``:
    a path must find its field to set it). Every built-in can be a base. Refused: an invader
    given as a Python function (:class:`~usvhunt.invaders.motion.FunctionVelocity`), which is code,
    not data.
    """
    sc = get_scenario(name_or_path)
    if isinstance(sc.invader.velocity, FunctionVelocity):
        raise ConfigError(
            f"base ({str(name_or_path)!r}): a FunctionVelocity invader cannot be swept "
            "(it is Python code, not data)"
        )
    return json.loads(json.dumps(scenario_data(sc)))


# --------------------------------------------------------------------------------------
# Field paths.

_TOKEN = re.compile(r"([A-Za-z_][A-Za-z0-9_]*)(?:\[(\d+|\*)\])?")


def parse_path(path: str, *, table: str = "parameters") -> list[str | int]:
    """``"hunters[*].psi"`` → ``["hunters", "*", "psi"]``; raises ConfigError when malformed.

    ``table`` names where the path was written (``parameters`` or ``overrides``) in the
    message.
    """
    out: list[str | int] = []
    for part in path.split("."):
        m = _TOKEN.fullmatch(part)
        if m is None:
            raise ConfigError(f"{table}[{path!r}]: not a field path (bad part {part!r})")
        out.append(m.group(1))
        if m.group(2) is not None:
            out.append("*" if m.group(2) == "*" else int(m.group(2)))
    return out


def is_per_hunter(path: str) -> bool:
    """True for a path that sets one value per hunter (``hunters[*].…``)."""
    return "[*]" in path


def set_path(data: dict, path: str, value: Any, *, table: str = "parameters") -> None:
    """Set ``value`` at ``path`` in nested scenario data (``*`` takes a list, one per item).

    ``table`` names where the path was written (``parameters`` or ``overrides``): a path
    that does not apply is reported under it.
    """
    keys = parse_path(path, table=table)
    _set(data, keys, value, f"{table}[{path!r}]", "")


def _set(node: Any, keys: list, value: Any, label: str, where: str) -> None:
    key, rest = keys[0], keys[1:]
    if key == "*":
        if not isinstance(node, list):
            raise ConfigError(f"{label}: {where or 'scenario'} is not a list")
        values = list(value)
        if len(values) != len(node):
            raise ConfigError(f"{label}: {len(values)} values for {len(node)} items of {where}")
        for i, v in enumerate(values):
            if rest:
                _set(node[i], rest, v, label, f"{where}[{i}]")
            else:
                node[i] = v
        return
    if isinstance(key, int):
        if not isinstance(node, list) or not (0 <= key < len(node)):
            n = len(node) if isinstance(node, list) else 0
            raise ConfigError(f"{label}: {where}[{key}] does not exist ({n} items)")
    else:
        if not isinstance(node, dict) or key not in node:
            known = ", ".join(sorted(node)) if isinstance(node, dict) else "none"
            here = f"{where}.{key}" if where else key
            raise ConfigError(f"{label}: no scenario field {here!r} (fields here: {known})")
    sub = f"{where}[{key}]" if isinstance(key, int) else (f"{where}.{key}" if where else key)
    if rest:
        _set(node[key], rest, value, label, sub)
    else:
        node[key] = value


def base_value(data: dict[str, Any], path: str) -> Any:
    """The value at ``path`` in scenario data (the first item for ``[*]``), or None."""
    node: Any = data
    for key in parse_path(path):
        if key == "*":
            key = 0
        if isinstance(key, int):
            if not isinstance(node, list) or not 0 <= key < len(node):
                return None
        elif not isinstance(node, dict) or key not in node:
            return None
        node = node[key]
    return node


#: The scenario fields that name a part, and the part kind of each
#: (:func:`usvhunt.parts.resolve`): a value with ":" there is a user part, "module:attr".
PART_FIELDS = {"law.kind": "law", "vessel.kind": "vessel", "invader.velocity.kind": "invader"}


def part_table_path(path: str) -> str | None:
    """The part table (``"law"``, ``"vessel"``, ``"invader.velocity"``) ``path`` lies in."""
    for kind_path in PART_FIELDS:
        table = kind_path.removesuffix(".kind")
        if path.startswith(table + ".") and "." not in path.removeprefix(table + "."):
            return table
    return None


def expand_part_table(data: dict, kind_path: str) -> None:
    """After ``kind_path`` (a part's ``kind``, :data:`PART_FIELDS`) was set: the new part's fields.

    The table keeps the values of the fields the new part shares, loses the old part's
    others, and gains the new part's own fields unset (None: its defaults), so that the
    spec's parameters and overrides can set them (``"law.kind" = "my_laws:spiral"`` with
    ``[parameters."law.w"]``). Built-in invader motions, named by their velocity kinds in
    files, keep their tables.
    """
    import dataclasses

    from ..parts import resolve

    table = base_value(data, kind_path.removesuffix(".kind"))
    ref = table.get("kind") if isinstance(table, dict) else None
    kind = PART_FIELDS[kind_path]
    if not isinstance(ref, str) or (kind == "invader" and ":" not in ref):
        return
    part = resolve(kind, ref)
    classes = part.params if isinstance(part.params, tuple) else (part.params,)
    names = [f.name for f in dataclasses.fields(classes[0])]
    kept = {name: table.get(name) for name in names}
    table.clear()
    table.update({"kind": ref, **kept})


def merge_overrides(base: dict, override: dict, prefix: str = "") -> None:
    """Apply ``overrides`` to ``base`` in place: dotted keys set a path; tables merge.

    A nested table merges into the base's table, except one with a ``kind`` key, which
    replaces it; ``gains = "preset"`` is expanded at once so later ``gains.*`` keys apply.
    """
    for key, value in override.items():
        path = f"{prefix}.{key}" if prefix else key
        if "." in key or "[" in key:
            set_path(base, path, value, table="overrides")
            if path in PART_FIELDS:
                expand_part_table(base, path)
            continue
        if key not in base:
            known = ", ".join(sorted(base))
            raise ConfigError(f"overrides[{path!r}]: no scenario field {path!r} (known: {known})")
        if isinstance(value, dict) and isinstance(base[key], dict) and "kind" not in value:
            merge_overrides(base[key], value, path)
        elif path == "gains" and isinstance(value, str):
            # A preset name, expanded at once so that later "gains.*" keys can change it
            # (the hull's own preset where it declares one).
            base[key] = asdict(preset_gains(value, base.get("vessel")))
        else:
            base[key] = copy.deepcopy(value)


def override_paths(overrides: dict[str, Any], prefix: str = "") -> list[str]:
    """The field paths ``overrides`` sets (nested tables flattened, ``kind`` tables whole)."""
    out = []
    for key, value in overrides.items():
        path = f"{prefix}.{key}" if prefix else key
        if isinstance(value, dict) and "kind" not in value:
            out += override_paths(value, path)
        else:
            out.append(path)
    return out


def check_overlaps(params: list[str], overrides: list[str]) -> None:
    """Refuse parameters that would silently overwrite each other or an override."""

    def norm(path: str) -> str:
        return re.sub(r"\[\d+\]", "[*]", path)

    def covers(a: str, b: str) -> bool:  # setting a also sets (part of) b
        a, b = norm(a), norm(b)
        return a == b or b.startswith(a + ".") or b.startswith(a + "[")

    for i, a in enumerate(params):
        for b in params[i + 1 :]:
            if covers(a, b) or covers(b, a):
                raise ConfigError(
                    f"parameters[{a!r}] and parameters[{b!r}] set the same scenario field"
                )
        for b in overrides:
            if covers(a, b):
                raise ConfigError(
                    f"parameters[{a!r}] would overwrite overrides[{b!r}]; drop one of them"
                )
