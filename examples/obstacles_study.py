"""What the obstacles option does to each built-in hunting law (docs/beyond.md, section 14).

Usage::

    python examples/obstacles_study.py

On the ``obstacles`` built-in (three hunters, tuned gains; an island 1 m off the invader's
path, a breakwater 2 m off it), run for 200 s instead of its 100 s (the invader has passed
both by 90 s: a law that settles later than 100 s shows it), for the laws ``paper``, ``standoff``,
``fixed-time`` and ``distributed``: the built-in's own starts and five seeded random starts
(3 hunters 4–10 m round the invader's start, none within 1 m of an obstacle), each with the
obstacles ignored (the option off; clearance and contacts measured afterwards on the
trajectory, recorded at every step, by the option's own definitions) and avoided (the
option on). Then the breakwater moved 1 m and 0.6 m closer to the path (1 m and 1.4 m off
it), the paper's law, built-in starts. Prints one line per case; nothing is written to disk.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

import usvhunt
from usvhunt.geometry.ring import starts_clear_of
from usvhunt.options.obstacles import Obstacles
from usvhunt.parts import Choice

LAWS = ("paper", "standoff", "fixed-time", "distributed")
SEEDS = range(5)


def clear_starts(base, seed: int):
    """Seeded random starts at least 1 m clear of every obstacle (redrawn until they are).

    Also the starts of examples/cover_study.py.
    """
    starts = starts_clear_of(
        base.obstacles.signed_distance, 1.0, base.n_hunters, np.random.default_rng(seed),
        center=(base.invader.x, base.invader.y), r_min=4.0, r_max=10.0,
    )  # fmt: skip
    return tuple(
        replace(h, x=float(x), y=float(y), psi=float(psi))
        for h, (x, y, psi) in zip(base.hunters, starts, strict=True)
    )


def _measured(result, obstacles: Obstacles) -> tuple[float, int]:
    """Least clearance and contacts (entries) from the record, as the option defines them."""
    d = np.stack(
        [
            Obstacles(circles=(c,)).signed_distance(result.state("x"), result.state("y"))
            for c in obstacles.circles
        ]
        + [
            Obstacles(polygons=(p,)).signed_distance(result.state("x"), result.state("y"))
            for p in obstacles.polygons
        ]
    )  # (obstacle, T, N)
    inside = (d < 0.0).sum(axis=(0, 2))  # pairs in contact at each step point
    entries = int(inside[0] + np.clip(np.diff(inside), 0, None).sum())
    return float(d.min()), entries


def _line(law: str, case: str, start: str, result, obstacles: Obstacles) -> tuple:
    m = result.metrics()
    clearance, contacts = _measured(result, obstacles)
    if "obstacle_clearance_m" in m:  # the kernel's watch agrees with the record
        assert abs(m["obstacle_clearance_m"] - clearance) < 1e-9
        assert m["obstacle_contacts"] == contacts
    settle = m["settling_time_s"]
    text = "-" if settle is None else f"{settle:.2f}"
    print(f"{law:<12}{case:<9}{start:<7}{text:>9}{clearance:>10.3f}{contacts:>9}")
    return settle, clearance, contacts


def main() -> None:
    base = replace(usvhunt.get_scenario("obstacles"), record_every=1, t_final=200.0)
    obstacles = base.obstacles
    print(f"{'law':<12}{'case':<9}{'start':<7}{'settle s':>9}{'clear m':>10}{'contacts':>9}")
    summary = {}
    for law in LAWS:
        sc = base if law == "paper" else replace(base, law=Choice("law", law))
        for case, option in (("ignored", Obstacles()), ("avoided", obstacles)):
            rows = []
            for start in ("own", *SEEDS):
                hunters = sc.hunters if start == "own" else clear_starts(base, start)
                run = usvhunt.simulate(replace(sc, hunters=hunters, obstacles=option))
                rows.append(_line(law, case, f"{start}", run, obstacles))
            summary[law, case] = rows
    print()
    print(f"{'law':<12}{'case':<9}{'settled':>8}{'by 100 s':>9}{'median s':>9}"
          f"{'least clear m':>15}{'runs in contact':>16}")  # fmt: skip
    for (law, case), rows in summary.items():
        times = [r[0] for r in rows if r[0] is not None]
        early = sum(t <= 100.0 for t in times)
        median = f"{np.median(times):.2f}" if times else "-"
        least = min(r[1] for r in rows)
        touched = sum(r[2] > 0 for r in rows)
        print(f"{law:<12}{case:<9}{len(times):>5}/{len(rows)}{early:>6}/{len(rows)}{median:>9}"
              f"{least:>15.3f}{touched:>13}/{len(rows)}")  # fmt: skip
    print()
    normal = np.array([-1.0, 2.0]) / np.sqrt(5.0)  # towards the invader's path
    for shift in (1.0, 0.6):
        poly = tuple(
            tuple(float(c) for c in np.round(v + shift * normal, 2)) for v in obstacles.polygons[0]
        )
        near = replace(obstacles, polygons=(poly,))
        run = usvhunt.simulate(replace(base, obstacles=near))
        _line("paper", f"bw+{shift:g}m", "own", run, near)


if __name__ == "__main__":
    main()
