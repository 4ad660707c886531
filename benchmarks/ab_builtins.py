"""A/B: every built-in scenario, this checkout against another copy of the package.

    mkdir -p /tmp/old && git archive REV src/usvhunt | tar -x -C /tmp/old
    mv /tmp/old/src/usvhunt /tmp/old/usvhunt_old
    python benchmarks/ab_builtins.py /tmp/old

Runs each built-in (with its own gains, with ``tuned`` gains where that differs, and with
kinematic hunters where the scenario allows them: no limits, no current) in both versions,
in one process, and prints per scenario whether the recorded trajectories (hunters,
invader, signals) are bit-identical, the largest difference if not, and every metric whose
value differs (a built-in the other copy lacks is named and skipped). Exits 1 if any
trajectory differs.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from dataclasses import replace

import numpy as np


def _scenario(pkg: str, name: str, gains: str | None, model: str):
    sc = importlib.import_module(f"{pkg}.scenario").get_scenario(name)
    if gains is not None:
        sc = sc.with_gains(gains)
    return replace(sc, hunter_model=model) if model != "dynamic" else sc


def _runs(pkg: str, name: str, gains: str | None, model: str = "dynamic"):
    simulation = importlib.import_module(f"{pkg}.simulation")
    return simulation.simulate(_scenario(pkg, name, gains, model))


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("old_dir", help="directory holding the package copy `usvhunt_old`")
    args = parser.parse_args()
    sys.path.insert(0, args.old_dir)
    from usvhunt.errors import ConfigError
    from usvhunt.scenario import BUILTINS

    old_builtins = importlib.import_module("usvhunt_old.scenario").BUILTINS
    differing = 0
    for name, sc in BUILTINS.items():
        if name not in old_builtins:
            print(f"{name:<36} new in this checkout (nothing to compare)")
            continue
        variants = [(None, "dynamic")]
        if sc.gains_label != "tuned":
            variants.append(("tuned", "dynamic"))
        try:
            _scenario("usvhunt", name, None, "kinematic")
            variants.append((None, "kinematic"))
        except ConfigError:
            pass  # limits or a current: no kinematic variant
        for gains, model in variants:
            old = _runs("usvhunt_old", name, gains, model)
            new = _runs("usvhunt", name, gains, model)
            label = name if gains is None else f"{name} --gains {gains}"
            label += " (kinematic)" if model == "kinematic" else ""
            same = True
            worst = 0.0
            for field in ("time", "hunters", "invader", "signals"):
                a, b = getattr(old, field), getattr(new, field)
                if a.shape != b.shape:
                    same = False
                    worst = np.inf
                    continue
                if not np.array_equal(a, b, equal_nan=True):
                    same = False
                    worst = max(worst, float(np.nanmax(np.abs(a - b))))
            differing += not same
            mo, mn = old.metrics(), new.metrics()
            changed = sorted(k for k in set(mo) | set(mn) if mo.get(k) != mn.get(k))
            verdict = "bit-identical" if same else f"DIFFERENT (max {worst:.3g})"
            print(f"{label:<36} records {verdict}")
            for key in changed:
                before, after = mo.get(key, "<absent>"), mn.get(key, "<absent>")
                print(f"    metric {key}: {before!r} -> {after!r}")
    return 1 if differing else 0


if __name__ == "__main__":
    sys.exit(main())
