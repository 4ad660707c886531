"""Figures of one run, to put beside the paper's Figs. 3–12.

Each ``plot_*`` function draws on given axes (or a new figure) and returns the figure;
nothing here calls ``plt.show()``. :func:`save_figures` writes the standard set of PNGs.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # files only; no display is assumed

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.patches import Circle, Polygon

from .output import atomic_path

#: Hull outline in body coordinates (m), a pointed boat shape 0.9 m long.
HULL = np.array([[0.45, 0.0], [0.2, 0.16], [-0.45, 0.16], [-0.45, -0.16], [0.2, -0.16]])
INVADER_COLOR = "tab:red"


def _colors(n: int) -> list:
    """Hunter colours: tab10 without its red (the invader's colour), viridis beyond nine."""
    if n <= 9:
        tab = plt.get_cmap("tab10")
        return [tab(i) for i in range(10) if i != 3][:n]
    cmap = plt.get_cmap("viridis")
    return [cmap(i / max(n - 1, 1)) for i in range(n)]


def hull_outline(x: float, y: float, psi: float, scale: float = 1.0) -> np.ndarray:
    """Earth-frame corners of the hull polygon at pose (x, y, ψ), shape (5, 2)."""
    c, s = np.cos(psi), np.sin(psi)
    rot = np.array([[c, -s], [s, c]])
    return (scale * HULL) @ rot.T + np.array([x, y])


def _axes(ax, **kw):
    if ax is None:
        fig, ax = plt.subplots(**kw)
        return fig, ax
    return ax.figure, ax


def plot_trajectories(result, ax=None, *, outlines: int = 4):
    """Paths of hunters and invader, the final ring, and vessel outlines along the way."""
    fig, ax = _axes(ax, figsize=(7, 6))
    sc = result.scenario
    n = sc.n_hunters
    colors = _colors(n)
    x, y, psi = result.state("x"), result.state("y"), result.state("psi")
    px, py, ppsi = result.invader[:, 0], result.invader[:, 1], result.invader[:, 2]
    extent = max(np.ptp(np.concatenate([x.ravel(), px])), np.ptp(np.concatenate([y.ravel(), py])))
    scale = max(extent / 25.0, 0.3) / 0.9
    picks = np.linspace(0, result.time.size - 1, outlines + 1).astype(int)
    ax.plot(px, py, color=INVADER_COLOR, lw=2, label="invader")
    for k in picks:
        ax.add_patch(
            Polygon(hull_outline(px[k], py[k], ppsi[k], scale), fc=INVADER_COLOR, ec="k", lw=0.5)
        )
    slots = sc.assigned_slots() + sc.ring_rate * result.time[-1]
    for i in range(n):
        ax.plot(x[:, i], y[:, i], color=colors[i], lw=1.2, label=f"hunter {i}")
        for k in picks:
            alpha = 0.35 if k != picks[-1] else 1.0
            poly = hull_outline(x[k, i], y[k, i], psi[k, i], scale)
            ax.add_patch(Polygon(poly, fc=colors[i], ec="k", lw=0.5, alpha=alpha))
        ax.plot(x[0, i], y[0, i], "o", color=colors[i], ms=4)
        # Desired slot at the end: p_p − l_d (cos α_d, sin α_d).
        l_d = sc.hunters[i].l_d
        ax.plot(
            px[-1] - l_d * np.cos(slots[i]), py[-1] - l_d * np.sin(slots[i]), "x",
            color=colors[i], ms=8, mew=2,
        )  # fmt: skip
    radii = sorted({h.l_d for h in sc.hunters})
    for radius in radii:
        ax.add_patch(Circle((px[-1], py[-1]), radius, fill=False, ls="--", color="0.4"))
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(f"{sc.name}: trajectories (o start, x final slot, dashed final ring)")
    ax.legend(loc="best", fontsize="small")
    ax.grid(alpha=0.3)
    return fig


def _time_series(result, names, labels, title, axes=None):
    if axes is None:
        fig, axes = plt.subplots(len(names), 1, sharex=True, figsize=(7, 2.6 * len(names)))
    fig = np.atleast_1d(axes)[0].figure
    colors = _colors(result.scenario.n_hunters)
    for ax, name, label in zip(np.atleast_1d(axes), names, labels, strict=True):
        data = result.signal(name)
        for i in range(data.shape[1]):
            ax.plot(result.time, data[:, i], color=colors[i], label=f"hunter {i}")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    np.atleast_1d(axes)[0].set_title(f"{result.scenario.name}: {title}")
    np.atleast_1d(axes)[0].legend(fontsize="small")
    np.atleast_1d(axes)[-1].set_xlabel("t [s]")
    fig.tight_layout()
    return fig


def plot_errors(result, axes=None):
    """Hunting errors e_l [m] and e_α [rad] over time (paper Figs. 4, 8, 11)."""
    fig = _time_series(
        result, ("e_l", "e_alpha"), ("$e_l$ [m]", r"$e_\alpha$ [rad]"), "hunting errors", axes
    )
    tol = result.scenario.settling
    for ax, band in zip(fig.axes[:2], (tol.distance, tol.bearing), strict=True):
        ax.axhspan(-band, band, color="0.85", zorder=0)
    settle = result.settling_time
    if settle is not None:
        for ax in fig.axes[:2]:
            ax.axvline(settle, color="k", ls=":", lw=1)
        fig.axes[0].annotate(
            f"settled {settle:.1f} s", (settle, 0), xytext=(5, 5), textcoords="offset points"
        )
    return fig


def plot_headings(result, axes=None):
    """Headings ψ_i against the invader's course (paper Figs. 5, 9, 12), and their difference."""
    if axes is None:
        fig, axes = plt.subplots(2, 1, sharex=True, figsize=(7, 5.2))
    fig = axes[0].figure
    colors = _colors(result.scenario.n_hunters)
    course = np.unwrap(result.invader_course)
    psi = result.state("psi")
    for i in range(psi.shape[1]):
        # Shift each unwrapped heading by whole turns so its end sits next to the course.
        h = np.unwrap(psi[:, i])
        h -= 2 * np.pi * np.round((h[-1] - course[-1]) / (2 * np.pi))
        axes[0].plot(result.time, h, color=colors[i], label=f"hunter {i}")
        diff = (psi[:, i] - result.invader_course + np.pi) % (2 * np.pi) - np.pi
        axes[1].plot(result.time, diff, color=colors[i])
    axes[0].plot(result.time, course, color=INVADER_COLOR, lw=2, ls="--", label="invader course")
    axes[0].set_ylabel(r"$\psi$ [rad]")
    axes[1].set_ylabel(r"$\psi_i - $course [rad]")
    axes[1].set_xlabel("t [s]")
    axes[0].set_title(f"{result.scenario.name}: headings")
    axes[0].legend(fontsize="small")
    for ax in axes:
        ax.grid(alpha=0.3)
    fig.tight_layout()
    return fig


def plot_inputs(result, axes=None):
    """Surge force τ1 [N] and yaw moment τ3 [N·m] over time (paper Figs. 6, 10)."""
    return _time_series(
        result, ("tau1", "tau3"), (r"$\tau_1$ [N]", r"$\tau_3$ [N m]"), "control inputs", axes
    )


FIGURES = {
    "trajectories": plot_trajectories,
    "errors": plot_errors,
    "headings": plot_headings,
    "inputs": plot_inputs,
}


def save_figure(fig, path: str | Path, dpi: int = 120) -> Path:
    """Save ``fig`` as PNG atomically and close it."""
    path = Path(path)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=dpi, format="png")
    plt.close(fig)
    return path


def save_figures(result, out_dir: str | Path) -> list[Path]:
    """Write trajectories.png, errors.png, headings.png and inputs.png into ``out_dir``."""
    out_dir = Path(out_dir)
    return [save_figure(draw(result), out_dir / f"{name}.png") for name, draw in FIGURES.items()]
