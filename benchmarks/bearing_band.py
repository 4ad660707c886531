"""The ``bearing-only`` benchmark family's cells under other settling bands (paper's hull).

    python benchmarks/bearing_band.py [--runs 40] [--seed 0] [--laws paper standoff ...]

For each law (default: paper, distributed, fixed-time, standoff) and a band of 0.1, 0.3,
0.5 and 0.75 m (bearing: the distance over the 3 m ring), runs the benchmark's cell of the
family (``cli.benchmark.family_scenario``, the same sweep and draws as ``usvhunt benchmark
--scenarios bearing-only --vessels paper``) with only the band changed, one worker, one
thread, in a temporary directory, and prints the runs settled, the mean fraction of the
last 30 s in the band and the median RMS e_l over it (which the band does not change).
docs/benchmark.md quotes its table to say why the family's band is 1.5 σ_p.
"""

from __future__ import annotations

import argparse
import dataclasses
import tempfile
from pathlib import Path

import pandas as pd

from usvhunt import sweep
from usvhunt.cli import benchmark as bm
from usvhunt.scenario import scenario_data

BANDS = (0.1, 0.3, 0.5, 0.75)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=40)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--laws", nargs="+", default=["paper", "distributed", "fixed-time",
                                                      "standoff"])  # fmt: skip
    args = parser.parse_args()
    print(f"{'law':12s} {'band [m]':>8s} {'settled':>8s} {'in band':>8s} {'RMS e_l [m]':>12s}")
    with tempfile.TemporaryDirectory() as tmp:
        for law in args.laws:
            for band in BANDS:
                sc = bm.family_scenario("bearing-only", law, "paper")
                ring = min(h.l_d for h in sc.hunters)
                settling = dataclasses.replace(sc.settling, distance=band, bearing=band / ring)
                sc = dataclasses.replace(sc, settling=settling)
                spec = sweep.spec_from_dict(
                    {"base": "bearing-only", "runs": args.runs, "seed": args.seed},
                    source="bearing_band",
                )
                where = Path(tmp) / f"{law}-{band}"
                sweep.run_sweep(spec, scenario_data(sc), where, workers=0, threads=1,
                                figures=False)  # fmt: skip
                runs = pd.read_parquet(where / "runs.parquet")
                print(
                    f"{law:12s} {band:8.2f} {int(runs['settled'].sum()):4d}/{len(runs):<3d} "
                    f"{runs['score_in_band_fraction'].mean():8.1%} "
                    f"{runs['score_rms_distance_m'].median():12.3f}",
                    flush=True,
                )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
