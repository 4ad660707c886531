"""The sweep plan: a spec and its base scenario validated together, and each run's draws.

:class:`SweepPlan` holds everything a worker needs to simulate any run of the sweep.

Common random numbers: run ``i`` is draw ``k`` of its grid point (``k = i mod runs``), and
all its randomness comes from that draw's streams, ``numpy.random.SeedSequence(seed,
spawn_key=(k,))`` and, for the sensing noise, ``SeedSequence(seed, spawn_key=(k,
SENSING_STREAM))``. Draw ``k`` of every grid point therefore meets the same starts,
parameter draws, disturbance and noise: two laws (or gains, hulls, ...) in one grid are
compared on identical draws, pair by pair (:mod:`usvhunt.analysis.paired`). A spec with
``paired = false`` keys the streams by the run index instead (``k = i``: every run its own
draws). Either way a run's draws do not depend on how the runs are chunked, on how many
workers run them, or in which order.

Draw order inside draw ``k``'s main stream (documented so a table can be reproduced by
hand):

1. the grid point (no draw: from the run index, first grid parameter slowest);
2. ``n_hunters`` if it is a parameter;
3. every other distribution parameter, in the order the spec lists them (``hunters[*].f``
   draws one value per hunter);
4. the initial poses (``initial.kind = "disc"``, the default):
   :func:`usvhunt.geometry.ring.random_starts` around the invader's start, three arrays of N values
   (distance ρ ~ U(r_min, r_max) [m], polar angle θ ~ U(−π, π), heading ψ ~ U(−π, π)
   [rad]); the hunters start at rest. Parameters named ``hunters[..].x/y/psi`` win;
5. the disturbance realisation (when the scenario has one), from the same generator.

The sensing noise (a scenario with Kalman sensing) comes from the second stream: 32 bits of
it are the run's ``sensing.seed``, written into the sampled scenario (so ``usvhunt run`` of
a row's scenario draws the same noise), unless the spec fixes ``sensing.seed`` in its
overrides or sweeps it as a parameter. Switching sensing on or off changes no other draw.
The disturbance is drawn from the main stream (step 5), whatever ``disturbance.seed`` says.
"""

from __future__ import annotations

import copy
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from ..errors import ConfigError
from ..geometry.ring import random_starts
from ..scenario import preset_gains, scenario_from_dict
from .spec import (
    PART_FIELDS,
    Grid,
    Normal,
    OneOf,
    Parameter,
    SweepSpec,
    Uniform,
    base_value,
    check_overlaps,
    column_kind,
    is_per_hunter,
    merge_overrides,
    override_paths,
    parse_path,
    part_table_path,
    set_path,
    value_kind,
)

#: Prefix of the parameter columns of ``runs.parquet`` (``param.gains.k``).
PARAM_PREFIX = "param."
#: The second spawn-key entry of a draw's sensing-noise stream.
SENSING_STREAM = 1


@dataclass(frozen=True)
class SweepPlan:
    """A validated spec with its base scenario data: everything a worker needs for a chunk.

    Building it checks the spec against the base (every path resolves, every value fits its
    field, the base with the fixed overrides is a valid scenario) and raises
    :class:`ConfigError` naming the parameter and value otherwise.
    """

    spec: SweepSpec
    base: dict[str, Any]
    _base_overridden: dict[str, Any] = field(default_factory=dict, repr=False, compare=False)
    _fixed_paths: set[str] = field(default_factory=set, repr=False, compare=False)

    def __post_init__(self) -> None:
        data = copy.deepcopy(self.base)
        merge_overrides(data, self.spec.overrides)
        if isinstance(data.get("gains"), str):  # a preset name: expand so gains.* can be set
            data["gains"] = asdict(preset_gains(data["gains"], data.get("vessel")))
        self._base_overridden.update(data)
        self._fixed_paths.update(override_paths(self.spec.overrides))
        self._validate()

    @property
    def total_runs(self) -> int:
        """Number of runs of the sweep."""
        return self.spec.total_runs

    @property
    def fixed(self) -> dict[str, Any]:
        """The base scenario's data with the spec's fixed overrides applied (do not modify)."""
        return self._base_overridden

    def _validate(self) -> None:
        spec = self.spec
        params = spec.parameters
        n_base = len(self.fixed["hunters"])
        if "n_hunters" in params:
            p = params["n_hunters"]
            if not isinstance(p, OneOf | Grid) or not all(
                column_kind(v) == "int" and v >= 1 for v in p.values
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
            keys = parse_path(path)
            table = part_table_path(path)
            held = base_value(self.fixed, table) if table else None
            if isinstance(held, dict) and keys[-1] not in held:
                ref = held.get("kind")
                raise ConfigError(
                    f"parameters[{path!r}]: the {table} {ref!r} of this sweep has no "
                    f"parameter {keys[-1]!r} (its parameters: "
                    f"{sorted(k for k in held if k != 'kind')}); to sweep a parameter of "
                    f'another part, name that part in [overrides] ("{table}.kind" = '
                    f'"my_module:my_part") or in the base scenario file'
                )
            if is_per_hunter(path) and isinstance(p, OneOf | Grid):
                if any(column_kind(v) not in ("int", "float") for v in p.values):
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
        check_overlaps(list(params), override_paths(spec.overrides))
        for path, value in spec.reference.items():
            grid = params.get(path)
            if not isinstance(grid, Grid):
                raise ConfigError(
                    f"reference[{path!r}]: names no grid parameter (grid parameters: "
                    f"{spec.grid_names})"
                )
            if not any(_same_value(value, v) for v in grid.values):
                raise ConfigError(
                    f"reference[{path!r}]: {value!r} is not one of the grid's values "
                    f"{grid.values!r}"
                )
        # The base with the fixed overrides must be a valid scenario: otherwise every run
        # would be "invalid" and the sweep a waste (refused before anything runs).
        fixed = self.fixed
        problem = scenario_problem(fixed)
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
        problem = scenario_problem(data)
        deterministic = spec.initial.kind == "none" and all(
            isinstance(p, Grid) for p in params.values()
        )
        if problem is not None and deterministic:
            raise ConfigError(f"sweep: run 0 is not a valid scenario: {problem}")

    def part_references(self) -> list[tuple[str, str]]:
        """``(kind, "module:attr")`` of every user part a run of this sweep can name.

        Read from the base with the fixed overrides and from the values of the ``choice``
        and ``grid`` parameters at :data:`PART_FIELDS` (sorted, without repeats). Built-in
        short names are left out; every reference was already resolved (imported) by
        the plan's validation.
        """
        found = set()
        for path, kind in PART_FIELDS.items():
            values = [base_value(self.fixed, path)]
            p = self.spec.parameters.get(path)
            if isinstance(p, OneOf | Grid):
                values += p.values
            found.update((kind, v) for v in values if isinstance(v, str) and ":" in v)
        return sorted(found)

    def parameter_columns(self) -> dict[str, str]:
        """Column name → kind (float, int, string, bool, list) of each parameter."""
        out = {}
        for path, p in self.spec.parameters.items():
            if is_per_hunter(path):
                out[path] = "list"
            elif isinstance(p, Uniform | Normal):
                out[path] = "float"
            else:
                kinds = {column_kind(v) for v in p.values}
                out[path] = "float" if kinds == {"int", "float"} else kinds.pop()
        return out

    def reference(self) -> dict[str, Any]:
        """The grid values that define the reference of the paired comparisons.

        The spec's ``reference``; by default ``{"law.kind": "paper"}`` where a grid runs over
        laws including the paper's, else the first value of the first grid parameter
        (empty without a grid).
        """
        spec = self.spec
        if spec.reference:
            return dict(spec.reference)
        grids = spec.grid_names
        if not grids:
            return {}
        law = spec.parameters.get("law.kind")
        if isinstance(law, Grid) and "paper" in law.values:
            return {"law.kind": "paper"}
        return {grids[0]: spec.parameters[grids[0]].values[0]}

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

    def draw(self, run: int) -> int:
        """The draw index of run ``run``: its index within its grid point when paired."""
        return run % self.spec.runs if self.spec.paired else run

    def sensing_seed(self, run: int) -> int:
        """Run ``run``'s ``sensing.seed``: 32 bits of its draw's second stream."""
        key = (self.draw(run), SENSING_STREAM)
        state = np.random.SeedSequence(self.spec.seed, spawn_key=key).generate_state(1)
        return int(state[0])

    def sample(self, run: int) -> tuple[dict[str, Any], dict[str, Any]]:
        """Run ``run``'s sampled parameters and its scenario data (not yet validated).

        Also returns, under the key ``"_rng"`` of the parameters, the generator whose next
        draws make the disturbance (step 5 of the module docstring).
        """
        if not 0 <= run < self.total_runs:
            raise ConfigError(f"run index {run!r} is outside 0..{self.total_runs - 1}")
        spec = self.spec
        key = (self.draw(run),)
        rng = np.random.default_rng(np.random.SeedSequence(spec.seed, spawn_key=key))
        data = copy.deepcopy(self.fixed)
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
                if is_per_hunter(path):  # a grid value is given to every hunter
                    values[path] = [values[path]] * n
                continue
            values[path] = _draw(p, rng, n if is_per_hunter(path) else None)
        if spec.initial.kind == "disc":
            center = (float(data["invader"]["x"]), float(data["invader"]["y"]))
            starts = random_starts(
                n, rng, center=center, r_min=spec.initial.r_min, r_max=spec.initial.r_max
            )
            for h, (x, y, psi) in zip(data["hunters"], starts.tolist(), strict=True):
                h.update(x=x, y=y, psi=psi, u=0.0, v=0.0, r=0.0)
        if "sensing.seed" not in self._fixed_paths:
            data.setdefault("sensing", {})["seed"] = self.sensing_seed(run)
        for path in params:
            if path != "n_hunters":
                set_path(data, path, values[path])
        values["_rng"] = rng
        return values, data


def _same_value(a: Any, b: Any) -> bool:
    """Equal values of one kind (``True`` is not ``1`` here, as in the spec's strict parsing)."""
    return isinstance(a, bool) == isinstance(b, bool) and a == b


def _draw(p: Parameter, rng: np.random.Generator, n: int | None) -> Any:
    if isinstance(p, Uniform):
        v = rng.uniform(p.low, p.high, n)
    elif isinstance(p, Normal):
        v = rng.normal(p.mean, p.std, n)
    else:
        idx = rng.integers(len(p.values), size=n)
        return [p.values[int(i)] for i in idx] if n is not None else p.values[int(idx)]
    return [float(x) for x in v] if n is not None else float(v)


def one_line(message: str) -> str:
    """A multi-line scenario error (a heading, then one indented line per field) on one line."""
    lines = [line.strip() for line in message.splitlines() if line.strip()]
    if len(lines) > 1 and lines[0].endswith("invalid scenario"):
        lines = lines[1:]
    return "; ".join(lines).removeprefix("scenario: ")


def scenario_problem(data: dict[str, Any]) -> str | None:
    """The validation message of scenario ``data`` on one line, or None when it is valid."""
    try:
        scenario_from_dict(data, source="scenario")
    except ConfigError as exc:
        return one_line(str(exc))
    return None


_SCALAR_KIND = {bool: "boolean", int: "number", float: "number", str: "string"}


def _check_parameter_values(fixed: dict[str, Any], path: str, p: Parameter) -> None:
    """Refuse a parameter whose values cannot fit its field, before anything runs.

    The kind of every value (number, boolean, string) must be that of the base's field
    (``values = [true]`` for the gain ``k`` is refused, not run as k = 1), and a ``choice``
    or ``grid`` value that alone, on the base with the fixed overrides, makes an invalid
    scenario is refused (every run that takes it would be invalid). Drawn values that fall
    outside a field's range are per-run ``"invalid"`` rows instead.
    """
    current = base_value(fixed, path)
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
        if want is not None and value_kind(v) != want:
            raise ConfigError(
                f"{where}: value {v!r} is a {value_kind(v)}, but the field holds a {want} "
                f"({current!r}) in the base"
            )
    for v in p.values:
        data = copy.deepcopy(fixed)
        n = len(data["hunters"])
        set_path(data, path, [v] * n if is_per_hunter(path) else v)
        problem = scenario_problem(data)
        if problem is not None:
            raise ConfigError(
                f"{where}: value {v!r} makes every run that takes it invalid: {problem}"
            )
