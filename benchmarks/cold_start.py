"""Cold start: wall time of ``usvhunt run paper-constant`` (with figures) in a fresh process.

    python benchmarks/cold_start.py

The first call may compile (numba's disk cache is keyed on the package sources); the
following ones load the compiled kernel from the cache, which is the figure of
docs/performance.md.
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
import time


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(4):
            t0 = time.perf_counter()
            subprocess.run(
                [sys.executable, "-m", "usvhunt.cli", "run", "paper-constant", "--out", tmp],
                check=True,
                capture_output=True,
            )
            label = "first (may compile)" if i == 0 else "warm cache"
            print(f"run {i}: {time.perf_counter() - t0:.2f} s  [{label}]", flush=True)


if __name__ == "__main__":
    main()
