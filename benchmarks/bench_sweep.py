"""Sweep throughput: runs/s of paper runs (100 s each) in-process and on a 2-worker LocalCluster.

    python benchmarks/bench_sweep.py --runs 100000     # what docs/performance.md records
    python benchmarks/bench_sweep.py --runs 2000       # a quicker check

Each mode runs the same sweep (``paper-constant``, default initial poses, seed 0) into a
temporary directory, writing runs.parquet and summary.json but no figures. The kernels are
compiled (or loaded) by a small warm-up sweep first; the LocalCluster figure includes
starting the cluster, reported separately. Both tables are checked to be identical.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import pyarrow.parquet as pq

from usvhunt import sweep
from usvhunt.simulation import LANES_MIN


def timed(spec, base, out, **kw) -> float:
    t0 = time.perf_counter()
    sweep.run_sweep(spec, base, out, figures=False, **kw)
    return time.perf_counter() - t0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=100_000)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--chunk-size", type=int, default=None)
    args = parser.parse_args()
    spec, base = sweep.spec_for_scenario("paper-constant", runs=args.runs, seed=0)
    # Warm-up chunks of LANES_MIN runs compile (or load) the lane kernel, and the last chunk
    # of one run the per-scenario kernel, each serial and parallel: nothing compiles later.
    warm, _ = sweep.spec_for_scenario("paper-constant", runs=2 * LANES_MIN + 1, seed=0)
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        for threads in (1, 2):
            timed(warm, base, tmp / f"warm{threads}", workers=0, threads=threads,
                  chunk_size=LANES_MIN)  # fmt: skip
        wall_in = timed(spec, base, tmp / "inprocess", workers=0, chunk_size=args.chunk_size)
        print(f"in-process (numba threads = all cores): {args.runs} runs in {wall_in:.1f} s "
              f"= {args.runs / wall_in:.0f} runs/s", flush=True)  # fmt: skip
        from distributed import Client, LocalCluster

        t0 = time.perf_counter()
        with (
            LocalCluster(
                n_workers=args.workers, threads_per_worker=1, host="127.0.0.1",
                dashboard_address="127.0.0.1:0",
                env={"NUMBA_NUM_THREADS": "1"},
            ) as cluster,
            Client(cluster) as client,
        ):  # fmt: skip
            client.run(lambda: __import__("usvhunt.sweep"))
            startup = time.perf_counter() - t0
            wall_cl = timed(spec, base, tmp / "cluster", scheduler=cluster.scheduler_address,
                            chunk_size=args.chunk_size)  # fmt: skip
        print(f"LocalCluster ({args.workers} workers x 1 thread): {args.runs} runs in "
              f"{wall_cl:.1f} s = {args.runs / wall_cl:.0f} runs/s "
              f"(+ {startup:.1f} s cluster start-up)")  # fmt: skip
        same = pq.read_table(tmp / "inprocess" / "runs.parquet").equals(
            pq.read_table(tmp / "cluster" / "runs.parquet")
        )
        print(f"tables identical: {same}")


if __name__ == "__main__":
    main()
