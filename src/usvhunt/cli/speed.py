"""Throughput of the compiled engine: ``usvhunt speed``.

:func:`bench` steps B randomised copies of one scenario's closed loop for S steps of its
dt and reports vehicle-steps per second, B × hunters × S / wall seconds, measured after a
warm-up call (whose time, mostly compilation or loading the compiled kernel from numba's
disk cache, is reported as ``compile_s``). The scenario is ``paper-constant`` (3 hunters,
dt = 0.01 s, the paper's parts) unless another is named (``usvhunt speed --scenario``: a
built-in or a scenario file, so a user's own law, vessel or invader is benchmarked in the
kernel its scenario composes, :meth:`usvhunt.scenario.Scenario.kernel_config`). In the
same process it measures the plain-Python baseline :mod:`usvhunt.studies.python_baseline`
(one vehicle at a time with the ``math`` module; the
paper-constant loop whatever the scenario).

The copies are the scenario's kernel inputs (:func:`usvhunt.simulation.scenario_arrays`)
tiled B times; they differ in the hunters' initial poses, drawn like a sweep's default
(:func:`usvhunt.geometry.ring.random_starts`): distance ρ ~ U(1, 10) m from the invader, polar
angle and heading ~ U(−π, π).
No figure is a timed assertion anywhere in the test-suite; see ``docs/performance.md``.
"""

from __future__ import annotations

import math
import resource
import time
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import ConfigError, check_integer
from ..geometry.ring import START_R_MAX, START_R_MIN, random_starts
from ..layout import STATE
from ..simulation import BatchArrays, run_batch, scenario_arrays, stack_arrays, use_lanes

if TYPE_CHECKING:
    from ..scenario import Scenario

#: The scenario benchmarked unless another is named.
DEFAULT_SCENARIO = "paper-constant"


def load_baseline():
    """The plain-Python baseline, :mod:`usvhunt.studies.python_baseline`."""
    from ..studies import python_baseline

    return python_baseline


def bench_scenario(scenario: str | Path | Scenario = DEFAULT_SCENARIO) -> Scenario:
    """The :class:`~usvhunt.scenario.Scenario` to bench: a built-in name, a file or one."""
    from ..scenario import Scenario, get_scenario

    return scenario if isinstance(scenario, Scenario) else get_scenario(scenario)


def _covering(sc: Scenario, steps: int) -> Scenario:
    # The inputs that follow time (a prescribed invader path, sensing noise, ...) are built
    # for the scenario's n_steps: a longer bench gets a scenario long enough for its steps.
    return sc if steps <= sc.n_steps else replace(sc, t_final=steps * sc.dt)


def bench_arrays(
    batch: int, rng: np.random.Generator, scenario: str | Path | Scenario = DEFAULT_SCENARIO
) -> BatchArrays:
    """B copies of ``scenario`` (default ``paper-constant``) with random hunter poses (x, y, ψ).

    The copies are its :func:`~usvhunt.simulation.scenario_arrays` tiled ``batch`` times;
    the poses are :func:`usvhunt.geometry.ring.random_starts` around the invader's start in the
    annulus of a sweep's default (``START_R_MIN`` … ``START_R_MAX`` = 1 … 10 m), one
    (B, N) draw each of ρ, θ and ψ from ``rng``; everything else is the scenario's.
    """
    check_integer("batch", batch, 1)
    sc = bench_scenario(scenario)
    arrays = stack_arrays([scenario_arrays(sc)] * batch)  # fresh, contiguous copies
    starts = random_starts(sc.n_hunters, rng, center=(sc.invader.x, sc.invader.y),
                           r_min=START_R_MIN, r_max=START_R_MAX, batch=batch)  # fmt: skip
    arrays.hunters[:, :, [STATE.index("x"), STATE.index("y"), STATE.index("psi")]] = starts
    return arrays


def check_bench_size(
    batch: int, steps: int, scenario: str | Path | Scenario = DEFAULT_SCENARIO
) -> None:
    """Refuse, before anything is allocated, a bench that cannot fit in memory or time.

    The run time and output memory are checked as for any run
    (:func:`usvhunt.simulation.check_run_size`, for the scenario's hunters); the B
    scenarios' inputs are held twice (the arrays and the kernel's working copy), and more
    than half the available memory is refused with the GiB needed.
    """
    from ..simulation import available_memory, check_run_size

    check_integer("batch", batch, 1)
    check_integer("steps", steps, 1)
    sc = bench_scenario(scenario)
    try:
        check_run_size(batch=batch, hunters=sc.n_hunters, n_steps=steps, record_every=None)
    except ConfigError as exc:  # name the options that set the size
        raise ConfigError(f"--batch {batch} --steps {steps}: {exc}") from None
    one = scenario_arrays(_covering(sc, steps))
    need = 2 * batch * sum(getattr(one, k).nbytes for k in one._fields)
    available = available_memory()
    if need > 0.5 * available:
        raise ConfigError(
            f"batch ({batch}): the bench's inputs need {need / 2**30:.3g} GiB, more than half "
            f"the {available / 2**30:.3g} GiB of memory available; use a smaller --batch"
        )


def _peak_rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0  # KiB on Linux


def bench(
    *,
    batch: int = 1000,
    steps: int = 1000,
    threads: int | None = None,
    seed: int = 0,
    baseline_steps: int = 300,
    min_time: float = 0.3,
    lanes: bool | None = None,
    scenario: str | Path | Scenario = DEFAULT_SCENARIO,
) -> dict[str, Any]:
    """Measure the engine's vehicle-steps per second and the plain-Python baseline.

    ``batch`` B copies of ``scenario`` (a built-in name, a scenario file or a
    :class:`~usvhunt.scenario.Scenario`; default ``paper-constant``, :func:`bench_arrays`),
    ``steps`` S RK4 steps of its dt, ``threads`` numba threads (default: all; one thread
    runs the serial kernel), on the kernel of its ``kernel_config()``. The timed call is
    repeated until ``min_time`` [s] has passed (at least once) and the best time is kept.
    Returns a dict with ``vehicle_steps_per_s``, ``batch``, ``steps``, ``threads``,
    ``compile_s``, ``baseline_vehicle_steps_per_s`` (:mod:`usvhunt.studies.python_baseline`),
    ``wall_s`` (best timed call), ``repeats``, ``peak_rss_mb`` (of this process so far),
    ``kernel`` (``"lanes"``, vectorised across scenarios, or ``"per-scenario"``; ``lanes``
    forces one or the other, default as :meth:`usvhunt.simulation.BatchStepper.advance`),
    ``scenario`` (its name), ``kernel_key`` (:attr:`usvhunt.engine.KernelConfig.key`, which
    names its parts), ``hunters`` and ``dt`` [s].
    """
    import numba

    from ..engine import build_kernel

    check_integer("steps", steps, 1)
    max_threads = numba.config.NUMBA_NUM_THREADS
    threads = max_threads if threads is None else threads
    check_integer("threads", threads, 1)
    if threads > max_threads:
        raise ConfigError(
            f"threads ({threads}) exceeds NUMBA_NUM_THREADS ({max_threads}) for this process"
        )
    sc = bench_scenario(scenario)
    check_bench_size(batch, steps, sc)
    sc = _covering(sc, steps)
    config = sc.kernel_config()  # a user part that numba cannot compile is named here
    arrays = bench_arrays(batch, np.random.default_rng(seed), sc)
    parallel = threads > 1
    n_hunters = arrays.hunters.shape[1]
    lanes = use_lanes(build_kernel(config), batch, lanes)
    kw = {"dt": sc.dt, "record_every": None, "parallel": parallel, "threads": threads}
    kw["lanes"] = lanes
    t0 = time.perf_counter()
    run_batch(config, arrays, n_steps=1, **kw)  # compile or load from the disk cache
    compile_s = time.perf_counter() - t0
    best, repeats, spent = math.inf, 0, 0.0
    while repeats == 0 or spent < min_time:
        t0 = time.perf_counter()
        run_batch(config, arrays, n_steps=steps, **kw)
        wall = time.perf_counter() - t0
        best, repeats, spent = min(best, wall), repeats + 1, spent + wall
    base_rate = load_baseline().vehicle_steps_per_s(baseline_steps)
    return {
        "vehicle_steps_per_s": batch * n_hunters * steps / best,
        "batch": batch,
        "steps": steps,
        "threads": threads,
        "compile_s": compile_s,
        "baseline_vehicle_steps_per_s": base_rate,
        "wall_s": best,
        "repeats": repeats,
        "peak_rss_mb": _peak_rss_mb(),
        "kernel": "lanes" if lanes else "per-scenario",
        "scenario": sc.name,
        "kernel_key": config.key,
        "hunters": n_hunters,
        "dt": sc.dt,
    }


def bench_text(result: dict[str, Any]) -> str:
    """Human-readable lines for a :func:`bench` result."""
    base = result["baseline_vehicle_steps_per_s"]
    lines = [
        f"{result['scenario']} closed loop, B = {result['batch']} x {result['hunters']} "
        f"hunters, S = {result['steps']} steps of {result['dt']:g} s, {result['threads']} "
        f"thread(s), {result['kernel']} kernel",
        f"  kernel key   {result['kernel_key']}",
        f"  engine       {result['vehicle_steps_per_s']:.3g} vehicle-steps/s "
        f"(best of {result['repeats']}: {1e3 * result['wall_s']:.2f} ms)",
        f"  compile/load {result['compile_s']:.2f} s (warm-up, not in the figure above)",
    ]
    if result["scenario"] == DEFAULT_SCENARIO:
        ratio = result["vehicle_steps_per_s"] / base
        lines.append(f"  plain Python {base:.3g} vehicle-steps/s (engine is {ratio:.0f}x faster)")
    else:  # the baseline is the paper-constant loop: no ratio to another
        lines.append(f"  plain Python {base:.3g} vehicle-steps/s (the {DEFAULT_SCENARIO} loop)")
    lines.append(f"  peak RSS     {result['peak_rss_mb']:.0f} MB")
    return "\n".join(lines)
