"""The wind option: the Harris gust spectrum and its realisation, the wind loads in closed
form (head, beam and oblique wind), and the option in the closed loop."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from scipy.integrate import quad

import usvhunt
from usvhunt.errors import ConfigError
from usvhunt.options import ENV
from usvhunt.options.wind import AT, HARRIS_VARIANCE, HULL_WINDAGE, RHO_AIR, Wind, wind_loads


def test_harris_variance_closed_form():
    wind = Wind(speed=8.0)
    total = quad(lambda f: float(wind.spectrum(f)), 0.0, np.inf, limit=500)[0]
    assert total == pytest.approx(HARRIS_VARIANCE * wind.kappa * 8.0**2, rel=1e-8)
    assert HARRIS_VARIANCE == pytest.approx(6.6775, abs=1e-4)
    # turbulence intensity σ/V̄ = √(c_H κ) ≈ 13 % for κ = 0.0026
    assert math.sqrt(wind.variance) / wind.speed == pytest.approx(0.1318, abs=1e-3)


@pytest.mark.parametrize("seed", [0, 5])
def test_the_realised_gust_carries_the_bands_variance(seed):
    wind = Wind(speed=5.0, seed=seed, f_min=0.01, f_max=2.0)
    b, f, _phase = wind.realise().T
    band = quad(lambda x: float(wind.spectrum(x)), wind.f_min, wind.f_max, limit=500)[0]
    assert 0.5 * np.sum(b**2) == pytest.approx(band, rel=1e-6)
    edges = np.exp(np.linspace(math.log(0.01), math.log(2.0), wind.components + 1))
    assert np.all((edges[:-1] <= f) & (f < edges[1:]))
    # a long record of the gust: its variance is the components' (sampling error ~2 %)
    t = np.arange(0.0, 40000.0, 0.1)
    g = wind.gust(t)
    assert np.var(g) == pytest.approx(0.5 * np.sum(b**2), rel=0.03)
    assert np.mean(g) == pytest.approx(0.0, abs=0.03 * math.sqrt(band))


def _env(wind, hull="paper"):
    env = np.zeros(len(ENV))
    row = wind.as_row(hull)
    env[AT : AT + len(row)] = row
    return env


def _loads(wind, psi=0.0, vg=(0.0, 0.0), t=0.0, hull="paper"):
    c, s = math.cos(psi), math.sin(psi)
    return wind_loads(t, 0, 0.0, 0.0, psi, c, s, 0.0, 0.0, 0.0, vg[0], vg[1], _env(wind, hull))


def test_head_wind_drags_the_hull_back():
    a_f, _a_l, _length = HULL_WINDAGE["cybership2"]
    # wind blowing towards −x on a hull heading +x at 0.5 m/s: relative air 3.5 m/s from ahead
    wind = Wind(speed=3.0, direction=math.pi, gusts=False)
    x, y, n = _loads(wind, 0.0, (0.5, 0.0), hull="cybership2")
    assert x == pytest.approx(-0.5 * RHO_AIR * wind.cx * a_f * 3.5**2, rel=1e-12)
    assert y == pytest.approx(0.0, abs=1e-12) and n == pytest.approx(0.0, abs=1e-12)
    # a tail wind at the hull's own speed: no relative air, no load
    tail = Wind(speed=0.5, direction=0.0, gusts=False)
    np.testing.assert_allclose(_loads(tail, 0.0, (0.5, 0.0)), (0.0, 0.0, 0.0), atol=1e-15)


def test_beam_wind_pushes_sideways_without_a_moment():
    _a_f, a_l, _length = HULL_WINDAGE["otter"]
    # heading +y, wind towards −x: from the hull's right; its body y axis points to −x
    wind = Wind(speed=4.0, direction=math.pi, gusts=False)
    x, y, n = _loads(wind, math.pi / 2, hull="otter")
    assert x == pytest.approx(0.0, abs=1e-12) and n == pytest.approx(0.0, abs=1e-12)
    assert y == pytest.approx(0.5 * RHO_AIR * wind.cy * a_l * 16.0, rel=1e-12)


@pytest.mark.parametrize("psi", [0.4, 2.2, -1.0])
def test_oblique_wind_against_fossens_coefficient_forms(psi):
    wind = Wind(speed=2.5, direction=0.3, gusts=False)
    a_f, a_l, length = HULL_WINDAGE["paper"]
    vg = (0.2, -0.1)
    # Fossen's forms with the angle: γ = −atan2(v_rw, u_rw)
    ax, ay = vg[0] - 2.5 * math.cos(0.3), vg[1] - 2.5 * math.sin(0.3)
    u_rw = ax * math.cos(psi) + ay * math.sin(psi)
    v_rw = -ax * math.sin(psi) + ay * math.cos(psi)
    gamma, v2 = -math.atan2(v_rw, u_rw), u_rw**2 + v_rw**2
    q = 0.5 * RHO_AIR * v2
    want = (
        -q * wind.cx * math.cos(gamma) * a_f,
        q * wind.cy * math.sin(gamma) * a_l,
        q * wind.cn * math.sin(2 * gamma) * a_l * length,
    )
    np.testing.assert_allclose(_loads(wind, psi, vg), want, rtol=1e-12, atol=1e-15)


def test_gusts_add_to_the_mean_wind_along_it():
    wind = Wind(speed=3.0, direction=math.pi, seed=2)
    for t in (0.0, 7.3, 41.0):
        speed = 3.0 + wind.gust(np.array([t]))[0]
        a_f = HULL_WINDAGE["paper"][0]
        assert _loads(wind, t=t)[0] == pytest.approx(
            -0.5 * RHO_AIR * wind.cx * a_f * speed * abs(speed), rel=1e-10
        )


def test_user_hulls_must_give_their_windage():
    with pytest.raises(ConfigError, match=r"the hull 'mine:hull' has no built-in windage"):
        Wind(speed=1.0).windage("mine:hull")
    assert Wind(speed=1.0, frontal_area=1, lateral_area=2, length=3).windage("x:y") == (1, 2, 3)
    with pytest.raises(ConfigError, match=r"f_max \(0.1\) must be > f_min"):
        Wind(f_min=0.2, f_max=0.1)


def test_no_wind_is_the_option_off_and_wind_changes_the_run():
    base = replace(usvhunt.get_scenario("paper-constant").with_gains("tuned"), t_final=20.0)
    calm = replace(base, wind=Wind(speed=0.0, direction=1.0))
    assert calm.kernel_config() == base.kernel_config()
    np.testing.assert_array_equal(usvhunt.simulate(calm).hunters, usvhunt.simulate(base).hunters)
    windy = usvhunt.get_scenario("wind")
    run = usvhunt.simulate(replace(windy, t_final=20.0))
    assert np.abs(run.hunters - usvhunt.simulate(base).hunters).max() > 1e-3
    still = usvhunt.simulate(replace(windy, t_final=20.0, wind=replace(windy.wind, gusts=False)))
    assert np.abs(run.hunters - still.hunters).max() > 1e-5  # the gusts act too
    m = run.metrics()
    assert m["wind_speed_m_per_s"] == 3.0 and m["wind_gust_std_m_per_s"] > 0
