"""What an invader that takes cover does to each built-in hunting law (docs/beyond.md, §14).

Usage::

    python examples/cover_study.py [FIGURE_DIR]

On the ``cover`` built-in (the ``obstacles`` layout, three hunters, tuned gains, 200 s), for
the laws ``paper``, ``standoff``, ``fixed-time`` and ``distributed``: the built-in's own
starts and nine seeded random starts (3 hunters 4–10 m round the invader's start, none
within 1 m of an obstacle; the same draws for both invaders), each against the plain
evasive invader (``kind = "evasive"``, same flight, top speed and autopilot; it does not see
the obstacles and sails through them) and against the cover-seeking one. The hunters avoid
the obstacles in both. Prints one line per run and a summary per law and invader; with
FIGURE_DIR, draws the paper's law from the built-in's starts against both invaders into
FIGURE_DIR/cover_trajectories.png.
"""

from __future__ import annotations

import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

import usvhunt
from obstacles_study import clear_starts  # the same starts as the obstacles study
from usvhunt.invaders.motion import EvasiveMotion
from usvhunt.parts import Choice

LAWS = ("paper", "standoff", "fixed-time", "distributed")
SEEDS = range(9)


def _invaders(base):
    """The plain evasive invader (the cover one's flight, speed and gains) and the cover one."""
    cover = base.invader.velocity
    plain = EvasiveMotion(strategy=cover.strategy, max_speed=cover.max_speed, gains=cover.gains)
    return {"evasive": replace(base.invader, velocity=plain), "cover": base.invader}


def figure(out_dir: Path) -> Path:
    """The paper's law from the built-in's starts against both invaders, side by side."""
    from usvhunt.viz.plots import new_figure, plot_trajectories, save_figure

    base = usvhunt.get_scenario("cover")
    fig, axes = new_figure(1, 2, figsize=(13.0, 5.4))
    for ax, (name, invader) in zip(axes, _invaders(base).items(), strict=True):
        run = usvhunt.simulate(replace(base, invader=invader))
        plot_trajectories(run, ax=ax)
        m = run.metrics()
        when = f"captured at {m['capture_time_s']:.1f} s" if m["captured"] else "not captured"
        ax.set_title(f"{name} invader, paper's law: {when} in {base.t_final:g} s")
    path = out_dir / "cover_trajectories.png"
    save_figure(fig, path)
    return path


def main(argv: list[str]) -> None:
    base = usvhunt.get_scenario("cover")
    invaders = _invaders(base)
    print(f"{'law':<12}{'invader':<9}{'start':<7}{'capture s':>10}{'inv. clear m':>13}"
          f"{'hunter contacts':>16}")  # fmt: skip
    summary = {}
    for law in LAWS:
        sc = base if law == "paper" else replace(base, law=Choice("law", law))
        for name, invader in invaders.items():
            rows = []
            for start in ("own", *SEEDS):
                hunters = sc.hunters if start == "own" else clear_starts(base, start)
                run = usvhunt.simulate(replace(sc, hunters=hunters, invader=invader))
                m = run.metrics()
                # the invader's least clearance over the record (every step point)
                clear = float(base.obstacles.signed_distance(*run.invader[:, :2].T).min())
                when = m["capture_time_s"] if m["captured"] else None
                text = "-" if when is None else f"{when:.2f}"
                print(f"{law:<12}{name:<9}{start!s:<7}{text:>10}{clear:>13.3f}"
                      f"{m['obstacle_contacts']:>16}")  # fmt: skip
                rows.append((when, clear, m["obstacle_contacts"]))
            summary[law, name] = rows
    print()
    print(f"{'law':<12}{'invader':<9}{'captured':>9}{'median s':>9}{'inv. least clear m':>19}"
          f"{'hunter contacts':>16}")  # fmt: skip
    for (law, name), rows in summary.items():
        times = [r[0] for r in rows if r[0] is not None]
        median = f"{np.median(times):.2f}" if times else "-"
        least = min(r[1] for r in rows)
        contacts = sum(r[2] for r in rows)
        print(f"{law:<12}{name:<9}{len(times):>6}/{len(rows)}{median:>9}{least:>19.3f}"
              f"{contacts:>16}")  # fmt: skip
    if len(argv) > 1:
        print(f"figure: {figure(Path(argv[1]))}")


if __name__ == "__main__":
    main(sys.argv)
