"""The invader-frame view: range and bearing round the invader, in figures and animations."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import usvhunt
from usvhunt.viz import animation, plots

from .conftest import wrap_ref
from .test_plots import fake_result

coord = st.floats(-1e3, 1e3, allow_nan=False, allow_infinity=False)


@given(
    hunters=st.lists(st.tuples(coord, coord), min_size=1, max_size=6),
    invader=st.tuples(coord, coord),
)
def test_range_and_bearing_is_eq_4_point_by_point(hunters, invader):
    xp, yp = invader
    if any(math.hypot(xp - x, yp - y) < 1e-6 for x, y in hunters):
        return  # the bearing of a hunter on the invader is undefined
    rng, alpha = plots.range_and_bearing(np.array(hunters), np.array(invader))
    for i, (x, y) in enumerate(hunters):
        assert rng[i] == pytest.approx(math.hypot(xp - x, yp - y), rel=1e-12, abs=1e-12)
        assert alpha[i] == pytest.approx(math.atan2(yp - y, xp - x), abs=1e-12)
        # the hunter sits at p_p − l (cos α, sin α)
        assert xp - rng[i] * math.cos(alpha[i]) == pytest.approx(x, abs=1e-9)
        assert yp - rng[i] * math.sin(alpha[i]) == pytest.approx(y, abs=1e-9)


@pytest.fixture(scope="module")
def run():
    sc = dataclasses.replace(usvhunt.get_scenario("paper-constant").with_gains("tuned"),
                             t_final=20.0)  # fmt: skip
    return usvhunt.simulate(sc)


def test_the_polar_data_are_the_kernels_own_range_and_bearing(run):
    """l − l_d and wrap(α − α_d) equal the errors the paper's law computed in the kernel."""
    rng, alpha = plots.invader_frame(run)
    sc = run.scenario
    x, y = run.state("x"), run.state("y")
    assert rng.shape == alpha.shape == x.shape
    k, i = 37, 2
    by_hand = math.hypot(run.invader[k, 0] - x[k, i], run.invader[k, 1] - y[k, i])
    assert rng[k, i] == pytest.approx(by_hand, rel=1e-12)
    l_d = np.array([h.l_d for h in sc.hunters])
    np.testing.assert_allclose(rng - l_d, run.signal("e_l"), atol=1e-9)
    slots = sc.assigned_slots()
    e_alpha = np.vectorize(wrap_ref)(alpha - slots[None, :])
    np.testing.assert_allclose(e_alpha, run.signal("e_alpha"), atol=1e-9)


def test_the_figure_draws_each_hunter_at_its_range_and_angle_without_wrapping_jumps():
    result = fake_result("ring-12")
    fig = plots.plot_invader_frame(result)
    ax = fig.axes[0]
    assert ax.name == "polar"
    rng, alpha = plots.invader_frame(result)
    lines = {li.get_label(): li for li in ax.get_lines()}
    for i in range(result.scenario.n_hunters):
        line = lines[f"hunter {i}"]
        theta, r = np.asarray(line.get_xdata()), np.asarray(line.get_ydata())
        np.testing.assert_allclose(r, rng[:, i])
        np.testing.assert_allclose(np.cos(theta), np.cos(alpha[:, i] + np.pi), atol=1e-12)
        np.testing.assert_allclose(np.sin(theta), np.sin(alpha[:, i] + np.pi), atol=1e-12)
        assert np.all(np.abs(np.diff(theta)) < np.pi)  # unwrapped: no stroke round the circle
    # the desired ring and one cross per slot, at the slot's angle on the ring
    crosses = [li for li in ax.get_lines() if li.get_marker() == "x"]
    slots = result.scenario.assigned_slots()
    assert len(crosses) == 12
    for c, a in zip(crosses, slots, strict=True):
        assert np.cos(c.get_xdata()[0]) == pytest.approx(np.cos(a + np.pi))
        assert c.get_ydata()[0] == pytest.approx(5.0)
    assert "desired ring l_d = 5 m" in [t.get_text() for t in ax.get_legend().get_texts()]


def test_a_hunter_crossing_angle_zero_is_drawn_across_it():
    alpha = np.array([[np.pi - 0.2], [np.pi - 0.05], [-np.pi + 0.05], [-np.pi + 0.2]])
    theta = plots.polar_angle(alpha)  # α + π goes 2π − 0.2 … 2π + 0.2, not back to 0
    np.testing.assert_allclose(np.diff(theta[:, 0]), [0.15, 0.1, 0.15], atol=1e-12)


def test_run_writes_the_invader_frame_figure():
    assert "invader_frame" in plots.figures_for(usvhunt.get_scenario("paper-constant"))
    assert "invader_frame" in plots.figures_for(usvhunt.get_scenario("crossing"))


def test_the_animation_has_a_polar_panel_beside_the_world_view(run):
    plain = next(animation.render_frames(run, fps=1, speed=10.0, size=200))
    frames = list(animation.render_frames(run, fps=1, speed=10.0, size=200, polar=True))
    assert plain.shape == (200, 200, 3)
    assert frames[0].shape == (200, 400, 3) and len(frames) == 3
    right = frames[-1][:, 210:]
    # the hunters' colours (tab10 blue, orange, green) and the invader's red are in the panel
    for rgb in ((31, 119, 180), (255, 127, 14), (44, 160, 44), (214, 39, 40)):
        assert np.any(np.all(np.abs(right.astype(int) - rgb) < 40, axis=-1)), rgb
    limits = animation.polar_limits(run, np.arange(run.time.size), smooth=2)
    rng, _ = plots.invader_frame(run)
    assert np.all(limits >= rng.max(axis=1) - 1e-12)  # no hunter leaves the panel
    assert np.all(limits >= 1.2 * 3.0)


def test_a_polar_animation_is_twice_as_wide_in_its_size_estimate(monkeypatch):
    from usvhunt.errors import ConfigError

    seen = []
    monkeypatch.setattr(animation, "check_animation_size",
                        lambda n, **kw: seen.append(kw))  # fmt: skip
    animation.check_animation_options("a.gif", size=300, t_final=10.0, polar=True)
    assert seen[-1]["width"] == 600
    animation.check_animation_options("a.gif", size=300, t_final=10.0)
    assert seen[-1]["width"] is None
    monkeypatch.undo()
    with pytest.raises(ConfigError, match="4000x2000"):
        animation.check_animation_size(10**6, size=2000, suffix=".gif", width=4000)


def test_cli_animate_polar_writes_frames_twice_as_wide(run, tmp_path, capsys):
    from PIL import Image

    from usvhunt.cli import main
    from usvhunt.scenario import scenario_to_toml

    path = tmp_path / "short.toml"
    path.write_text(scenario_to_toml(run.scenario))
    out = tmp_path / "polar.gif"
    argv = ["animate", str(path), "--out", str(out), "--fps", "1", "--speed", "10",
            "--size", "160", "--polar", "--quiet"]  # fmt: skip
    assert main(argv) == 0
    assert "wrote" in capsys.readouterr().out
    with Image.open(out) as gif:
        assert gif.size == (320, 160) and gif.n_frames == 3
