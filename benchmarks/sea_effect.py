"""What waves or wind do to each built-in hunting law: the ``waves`` or ``wind`` built-in.

    python benchmarks/sea_effect.py waves [--seeds 3]
    python benchmarks/sea_effect.py wind [--seeds 3]

For every built-in law and H_s in {0, 0.01, 0.02, 0.04} m (``waves``: T_p = 1 s, beam sea)
or a mean wind of {0, 2, 4, 6} m/s (``wind``: beam wind with gusts), the built-in
otherwise (tuned gains, the paper's hull and invader, 100 s), runs each seed of the sea or
the gusts and prints the fraction of runs that settled, the mean final max|e_l|, and the
mean over the last 20 s of max|e_l| (the ring error left), then the cost of the loads: the
warm wall time of one run of the built-in over the same run without the option
(alternating, best of 3, in this process).
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace

import numpy as np

import usvhunt
from usvhunt.parts import Choice, builtin_names
from usvhunt.simulation.metrics import run_metrics

#: The option's size field and its values.
SIZES = {"waves": ("hs", (0.0, 0.01, 0.02, 0.04)), "wind": ("speed", (0.0, 2.0, 4.0, 6.0))}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("option", choices=sorted(SIZES))
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--cost-only", action="store_true", help="only the timing")
    args = parser.parse_args()
    base = usvhunt.get_scenario(args.option)
    field, sizes = SIZES[args.option]
    params = getattr(base, args.option)
    print(f"{'law':12s} {field:>8s} {'settled':>8s} {'final max|e_l| [m]':>19s} "
          f"{'last-20-s max|e_l| [m]':>23s}")  # fmt: skip
    for law in [] if args.cost_only else builtin_names("law"):
        for size in sizes:
            settled, final, tail = [], [], []
            for seed in range(args.seeds):
                option = replace(params, **{field: size, "seed": seed})
                sc = replace(base, law=Choice("law", law), **{args.option: option})
                result = usvhunt.simulate(sc)
                m = run_metrics(result)
                settled.append(m["settling_time_s"] is not None)
                final.append(max(abs(e) for e in m["final_distance_error_m"]))
                last = result.time >= result.time[-1] - 20.0
                tail.append(float(np.mean(np.abs(result.signals[last, :, 0]).max(axis=1))))
            print(f"{law:12s} {size:8.2f} {np.mean(settled):8.2f} {np.mean(final):19.3f} "
                  f"{np.mean(tail):23.3f}")  # fmt: skip
    calm = replace(base, **{args.option: replace(params, **{field: 0.0})})
    best = {"off": np.inf, "on": np.inf}
    for _ in range(3):
        for name, sc in (("off", calm), ("on", base)):
            t0 = time.perf_counter()
            usvhunt.simulate(sc)
            best[name] = min(best[name], time.perf_counter() - t0)
    print(
        f"one 100 s run, warm: without {best['off']:.3f} s, with {args.option} "
        f"({params.components} components) {best['on']:.3f} s, ratio "
        f"{best['on'] / best['off']:.1f}"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
