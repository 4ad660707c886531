"""Throughput of the compiled engine: ``usvhunt bench``.

:func:`bench` steps B randomised copies of the ``paper-constant`` closed loop (3 hunters
each, dt = 0.01 s) for S steps and reports vehicle-steps per second,
B × hunters × S / wall seconds, measured after a warm-up call (whose time, mostly
compilation or loading the compiled kernel from numba's disk cache, is reported as
``compile_s``). In the same process it measures the plain-Python baseline kept in
``benchmarks/python_baseline.py`` (one vehicle at a time with the ``math`` module).

The copies differ in the hunters' initial poses, drawn like a sweep's default
(:mod:`usvhunt.sweep`): ρ² ~ U(1, 100) m² around the invader, θ, ψ uniform.
No figure is a timed assertion anywhere in the test-suite; see ``docs/performance.md``.
"""

from __future__ import annotations

import importlib.util
import math
import resource
import time
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np

from .errors import ConfigError, check_integer
from .simulation import BatchArrays, run_batch, scenario_arrays, use_lanes

#: Where the plain-Python baseline lives in a source checkout.
BASELINE_PATH = Path(__file__).resolve().parents[2] / "benchmarks" / "python_baseline.py"


@cache
def load_baseline():
    """The ``benchmarks/python_baseline.py`` module, or None outside a source checkout."""
    if not BASELINE_PATH.is_file():
        return None
    spec = importlib.util.spec_from_file_location("usvhunt_python_baseline", BASELINE_PATH)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def bench_arrays(batch: int, rng: np.random.Generator) -> BatchArrays:
    """B copies of ``paper-constant`` with randomised initial hunter poses (x, y, ψ)."""
    from .scenario import get_scenario

    check_integer("batch", batch, 1)
    sc = get_scenario("paper-constant")
    one = scenario_arrays(sc)
    tiled = {
        name: np.ascontiguousarray(np.repeat(getattr(one, name), batch, axis=0))
        for name in BatchArrays.__dataclass_fields__
    }
    n = sc.n_hunters
    rho = np.sqrt(rng.uniform(1.0, 100.0, (batch, n)))
    theta = rng.uniform(0.0, 2.0 * math.pi, (batch, n))
    hunters = tiled["hunters"]
    hunters[:, :, 0] = sc.invader.x + rho * np.cos(theta)
    hunters[:, :, 1] = sc.invader.y + rho * np.sin(theta)
    hunters[:, :, 2] = rng.uniform(-math.pi, math.pi, (batch, n))
    return BatchArrays(**tiled)


def check_bench_size(batch: int, steps: int) -> None:
    """Refuse, before anything is allocated, a bench that cannot fit in memory or time.

    The B scenarios' inputs are held twice (the arrays and the kernel's working copy);
    more than half the available memory is refused with the GiB needed, and the run time
    is checked as for any run (:func:`usvhunt.simulation.check_run_size`).
    """
    from .scenario import get_scenario
    from .simulation import available_memory, check_run_size

    check_integer("batch", batch, 1)
    check_integer("steps", steps, 1)
    one = scenario_arrays(get_scenario("paper-constant"))
    need = 2 * batch * sum(getattr(one, k).nbytes for k in BatchArrays.__dataclass_fields__)
    available = available_memory()
    if need > 0.5 * available:
        raise ConfigError(
            f"batch ({batch}): the bench's inputs need {need / 2**30:.3g} GiB, more than half "
            f"the {available / 2**30:.3g} GiB of memory available; use a smaller --batch"
        )
    check_run_size(batch=batch, hunters=one.hunters.shape[1], n_steps=steps, record_every=None)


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
) -> dict[str, Any]:
    """Measure the engine's vehicle-steps per second and the plain-Python baseline.

    ``batch`` B scenarios, ``steps`` S RK4 steps, ``threads`` numba threads (default: all;
    one thread runs the serial kernel). The timed call is repeated until ``min_time`` [s]
    has passed (at least once) and the best time is kept. Returns a dict with
    ``vehicle_steps_per_s``, ``batch``, ``steps``, ``threads``, ``compile_s``,
    ``baseline_vehicle_steps_per_s`` (None outside a source checkout), ``wall_s`` (best
    timed call), ``repeats``, ``peak_rss_mb`` (of this process so far) and ``kernel``
    (``"lanes"``, vectorised across scenarios, or ``"per-scenario"``; ``lanes`` forces
    one or the other, default as :meth:`usvhunt.simulation.BatchStepper.advance`).
    """
    import numba

    from .engine import KernelConfig, build_kernel

    check_integer("steps", steps, 1)
    max_threads = numba.config.NUMBA_NUM_THREADS
    threads = max_threads if threads is None else threads
    check_integer("threads", threads, 1)
    if threads > max_threads:
        raise ConfigError(
            f"threads ({threads}) exceeds NUMBA_NUM_THREADS ({max_threads}) for this process"
        )
    check_bench_size(batch, steps)
    arrays = bench_arrays(batch, np.random.default_rng(seed))
    config = KernelConfig()
    parallel = threads > 1
    n_hunters = arrays.hunters.shape[1]
    lanes = use_lanes(build_kernel(config), batch, lanes)
    kw = {"dt": 0.01, "record_every": None, "parallel": parallel, "threads": threads}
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
    baseline = load_baseline()
    base_rate = None if baseline is None else baseline.vehicle_steps_per_s(baseline_steps)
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
    }


def bench_text(result: dict[str, Any]) -> str:
    """Human-readable lines for a :func:`bench` result."""
    base = result["baseline_vehicle_steps_per_s"]
    lines = [
        f"paper-constant closed loop, B = {result['batch']} x 3 hunters, S = {result['steps']} "
        f"steps, {result['threads']} thread(s), {result['kernel']} kernel",
        f"  engine       {result['vehicle_steps_per_s']:.3g} vehicle-steps/s "
        f"(best of {result['repeats']}: {1e3 * result['wall_s']:.2f} ms)",
        f"  compile/load {result['compile_s']:.2f} s (warm-up, not in the figure above)",
    ]
    if base is not None:
        ratio = result["vehicle_steps_per_s"] / base
        lines.append(f"  plain Python {base:.3g} vehicle-steps/s (engine is {ratio:.0f}x faster)")
    else:
        lines.append("  plain Python baseline not found (benchmarks/ is in the source checkout)")
    lines.append(f"  peak RSS     {result['peak_rss_mb']:.0f} MB")
    return "\n".join(lines)
