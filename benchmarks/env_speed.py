"""Speed of the batched environment against the kernel alone, measured in one process.

Prints one JSON object (:func:`usvhunt.envs.speed.env_bench`): ``env_steps_per_s``,
``agent_steps_per_s``, ``kernel_vehicle_steps_per_s`` (the kernel alone on the same
physics, B, hunters and threads), ``physics_fraction`` = env_steps_per_s × hunters ×
substeps / kernel_vehicle_steps_per_s, every repeat of both, and the settings. The case of
docs/learning.md: B = 1024, 3 hunters, 10 substeps, 2 threads::

    python benchmarks/env_speed.py --batch 1024 --threads 2
    python benchmarks/env_speed.py --batch 1024 --threads 2 --text   # readable lines

The machine may be shared: run it more than once and quote the spread (docs/learning.md).
"""

from __future__ import annotations

import argparse
import json

from usvhunt.envs.speed import env_bench, env_bench_text


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--batch", type=int, default=1024, help="sub-environments B")
    p.add_argument("--threads", type=int, help="numba threads (default: all)")
    p.add_argument("--substeps", type=int, default=10, help="RK4 steps per env step")
    p.add_argument("--steps", type=int, default=250, help="env steps per repeat")
    p.add_argument("--repeats", type=int, default=3, help="repeats of env and kernel alone")
    p.add_argument("--policy", choices=("zero", "random"), default="zero", help="actions")
    p.add_argument("--scenario", default="paper-constant", help="built-in or TOML file")
    p.add_argument(
        "--lanes",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="force or forbid the lane kernel (default: from 128 scenarios on)",
    )
    p.add_argument("--text", action="store_true", help="readable lines instead of JSON")
    args = p.parse_args(argv)
    result = env_bench(
        batch=args.batch, threads=args.threads, substeps=args.substeps, steps=args.steps,
        repeats=args.repeats, policy=args.policy, scenario=args.scenario, lanes=args.lanes,
    )  # fmt: skip
    print(env_bench_text(result) if args.text else json.dumps(result))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
