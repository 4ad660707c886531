"""Throughput of the batched environment against the kernel alone: ``benchmarks/env_speed.py``.

:func:`env_bench` steps a :class:`~usvhunt.envs.HuntingVectorEnv` of B sub-environments
(zero actions, as docs/performance.md compares it with VMAS, or uniform random ones) and, in
the same process and in alternation with it, the kernel alone on the same physics: the same
arrays (the env's B scenarios, ``control="references"``), the same kernel (lane or
per-scenario), the same threads, integrated by :func:`usvhunt.simulation.run_batch` in one
call of ``steps × substeps`` RK4 steps with nothing recorded. Their ratio,

    physics_fraction = env_steps_per_s × hunters × substeps / kernel_vehicle_steps_per_s,

is the share of the kernel's own throughput the environment keeps (1: the environment's
machinery costs nothing; docs/learning.md gives it at B = 1024, 3 hunters, 10 substeps, 2
threads). Every repeat is reported (the machine may be shared); the headline figures are
the best repeat of each. No figure is a timed assertion in the test-suite.
"""

from __future__ import annotations

import time
from typing import Any

import numba
import numpy as np

from ..errors import ConfigError, check_choice, check_integer
from ..scenario import Scenario
from ..simulation import check_run_size, run_batch
from .core import EnvOptions, check_batch_size, resolve_scenario


def env_bench(
    *,
    batch: int = 1024,
    threads: int | None = None,
    substeps: int = 10,
    steps: int = 250,
    repeats: int = 3,
    seed: int = 0,
    scenario: Scenario | str = "paper-constant",
    lanes: bool | None = None,
    policy: str = "zero",
) -> dict[str, Any]:
    """Measure env-steps/s of the batched environment and the kernel alone, alternately.

    ``batch`` B sub-environments of ``scenario`` with ``substeps`` RK4 steps per env step
    on ``threads`` numba threads (default: all); ``repeats`` times ``steps`` env steps,
    each followed by the kernel alone for ``steps × substeps`` RK4 steps. ``policy``
    ``"zero"`` (all actions 0) or ``"random"`` (uniform in [−1, 1], drawn beforehand from
    ``seed``). Returns a dict: ``env_steps_per_s`` (sub-environment steps per second, best
    repeat), ``agent_steps_per_s`` (× hunters), ``kernel_vehicle_steps_per_s`` (best
    repeat), ``physics_fraction`` (their ratio as in the module docstring), the lists
    ``env_steps_per_s_runs`` and ``kernel_vehicle_steps_per_s_runs``, ``batch``,
    ``hunters``, ``substeps``, ``threads``, ``kernel`` (``"lanes"`` or
    ``"per-scenario"``), ``steps``, ``repeats``, ``policy``, ``compile_s`` (the first
    reset and step, mostly compiling or loading kernels), ``scenario``, ``dt`` [s].
    """
    from .gym_env import HuntingVectorEnv

    max_threads = numba.config.NUMBA_NUM_THREADS
    threads = max_threads if threads is None else check_integer("threads", threads, 1)
    if threads > max_threads:
        raise ConfigError(
            f"threads ({threads}) exceeds NUMBA_NUM_THREADS ({max_threads}) for this process"
        )
    check_integer("steps", steps, 1)
    check_integer("repeats", repeats, 1)
    check_choice("policy", policy, ("zero", "random"))
    # Refused up front with the estimate, before anything of size B is made: the
    # environment's memory and the run time of the alternated env and kernel runs, as
    # run and bench refuse theirs.
    check_integer("substeps", substeps, 1)
    sc = resolve_scenario(scenario)
    check_batch_size(sc, batch, name="batch")
    try:
        check_run_size(batch=batch, hunters=sc.n_hunters, n_steps=2 * repeats * steps * substeps,
                       record_every=None, workers=threads)  # fmt: skip
    except ConfigError as exc:  # name the options that set the size
        raise ConfigError(f"--batch {batch} --steps {steps} --substeps {substeps}: {exc}") from None
    t0 = time.perf_counter()
    env = HuntingVectorEnv(
        batch, scenario, EnvOptions(substeps=substeps), threads=threads, lanes=lanes
    )
    core = env.core
    n = core.n_hunters
    if policy == "zero":
        actions = np.zeros((1, batch, 2 * n), dtype=np.float32)
    else:
        rng = np.random.default_rng(seed)
        actions = rng.uniform(-1.0, 1.0, (steps, batch, 2 * n)).astype(np.float32)
    env.reset(seed=seed)
    env.step(actions[0])
    compile_s = time.perf_counter() - t0
    kernel_arrays = core.arrays.copy()
    kernel_arrays.inputs[:] = 0.0
    sc = core.scenario
    kw = {"dt": sc.dt, "record_every": None, "parallel": threads > 1, "threads": threads}
    kw["lanes"] = core.lanes
    run_batch(core.config, kernel_arrays, n_steps=1, **kw)  # compiled by now; warm caches
    env_runs, kernel_runs = [], []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for k in range(steps):
            env.step(actions[k % actions.shape[0]])
        env_runs.append(batch * steps / (time.perf_counter() - t0))
        t0 = time.perf_counter()
        run_batch(core.config, kernel_arrays, n_steps=steps * substeps, **kw)
        kernel_runs.append(batch * n * steps * substeps / (time.perf_counter() - t0))
    best_env, best_kernel = max(env_runs), max(kernel_runs)
    return {
        "env_steps_per_s": best_env,
        "agent_steps_per_s": best_env * n,
        "kernel_vehicle_steps_per_s": best_kernel,
        "physics_fraction": best_env * n * substeps / best_kernel,
        "env_steps_per_s_runs": env_runs,
        "kernel_vehicle_steps_per_s_runs": kernel_runs,
        "batch": batch,
        "hunters": n,
        "substeps": substeps,
        "threads": threads,
        "kernel": "lanes" if core.lanes else "per-scenario",
        "steps": steps,
        "repeats": repeats,
        "policy": policy,
        "compile_s": compile_s,
        "scenario": sc.name,
        "dt": sc.dt,
    }


def env_bench_text(result: dict[str, Any]) -> str:
    """Human-readable lines for an :func:`env_bench` result."""
    r = result
    bound = r["kernel_vehicle_steps_per_s"] / (r["hunters"] * r["substeps"])

    def spread(runs: list[float]) -> str:
        return f"{min(runs):.3g}–{max(runs):.3g} over {len(runs)} repeats"

    return "\n".join(
        [
            f"{r['scenario']} batched env, B = {r['batch']} x {r['hunters']} hunters, "
            f"{r['substeps']} RK4 steps of {r['dt']:g} s per env step, {r['threads']} "
            f"thread(s), {r['kernel']} kernel, {r['policy']} actions",
            f"  env          {r['env_steps_per_s']:.3g} env-steps/s "
            f"({r['agent_steps_per_s']:.3g} agent-steps/s; {spread(r['env_steps_per_s_runs'])})",
            f"  kernel alone {r['kernel_vehicle_steps_per_s']:.3g} vehicle-steps/s "
            f"({spread(r['kernel_vehicle_steps_per_s_runs'])})",
            f"  physics fraction {r['physics_fraction']:.2f} "
            "(env-steps/s x hunters x substeps / kernel vehicle-steps/s; the kernel alone "
            f"would allow {bound:.3g} env-steps/s)",
            f"  compile/load {r['compile_s']:.2f} s (first reset and step, not in the figures)",
        ]
    )
