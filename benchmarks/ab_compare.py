"""A/B: this checkout's engine against another copy of the package, interleaved in one process.

    mkdir -p /tmp/old && git archive HEAD src/usvhunt | tar -x -C /tmp/old
    mv /tmp/old/src/usvhunt /tmp/old/usvhunt_old
    python benchmarks/ab_compare.py /tmp/old --batch 1 --steps 10000 --rounds 15

Both versions run the same randomised paper-constant batch, alternately (the first of each
round swapped every round), and the best CPU time (``time.process_time``) of each is kept,
so a busy machine slows both alike. Prints
vehicle-steps/s of each, their ratio, and whether the final states are bit-identical.
"""

from __future__ import annotations

import argparse
import importlib
import sys
import time

import numpy as np


def _in_layout_of(sim, arrays):
    """``arrays`` (this checkout's layout) as the other package's ``BatchArrays`` takes them.

    Before the typed bundle ``KernelArrays`` the arrays had no ``nominal`` row, ``slots``
    had two columns and ``law`` held (k, ring rate). An environment row of other options is cut to
    the other package's entries, by name.
    """
    fields = arrays._asdict()
    pkg = sim.__name__.split(".")[0]
    try:  # the env entries live in options/ since options describe themselves
        old_env = importlib.import_module(f"{pkg}.options").ENV
    except (ModuleNotFoundError, AttributeError):
        old_env = importlib.import_module(f"{pkg}.layout").ENV
    if len(old_env) != fields["env"].shape[1]:  # another set of options: their entries by name
        from usvhunt.options import ENV

        fields["env"] = fields["env"][:, [ENV.index(name) for name in old_env]]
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
        impls[name] = (sim, eng.KernelConfig(), _in_layout_of(sim, arrays))
    kw = {"dt": 0.01, "record_every": None, "parallel": args.threads > 1}
    kw["threads"] = args.threads
    for sim, config, arr in impls.values():
        sim.run_batch(config, arr, n_steps=1, **kw)  # compile or load
    best = dict.fromkeys(impls, np.inf)
    finals = {}
    for k in range(args.rounds):
        # Each round swaps which version goes first: the first slot of a round runs a few
        # per cent faster on this machine (an A/A run showed it), which would bias the ratio.
        for name in list(impls) if k % 2 == 0 else list(impls)[::-1]:
            sim, config, arr = impls[name]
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
