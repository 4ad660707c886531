"""What each fault does to each built-in hunting law (docs/beyond.md, section 12).

Usage::

    python examples/faults_study.py

On the ``lost-hunter`` built-in (four hunters, tuned gains, 200 s), for the laws ``paper``,
``standoff``, ``fixed-time`` and ``distributed``: the settling time without faults; with
hunter 1 lost at 80 s whether and how fast the three left re-form; with hunter 0's thrust
halved and its yaw moment bounded by 0.05 N·m; with the invader unseen on [40, 60) s, its
estimate held or coasted. Then ten seeded loss times drawn from [60, 100] s for the paper
law. Prints one line per case; nothing is written to disk.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

import usvhunt
from usvhunt.options.faults import Faults
from usvhunt.parts import Choice

LAWS = ("paper", "standoff", "fixed-time", "distributed")
CASES = {
    "none": Faults(),
    "lost": Faults(lost=1, lost_time=80.0),
    "degraded": Faults(degraded=0, thrust_scale=0.5, yaw_limit=0.05),
    "dropout-hold": Faults(dropout=(40.0, 60.0), dropout_mode="hold"),
    "dropout-coast": Faults(dropout=(40.0, 60.0), dropout_mode="coast"),
}


def _fmt(value, digits: str = ".2f") -> str:
    return "-" if value is None else f"{value:{digits}}"


def main() -> None:
    base = usvhunt.get_scenario("lost-hunter")
    print(f"{'law':<12}{'case':<15}{'settle s':>9}{'reform s':>9}  {'max|e_l| s>40':>13}  final")
    for law in LAWS:
        sc = base if law == "paper" else replace(base, law=Choice("law", law))
        for case, faults in CASES.items():
            res = usvhunt.simulate(replace(sc, faults=faults))
            m = res.metrics()
            e_l = np.abs(res.signals[res.time > 40.0, :, 0]).max()
            final = max(m["final_distance_error_m"])
            print(
                f"{law:<12}{case:<15}{_fmt(m['settling_time_s']):>9}"
                f"{_fmt(m.get('reform_time_s')):>9}  {e_l:13.3f}  {final:.3g} m"
            )
    times, reforms = [], []
    for seed in range(10):
        faults = Faults(lost=1, lost_window=(60.0, 100.0), seed=seed)
        m = usvhunt.simulate(replace(base, faults=faults)).metrics()
        times.append(m["fault_lost_time_s"])
        reforms.append(m["reform_time_s"])
    done = [r for r in reforms if r is not None]
    print(
        f"paper, loss at U(60, 100) s, seeds 0-9: {len(done)}/10 re-form; reform time "
        f"median {np.median(done):.2f} s, range {min(done):.2f}-{max(done):.2f} s "
        f"(loss times {min(times):.1f}-{max(times):.1f} s)"
    )


if __name__ == "__main__":
    main()
