"""A/B: this checkout's engine against another copy of the package, interleaved in one process.

    mkdir -p /tmp/old && git archive HEAD src/usvhunt | tar -x -C /tmp/old
    mv /tmp/old/src/usvhunt /tmp/old/usvhunt_old
    python benchmarks/ab_compare.py /tmp/old --batch 1 --steps 10000 --rounds 15

Both versions run the same randomised paper-constant batch, alternately, and the best CPU
time (``time.process_time``) of each is kept, so a busy machine slows both alike. Prints
vehicle-steps/s of each, their ratio, and whether the final states are bit-identical.
"""

from __future__ import annotations

import argparse
import importlib
import sys
import time

import numpy as np


def _env_width(pkg: str) -> int:
    """Width of the package's environment row (in ``layout`` before the options declared it)."""
    env = getattr(importlib.import_module(f"{pkg}.layout"), "ENV", None)
    return len(env if env is not None else importlib.import_module(f"{pkg}.options").ENV)


def _in_layout_of(sim, arrays, env_width):
    """``arrays`` (this checkout's layout) as the other package's ``BatchArrays`` takes them.

    Versions before the typed bundle ``KernelArrays``: their arrays had no ``nominal`` row,
    ``slots`` had two columns and ``law`` held (k, ring rate). The environment row grows as
    options are added at its end, so an older package takes its first ``env_width`` entries.
    """
    fields = arrays._asdict()
    fields["env"] = fields["env"][:, :env_width]
    cls = sim.BatchArrays
    names = getattr(cls, "_fields", None) or list(cls.__dataclass_fields__)
    if "nominal" not in names:
        slots = fields.pop("slots")
        fields.pop("nominal")
        fields["slots"] = np.ascontiguousarray(slots[..., :2])
        fields["law"] = np.stack([fields["law"][:, 0], slots[:, 0, 2]], axis=-1)
    return cls(**{k: np.ascontiguousarray(fields[k]) for k in names})


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("old_dir", help="directory holding the package copy `usvhunt_old`")
    parser.add_argument("--batch", type=int, default=1)
    parser.add_argument("--steps", type=int, default=10_000)
    parser.add_argument("--rounds", type=int, default=15)
    parser.add_argument("--threads", type=int, default=1)
    args = parser.parse_args()
    sys.path.insert(0, args.old_dir)
    from usvhunt.cli.speed import bench_arrays

    arrays = bench_arrays(args.batch, np.random.default_rng(0))
    impls = {}
    for name, pkg in (("old", "usvhunt_old"), ("new", "usvhunt")):
        sim = importlib.import_module(f"{pkg}.simulation")
        eng = importlib.import_module(f"{pkg}.engine")
        impls[name] = (sim, eng.KernelConfig(), _in_layout_of(sim, arrays, _env_width(pkg)))
    kw = {"dt": 0.01, "record_every": None, "parallel": args.threads > 1}
    kw["threads"] = args.threads
    for sim, config, arr in impls.values():
        sim.run_batch(config, arr, n_steps=1, **kw)  # compile or load
    best = dict.fromkeys(impls, np.inf)
    finals = {}
    for _ in range(args.rounds):
        for name, (sim, config, arr) in impls.items():
            t0 = time.process_time()
            out = sim.run_batch(config, arr, n_steps=args.steps, **kw)
            best[name] = min(best[name], time.process_time() - t0)
            finals[name] = out.final.hunters
    work = args.batch * arrays.hunters.shape[1] * args.steps
    for name, t in best.items():
        print(f"{name}: {work / t:.3g} vehicle-steps/s (CPU time)")
    print(f"new / old: {best['old'] / best['new']:.2f}x")
    diff = np.abs(finals["old"] - finals["new"]).max()
    print(f"bit-identical: {np.array_equal(finals['old'], finals['new'])} (max diff {diff:.3g})")


if __name__ == "__main__":
    main()
