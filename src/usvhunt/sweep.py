"""Monte Carlo sweeps: many randomised runs of one base scenario, chunked, resumable, on Dask.

A sweep is described by a :class:`SweepSpec` (a TOML file validated by pydantic, or built by
:func:`spec_for_scenario` from a scenario and a run count). Run ``i`` of a sweep draws all its
randomness from ``numpy.random.SeedSequence(seed).spawn(total)[i]``, built directly as
``SeedSequence(seed, spawn_key=(i,))`` (the same object), so a run's parameters and results do
not depend on how the runs are chunked, on how many workers run them, or in which order.

Draw order inside run ``i`` (documented so a table can be reproduced by hand):

1. the grid point (no draw: from the run index, first grid parameter slowest);
2. ``n_hunters`` if it is a parameter;
3. every other distribution parameter, in the order the spec lists them (``hunters[*].f``
   draws one value per hunter);
4. the initial poses (``initial.kind = "disc"``, the default): for every hunter a radius
   ρ with ρ² ~ U(r_min², r_max²) [m], a polar angle θ ~ U(0, 2π) and a heading
   ψ ~ U(−π, π) [rad], drawn as three arrays of N values; the hunter starts at
   p_p(0) + ρ (cos θ, sin θ) at rest. Parameters named ``hunters[..].x/y/psi`` win over them;
5. the disturbance realisation (when the scenario has one), from the same generator.

Runs are grouped by kernel configuration, hunter count, time grid and settling criterion
before batching (array shapes differ between groups), integrated with
:func:`usvhunt.simulation.run_batch` with ``record_every=None`` (no trajectories kept), and
turned into one table row each. Finished chunks are written to ``DIR/chunks/`` as they
complete (temporary name, then rename); :func:`resume_sweep` skips them. A run that
diverges is a row with ``status = "failed"`` and the reason from
:func:`usvhunt.simulation.failure_reason`; a sampled parameter set that is not a valid
scenario is a row with ``status = "invalid"`` and the validation message.

Before anything runs or is written, the spec (strict types), the base with its fixed
overrides, every parameter's values against its field, the options, the output directory,
the sweep's size and the Dask scheduler are checked: a failed start leaves nothing behind.
A sweep directory is locked (``flock``) while a process works in it, and every chunk carries
the fingerprint of the manifest it belongs to, so a resume never merges another sweep's
chunk. "Settled" is :func:`usvhunt.metrics.settling_time` with the scenario's hold, as in
``usvhunt run``.

Outputs: ``DIR/runs.parquet`` (one row per run), ``DIR/summary.json``, ``DIR/sweep.json``
(the manifest that makes resuming possible) and figures (``settling_hist.png`` when some run
settled, ``success_vs_<parameter>.png`` with counts and 95 % Wilson intervals).
"""

from __future__ import annotations

import concurrent.futures
import contextlib
import copy
import fcntl
import hashlib
import json
import math
import os
import re
import signal
import tomllib
from collections.abc import Callable, Iterator, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any, Literal

import numpy as np
import pydantic
from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from .errors import ConfigError, check_integer
from .output import atomic_path, check_writable_in, write_json
from .scenario import BUILTINS, get_scenario, scenario_from_dict

if TYPE_CHECKING:
    import pandas as pd
    import pyarrow as pa

#: Version of the manifest / table layout written by this module (2: fingerprinted chunks).
FORMAT = 2
#: Name of the manifest file in a sweep directory.
MANIFEST = "sweep.json"
#: Name of the lock file in a sweep directory (held with flock while a process works there).
LOCK = ".sweep.lock"
#: Parquet schema metadata key holding the sweep fingerprint of a chunk.
FINGERPRINT_KEY = "usvhunt.sweep.fingerprint"
#: Seconds to wait for an existing Dask scheduler (``scheduler=``) to answer.
CONNECT_TIMEOUT = 10.0
#: Seconds to wait for the Dask client and LocalCluster to close.
CLOSE_TIMEOUT = 5.0
#: Most LocalCluster worker processes per core accepted.
MAX_WORKERS_PER_CORE = 4
#: Size estimate of one table row [bytes per run and per (1 + hunters)], and how many copies
#: of the table exist when it is gathered (pyarrow chunks, concatenation, pandas).
ROW_BYTES, TABLE_COPIES = 160, 3
#: Conservative throughput [vehicle-steps/s per core] for the time estimate of a sweep
#: (docs/performance.md measures 3.5e6 to 4e6 per core).
STEPS_PER_CORE_SECOND = 2.0e6
#: Longest estimated compute time [s] accepted (a year): beyond it, split the sweep.
MAX_SECONDS = 365.25 * 86400.0
#: Prefix of the parameter columns of ``runs.parquet`` (``param.gains.k``).
PARAM_PREFIX = "param."
#: Default radii [m] of the initial-pose disc around the invader's start.
DEFAULT_R_MIN, DEFAULT_R_MAX = 1.0, 10.0


# --------------------------------------------------------------------------------------
# The spec.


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


def _value_kind(value: Any) -> str:
    """``"number"`` (int or float), ``"boolean"`` or ``"string"``: what a list may not mix."""
    kind = _column_kind(value)
    return {"int": "number", "float": "number", "bool": "boolean"}.get(kind, kind)


def _check_values(values: list) -> list:
    """The values of a ``choice`` or ``grid``: one kind, finite; mixed int/float → floats."""
    if not values:
        raise ValueError("values must not be empty")
    kinds = {_value_kind(v) for v in values}
    if len(kinds) > 1:
        raise ValueError(f"values must be all numbers, all booleans or all strings, got {values!r}")
    for v in values:
        if isinstance(v, float) and not math.isfinite(v):
            raise ValueError(f"values must be finite, got {v!r}")
    if {_column_kind(v) for v in values} == {"int", "float"}:
        return [float(v) for v in values]  # [1, 0.5] are numbers of one float field
    return values


class _ValueList(_Model):
    values: list[Value]

    @field_validator("values")
    @classmethod
    def _values(cls, values: list) -> list:
        return _check_values(values)


class Choice(_ValueList):
    """One of ``values``, each with equal probability."""

    dist: Literal["choice"]


class Grid(_ValueList):
    """Every one of ``values``: the sweep runs the Cartesian product of all grids."""

    dist: Literal["grid"]


Parameter = Annotated[Uniform | Normal | Choice | Grid, Field(discriminator="dist")]


class InitialPoses(_Model):
    """The default randomisation of the hunters' initial poses (see the module docstring).

    ``kind = "disc"``: positions in the annulus r_min ≤ ρ ≤ r_max [m] around the invader's
    start (uniform over its area), headings uniform in (−π, π], at rest.
    ``kind = "none"``: keep the base scenario's initial states.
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


def _format_loc(loc: tuple) -> str:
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
        lines = []
        for err in exc.errors():
            where = _format_loc(tuple(err["loc"]))
            msg = err["msg"].removeprefix("Value error, ")
            if err["type"] == "extra_forbidden":
                lines.append(f"{where}: unknown key (value {err.get('input')!r})")
            elif err["type"] == "missing":
                lines.append(f"{where}: required key is missing")
            elif err["type"] == "value_error" and repr(err.get("input")) in msg:
                lines.append(f"{where}: {msg}")  # the message already shows the value
            else:
                lines.append(f"{where}: {msg} (got {err.get('input')!r})")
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
    """Read a spec file; return the spec and its base scenario as plain data."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"sweep spec file not found: {str(path)!r}")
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
    """The scenario (built-in name or TOML file) as JSON-ready plain data."""
    sc = get_scenario(name_or_path)
    if sc.invader.model == "sampled":  # the only invader model that is code, not data
        raise ConfigError(
            f"base ({str(name_or_path)!r}): a FunctionVelocity invader cannot be swept "
            "(it is Python code, not data)"
        )
    return json.loads(json.dumps(asdict(sc)))


# --------------------------------------------------------------------------------------
# Field paths.

_TOKEN = re.compile(r"([A-Za-z_][A-Za-z0-9_]*)(?:\[(\d+|\*)\])?")


def _parse_path(path: str) -> list[str | int]:
    """``"hunters[*].psi"`` → ``["hunters", "*", "psi"]``; raises ConfigError when malformed."""
    out: list[str | int] = []
    for part in path.split("."):
        m = _TOKEN.fullmatch(part)
        if m is None:
            raise ConfigError(f"parameters[{path!r}]: not a field path (bad part {part!r})")
        out.append(m.group(1))
        if m.group(2) is not None:
            out.append("*" if m.group(2) == "*" else int(m.group(2)))
    return out


def _is_per_hunter(path: str) -> bool:
    return "[*]" in path


def _set_path(data: dict, path: str, value: Any) -> None:
    """Set ``value`` at ``path`` in nested scenario data (``*`` takes a list, one per item)."""
    keys = _parse_path(path)
    _set(data, keys, value, path, "")


def _set(node: Any, keys: list, value: Any, path: str, where: str) -> None:
    key, rest = keys[0], keys[1:]
    if key == "*":
        if not isinstance(node, list):
            raise ConfigError(f"parameters[{path!r}]: {where or 'scenario'} is not a list")
        values = list(value)
        if len(values) != len(node):
            raise ConfigError(
                f"parameters[{path!r}]: {len(values)} values for {len(node)} items of {where}"
            )
        for i, v in enumerate(values):
            if rest:
                _set(node[i], rest, v, path, f"{where}[{i}]")
            else:
                node[i] = v
        return
    if isinstance(key, int):
        if not isinstance(node, list) or not (0 <= key < len(node)):
            n = len(node) if isinstance(node, list) else 0
            raise ConfigError(f"parameters[{path!r}]: {where}[{key}] does not exist ({n} items)")
    else:
        if not isinstance(node, dict) or key not in node:
            known = ", ".join(sorted(node)) if isinstance(node, dict) else "none"
            here = f"{where}.{key}" if where else key
            raise ConfigError(
                f"parameters[{path!r}]: no scenario field {here!r} (fields here: {known})"
            )
    sub = f"{where}[{key}]" if isinstance(key, int) else (f"{where}.{key}" if where else key)
    if rest:
        _set(node[key], rest, value, path, sub)
    else:
        node[key] = value


def _merge(base: dict, override: dict, prefix: str = "") -> None:
    """Apply ``overrides``: dotted keys set a path; nested tables merge (``kind`` replaces)."""
    for key, value in override.items():
        path = f"{prefix}.{key}" if prefix else key
        if "." in key or "[" in key:
            _set_path(base, path, value)
            continue
        if key not in base:
            known = ", ".join(sorted(base))
            raise ConfigError(f"overrides[{path!r}]: no scenario field {path!r} (known: {known})")
        if isinstance(value, dict) and isinstance(base[key], dict) and "kind" not in value:
            _merge(base[key], value, path)
        elif path == "gains" and isinstance(value, str):
            # A preset name, expanded at once so that later "gains.*" keys can change it.
            from .autopilot import gains_preset

            base[key] = asdict(gains_preset(value))
        else:
            base[key] = copy.deepcopy(value)


# --------------------------------------------------------------------------------------
# The plan: spec + base, validated together, and the per-run sampling.


def _column_kind(value: Any) -> str:
    if isinstance(value, str):
        return "string"
    if isinstance(value, bool):
        return "bool"
    if isinstance(value, int):
        return "int"
    return "float"


@dataclass(frozen=True)
class SweepPlan:
    """A validated spec with its base scenario data: everything a worker needs for a chunk."""

    spec: SweepSpec
    base: dict[str, Any]
    _base_overridden: dict[str, Any] = field(default_factory=dict, repr=False, compare=False)

    def __post_init__(self) -> None:
        data = copy.deepcopy(self.base)
        _merge(data, self.spec.overrides)
        if isinstance(data.get("gains"), str):  # a preset name: expand so gains.* can be set
            from .autopilot import gains_preset

            data["gains"] = asdict(gains_preset(data["gains"]))
        self._base_overridden.update(data)
        self._validate()

    @property
    def total_runs(self) -> int:
        """Number of runs of the sweep."""
        return self.spec.total_runs

    def _validate(self) -> None:
        spec = self.spec
        params = spec.parameters
        n_base = len(self._base_overridden["hunters"])
        if "n_hunters" in params:
            p = params["n_hunters"]
            if not isinstance(p, Choice | Grid) or not all(
                _column_kind(v) == "int" and v >= 1 for v in p.values
            ):
                raise ConfigError(
                    "parameters['n_hunters']: needs dist = 'choice' or 'grid' with integer "
                    f"values >= 1, got {p.model_dump()!r}"
                )
            if spec.initial.kind == "none":
                raise ConfigError(
                    "parameters['n_hunters']: sweeping the number of hunters needs "
                    "initial.kind = 'disc' to place them (got initial.kind = 'none')"
                )
            n_min = min(p.values)
        else:
            n_min = n_base
        for path, p in params.items():
            if path == "n_hunters":
                continue
            keys = _parse_path(path)
            if _is_per_hunter(path) and isinstance(p, Choice | Grid):
                if any(_column_kind(v) not in ("int", "float") for v in p.values):
                    raise ConfigError(
                        f"parameters[{path!r}]: per-hunter values must be numbers, got {p.values!r}"
                    )
            if (
                len(keys) >= 2
                and keys[0] == "hunters"
                and isinstance(keys[1], int)
                and keys[1] >= n_min
            ):
                raise ConfigError(
                    f"parameters[{path!r}]: hunter {keys[1]} does not exist in every run "
                    f"(the fewest hunters is {n_min})"
                )
        _check_overlaps(list(params), _override_paths(spec.overrides))
        # The base with the fixed overrides must be a valid scenario: otherwise every run
        # would be "invalid" and the sweep a waste (refused before anything runs).
        fixed = self._base_overridden
        problem = _scenario_problem(fixed)
        if problem is not None:
            raise ConfigError(
                f"sweep: the base scenario {fixed.get('name')!r} with the spec's [overrides] "
                f"is not valid: {problem}"
            )
        # Probe run 0: every path must resolve. Without random draws its scenario must also
        # be valid (with draws, an invalid sample is a row with status "invalid").
        _, data = self.sample(0)
        for path, p in params.items():
            if path != "n_hunters":
                _check_parameter_values(fixed, path, p)
        problem = _scenario_problem(data)
        deterministic = spec.initial.kind == "none" and all(
            isinstance(p, Grid) for p in params.values()
        )
        if problem is not None and deterministic:
            raise ConfigError(f"sweep: run 0 is not a valid scenario: {problem}")

    def parameter_columns(self) -> dict[str, str]:
        """Column name → kind (float, int, string, bool, list) of each parameter."""
        out = {}
        for path, p in self.spec.parameters.items():
            if _is_per_hunter(path):
                out[path] = "list"
            elif isinstance(p, Uniform | Normal):
                out[path] = "float"
            else:
                kinds = {_column_kind(v) for v in p.values}
                out[path] = "float" if kinds == {"int", "float"} else kinds.pop()
        return out

    def grid_values(self, run: int) -> dict[str, Any]:
        """The grid parameters' values of run ``run`` (first grid parameter slowest)."""
        spec = self.spec
        point = run // spec.runs
        grids = [(k, spec.parameters[k].values) for k in spec.grid_names]
        out = {}
        for name, values in reversed(grids):
            point, j = divmod(point, len(values))
            out[name] = values[j]
        return {name: out[name] for name, _ in grids}

    def sample(self, run: int) -> tuple[dict[str, Any], dict[str, Any]]:
        """Run ``run``'s sampled parameters and its scenario data (not yet validated).

        Also returns, under the key ``"_rng"`` of the parameters, the generator whose next
        draws make the disturbance (step 5 of the module docstring).
        """
        if not 0 <= run < self.total_runs:
            raise ConfigError(f"run index {run!r} is outside 0..{self.total_runs - 1}")
        spec = self.spec
        rng = np.random.default_rng(np.random.SeedSequence(spec.seed, spawn_key=(run,)))
        data = copy.deepcopy(self._base_overridden)
        values: dict[str, Any] = dict(self.grid_values(run))
        params = spec.parameters
        if "n_hunters" in params and not isinstance(params["n_hunters"], Grid):
            values["n_hunters"] = _draw(params["n_hunters"], rng, None)
        if "n_hunters" in params:
            n = int(values["n_hunters"])
            base_h = data["hunters"]
            data["hunters"] = [
                {**copy.deepcopy(base_h[i % len(base_h)]), "alpha_d": None} for i in range(n)
            ]
        n = len(data["hunters"])
        for path, p in params.items():
            if path == "n_hunters":
                continue
            if isinstance(p, Grid):
                if _is_per_hunter(path):  # a grid value is given to every hunter
                    values[path] = [values[path]] * n
                continue
            values[path] = _draw(p, rng, n if _is_per_hunter(path) else None)
        poses = None
        if spec.initial.kind == "disc":
            r2 = rng.uniform(spec.initial.r_min**2, spec.initial.r_max**2, n)
            theta = rng.uniform(0.0, 2.0 * math.pi, n)
            psi = rng.uniform(-math.pi, math.pi, n)
            xp, yp = float(data["invader"]["x"]), float(data["invader"]["y"])
            rho = np.sqrt(r2)
            poses = (xp + rho * np.cos(theta), yp + rho * np.sin(theta), psi)
            for i, h in enumerate(data["hunters"]):
                h.update(x=float(poses[0][i]), y=float(poses[1][i]), psi=float(poses[2][i]))
                h.update(u=0.0, v=0.0, r=0.0)
        for path in params:
            if path != "n_hunters":
                _set_path(data, path, values[path])
        values["_rng"] = rng
        return values, data


def _override_paths(overrides: dict[str, Any], prefix: str = "") -> list[str]:
    out = []
    for key, value in overrides.items():
        path = f"{prefix}.{key}" if prefix else key
        if isinstance(value, dict) and "kind" not in value:
            out += _override_paths(value, path)
        else:
            out.append(path)
    return out


def _check_overlaps(params: list[str], overrides: list[str]) -> None:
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


def _draw(p: Parameter, rng: np.random.Generator, n: int | None) -> Any:
    if isinstance(p, Uniform):
        v = rng.uniform(p.low, p.high, n)
    elif isinstance(p, Normal):
        v = rng.normal(p.mean, p.std, n)
    else:
        idx = rng.integers(len(p.values), size=n)
        return [p.values[int(i)] for i in idx] if n is not None else p.values[int(idx)]
    return [float(x) for x in v] if n is not None else float(v)


def _one_line(message: str) -> str:
    """A multi-line scenario error (a heading, then one indented line per field) on one line."""
    lines = [line.strip() for line in message.splitlines() if line.strip()]
    if len(lines) > 1 and lines[0].endswith("invalid scenario"):
        lines = lines[1:]
    return "; ".join(lines).removeprefix("scenario: ")


def _scenario_problem(data: dict[str, Any]) -> str | None:
    """The validation message of scenario ``data`` on one line, or None when it is valid."""
    try:
        scenario_from_dict(data, source="scenario")
    except ConfigError as exc:
        return _one_line(str(exc))
    return None


def _base_value(data: dict[str, Any], path: str) -> Any:
    """The value at ``path`` in scenario data (the first item for ``[*]``), or None."""
    node: Any = data
    for key in _parse_path(path):
        if key == "*":
            key = 0
        if isinstance(key, int):
            if not isinstance(node, list) or not 0 <= key < len(node):
                return None
        elif not isinstance(node, dict) or key not in node:
            return None
        node = node[key]
    return node


_SCALAR_KIND = {bool: "boolean", int: "number", float: "number", str: "string"}


def _check_parameter_values(fixed: dict[str, Any], path: str, p: Parameter) -> None:
    """Refuse a parameter whose values cannot fit its field, before anything runs.

    The kind of every value (number, boolean, string) must be that of the base's field
    (``values = [true]`` for the gain ``k`` is refused, not run as k = 1), and a ``choice``
    or ``grid`` value that alone, on the base with the fixed overrides, makes an invalid
    scenario is refused (every run that takes it would be invalid). Drawn values that fall
    outside a field's range are per-run ``"invalid"`` rows instead.
    """
    current = _base_value(fixed, path)
    want = _SCALAR_KIND.get(type(current))  # None: a table, a list or unset (no kind check)
    where = f"parameters[{path!r}]"
    if isinstance(p, Uniform | Normal):
        if want is not None and want != "number":
            raise ConfigError(
                f"{where}: dist = {p.dist!r} draws numbers, but the field holds a {want} "
                f"({current!r}) in the base"
            )
        return
    for v in p.values:
        if want is not None and _value_kind(v) != want:
            raise ConfigError(
                f"{where}: value {v!r} is a {_value_kind(v)}, but the field holds a {want} "
                f"({current!r}) in the base"
            )
    for v in p.values:
        data = copy.deepcopy(fixed)
        n = len(data["hunters"])
        _set_path(data, path, [v] * n if _is_per_hunter(path) else v)
        problem = _scenario_problem(data)
        if problem is not None:
            raise ConfigError(
                f"{where}: value {v!r} makes every run that takes it invalid: {problem}"
            )


# --------------------------------------------------------------------------------------
# One chunk of runs (this is what a Dask worker executes).

_METRIC_FLOATS = (
    "t_final",
    "settling_time_s",
    "max_final_distance_error_m",
    "max_final_bearing_error_rad",
    "heading_spread_rad",
    "course_error_rad",
    "min_separation_m",
    "peak_surge_force",
    "peak_yaw_moment",
)
_METRIC_LISTS = ("final_distance_error_m", "final_bearing_error_rad", "final_spacing_rad")


def table_schema(plan: SweepPlan) -> pa.Schema:
    """The pyarrow schema of ``runs.parquet`` for ``plan`` (fixed, so chunks concatenate)."""
    import pyarrow as pa

    kinds = {
        "float": pa.float64(),
        "int": pa.int64(),
        "string": pa.string(),
        "bool": pa.bool_(),
        "list": pa.list_(pa.float64()),
    }
    fields = [
        pa.field("run", pa.int64(), nullable=False),
        pa.field("status", pa.string(), nullable=False),
        pa.field("failure", pa.string()),
        pa.field("settled", pa.bool_(), nullable=False),
    ]
    for name, kind in plan.parameter_columns().items():
        fields.append(pa.field(PARAM_PREFIX + name, kinds[kind]))
    for name in ("init_x", "init_y", "init_psi"):
        fields.append(pa.field(name, pa.list_(pa.float64())))
    fields += [pa.field("hunters", pa.int64()), pa.field("gains", pa.string())]
    fields += [pa.field(name, pa.float64()) for name in _METRIC_FLOATS]
    fields += [pa.field(name, pa.list_(pa.float64())) for name in _METRIC_LISTS]
    return pa.schema(fields)


def _finite_or_none(x: float) -> float | None:
    x = float(x)
    return x if math.isfinite(x) else None


def run_chunk(plan: SweepPlan, start: int, stop: int, threads: int = 1) -> pa.Table:
    """Simulate runs ``start`` … ``stop − 1`` of ``plan``; return their rows as a pyarrow Table.

    ``threads`` > 1 runs each batch on that many numba threads (only where one task runs per
    process: numba's default threading layer must not be entered from two threads at once).
    """
    import pyarrow as pa

    from .metrics import final_metrics, settling_time
    from .simulation import failure_reason, run_batch, scenario_arrays, stack_arrays

    rows: dict[int, dict[str, Any]] = {}
    groups: dict[tuple, list] = {}
    for run in range(start, stop):
        values, data = plan.sample(run)
        rng = values.pop("_rng")
        row: dict[str, Any] = {"run": run, "status": "ok", "failure": None, "settled": False}
        row.update({PARAM_PREFIX + k: v for k, v in values.items()})
        rows[run] = row
        try:
            sc = scenario_from_dict(data, source=f"run {run}")
        except ConfigError as exc:
            row.update(status="invalid", failure=str(exc))
            continue
        row["init_x"] = [h.x for h in sc.hunters]
        row["init_y"] = [h.y for h in sc.hunters]
        row["init_psi"] = [h.psi for h in sc.hunters]
        row.update(hunters=sc.n_hunters, gains=sc.gains_label, t_final=sc.t_final)
        arrays = scenario_arrays(sc, disturbance_rng=rng)
        key = (
            sc.kernel_config(),
            sc.n_hunters,
            sc.dt,
            sc.n_steps,
            sc.settling.distance,
            sc.settling.bearing,
            sc.settling.hold,
        )
        groups.setdefault(key, []).append((run, arrays))
    for (config, _, dt, n_steps, tol_l, tol_a, hold), members in groups.items():
        out = run_batch(
            config,
            stack_arrays([a for _, a in members]),
            dt=dt,
            n_steps=n_steps,
            record_every=None,
            tol=(tol_l, tol_a, hold),
            parallel=threads > 1,
            threads=threads,
        )
        for b, (run, _) in enumerate(members):
            row = rows[run]
            reason = failure_reason(out.status[b], dt)
            if reason is not None:
                row.update(status="failed", failure=reason)
                continue
            # One run at a time, so numpy's kernels see the same shapes whatever the chunking.
            final = final_metrics(out.hunters[-1, b], out.signals[-1, b], out.invader[-1, b])
            # The one definition `usvhunt run` uses: the final interval in the band, held
            # for at least settling.hold seconds.
            settle = settling_time(int(out.status[b, 3]), dt, n_steps, hold=hold)
            row.update(
                settled=settle is not None,
                settling_time_s=settle,
                max_final_distance_error_m=float(final["final_distance_error_m"].max()),
                max_final_bearing_error_rad=float(final["final_bearing_error_rad"].max()),
                heading_spread_rad=float(final["heading_spread_rad"]),
                course_error_rad=float(final["course_error_rad"]),
                min_separation_m=_finite_or_none(out.stats[b, 0]),
                peak_surge_force=float(out.stats[b, 1]),
                peak_yaw_moment=float(out.stats[b, 2]),
                **{name: [float(x) for x in final[name]] for name in _METRIC_LISTS},
            )
    ordered = [rows[run] for run in range(start, stop)]
    return pa.Table.from_pylist(ordered, schema=table_schema(plan))


# --------------------------------------------------------------------------------------
# Driving a sweep: chunks, executors, files.


@dataclass(frozen=True)
class SweepResult:
    """What :func:`run_sweep` returns: where it wrote, the table, and what it computed.

    ``table`` is a pandas DataFrame of ``runs.parquet``; ``computed`` and ``skipped``
    count chunks computed now and found finished on disk (resume). ``files`` lists every
    file written at the top of ``out`` (runs.parquet, summary.json, sweep.json, figures).
    """

    out: Path
    table: Any
    summary: dict[str, Any]
    computed: int
    skipped: int
    figures: list[Path]
    files: list[Path] = field(default_factory=list)


def chunk_bounds(total: int, chunk_size: int) -> list[tuple[int, int]]:
    """``[(start, stop), …]`` covering ``range(total)`` in pieces of ``chunk_size`` runs."""
    return [(s, min(s + chunk_size, total)) for s in range(0, total, chunk_size)]


def _chunk_path(out: Path, k: int) -> Path:
    return out / "chunks" / f"chunk-{k:06d}.parquet"


def _default_chunk_size(total: int, parallelism: int) -> int:
    return max(1, min(1000, math.ceil(total / (4 * max(1, parallelism)))))


def _cpu_count() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


def _write_chunk(out: Path, k: int, table, fingerprint: str) -> None:
    import pyarrow.parquet as pq

    table = table.replace_schema_metadata({FINGERPRINT_KEY: fingerprint})
    with atomic_path(_chunk_path(out, k)) as tmp:
        pq.write_table(table, tmp)


def _finished_chunks(
    out: Path, bounds: Sequence[tuple[int, int]], schema, fingerprint: str
) -> set[int]:
    """Chunk indices whose file is complete (readable, right rows); temporaries removed.

    Call with the sweep's lock held (the temporaries may otherwise be another process's
    chunk being written). A chunk of another sweep (its fingerprint differs from
    ``fingerprint``) is refused with :class:`ConfigError`, never merged.
    """
    import pyarrow.parquet as pq

    done = set()
    folder = out / "chunks"
    if not folder.is_dir():
        return done
    for tmp in folder.glob(".chunk-*"):
        tmp.unlink(missing_ok=True)  # left by a killed process mid-write
    for k, (start, stop) in enumerate(bounds):
        path = _chunk_path(out, k)
        if not path.is_file():
            continue
        try:
            t = pq.read_table(path)
        except Exception:  # a damaged file is recomputed
            path.unlink(missing_ok=True)
            continue
        theirs = (t.schema.metadata or {}).get(FINGERPRINT_KEY.encode(), b"").decode()
        if theirs != fingerprint:
            what = f"fingerprint {theirs[:12]}…" if theirs else "no sweep fingerprint"
            raise ConfigError(
                f"{path}: this chunk is not from this sweep ({what}, the sweep's is "
                f"{fingerprint[:12]}…); it is not merged: remove it and resume again"
            )
        if t.schema.equals(schema) and t.num_rows == stop - start:
            done.add(k)
        else:
            path.unlink(missing_ok=True)
    return done


class _Inline:
    """Runs chunks one after another in this process (``workers = 0``)."""

    def __init__(self, threads: int):
        self.threads = threads

    def run(self, plan: SweepPlan, todo: list[tuple[int, int, int]]) -> Iterator[tuple]:
        for k, start, stop in todo:
            yield k, run_chunk(plan, start, stop, self.threads)

    def abort(self) -> None:
        pass

    def close(self) -> None:
        pass


@contextlib.contextmanager
def _running(runner: _Inline | _Dask) -> Iterator[_Inline | _Dask]:
    """Close ``runner`` at the end; on Ctrl-C stop its workers at once first."""
    try:
        yield runner
    except KeyboardInterrupt:
        runner.abort()
        raise
    finally:
        runner.close()


def _probe_scheduler(address: str, timeout: float) -> None:
    """Refuse ``address`` unless a Dask scheduler answers there within ``timeout`` [s].

    ``distributed.Client`` can wait forever on a server that accepts the connection and
    says nothing; this asks for the server's identity with a hard deadline first.
    """
    import asyncio

    from distributed.comm import connect

    async def identity() -> Any:
        comm = await asyncio.wait_for(connect(address, timeout=timeout), timeout + 1.0)
        try:
            await comm.write({"op": "identity"})
            return await asyncio.wait_for(comm.read(), timeout)
        finally:
            comm.abort()

    where = f"--scheduler {address!r}"
    try:
        answer = asyncio.run(asyncio.wait_for(identity(), 2.0 * timeout + 1.0))
    except TimeoutError:
        raise ConfigError(f"{where}: no Dask scheduler answered within {timeout:g} s") from None
    except Exception as exc:  # refused, unreachable, malformed address, not Dask's protocol
        text = str(exc) or type(exc).__name__
        raise ConfigError(f"{where}: cannot connect: {text}") from None
    kind = answer.get("type") if isinstance(answer, dict) else None
    if kind != "Scheduler":
        raise ConfigError(
            f"{where}: the server there is not a Dask scheduler (it answered as {kind!r})"
        )


class _Dask:
    """Sends chunks to a Dask cluster through its ``concurrent.futures`` executor."""

    def __init__(self, *, workers: int | None, scheduler: str | None, threads: int):
        import logging

        from distributed import Client, LocalCluster

        self.cluster = None
        self.client = None
        self.muted: dict[Any, int] = {}  # loggers abort() silenced, with their levels
        if scheduler is not None:
            _probe_scheduler(scheduler, CONNECT_TIMEOUT)
            try:
                self.client = Client(scheduler, timeout=CONNECT_TIMEOUT)
            except (OSError, TimeoutError, ValueError) as exc:
                raise ConfigError(f"--scheduler {scheduler!r}: cannot connect: {exc}") from None
        else:
            n = _cpu_count() if workers is None else workers
            self.cluster = LocalCluster(
                n_workers=n,
                threads_per_worker=1,
                processes=True,
                host="127.0.0.1",  # loopback only
                dashboard_address="127.0.0.1:0",  # any free port: 8787 may be taken
                silence_logs=logging.ERROR,
                env={"NUMBA_NUM_THREADS": str(max(1, threads)), "OMP_NUM_THREADS": "1"},
                preload=[__name__],  # dask_setup below: Ctrl-C is for this process only
            )
            try:
                self.client = Client(self.cluster)
            except BaseException:
                self.cluster.close()
                raise
        self.threads = threads

    def run(self, plan: SweepPlan, todo: list[tuple[int, int, int]]) -> Iterator[tuple]:
        executor = self.client.get_executor(pure=False)
        futures = {
            executor.submit(run_chunk, plan, start, stop, self.threads): k
            for k, start, stop in todo
        }
        try:
            for fut in concurrent.futures.as_completed(futures):
                yield futures[fut], fut.result()
        finally:
            # One call cancels all (not one round trip per future): an interrupt ends fast.
            executor.shutdown(wait=False)

    def abort(self) -> None:
        """On an interrupt: kill this process's LocalCluster workers (never a remote one's).

        A graceful close waits for the chunk a worker is computing (seconds); the chunks'
        results are worthless once the sweep stops, and finished chunks are on disk.
        """
        if self.cluster is None:
            return
        # The in-process scheduler logs every chunk it loses to the killed workers (two dozen
        # lines, seen in a test); those losses are the point, and the user gets one line.
        import logging

        for name in ["distributed", "tornado", *logging.root.manager.loggerDict]:
            if name.split(".")[0] in ("distributed", "tornado"):
                logger = logging.getLogger(name)
                self.muted.setdefault(logger, logger.level)  # restored by close()
                logger.setLevel(logging.CRITICAL + 1)
        for nanny in list(getattr(self.cluster, "workers", {}).values()):
            pid = getattr(getattr(nanny, "process", None), "pid", None)
            if pid:
                with contextlib.suppress(OSError):
                    os.kill(pid, signal.SIGKILL)

    def close(self) -> None:
        try:
            if self.client is not None:
                self.client.close(timeout=CLOSE_TIMEOUT)
            if self.cluster is not None:
                self.cluster.close(timeout=CLOSE_TIMEOUT)
        finally:
            for logger, level in self.muted.items():
                logger.setLevel(level)


def dask_setup(worker: Any) -> None:
    """Dask preload hook, run in each LocalCluster worker process as it starts.

    A Ctrl-C at a terminal sends SIGINT to the whole process group, workers included;
    they ignore it (no traceback from each of them); this process, on seeing the
    interrupt, kills them and closes the cluster (:meth:`_Dask.abort`).
    """
    import threading

    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, signal.SIG_IGN)


def _runner(workers: int | None, scheduler: str | None, threads: int) -> _Inline | _Dask:
    if workers == 0 and scheduler is None:
        return _Inline(threads)
    return _Dask(workers=workers, scheduler=scheduler, threads=threads)


def _fingerprint(manifest: dict[str, Any]) -> str:
    """SHA-256 of what fixes a sweep's table: format, spec, base scenario and chunking."""
    keys = ("format", "spec", "base_scenario", "total_runs", "chunk_size")
    text = json.dumps({k: manifest.get(k) for k in keys}, sort_keys=True, allow_nan=False)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def _manifest(plan: SweepPlan, chunk_size: int) -> dict[str, Any]:
    from . import __version__

    manifest = {
        "format": FORMAT,
        "usvhunt_version": __version__,
        "spec": plan.spec.model_dump(mode="json"),
        "base_scenario": plan.base,
        "total_runs": plan.total_runs,
        "chunk_size": chunk_size,
    }
    return {**manifest, "fingerprint": _fingerprint(manifest)}


# --- checks made before anything is written ---------------------------------------------


def _check_options(workers: int | None, scheduler: str | None, threads: int | None) -> int:
    """Validate ``workers`` and ``threads``; return the numba threads per chunk to use."""
    if workers is not None:
        check_integer("workers", workers, 0)
        limit = MAX_WORKERS_PER_CORE * _cpu_count()
        if workers > limit:
            raise ConfigError(
                f"--workers {workers}: more than {limit} ({MAX_WORKERS_PER_CORE} per core on "
                f"these {_cpu_count()} cores); each worker is a process running one chunk at "
                "a time on one core"
            )
    if scheduler is not None and (not isinstance(scheduler, str) or not scheduler):
        raise ConfigError(
            f"--scheduler must be an address such as tcp://HOST:PORT, got {scheduler!r}"
        )
    in_process = workers == 0 and scheduler is None
    import numba

    numba_max = int(numba.config.NUMBA_NUM_THREADS)
    if threads is None:
        return min(_cpu_count(), numba_max) if in_process else 1
    check_integer("threads", threads, 1)
    if in_process and threads > numba_max:
        raise ConfigError(
            f"--threads {threads}: more than the {numba_max} threads numba can start in this "
            f"process (NUMBA_NUM_THREADS = {numba_max}; this machine has {_cpu_count()} cores)"
        )
    if not in_process and scheduler is None and threads > _cpu_count():
        raise ConfigError(
            f"--threads {threads}: more than the {_cpu_count()} cores of this machine"
        )
    return threads


def _check_new_out(out: Path) -> None:
    """Refuse ``out`` unless a new sweep can be written there (checked, nothing created)."""
    where = f"--out {str(out)!r}"
    if out.exists() or out.is_symlink():
        if not out.is_dir():
            raise ConfigError(f"{where}: exists and is not a directory")
        if (out / MANIFEST).exists():
            raise ConfigError(
                f"{where} already holds a sweep; resume it with --resume {str(out)!r} "
                "or choose another directory"
            )
        others = sorted(p.name for p in out.iterdir() if p.name != LOCK)
        if others:
            shown = ", ".join(others[:3]) + (", …" if len(others) > 3 else "")
            raise ConfigError(
                f"{where}: the directory is not empty ({shown}); a sweep needs an empty or "
                "new directory"
            )
    # A sweep writes inside ``out`` (or creates it): probe there, or in its nearest ancestor.
    check_writable_in(out, option="--out", path=out)


def _worst(plan: SweepPlan, path: str, largest: bool) -> float:
    """The largest (or smallest) value ``path`` takes in any run (distributions: ±4σ)."""
    value = float(plan._base_overridden[path])
    p = plan.spec.parameters.get(path)
    if isinstance(p, Uniform):
        value = p.high if largest else p.low
    elif isinstance(p, Normal):
        value = p.mean + (4.0 if largest else -4.0) * p.std
    elif isinstance(p, Choice | Grid):
        numbers = [float(v) for v in p.values if _value_kind(v) == "number"]
        value = (max if largest else min)(numbers, default=value)
    return value


def _format_bytes(n: float) -> str:
    for unit in ("B", "kB", "MB", "GB", "TB", "PB"):
        if n < 1000 or unit == "PB":
            return f"{n:.3g} {unit}"
        n /= 1000
    raise AssertionError  # pragma: no cover


def _check_size(plan: SweepPlan, chunk_size: int) -> None:
    """Refuse a sweep this machine cannot finish: table memory, compute time, chunk size.

    The table of all runs is gathered in memory at the end (pyarrow + pandas, about
    ``TABLE_COPIES`` copies of ``ROW_BYTES`` per run and hunter); the compute time is
    estimated at ``STEPS_PER_CORE_SECOND`` vehicle-steps/s per core (docs/performance.md).
    """
    total = plan.total_runs
    hunters = len(plan._base_overridden["hunters"])
    if "n_hunters" in plan.spec.parameters:
        hunters = max(int(v) for v in plan.spec.parameters["n_hunters"].values)
    t_final, dt = _worst(plan, "t_final", True), max(_worst(plan, "dt", False), 1e-300)
    n_steps = max(1, math.ceil(t_final / dt - 1e-9))
    from .simulation import check_run_size, format_duration

    # One chunk is one batch of the engine: its own memory and time limits apply to it.
    check_run_size(batch=min(chunk_size, total), hunters=hunters, n_steps=n_steps,
                   record_every=None)  # fmt: skip
    need = total * ROW_BYTES * (1 + hunters) * TABLE_COPIES
    have = os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    seconds = total * hunters * n_steps / (STEPS_PER_CORE_SECOND * _cpu_count())
    cost = (
        f"about {_format_bytes(need)} of memory to gather its table and "
        f"{format_duration(seconds)} of computing here"
    )
    if need > have / 2:
        raise ConfigError(
            f"runs: {total} runs of {hunters} hunters × {n_steps} steps would need {cost}; "
            f"this machine has {_format_bytes(have)} of memory: split the sweep"
        )
    if seconds > MAX_SECONDS:
        raise ConfigError(
            f"runs: {total} runs of {hunters} hunters × {n_steps} steps would need {cost} "
            f"(more than {format_duration(MAX_SECONDS)}): split the sweep or shorten the runs"
        )


@contextlib.contextmanager
def _locked(out: Path) -> Iterator[None]:
    """Hold an exclusive lock on the sweep directory ``out`` (flock on ``out/.sweep.lock``).

    A second process gets :class:`ConfigError` at once ("in use by process PID") instead of
    racing the first (deleting its temporary chunk, writing the same files). The lock goes
    with the process, so a killed sweep never leaves a stale lock behind.
    """
    path = out / LOCK
    try:
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
    except OSError as exc:
        raise ConfigError(
            f"sweep {str(out)!r}: cannot open {LOCK}: {exc.strerror or exc}"
        ) from None
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            pid = os.pread(fd, 32, 0).decode(errors="replace").strip() or "?"
            raise ConfigError(
                f"sweep {str(out)!r} is in use by process {pid}; wait for it to finish or "
                "stop it, then resume"
            ) from None
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        yield
    finally:
        os.close(fd)  # releases the lock


def run_sweep(
    spec: SweepSpec,
    base: dict[str, Any],
    out: str | Path,
    *,
    chunk_size: int | None = None,
    workers: int | None = None,
    scheduler: str | None = None,
    threads: int | None = None,
    progress: Callable[[int], None] | None = None,
    figures: bool = True,
) -> SweepResult:
    """Run a sweep into the directory ``out`` (new, or empty).

    ``workers``: None (default) a Dask ``LocalCluster`` with one single-threaded worker
    process per core; 0 in this process; N a LocalCluster of N workers. ``scheduler``
    (``"tcp://host:port"``) sends the chunks to an existing Dask cluster instead.
    ``threads``: numba threads per chunk (default: all cores in-process, 1 on Dask, so
    workers × threads never exceeds the cores). ``chunk_size``: runs per chunk (default:
    about four chunks per worker, at most 1000). ``progress(n)`` is called with the number
    of runs of each finished chunk.

    Everything is checked before anything is written (the spec and its base, ``out``,
    the options, the sweep's size, the scheduler or cluster): a failed start leaves no
    ``sweep.json`` behind. Raises :class:`ConfigError`; ``KeyboardInterrupt`` passes through
    once the cluster is closed, with the finished chunks kept for :func:`resume_sweep`.
    """
    out = Path(out)
    _check_new_out(out)
    plan = SweepPlan(spec, base)
    threads = _check_options(workers, scheduler, threads)
    parallelism = _cpu_count() if workers is None else max(1, workers)
    if chunk_size is None:
        chunk_size = _default_chunk_size(plan.total_runs, parallelism)
    check_integer("chunk_size", chunk_size, 1)
    _check_size(plan, chunk_size)
    manifest = _manifest(plan, chunk_size)
    # Connect (or start the LocalCluster) first: a dead scheduler leaves nothing written.
    with _running(_runner(workers, scheduler, threads)) as runner:
        try:
            out.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise ConfigError(f"--out {str(out)!r}: cannot create: {exc.strerror or exc}") from None
        with _locked(out):
            _check_new_out(out)  # another process may have started a sweep here meanwhile
            write_json(out / MANIFEST, manifest)
            return _execute(plan, out, manifest, lambda: runner, progress, figures, resumed=False)


class _ManifestModel(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True)

    format: int
    usvhunt_version: str
    fingerprint: str
    spec: dict[str, Any]
    base_scenario: dict[str, Any]
    total_runs: int = Field(ge=1)
    chunk_size: int = Field(ge=1)


def _read_manifest(out: Path) -> tuple[dict[str, Any], SweepPlan]:
    """The manifest of the sweep in ``out`` and its plan, every field checked."""
    path = out / MANIFEST
    if not path.is_file():
        raise ConfigError(f"--resume {str(out)!r}: no {MANIFEST} there (not a sweep directory)")
    try:
        manifest = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise ConfigError(f"{path}: unreadable manifest: {exc}") from None
    if not isinstance(manifest, dict):
        raise ConfigError(f"{path}: not a sweep manifest (a JSON object is expected)")
    if manifest.get("format") != FORMAT:
        raise ConfigError(
            f"{path}: format {manifest.get('format')!r} is not {FORMAT} (written by another "
            "usvhunt version, or edited)"
        )
    try:
        _ManifestModel.model_validate(manifest)
    except pydantic.ValidationError as exc:
        problems = "; ".join(
            f"{_format_loc(tuple(e['loc']))}: {e['msg']} (got {e.get('input')!r})"[:200]
            for e in exc.errors()
        )
        raise ConfigError(f"{path}: damaged manifest: {problems}") from None
    if manifest["fingerprint"] != _fingerprint(manifest):
        raise ConfigError(
            f"{path}: the manifest was edited (its fingerprint does not match its content); "
            "a sweep's spec cannot change once it runs: start a new sweep"
        )
    try:
        spec = spec_from_dict(manifest["spec"], source=str(path))
        plan = SweepPlan(spec, manifest["base_scenario"])
    except ConfigError as exc:
        raise ConfigError(_one_line(str(exc))) from None
    except (KeyError, TypeError, ValueError, AttributeError, IndexError) as exc:
        raise ConfigError(f"{path}: damaged manifest: {type(exc).__name__}: {exc}") from None
    if manifest["total_runs"] != plan.total_runs:
        raise ConfigError(
            f"{path}: damaged manifest: total_runs {manifest['total_runs']!r} is not the "
            f"spec's {plan.total_runs}"
        )
    return manifest, plan


def resume_total(out: str | Path) -> int:
    """Total number of runs of the sweep in ``out`` (from its manifest)."""
    return int(_read_manifest(Path(out))[0]["total_runs"])


def resume_sweep(
    out: str | Path,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    threads: int | None = None,
    progress: Callable[[int], None] | None = None,
    figures: bool = True,
) -> SweepResult:
    """Finish the sweep in ``out``: compute only the chunks not on disk, then write outputs.

    The spec, base scenario and chunking come from ``out/sweep.json``; the final table
    equals that of an uninterrupted run. The directory is locked while this runs (a
    second process gets :class:`ConfigError`), and a chunk file from another sweep is
    refused, not merged.
    """
    out = Path(out)
    manifest, plan = _read_manifest(out)
    threads = _check_options(workers, scheduler, threads)
    with _locked(out):
        return _execute(
            plan,
            out,
            manifest,
            lambda: _runner(workers, scheduler, threads),
            progress,
            figures,
            resumed=True,
        )


def _execute(plan, out, manifest, make_runner, progress, figures, *, resumed) -> SweepResult:
    """Compute the missing chunks (with the runner ``make_runner()``), then write outputs."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    fingerprint = manifest["fingerprint"]
    bounds = chunk_bounds(plan.total_runs, manifest["chunk_size"])
    schema = table_schema(plan)
    done = _finished_chunks(out, bounds, schema, fingerprint) if resumed else set()
    if progress is not None and done:
        progress(sum(bounds[k][1] - bounds[k][0] for k in done))
    todo = [(k, s, e) for k, (s, e) in enumerate(bounds) if k not in done]
    computed = 0
    if todo:
        # run_sweep made its runner before writing anything, and closes it; a resume
        # starts one only when there is something to compute.
        runner = make_runner()
        with _running(runner) if resumed else contextlib.nullcontext(runner):
            for k, table in runner.run(plan, todo):
                _write_chunk(out, k, table, fingerprint)
                computed += 1
                if progress is not None:
                    progress(table.num_rows)
    tables = [pq.read_table(_chunk_path(out, k)) for k in range(len(bounds))]
    table = pa.concat_tables(tables)
    with atomic_path(out / "runs.parquet") as tmp:
        pq.write_table(table, tmp)
    frame = table.to_pandas()
    summary = summarize(frame, plan)
    write_json(out / "summary.json", summary)
    written = sweep_figures(frame, plan, out) if figures else []
    files = [out / "runs.parquet", out / "summary.json", out / MANIFEST, *written]
    return SweepResult(out, frame, summary, computed, len(done), written, files)


# --------------------------------------------------------------------------------------
# Summary and figures.


def _none_if_nan(x: Any) -> Any:
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None


def summarize(frame: pd.DataFrame, plan: SweepPlan) -> dict[str, Any]:
    """The summary.json dictionary of a runs table (pandas DataFrame)."""
    n = len(frame)
    ok = frame[frame["status"] == "ok"]
    settled = ok[ok["settled"]]
    settle = settled["settling_time_s"].to_numpy(dtype=float)
    qs = (0.05, 0.25, 0.5, 0.75, 0.95)
    quantiles = (
        {f"q{round(q * 100):02d}": float(np.quantile(settle, q)) for q in qs}
        | {"min": float(settle.min()), "max": float(settle.max())}
        if settle.size
        else None
    )

    def worst(column: str, largest: bool = True) -> dict[str, Any] | None:
        values = ok[column].dropna()
        if values.empty:
            return None
        idx = values.idxmax() if largest else values.idxmin()
        return {"value": float(values[idx]), "run": int(ok.loc[idx, "run"])}

    failures = frame[frame["status"] != "ok"]
    spec = plan.spec
    return {
        "base": plan.base["name"],
        "seed": spec.seed,
        "runs": n,
        "ok": len(ok),
        "failed": int((frame["status"] == "failed").sum()),
        "invalid": int((frame["status"] == "invalid").sum()),
        "settled": len(settled),
        "success_rate": len(settled) / n if n else None,
        "settling_criterion": plan._base_overridden["settling"],
        "settling_time_s": quantiles,
        "worst_final_distance_error_m": worst("max_final_distance_error_m"),
        "worst_final_bearing_error_rad": worst("max_final_bearing_error_rad"),
        "min_separation_m": worst("min_separation_m", largest=False),
        "failures": [
            {"run": int(r.run), "status": r.status, "reason": r.failure}
            for r in failures.head(20).itertuples()
        ],
        "parameters": list(spec.parameters),
    }


def _scalar_parameters(plan: SweepPlan) -> list[str]:
    return [
        name
        for name, kind in plan.parameter_columns().items()
        if kind in ("float", "int", "string", "bool")
    ]


#: z of a two-sided 95 % normal interval.
Z95 = 1.959963984540054


def wilson_interval(k: int, n: int, z: float = Z95) -> tuple[float, float]:
    """Wilson score interval (95 % by default) of a success rate of ``k`` in ``n`` trials.

    Unlike the normal approximation p ± z√(p(1−p)/n) it stays inside [0, 1] and does not
    collapse to a point at k = 0 or k = n.
    """
    if n <= 0:
        raise ConfigError(f"n must be >= 1, got {n!r}")
    p = k / n
    denom = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1.0 - p) / n + z * z / (4 * n * n)) / denom
    low = 0.0 if k == 0 else max(0.0, centre - half)  # exact ends (no 1e-17 rounding)
    high = 1.0 if k == n else min(1.0, centre + half)
    return low, high


def parameter_label(path: str) -> str:
    """An axis label for parameter ``path``: the path and its unit (``gains.k [1/s]``)."""
    from .scenario import field_unit

    if path == "n_hunters":
        return "number of hunters N"
    keys = [k for k in _parse_path(path) if isinstance(k, str) and k != "*"]
    unit = field_unit(".".join(keys[:-1]), keys[-1])
    return f"{path} [{unit}]" if unit else path


def success_by_parameter(frame: pd.DataFrame, plan: SweepPlan, name: str) -> pd.DataFrame:
    """Settled fraction of the runs against the scalar parameter ``name``: the figure's data.

    One row per distinct value (at most 12 distinct values, or strings and booleans:
    ``value`` is that value) or per bin of equal count (ten bins between the deciles of the
    drawn values: ``value`` is the bin's centre, ``low_edge``/``high_edge`` its edges).
    Columns ``runs`` n, ``settled`` k, ``rate`` k/n, and ``ci_low``/``ci_high`` the 95 %
    Wilson score interval (:func:`wilson_interval`). Runs without a value are left out.
    """
    import pandas as pd

    col = frame[PARAM_PREFIX + name]
    known = col.notna().to_numpy()
    success = ((frame["status"] == "ok") & frame["settled"]).to_numpy()[known]
    values = col[known]
    rows = []
    distinct = values.unique()
    if len(distinct) <= 12 or plan.parameter_columns()[name] in ("string", "bool"):
        for v in sorted(distinct, key=lambda v: (str(type(v)), v)):
            sel = (values == v).to_numpy()
            rows.append({"value": v, "low_edge": None, "high_edge": None,
                         "runs": int(sel.sum()), "settled": int(success[sel].sum())})  # fmt: skip
    else:
        v = values.to_numpy(dtype=float)
        edges = np.unique(np.quantile(v, np.linspace(0, 1, 11)))
        which = np.clip(np.searchsorted(edges, v, "right") - 1, 0, len(edges) - 2)
        for j in range(len(edges) - 1):
            sel = which == j
            if sel.any():
                rows.append({"value": 0.5 * (edges[j] + edges[j + 1]), "low_edge": edges[j],
                             "high_edge": edges[j + 1], "runs": int(sel.sum()),
                             "settled": int(success[sel].sum())})  # fmt: skip
    table = pd.DataFrame(rows, columns=["value", "low_edge", "high_edge", "runs", "settled"])
    table["rate"] = table["settled"] / table["runs"]
    ci = [wilson_interval(k, n) for k, n in zip(table["settled"], table["runs"], strict=True)]
    table["ci_low"] = [lo for lo, _ in ci]
    table["ci_high"] = [hi for _, hi in ci]
    return table


def _success_axes(ax, x, table: pd.DataFrame, *, bars: bool) -> None:
    """Draw ``table`` (:func:`success_by_parameter`) at positions ``x``: rate, CI, counts."""
    rate = table["rate"].to_numpy(dtype=float)
    err = np.vstack([rate - table["ci_low"].to_numpy(), table["ci_high"].to_numpy() - rate])
    err = np.maximum(err, 0.0)
    if bars:
        ax.bar(x, rate, color="tab:green", alpha=0.8, label="settled fraction")
    else:
        ax.plot(x, rate, "o-", color="tab:green", label="settled fraction")
    ax.errorbar(x, rate, yerr=err, fmt="none", ecolor="black", capsize=4, lw=1,
                label="95 % Wilson interval")  # fmt: skip
    for xi, yi, k, n in zip(x, table["ci_high"], table["settled"], table["runs"], strict=True):
        ax.annotate(f"{k}/{n}", (xi, yi), textcoords="offset points", xytext=(0, 4),
                    ha="center", va="bottom", fontsize=8)  # fmt: skip
    ax.set_ylim(0.0, 1.12)
    ax.set_ylabel("settled fraction of runs")
    ax.grid(axis="y", alpha=0.3)
    ax.legend(loc="upper left", bbox_to_anchor=(0.0, -0.18), ncol=2, frameon=False, fontsize=8)


def _figure_title(plan: SweepPlan) -> str:
    """The base's name, with its gain preset unless the gains are swept."""
    name = str(plan.base.get("name", "sweep"))
    if any(p == "gains" or p.startswith("gains.") for p in plan.spec.parameters):
        return name
    label = scenario_from_dict(plan._base_overridden).gains_label
    return f"{name}, {label} gains" if label != "custom" else f"{name}, custom gains"


def sweep_figures(frame: pd.DataFrame, plan: SweepPlan, out: str | Path) -> list[Path]:
    """Write the figures of a sweep into ``out``; return the paths written.

    ``settling_hist.png``: histogram of the settling times [s] of the settled runs (not
    written when no run settled). ``success_vs_<parameter>.png`` for every scalar
    parameter: the fraction of runs that settled, with the count k/n of every bar or bin
    and its 95 % Wilson score interval (:func:`wilson_interval`); bars per value for at
    most 12 distinct values (and for strings and booleans), else ten bins of equal count
    (deciles of the drawn values).
    """
    from matplotlib.figure import Figure

    from .plots import save_figure

    out = Path(out)
    written = []
    success = ((frame["status"] == "ok") & frame["settled"]).to_numpy()
    settle = frame.loc[success, "settling_time_s"].to_numpy(dtype=float)
    base = _figure_title(plan)
    if settle.size:
        fig = Figure(figsize=(6.4, 4.2), layout="constrained")
        ax = fig.subplots()
        ax.hist(settle, bins=min(50, max(5, int(math.sqrt(settle.size)))), color="tab:blue",
                edgecolor="white", linewidth=0.5)  # fmt: skip
        median = float(np.median(settle))
        ax.axvline(median, color="black", ls="--", lw=1, label=f"median {median:.1f} s")
        ax.set_xlabel("settling time [s]")
        ax.set_ylabel("runs")
        ax.set_title(f"{base}: {settle.size} of {len(frame)} runs settled", fontsize=10)
        # Below the axes: a legend inside could hide a bar.
        ax.legend(loc="upper left", bbox_to_anchor=(0.0, -0.14), frameon=False, fontsize=8)
        written.append(save_figure(fig, out / "settling_hist.png"))
    for name in _scalar_parameters(plan):
        table = success_by_parameter(frame, plan, name)
        if table.empty:
            continue
        fig = Figure(figsize=(6.4, 4.4), layout="constrained")
        ax = fig.subplots()
        if table["low_edge"].isna().all():  # one bar per value
            x = np.arange(len(table))
            _success_axes(ax, x, table, bars=True)
            labels = [f"{v:g}" if isinstance(v, float) else str(v) for v in table["value"]]
            ax.set_xticks(x, labels)
        else:
            _success_axes(ax, table["value"].to_numpy(dtype=float), table, bars=False)
            for edge in {*table["low_edge"], *table["high_edge"]}:
                ax.axvline(edge, color="0.85", lw=0.6, zorder=0)
        ax.set_xlabel(parameter_label(name))
        runs = int(table["runs"].sum())
        ax.set_title(f"{base}: settled runs against {name} ({runs} runs)", fontsize=10)
        safe = re.sub(r"[^A-Za-z0-9_.-]+", "_", name)
        written.append(save_figure(fig, out / f"success_vs_{safe}.png"))
    return written
