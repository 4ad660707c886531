"""Engine throughput: the figures of docs/performance.md.

    python benchmarks/bench_engine.py            # the cases of docs/performance.md
    python benchmarks/bench_engine.py --quick    # smaller, for a smoke check

Each case is ``usvhunt.cli.speed.bench`` (warm-up excluded, best of repeats) and is printed
with the plain-Python baseline measured in the same process. The peak RSS of a
B = 100,000 metrics-only run is measured in a fresh subprocess so earlier cases do not
count.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys

from usvhunt.cli.speed import bench, bench_text

RSS_CODE = """
import json, resource, numpy as np
from usvhunt.cli.speed import bench_arrays
from usvhunt.engine import KernelConfig
from usvhunt.simulation import run_batch
arrays = bench_arrays({batch}, np.random.default_rng(0))
run_batch(KernelConfig(), arrays, dt=0.01, n_steps={steps}, record_every=None, parallel=True)
print(json.dumps({{"batch": {batch}, "steps": {steps},
    "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}}))
"""


def peak_rss(batch: int, steps: int) -> dict:
    code = RSS_CODE.format(batch=batch, steps=steps)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return json.loads(out.stdout)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="small sizes")
    parser.add_argument("--json", action="store_true", help="one JSON object per line")
    args = parser.parse_args()
    if args.quick:
        cases = [(1, 1000, 1), (1000, 100, 2)]
        rss_case = (10_000, 10)
    else:
        cases = [(1, 10_000, 1), (10_000, 1000, 1), (10_000, 1000, 2)]
        rss_case = (100_000, 100)
    for batch, steps, threads in cases:
        result = bench(batch=batch, steps=steps, threads=threads)
        print(json.dumps(result) if args.json else bench_text(result) + "\n", flush=True)
    rss = peak_rss(*rss_case)
    print(
        json.dumps(rss)
        if args.json
        else f"metrics-only run, B = {rss['batch']}, S = {rss['steps']}: "
        f"peak RSS {rss['peak_rss_mb']:.0f} MB"
    )


if __name__ == "__main__":
    main()
