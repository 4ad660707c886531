"""Figures: no backend touched, limits and bands drawn, legends clear of the data, colours.

Most tests draw a hand-made :class:`SimulationResult` (no kernel run, milliseconds): the
hunters close in on a 3 m ring around an invader at 0.5 m/s, the errors decay, and the
inputs start with the t = 0 kick a PID gives a large initial error.
"""

from __future__ import annotations

import dataclasses
import itertools
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from matplotlib.colors import to_rgb
from matplotlib.legend import Legend
from PIL import Image

import usvhunt
from usvhunt.layout import SIGNALS
from usvhunt.simulation import SimulationResult
from usvhunt.viz import plots

ROOT = Path(__file__).resolve().parents[1]


def fake_result(
    name: str = "paper-constant",
    *,
    t_final: float = 40.0,
    samples: int = 401,
    settled_at: float | None = 20.0,
    capture_at: float | None = None,
) -> SimulationResult:
    """A plausible run of built-in ``name`` made by hand (shapes as :func:`simulate` gives)."""
    sc = dataclasses.replace(usvhunt.get_scenario(name), t_final=t_final)
    t = np.linspace(0.0, t_final, samples)
    n = sc.n_hunters
    decay = np.exp(-t / 5.0)[:, None]
    slots = sc.assigned_slots()[None, :]
    invader = np.zeros((samples, 5))
    invader[:, 0], invader[:, 1], invader[:, 3] = 0.5 * t, 0.2 * t, 0.5
    invader[:, 4] = 0.2
    invader[:, 2] = np.arctan2(0.2, 0.5)
    radius = 3.0 + 12.0 * decay
    angle = slots + 0.8 * decay * np.linspace(-1, 1, n)[None, :]
    hunters = np.zeros((samples, n, 8))
    hunters[..., 0] = invader[:, :1] - radius * np.cos(angle)
    hunters[..., 1] = invader[:, 1:2] - radius * np.sin(angle)
    hunters[..., 2] = invader[0, 2] + 1.5 * decay * np.linspace(-1, 1, n)[None, :]
    signals = np.zeros((samples, n, len(SIGNALS)))
    signals[..., 0] = radius - 3.0
    signals[..., 1] = 0.8 * decay * np.linspace(-1, 1, n)[None, :]
    kick = np.exp(-t / 0.3)[:, None]
    signals[..., SIGNALS.index("tau1")] = 15.0 * kick + 0.5 + 0.1 * np.sin(t)[:, None]
    tau3 = 0.3 * kick * np.linspace(-1, 1, n)[None, :] + 2e-3 * np.sin(0.5 * t)[:, None]
    signals[..., SIGNALS.index("tau3")] = tau3
    last = sc.n_steps if settled_at is None else round(settled_at / sc.dt) - 1
    return SimulationResult(
        scenario=sc, time=t, hunters=hunters, invader=invader, signals=signals,
        min_separation=1.23, peak_tau1=15.6, peak_tau3=0.3, last_unsettled_step=last,
        capture_step=-1 if capture_at is None else round(capture_at / sc.dt),
    )  # fmt: skip


def drawn(fig):
    fig.canvas.draw()
    return fig


def legends(fig) -> list[Legend]:
    return [ax.get_legend() for ax in fig.axes if ax.get_legend() is not None]


def legend_texts(fig) -> list[str]:
    return [t.get_text() for leg in legends(fig) for t in leg.get_texts()]


# -- the backend ------------------------------------------------------------------------
SCRIPT = """
import sys, matplotlib
before = matplotlib.rcParams._get_backend_or_none()
sys.path.insert(0, {root!r})
from tests.test_plots import fake_result
import usvhunt.viz.plots, usvhunt.viz.animation, usvhunt.viz.report
from pathlib import Path
fig = usvhunt.viz.plots.plot_separation(fake_result("crossing"))
path = usvhunt.viz.plots.save_figure(fig, Path({out!r}) / "separation.png")
print(before, matplotlib.rcParams._get_backend_or_none(), "matplotlib.pyplot" in sys.modules,
      path.name)
print(matplotlib.get_backend())
"""


@pytest.mark.slow
@pytest.mark.parametrize("backend", [None, "svg"])
def test_import_and_drawing_leave_the_backend_alone(tmp_path, backend):
    # A library never selects a backend: drawing files must not resolve, change or even
    # need pyplot, so a user's interactive session (or env human rendering) keeps its own.
    env = {k: v for k, v in os.environ.items() if k != "MPLBACKEND"}
    if backend is not None:
        env["MPLBACKEND"] = backend
    code = SCRIPT.format(root=str(ROOT), out=str(tmp_path))
    proc = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=120
    )
    assert proc.returncode == 0, proc.stderr
    first, second = proc.stdout.splitlines()
    before, after, pyplot, written = first.split()
    assert (before, after) == (str(backend), str(backend))  # not resolved, not switched
    assert pyplot == "False" and written == "separation.png"
    if backend is not None:
        assert second == backend
    with Image.open(tmp_path / "separation.png") as img:
        assert img.size[0] > 600


def test_save_figure_also_takes_pyplot_figures(tmp_path):
    # Callers with their own pyplot figures (sweep plots, notebooks) can still save them.
    fig, ax = plots.new_figure()
    ax.plot([0, 1], [0, 1])
    assert plots.save_figure(fig, tmp_path / "a.png").stat().st_size > 1000
    assert fig.canvas.manager is None  # a plain Figure: nothing registered with pyplot


# -- inputs -----------------------------------------------------------------------------
def limit_lines(ax) -> list[float]:
    """y of the horizontal actuator-limit lines in ``ax``."""
    out = []
    for line in ax.get_lines():
        y = np.asarray(line.get_ydata(), dtype=float)
        x = np.asarray(line.get_xdata(), dtype=float)
        if line.get_ls() == "--" and y.size == 2 and y[0] == y[1] and tuple(x) == (0.0, 1.0):
            out.append(float(y[0]))
    return sorted(out)


def test_inputs_draw_the_actuator_limits():
    sat = fake_result("saturated")
    fig = drawn(plots.plot_inputs(sat))
    tau1_ax, tau3_ax = fig.axes[:2]
    assert limit_lines(tau1_ax) == [-2.0, 2.0]
    assert limit_lines(tau3_ax) == [-0.05, 0.05]
    for ax, lim in ((tau1_ax, 2.0), (tau3_ax, 0.05)):  # room beyond the lines
        lo, hi = ax.get_ylim()
        assert lo < -lim and hi > lim
    assert any(t.startswith("actuator limits") and "±2 N" in t for t in legend_texts(fig))
    evasive = drawn(plots.plot_inputs(fake_result("evasive")))
    assert limit_lines(evasive.axes[0]) == [-2.436, 2.436]
    assert limit_lines(evasive.axes[1]) == [-0.3, 0.3]
    free = drawn(plots.plot_inputs(fake_result("paper-constant")))
    assert limit_lines(free.axes[0]) == [] and limit_lines(free.axes[1]) == []
    assert not any(t.startswith("actuator") for t in legend_texts(free))


def test_inputs_use_symlog_when_the_start_dwarfs_the_rest():
    fig = plots.plot_inputs(fake_result())
    # τ1: 15.5 N kick, then ~0.6 N; τ3: 0.3 N m kick, then ~2e-3 N m.
    assert [ax.get_yscale() for ax in fig.axes[:2]] == ["symlog", "symlog"]
    assert fig.axes[0].yaxis.get_transform().linthresh == 0.1
    assert fig.axes[1].yaxis.get_transform().linthresh == 0.001
    t = np.linspace(0, 10, 101)
    flat = np.column_stack([np.sin(t), 0.5 * np.cos(t)])
    assert plots.symlog_threshold(t, flat) is None  # no spike: linear axis
    assert plots.symlog_threshold(t, np.zeros((101, 2))) is None


# -- errors -----------------------------------------------------------------------------
def test_errors_legend_names_band_settling_and_capture():
    fig = drawn(plots.plot_errors(fake_result(settled_at=20.0)))
    texts = legend_texts(fig)
    assert any(t.startswith("settling band") and "0.1 m" in t and "0.05 rad" in t for t in texts)
    assert "settled 20.0 s" in texts
    band = [p for p in fig.axes[0].patches if p.get_label().startswith("settling band")]
    assert len(band) == 1
    assert sorted(np.round(band[0].get_bbox().get_points()[:, 1], 9)) == [-0.1, 0.1]
    assert fig.axes[0].get_title() == "paper-constant: hunting errors"  # no key in the title
    late = drawn(plots.plot_errors(fake_result(settled_at=None)))
    assert "not settled by 40 s" in legend_texts(late)
    # In the band from 35 s to the end is 5 s, short of the 10 s hold: not settled either.
    short = drawn(plots.plot_errors(fake_result(settled_at=35.0)))
    assert "not settled by 40 s" in legend_texts(short)
    assert not any(t.startswith("settled") for t in legend_texts(short))
    cap = drawn(plots.plot_errors(fake_result("evasive", settled_at=None, capture_at=15.0)))
    assert any(t.startswith("captured 15.0 s") for t in legend_texts(cap))
    xs = [line.get_xdata()[0] for line in cap.axes[0].get_lines() if line.get_ls() == "-."]
    assert xs == [15.0]
    # Capture is an evasive-invader notion: not marked for other scenarios.
    other = drawn(plots.plot_errors(fake_result(capture_at=15.0)))
    assert not any(t.startswith("captured") for t in legend_texts(other))


def test_trajectory_key_is_in_the_legend_not_the_title():
    fig = drawn(plots.plot_trajectories(fake_result("evasive", capture_at=15.0)))
    texts = legend_texts(fig)
    assert {"start", "final slot", "final ring", "invader"} <= set(texts)
    assert "invader at capture (15.0 s)" in texts
    assert fig.axes[0].get_title() == "evasive: trajectories"


# -- legends never cover data -----------------------------------------------------------
@pytest.mark.parametrize("name", ["paper-constant", "ring-12", "crossing", "saturated"])
def test_legends_lie_outside_every_axes(name):
    result = fake_result(name)
    for fig_name, draw in plots.figures_for(result.scenario).items():
        fig = drawn(draw(result))
        renderer = fig.canvas.get_renderer()
        assert legends(fig), fig_name
        for leg in legends(fig):
            box = leg.get_window_extent(renderer)
            for ax in fig.axes:
                assert not box.overlaps(ax.get_window_extent(renderer)), (fig_name, ax)
            # ... and inside the figure (not cut off).
            assert box.x1 <= fig.bbox.x1 + 1 and box.y0 >= fig.bbox.y0 - 1, fig_name


def test_headings_legend_does_not_hide_hunter_0_at_start():
    result = fake_result()
    fig = drawn(plots.plot_headings(result))
    ax = fig.axes[0]
    line = next(li for li in ax.get_lines() if li.get_label() == "hunter 0")
    early = result.time <= 2.0
    pts = ax.transData.transform(np.column_stack([line.get_xdata(), line.get_ydata()])[early])
    box = ax.get_legend().get_window_extent(fig.canvas.get_renderer())
    assert not any(box.contains(x, y) for x, y in pts)
    assert all(ax.bbox.contains(x, y) for x, y in pts)  # the data is drawn, in the axes


# -- colours ----------------------------------------------------------------------------
def test_twelve_hunters_get_distinguishable_styles():
    styles = plots.hunter_styles(12)
    rgb = [to_rgb(s["color"]) for s in styles]
    assert len(set(rgb)) == 12
    # No hunter has the invader's red, and any two hunters differ clearly in colour.
    red = to_rgb(plots.INVADER_COLOR)
    assert min(np.linalg.norm(np.subtract(c, red)) for c in rgb) > 0.2
    gaps = [np.linalg.norm(np.subtract(a, b)) for a, b in itertools.combinations(rgb, 2)]
    assert min(gaps) > 0.1
    assert {s["ls"] for s in styles[:9]} == {"-"} and {s["ls"] for s in styles[9:]} == {"--"}
    assert len({(to_rgb(s["color"]), s["ls"]) for s in plots.hunter_styles(36)}) == 36
    fig = plots.plot_trajectories(fake_result("ring-12"))
    lines = [li for li in fig.axes[0].get_lines() if li.get_label().startswith("hunter")]
    assert len(lines) == 12
    assert len({(to_rgb(li.get_color()), li.get_ls()) for li in lines}) == 12
    assert len({to_rgb(li.get_color()) for li in lines}) == 12


# -- scenario-specific panels -----------------------------------------------------------
def test_crossing_gets_a_separation_panel():
    result = fake_result("crossing")
    assert list(plots.figures_for(result.scenario)) == [
        "trajectories", "errors", "headings", "inputs", "invader_frame", "separation",
    ]  # fmt: skip
    assert "separation" not in plots.figures_for(usvhunt.get_scenario("paper-constant"))
    x, y = result.state("x"), result.state("y")
    k = 7
    by_hand = min(
        np.hypot(x[k, i] - x[k, j], y[k, i] - y[k, j])
        for i, j in itertools.combinations(range(4), 2)
    )
    assert plots.closest_pair(result)[k] == pytest.approx(by_hand)
    fig = drawn(plots.plot_separation(result))
    ax = fig.axes[0]
    radius = [li for li in ax.get_lines() if li.get_label().startswith("safety radius 1 m")]
    assert len(radius) == 1 and list(radius[0].get_ydata()) == [1.0, 1.0]
    assert any("1.3 m" in t for t in legend_texts(fig))  # the filter's inflated radius
    assert any("1.23 m" in t for t in legend_texts(fig))  # min over every step


def test_real_run_inputs_spike_gets_symlog():
    # A real (short) run: the paper gains kick τ3 at t = 0 far above its later values.
    res = usvhunt.simulate(dataclasses.replace(usvhunt.get_scenario("paper-constant"), t_final=8.0))
    fig = plots.plot_inputs(res)
    assert fig.axes[1].get_yscale() == "symlog"
    tau3 = np.abs(res.signal("tau3"))
    assert tau3.max() > 10 * np.percentile(tau3[res.time > 0.8], 99)


def test_heading_difference_breaks_at_the_wrap():
    res = fake_result()
    hunters = res.hunters.copy()
    hunters[:, 0, 2] = res.invader[:, 2] + np.linspace(0.0, 4 * np.pi, res.time.size)  # 2 turns
    fig = plots.plot_headings(dataclasses.replace(res, hunters=hunters))
    diff = fig.axes[1].get_lines()[0].get_ydata()
    assert np.all(np.abs(diff[np.isfinite(diff)]) <= np.pi)
    steps = np.abs(np.diff(diff))
    assert np.nanmax(steps) < 0.1 and np.isnan(steps).sum() >= 2  # broken, not joined by strokes
