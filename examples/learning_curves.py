"""Learning curves of several training runs against wall time: the interquartile mean over seeds.

Reads the ``curve.csv`` of each run directory (``examples/train_ppo.py``), puts every
run on one grid of wall times (the last record at or before each grid time), and plots,
for the fraction of full-length training episodes that ended settled and for the mean
team return, each seed (thin) and their interquartile mean (thick; ``scipy.stats.
trim_mean(values, 0.25)``, as rliable's IQM — with three seeds it keeps all three, with
four the middle two). Writes ``curves.png`` and ``curves.csv`` to ``--out``. Usage::

    python examples/learning_curves.py runs/ppo-s0 runs/ppo-s1 runs/ppo-s2 --out DIR
"""

from __future__ import annotations

import argparse
import csv
from pathlib import Path

import numpy as np
from scipy.stats import trim_mean


def read(path: Path) -> dict[str, np.ndarray]:
    """A curve.csv as columns of floats (empty cells: NaN)."""
    with open(path / "curve.csv") as f:
        rows = list(csv.DictReader(f))
    return {k: np.array([float(r[k]) if r[k] not in ("", "nan") else np.nan for r in rows])
            for k in rows[0]}  # fmt: skip


def on_grid(curve: dict[str, np.ndarray], key: str, grid: np.ndarray) -> np.ndarray:
    """``key`` at each grid time: the last finite record at or before it (NaN before any)."""
    t, v = curve["wall_s"], curve[key]
    keep = np.isfinite(v)
    t, v = t[keep], v[keep]
    idx = np.searchsorted(t, grid, side="right") - 1
    return np.where(idx >= 0, v[np.maximum(idx, 0)], np.nan)


def iqm(values: np.ndarray) -> np.ndarray:
    """Interquartile mean over axis 0, ignoring NaN columns entries."""
    out = np.full(values.shape[1], np.nan)
    for j in range(values.shape[1]):
        col = values[:, j][np.isfinite(values[:, j])]
        if col.size:
            out[j] = trim_mean(col, 0.25)
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("runs", nargs="+")
    p.add_argument("--out", required=True)
    p.add_argument(
        "--law-settled",
        type=float,
        default=None,
        help="the law's settled fraction on the training starts (a reference line)",
    )
    args = p.parse_args(argv)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    curves = [read(Path(r)) for r in args.runs]
    end = min(c["wall_s"].max() for c in curves)
    grid = np.linspace(0.0, end, 200)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.8))
    table = {"wall_s": grid}
    for ax, key, label in ((axes[0], "settled", "settled (training episodes)"),
                           (axes[1], "mean_return", "mean team return")):  # fmt: skip
        values = np.array([on_grid(c, key, grid) for c in curves])
        for k, v in enumerate(values):
            ax.plot(grid / 60, v, lw=0.8, alpha=0.5, label=f"seed {k}")
        m = iqm(values)
        ax.plot(grid / 60, m, lw=2.2, color="k", label="IQM over seeds")
        table[key + "_iqm"] = m
        ax.set_xlabel("wall time [min]")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    if args.law_settled is not None:
        axes[0].axhline(args.law_settled, color="tab:red", ls="--", label="law (deterministic)")
    axes[0].set_ylim(-0.02, 1.02)
    axes[0].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "curves.png", dpi=120)
    with open(out / "curves.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(table)
        w.writerows(zip(*table.values(), strict=True))
    print(f"wrote {out / 'curves.png'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
