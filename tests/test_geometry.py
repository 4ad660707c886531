import math

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from usvhunt.geometry import body_to_earth, earth_to_body, range_bearing, rotation, wrap, wrap_angle

from .conftest import wrap_ref

angles = st.floats(-1e4, 1e4, allow_nan=False)
coords = st.floats(-1e3, 1e3, allow_nan=False)


@given(angles)
def test_wrap_range_and_equivalence(a):
    w = wrap_angle(a)
    assert -math.pi < w <= math.pi
    # w differs from a by a whole number of turns
    turns = (a - w) / (2 * math.pi)
    assert abs(turns - round(turns)) < 1e-9
    assert abs(w - wrap_ref(a)) < 1e-9 or abs(abs(w - wrap_ref(a)) - 2 * math.pi) < 1e-9


@given(angles)
def test_wrap_is_idempotent_and_matches_numpy(a):
    w = wrap_angle(a)
    assert wrap_angle(w) == w
    assert wrap(np.array([a]))[0] == w


@given(st.floats(-3.0, 3.0), st.integers(-50, 50))
def test_wrap_is_periodic(a, k):
    assert math.isclose(wrap_angle(a + 2 * math.pi * k), wrap_angle(a), abs_tol=1e-11)


def test_wrap_boundaries():
    assert wrap_angle(math.pi) == math.pi
    assert wrap_angle(-math.pi) == math.pi
    assert wrap_angle(3 * math.pi) == math.pi
    assert wrap_angle(0.0) == 0.0
    # the short way round: from +179° to −179° is +2°, not −358°
    assert math.isclose(wrap_angle(math.radians(-179) - math.radians(179)), math.radians(2))


@given(coords, coords, angles)
def test_frames_round_trip(u, v, psi):
    vx, vy = body_to_earth(u, v, psi)
    assert np.allclose(earth_to_body(vx, vy, psi), (u, v), atol=1e-9 * (1 + abs(u) + abs(v)))
    assert np.allclose(rotation(psi) @ [u, v], (vx, vy), atol=1e-9 * (1 + abs(u) + abs(v)))
    assert math.isclose(math.hypot(vx, vy), math.hypot(u, v), rel_tol=1e-12, abs_tol=1e-12)


@given(coords, coords, coords, coords)
def test_range_bearing_places_hunter_behind_invader(x, y, xp, yp):
    dist, alpha, c, s = range_bearing(x, y, xp, yp)
    if dist < 1e-6:
        return
    assert math.isclose(c, math.cos(alpha), abs_tol=1e-12)
    assert math.isclose(s, math.sin(alpha), abs_tol=1e-12)
    # the hunter sits at p_p − l (cos α, sin α)  (ERRATA notation)
    assert np.allclose([xp - dist * c, yp - dist * s], [x, y], atol=1e-9)


def test_range_bearing_undefined_on_top():
    dist, _, c, s = range_bearing(1.0, 2.0, 1.0, 2.0)
    assert dist == 0.0
    assert math.isnan(c) and math.isnan(s)
