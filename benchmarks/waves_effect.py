"""What a sea state does to each built-in hunting law: the ``waves`` built-in, H_s varied.

    python benchmarks/waves_effect.py [--seeds 3]

For every built-in law and H_s in {0, 0.01, 0.02, 0.04} m (T_p = 1 s, beam sea, the
``waves`` built-in otherwise: tuned gains, the paper's hull and invader, 100 s), runs each
wave seed and prints the fraction of runs that settled, the mean final max|e_l|, and the
mean over the last 20 s of max|e_l| (the ring error the sea leaves), then the cost of the
wave loads: the warm wall time of one run with waves over the same run in calm water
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

HEIGHTS = (0.0, 0.01, 0.02, 0.04)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=3)
    args = parser.parse_args()
    base = usvhunt.get_scenario("waves")
    print(f"{'law':12s} {'H_s [m]':>8s} {'settled':>8s} {'final max|e_l| [m]':>19s} "
          f"{'last-20-s max|e_l| [m]':>23s}")  # fmt: skip
    for law in builtin_names("law"):
        for hs in HEIGHTS:
            settled, final, tail = [], [], []
            for seed in range(args.seeds):
                sc = replace(base, law=Choice("law", law),
                             waves=replace(base.waves, hs=hs, seed=seed))  # fmt: skip
                result = usvhunt.simulate(sc)
                m = run_metrics(result)
                settled.append(m["settling_time_s"] is not None)
                final.append(max(abs(e) for e in m["final_distance_error_m"]))
                last = result.time >= result.time[-1] - 20.0
                tail.append(float(np.mean(np.abs(result.signals[last, :, 0]).max(axis=1))))
            print(f"{law:12s} {hs:8.2f} {np.mean(settled):8.2f} {np.mean(final):19.3f} "
                  f"{np.mean(tail):23.3f}")  # fmt: skip
    calm = replace(base, waves=replace(base.waves, hs=0.0))
    best = {"calm": np.inf, "waves": np.inf}
    for _ in range(3):
        for name, sc in (("calm", calm), ("waves", base)):
            t0 = time.perf_counter()
            usvhunt.simulate(sc)
            best[name] = min(best[name], time.perf_counter() - t0)
    print(
        f"one 100 s run, warm: calm {best['calm']:.3f} s, waves ({base.waves.components} "
        f"components) {best['waves']:.3f} s, ratio {best['waves'] / best['calm']:.1f}"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
