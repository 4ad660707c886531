"""The cover-seeking invader: its lee point and desired velocity against closed forms and
an independent numpy form (property tests), the exact reduction to the evasive invader with
no obstacle, the cover term's effect in the closed loop, no entry into an obstacle on random
layouts, both kernel layouts, files and bad input."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from usvhunt.engine import LANES
from usvhunt.errors import ConfigError
from usvhunt.invaders.cover import CoverMotion, cover_velocity, lee_point, waypoint
from usvhunt.invaders.motion import EvasiveMotion, PIDPair, _flee_direction
from usvhunt.layout import STATUS_CODE
from usvhunt.options import ENV
from usvhunt.options.obstacles import AT, Obstacles
from usvhunt.scenario import BUILTINS, Invader, load_scenario, scenario_to_toml
from usvhunt.simulation import run_batch, simulate

from .test_lanes import assert_same, random_batch

COVER = BUILTINS["cover"]


def _env(obstacles: Obstacles) -> np.ndarray:
    env = np.zeros(len(ENV))
    row = obstacles.as_row()
    env[AT : AT + len(row)] = row
    return env


def _hunters(points) -> np.ndarray:
    """(8, N) hunter states at the given (x, y)."""
    others = np.zeros((8, len(points)))
    others[0:2] = np.array(points, dtype=float).T
    return others


def _lee_numpy(centre, radius, hunters_xy, standoff):
    """The lee point of a circle, written out from the definition: behind the centre on the
    ray from the hunters' centroid, ``radius + standoff`` from the centre."""
    g = np.mean(hunters_xy, axis=0)
    u = np.asarray(centre) - g
    return np.asarray(centre) + (radius + standoff) * u / np.linalg.norm(u)


coordinate = st.floats(-20.0, 20.0, allow_nan=False)
point = st.tuples(coordinate, coordinate)


@settings(max_examples=150, deadline=None)
@given(point, st.floats(0.2, 5.0), st.lists(point, min_size=1, max_size=6), point,
       st.floats(0.1, 3.0))  # fmt: skip
def test_the_lee_of_a_circle_is_behind_it_as_the_hunters_centroid_sees_it(
    centre, radius, hunters, invader, standoff
):
    g = np.mean(np.array(hunters), axis=0)
    assume(np.hypot(*(np.array(centre) - g)) > 1e-3)
    env = _env(Obstacles(circles=((*centre, radius),)))
    lx, ly = lee_point(invader[0], invader[1], _hunters(hunters), env, standoff)
    expected = _lee_numpy(centre, radius, hunters, standoff)
    assert (lx, ly) == pytest.approx(tuple(expected), abs=1e-9)
    # closed form: the standoff beyond the edge, and the centre between it and the hunters
    assert math.hypot(lx - centre[0], ly - centre[1]) - radius == pytest.approx(standoff)
    assert np.dot(np.array([lx, ly]) - centre, np.array(centre) - g) > 0.0


def test_the_lee_is_that_of_the_obstacle_nearest_the_invader_polygons_by_their_circumcircle():
    square = ((10.0, -1.0), (12.0, -1.0), (12.0, 1.0), (10.0, 1.0))  # centre (11, 0), R = √2
    obstacles = Obstacles(circles=((-10.0, 0.0, 1.0),), polygons=(square,))
    env = _env(obstacles)
    hunters = _hunters([(0.0, 0.0), (0.0, 0.0)])
    near_square = lee_point(8.0, 3.0, hunters, env, 0.5)
    assert near_square == pytest.approx((11.0 + math.sqrt(2.0) + 0.5, 0.0))
    near_circle = lee_point(-7.0, 3.0, hunters, env, 0.5)
    assert near_circle == pytest.approx((-11.5, 0.0))
    # the polygon's lee lies outside it by at least the standoff (its circumcircle's lee)
    assert obstacles.signed_distance(*near_square) >= 0.5 - 1e-12


def _filter_numpy(v, p, circles, margin, gamma):
    """The barrier projection over circles in turn, written out (options/obstacles docstring)."""
    v = np.array(v, dtype=float)
    for cx, cy, r in circles:
        rel = p - np.array([cx, cy])
        d = np.linalg.norm(rel) - r
        n = rel / np.linalg.norm(rel)
        bound = -gamma * (d - margin)
        if n @ v < bound:
            v = v + (bound - n @ v) * n
    return v


def _waypoint_numpy(p, c, rho_c, lee, reach):
    """The waypoint, written out (cover module docstring): L if p sees it past the lee
    circle, else the point β round the circle from p towards L."""
    q = p - c
    dist, phi = np.linalg.norm(q), math.atan2(q[1], q[0])
    delta = (math.atan2(lee[1] - c[1], lee[0] - c[0]) - phi + math.pi) % (2 * math.pi) - math.pi
    seen = math.acos(rho_c / dist) if dist > rho_c else 0.0
    beta = max(seen, min(reach / rho_c, math.pi / 2))
    if abs(delta) <= beta:
        return np.asarray(lee), delta
    a = phi + math.copysign(beta, delta)
    return c + rho_c * np.array([math.cos(a), math.sin(a)]), delta


@settings(max_examples=150, deadline=None)
@given(point, st.floats(0.2, 5.0), point, st.floats(-math.pi, math.pi), st.floats(0.1, 4.0))
def test_a_hidden_lee_is_reached_by_the_tangent_point(centre, rho_c, invader, angle, reach):
    """Where L is hidden behind the lee circle from p well outside it, W is the tangent
    point from p ((W − c) ⊥ (W − p)) on L's side; where L is in sight, W = L."""
    c, p = np.array(centre), np.array(invader)
    assume(np.linalg.norm(p - c) > 1e-3)
    lee = c + rho_c * np.array([math.cos(angle), math.sin(angle)])
    w = waypoint(p[0], p[1], c[0], c[1], rho_c, lee[0], lee[1], reach)
    expected, delta = _waypoint_numpy(p, c, rho_c, lee, reach)
    assume(abs(abs(delta) - math.pi) > 1e-9)  # L straight behind: either way round
    assert w == pytest.approx(tuple(expected), abs=1e-9)
    dist = np.linalg.norm(p - c)
    if w != pytest.approx(tuple(lee), abs=1e-9) and math.acos(rho_c / max(dist, rho_c)) > min(
        reach / rho_c, math.pi / 2
    ):
        assert np.dot(np.array(w) - c, np.array(w) - p) == pytest.approx(0.0, abs=1e-6)
        assert np.linalg.norm(np.array(w) - c) == pytest.approx(rho_c)


@settings(max_examples=150, deadline=None)
@given(st.lists(point, min_size=2, max_size=5), point, st.floats(0.0, 1.0),
       st.floats(0.2, 3.0), st.floats(0.1, 4.0), st.sampled_from(["gap", "nearest"]))  # fmt: skip
def test_the_desired_velocity_is_the_blend_of_flight_and_cover_then_the_filter(
    hunters, invader, weight, standoff, reach, strategy
):
    circles = ((3.0, 4.0, 1.5), (-6.0, 2.0, 1.0))
    obstacles = Obstacles(circles=circles, margin=0.4, gamma=0.7)
    p = np.zeros(8)
    p[:2] = invader
    others = _hunters(hunters)
    assume(min(np.hypot(*(p[:2] - np.array(h))) for h in hunters) > 1e-3)
    assume(obstacles.signed_distance(*invader) > 1e-3)
    g = np.mean(np.array(hunters), axis=0)
    assume(min(np.hypot(*(np.array(c[:2]) - g)) for c in circles) > 1e-3)
    vel = CoverMotion(strategy=strategy, max_speed=0.4, weight=weight, standoff=standoff,
                      reach=reach)  # fmt: skip
    row = Invader(velocity=vel).params(0.01, 10)
    got = cover_velocity(p, others, row, _env(obstacles))
    # the reference: flight (the evasive invader's course), the pull, the blend, the filter
    theta = _flee_direction(p, others, row[1])
    d = [np.hypot(*(p[:2] - c[:2])) - c[2] for c in circles]
    k = int(np.argmin(d))
    lee = _lee_numpy(circles[k][:2], circles[k][2], hunters, standoff)
    w, delta = _waypoint_numpy(p[:2], np.array(circles[k][:2]), circles[k][2] + standoff, lee,
                               reach)  # fmt: skip
    assume(abs(abs(delta) - math.pi) > 1e-9)
    a = (w - p[:2]) / max(np.linalg.norm(w - p[:2]), reach)
    v_d = 0.4 * ((1 - weight) * np.array([math.cos(theta), math.sin(theta)]) + weight * a)
    assert np.linalg.norm(v_d) <= 0.4 + 1e-12
    expected = _filter_numpy(v_d, p[:2], circles, 0.4, 0.7)
    assert got == pytest.approx(tuple(expected), abs=1e-12)


def test_with_no_obstacle_it_is_the_evasive_invader_to_the_bit():
    sc = replace(COVER, obstacles=Obstacles(), t_final=40.0)
    cover = simulate(sc)
    evasive = simulate(replace(sc, invader=replace(sc.invader, velocity=EvasiveMotion())))
    assert np.array_equal(cover.hunters, evasive.hunters)
    assert np.array_equal(cover.invader, evasive.invader)
    assert np.abs(cover.invader[-1, :2] - cover.invader[0, :2]).max() > 5.0  # it fled


def _lee_track(result, circle, standoff):
    """The island's lee point at each record, from the recorded hunters (numpy)."""
    hx, hy = result.state("x"), result.state("y")  # (T, N)
    g = np.stack([hx.mean(axis=1), hy.mean(axis=1)], axis=1)
    u = np.array(circle[:2]) - g
    return np.array(circle[:2]) + (circle[2] + standoff) * u / np.linalg.norm(u, axis=1)[:, None]


def test_the_cover_term_keeps_the_invader_at_the_island():
    """The built-in against the same invader with w = 0 (flight and the obstacle filter
    only, the same start): with the pull it ends by the island, nearer its lee point, and
    is not captured; without it it flees into open water."""
    island = COVER.obstacles.circles[0]
    standoff = COVER.invader.velocity.standoff
    runs = {}
    for w in (COVER.invader.velocity.weight, 0.0):
        vel = replace(COVER.invader.velocity, weight=w)
        runs[w] = simulate(replace(COVER, invader=replace(COVER.invader, velocity=vel)))
    seeking, fleeing = runs[COVER.invader.velocity.weight], runs[0.0]
    last = slice(-seeking.invader.shape[0] // 4, None)  # the last quarter of the run
    lee = {w: _lee_track(r, island, standoff)[last] for w, r in runs.items()}
    near = np.hypot(*(seeking.invader[last, :2] - lee[COVER.invader.velocity.weight]).T).mean()
    far = np.hypot(*(fleeing.invader[last, :2] - lee[0.0]).T).mean()
    assert near < 0.5 * far
    edge = COVER.obstacles.signed_distance(*seeking.invader[last, :2].T)
    assert edge.max() < island[2] + standoff  # never farther than the lee circle's width
    assert COVER.obstacles.signed_distance(*fleeing.invader[-1, :2]) > 8.0
    assert not seeking.metrics()["captured"]


def test_it_never_enters_an_obstacle_on_random_layouts():
    """A seeded batch of layouts (three random circles and a triangle round the invader,
    the hunters at random starts): the recorded invader never is inside one."""
    batch = 24
    rng = np.random.default_rng(5)
    config, arrays, dt = random_batch("cover", batch, seed=5)
    layouts = []
    for b in range(batch):
        while True:
            rho, phi = rng.uniform(2.5, 10.0, 3), rng.uniform(0.0, 2 * math.pi, 3)
            x0, y0 = COVER.invader.x, COVER.invader.y
            circles = tuple(
                (x0 + q * math.cos(f), y0 + q * math.sin(f), r)
                for q, f, r in zip(rho, phi, rng.uniform(0.5, 2.0, 3), strict=True)
            )
            t = rng.uniform(0.0, 2 * math.pi)
            cx, cy = x0 + 6.0 * math.cos(t), y0 + 6.0 * math.sin(t)
            tri = tuple((cx + math.cos(t + k * 2.1), cy + math.sin(t + k * 2.1)) for k in range(3))
            obstacles = Obstacles(circles=circles, polygons=(tri,), margin=0.5)
            if obstacles.signed_distance(x0, y0) > 0.6:
                break
        layouts.append(obstacles)
        arrays.env[b, AT : AT + len(obstacles.as_row())] = obstacles.as_row()
    out = run_batch(config, arrays, dt=dt, n_steps=8000, record_every=5, lanes=False)
    assert (out.status[:, STATUS_CODE] == 0).all()
    least = np.array(
        [o.signed_distance(out.invader[:, b, 0], out.invader[:, b, 1]).min()
         for b, o in enumerate(layouts)]
    )  # fmt: skip
    assert least.min() > 0.0
    assert (least < 1.0).sum() >= batch // 4  # many came close: the filter was exercised


def test_both_kernel_layouts_give_the_same_bits_for_the_cover_invader():
    config, arrays, dt = random_batch("cover", LANES + 3, seed=2)
    kw = {"dt": dt, "n_steps": 3000, "record_every": 11, "tol": (0.1, 0.05, 10.0)}
    row = run_batch(config, arrays, lanes=False, **kw)
    lanes = run_batch(config, arrays, lanes=True, **kw)
    assert_same(row, lanes)
    island = COVER.obstacles.circles[0]
    d = np.hypot(lanes.invader[-1, :, 0] - island[0], lanes.invader[-1, :, 1] - island[1])
    assert (d < island[2] + 3.0).sum() > 2  # several lanes hid at the island: env was read


def test_the_cover_builtin_reads_back_from_toml(tmp_path):
    text = scenario_to_toml(COVER)
    assert 'kind = "cover"' in text and "weight = 0.6" in text
    path = tmp_path / "c.toml"
    path.write_text(text, encoding="utf-8")
    assert load_scenario(path) == COVER
    bad = text.replace("weight = 0.6", "weight = 1.5")
    path.write_text(bad, encoding="utf-8")
    with pytest.raises(ConfigError, match=r"invader\.velocity\.weight.*1\.5"):
        load_scenario(path)


def test_an_invader_that_keeps_out_may_not_start_inside_an_obstacle():
    inside = replace(COVER.invader, x=COVER.obstacles.circles[0][0], y=13.0)
    with pytest.raises(ConfigError, match=r"the invader \('cover'.*starts inside"):
        replace(COVER, invader=inside)
    # a prescribed invader passes through obstacles and may start in one
    replace(BUILTINS["obstacles"], invader=replace(BUILTINS["obstacles"].invader, x=16.9, y=13.0))


@pytest.mark.parametrize(
    ("changes", "match"),
    [
        ({"weight": 1.5}, r"weight must be within \[0, 1\], got 1\.5"),
        ({"weight": -0.1}, r"weight must be within \[0, 1\], got -0\.1"),
        ({"weight": math.nan}, "weight must be finite"),
        ({"standoff": 0.0}, "standoff must be > 0"),
        ({"reach": -1.0}, "reach must be > 0"),
        ({"max_speed": 0.0}, "max_speed must be > 0"),
        ({"strategy": "hide"}, "strategy must be one of 'nearest', 'gap'"),
        ({"gains": "tuned"}, "gains must be a PIDPair"),
        ({"kind": "evasive"}, "kind must be one of 'cover'"),
    ],
)
def test_bad_cover_parameters_are_refused_by_name(changes, match):
    with pytest.raises(ConfigError, match=match):
        CoverMotion(**changes)


def test_the_speed_scale_scales_the_top_speed_only():
    from usvhunt.invaders.motion import scaled_velocity

    vel = CoverMotion(max_speed=0.3, gains=PIDPair())
    assert scaled_velocity(vel, 2.0) == replace(vel, max_speed=0.6)


SIGHTED = """
import math
from dataclasses import dataclass

from usvhunt.options.obstacles import AT
from usvhunt.parts import InvaderMotion


@dataclass(frozen=True)
class Drift:
    speed: float = 0.1


def drift_rates(t, p, others, q, nominal, dp, out, env):
    v = q[1] * env[AT]  # its speed times the number of circles in the scenario
    for k in range(dp.shape[0]):
        dp[k] = 0.0
    dp[0] = v
    out[0], out[1], out[2], out[3], out[4], out[5], out[6] = v, 0.0, 0.0, 0.0, math.nan, v, 0.0


drift = InvaderMotion("drift", params=Drift, rates=drift_rates, min_params=2,
                      environment=AT + 1)
"""


def test_a_users_motion_that_reads_the_environment_row_gets_it(tmp_path):
    from usvhunt.parts import Choice

    from ._user_law import user_module

    base = BUILTINS["obstacles"]
    with user_module(tmp_path, "cover_user_mod", SIGHTED) as mod:
        invader = Invader(x=8.0, y=6.0, velocity=Choice("invader", mod.drift))
        for obstacles, speed in ((base.obstacles, 0.1), (Obstacles(), 0.0)):
            sc = replace(base, invader=invader, obstacles=obstacles, t_final=5.0)
            x = simulate(sc).invader[:, 0]
            assert x[-1] - x[0] == pytest.approx(speed * 5.0, abs=1e-12)
        two = replace(base.obstacles, circles=(*base.obstacles.circles, (0.0, -20.0, 1.0)))
        x = simulate(replace(base, invader=invader, obstacles=two, t_final=5.0)).invader[:, 0]
        assert x[-1] - x[0] == pytest.approx(1.0, abs=1e-12)
