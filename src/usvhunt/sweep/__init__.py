"""Monte Carlo sweeps: many randomised runs of one base scenario, chunked, resumable, on Dask.

A sweep is described by a :class:`SweepSpec` (a TOML file validated by pydantic, or built by
:func:`spec_for_scenario` from a scenario and a run count). Run ``i`` of a sweep draws all its
randomness from ``numpy.random.SeedSequence(seed).spawn(total)[i]``, built directly as
``SeedSequence(seed, spawn_key=(i,))`` (the same object), so a run's parameters and results do
not depend on how the runs are chunked, on how many workers run them, or in which order. The
draw order inside a run is in :mod:`usvhunt.sweep.plan`; the default initial poses are
:func:`usvhunt.geometry.ring.random_starts` around the invader's start (distance ρ ~ U(1, 10) m,
polar angle and heading ~ U(−π, π)), at rest.

Each run is one row of ``DIR/runs.parquet`` carrying every metric ``usvhunt run`` writes to
metrics.json for that scenario (the same function,
:func:`usvhunt.simulation.metrics.metrics_of_run`; "settled" is its settling time with the
scenario's hold). Outputs: ``DIR/runs.parquet``,
``DIR/summary.json``, ``DIR/sweep.json`` (the manifest that makes resuming possible) and
figures (``settling_hist.png`` when some run settled, ``success_vs_<parameter>.png`` with
counts and 95 % Wilson intervals). docs/sweeps.md is the user's guide.

The package, by concern:

- :mod:`~usvhunt.sweep.spec`: the spec schema, reading it, the path language of its fields;
- :mod:`~usvhunt.sweep.plan`: :class:`SweepPlan` (spec and base validated together) and the
  sampling of every run's parameters and start poses;
- :mod:`~usvhunt.sweep.execute`: :func:`run_chunk`, the executors (in-process or Dask),
  manifest, resume, lock and size checks, :func:`run_sweep` and :func:`resume_sweep`;
- :mod:`~usvhunt.sweep.summary`: summary.json, success tables and the figures.

This module re-exports their public names.
"""

from __future__ import annotations

import warnings
from typing import Any

from ..analysis import Z95, wilson_interval
from ..errors import ConfigError
from . import execute, plan, spec, summary
from .execute import (
    CLOSE_TIMEOUT,
    CONNECT_TIMEOUT,
    FINGERPRINT_KEY,
    FORMAT,
    LOCK,
    MANIFEST,
    InProcessExecutor,
    SweepResult,
    chunk_bounds,
    completed,
    dask_setup,
    resume_sweep,
    resume_total,
    run_chunk,
    run_sweep,
    sweep_executor,
    table_schema,
)
from .execute import _locked as _locked  # the lock, for tests that hold it
from .plan import PARAM_PREFIX, SweepPlan
from .spec import (
    DEFAULT_R_MAX,
    DEFAULT_R_MIN,
    Grid,
    InitialPoses,
    Normal,
    OneOf,
    SweepSpec,
    Uniform,
    base_scenario_data,
    is_spec_file,
    load_spec,
    spec_for_scenario,
    spec_from_dict,
    with_choices,
)
from .summary import (
    grid_comparisons,
    parameter_label,
    success_by_parameter,
    summarize,
    sweep_figures,
)

__all__ = [
    "CLOSE_TIMEOUT",
    "CONNECT_TIMEOUT",
    "DEFAULT_R_MAX",
    "DEFAULT_R_MIN",
    "FINGERPRINT_KEY",
    "FORMAT",
    "LOCK",
    "MANIFEST",
    "PARAM_PREFIX",
    "Z95",
    "ConfigError",
    "Grid",
    "InProcessExecutor",
    "InitialPoses",
    "Normal",
    "OneOf",
    "SweepPlan",
    "SweepResult",
    "SweepSpec",
    "Uniform",
    "base_scenario_data",
    "chunk_bounds",
    "completed",
    "dask_setup",
    "execute",
    "grid_comparisons",
    "is_spec_file",
    "load_spec",
    "parameter_label",
    "plan",
    "resume_sweep",
    "resume_total",
    "run_chunk",
    "run_sweep",
    "spec",
    "spec_for_scenario",
    "spec_from_dict",
    "success_by_parameter",
    "summarize",
    "summary",
    "sweep_executor",
    "sweep_figures",
    "table_schema",
    "wilson_interval",
    "with_choices",
]


def __getattr__(name: str) -> Any:
    # ``Choice`` was the former name of OneOf (not usvhunt.parts.Choice, a part's choice).
    if name == "Choice":
        warnings.warn(
            "usvhunt.sweep.Choice is now usvhunt.sweep.OneOf", DeprecationWarning, stacklevel=2
        )
        return OneOf
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
