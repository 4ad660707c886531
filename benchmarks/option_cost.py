"""What an option costs when its compiled code runs with data that switches it off.

    python benchmarks/option_cost.py [--quick]

An option can leave the kernel's build-time composition only if running
its general code with "off" data costs nothing measurable. For each candidate this script
steps the same ``paper-constant`` batch (no limits, no current) with two compositions —
the special one (``limits="none"``, ``current="none"``) and the general one
(``"saturate"`` with infinite limits, ``"drift"`` with a zero current) — alternately, in
one process, and prints the best wall time of each and their ratio, for one scenario on
the per-scenario kernel and for B = 10,000 on the lane kernel (2 threads). The two give
the same results to the bit (checked here too).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from usvhunt.cli.speed import bench_arrays
from usvhunt.engine import KernelConfig
from usvhunt.simulation import run_batch

CANDIDATES = {
    "limits": ("none", "saturate"),
    "current": ("none", "drift"),
}


def _time(config, arrays, steps, parallel, lanes, repeats):
    best, out = float("inf"), None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = run_batch(config, arrays, dt=0.01, n_steps=steps, record_every=None,
                        parallel=parallel, lanes=lanes)  # fmt: skip
        best = min(best, time.perf_counter() - t0)
    return best, out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="smaller batches")
    args = parser.parse_args()
    cases = [(1, 20_000, False, False), (10_000, 200 if args.quick else 1000, True, True)]
    for option, (special, general) in CANDIDATES.items():
        configs = {name: KernelConfig(**{option: name}) for name in (special, general)}
        for batch, steps, parallel, lanes in cases:
            arrays = bench_arrays(batch, np.random.default_rng(0))
            for config in configs.values():  # compile (or load) outside the timing
                _time(config, arrays, 1, parallel, lanes, 1)
            best = {name: float("inf") for name in configs}
            outs = {}
            for _ in range(5):  # alternate, so a slow moment of the host hits both
                for name, config in configs.items():
                    t, outs[name] = _time(config, arrays, steps, parallel, lanes, 1)
                    best[name] = min(best[name], t)
            a, b = outs[special], outs[general]
            same = all(
                np.array_equal(x, y, equal_nan=True)
                for x, y in ((a.final.hunters, b.final.hunters), (a.stats, b.stats))
            )
            vsteps = batch * 3 * steps
            print(
                f"{option:8} B={batch:<6} {'lanes' if lanes else 'per-scenario':12} "
                f"{special}: {vsteps / best[special]:.3g} veh-steps/s  "
                f"{general}: {vsteps / best[general]:.3g}  "
                f"ratio {best[special] / best[general]:.3f}  same bits: {same}",
                flush=True,
            )


if __name__ == "__main__":
    main()
