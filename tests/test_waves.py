"""The waves option: the realised sea against its JONSWAP spectrum, the Froude–Krylov loads
against a quadrature of the wave pressure over the box, the drift force against its closed
form, and the option in the closed loop (off is off, on changes the run)."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from scipy.integrate import quad

import usvhunt
from usvhunt.errors import ConfigError
from usvhunt.options import ENV
from usvhunt.options.waves import AT, BAND, HULL_BOX, RHO, G, Waves, drift_force, wave_loads

HS = 0.05


def moment(waves: Waves, n: int, lo: float, hi: float) -> float:
    """m_n = ∫ ω^n S(ω) dω over [lo, hi] (adaptive quadrature)."""
    return quad(lambda w: w**n * float(waves.spectrum(w)), lo, hi, limit=400)[0]


def m0_of(waves: Waves, lo: float = 1e-3, hi: float | None = None) -> float:
    return moment(waves, 0, lo, 200 * waves.omega_p if hi is None else hi)


@pytest.mark.parametrize("gamma", [1.0, 3.3, 5.0])
def test_the_spectrum_holds_hs_squared_over_16(gamma):
    waves = Waves(hs=HS, tp=1.2, gamma=gamma)
    # γ = 1 is Pierson–Moskowitz, whose m0 is H_s²/16 exactly; A_γ normalises JONSWAP to
    # within 1 % for γ ≤ 5 (DNV-RP-C205 §3.5.5.3).
    tol = 1e-6 if gamma == 1.0 else 0.01
    assert m0_of(waves, 1e-3) == pytest.approx(HS**2 / 16, rel=tol)
    # the peak is at ω_p
    w = np.linspace(0.5, 3, 2001) * waves.omega_p
    assert w[np.argmax(waves.spectrum(w))] == pytest.approx(waves.omega_p, rel=2e-3)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_realisation_carries_the_bands_moments(seed):
    waves = Waves(hs=HS, tp=1.2, seed=seed)
    a, w, phase = waves.realise().T
    lo, hi = (f * waves.omega_p for f in BAND)
    band = m0_of(waves, lo, hi)
    assert 0.5 * np.sum(a**2) == pytest.approx(band, rel=1e-6)  # each bin's energy exactly
    assert band == pytest.approx(HS**2 / 16, rel=0.01)  # the tail above 3 ω_p: < 1 %
    # one frequency per bin, phases spread
    width = (hi - lo) / waves.components
    assert np.all(np.floor((w - lo) / width) == np.arange(waves.components))
    assert 0 <= phase.min() and phase.max() < 2 * math.pi
    # m1, m2 of the realisation against the spectrum's: the frequency inside each bin is
    # random, so they agree to within the bin width, not exactly
    for n in (1, 2):
        assert 0.5 * np.sum(a**2 * w**n) == pytest.approx(moment(waves, n, lo, hi), rel=0.02)


def test_the_elevation_record_has_the_spectrums_variance():
    waves = Waves(hs=HS, tp=1.2, seed=3)
    t = np.arange(0.0, 3600.0, 0.05)
    zeta = waves.elevation(1.0, -2.0, t)
    m0 = 0.5 * np.sum(waves.realise()[:, 0] ** 2)
    # an hour of a sea of ~1 s waves: the time variance is within 2 % of m0 (sampling)
    assert np.mean(zeta) == pytest.approx(0.0, abs=0.02 * HS)
    assert np.var(zeta) == pytest.approx(m0, rel=0.02)
    assert 4 * np.std(zeta) == pytest.approx(HS, rel=0.02)
    # m2 = var(dζ/dt), from the record by central differences, which see a component of
    # frequency ω with the gain sin(ω h)/(ω h) (h the sample step)
    a, w, _ = waves.realise().T
    rate = (zeta[2:] - zeta[:-2]) / (2 * 0.05)
    gain = np.sin(w * 0.05) / (w * 0.05)
    assert np.var(rate) == pytest.approx(0.5 * np.sum(a**2 * w**2 * gain**2), rel=0.02)


def test_same_seed_same_sea_other_seed_other_sea():
    a, b = Waves(hs=HS, seed=4), Waves(hs=HS, seed=4)
    np.testing.assert_array_equal(a.realise(), b.realise())
    assert not np.array_equal(a.realise(), Waves(hs=HS, seed=5).realise())


def _row(waves: Waves, hull="paper", m11=1.956) -> np.ndarray:
    env = np.zeros(len(ENV))
    env[AT : AT + len(waves.as_row())] = waves.as_row(hull, m11)
    return env


def _fk_quadrature(waves, hull, m11, x0, y0, psi, t, n=60):
    """X, Y, N of the undisturbed pressure p = ρ g a e^{kz} cos θ on the box, by midpoint
    quadrature over its four walls (the bottom carries no horizontal force)."""
    length, beam, draft = waves.box(hull, m11)
    comp = waves.realise()
    c, s = math.cos(psi), math.sin(psi)
    z = -draft * (np.arange(n) + 0.5) / n
    dz = draft / n

    def pressure(xb, yb):
        xe, ye = x0 + xb * c - yb * s, y0 + xb * s + yb * c
        along = xe * math.cos(waves.direction) + ye * math.sin(waves.direction)
        p = 0.0
        for a, w, phi in comp:
            k = w * w / G
            p = p + RHO * G * a * np.exp(k * z)[:, None] * np.cos(w * t - k * along + phi)
        return p  # (n_z, n_along)

    fx = fy = fn = 0.0
    ys = beam * ((np.arange(n) + 0.5) / n - 0.5)
    xs = length * ((np.arange(n) + 0.5) / n - 0.5)
    for sign in (1.0, -1.0):  # bow/stern walls, normal (±1, 0): force −p n
        p = pressure(np.full(n, sign * length / 2), ys)
        f = -sign * p * dz * (beam / n)
        fx += f.sum()
        fn += (-ys[None] * f).sum()  # moment of an x-force at y: −y F_x
    for sign in (1.0, -1.0):  # starboard/port walls, normal (0, ±1)
        p = pressure(xs, np.full(n, sign * beam / 2))
        f = -sign * p * dz * (length / n)
        fy += f.sum()
        fn += (xs[None] * f).sum()
    return fx, fy, fn


@pytest.mark.parametrize(("direction", "psi"), [(0.3, 1.1), (2.0, -0.4), (math.pi, 0.0)])
def test_froude_krylov_loads_match_a_quadrature_of_the_pressure(direction, psi):
    waves = Waves(hs=HS, tp=1.0, direction=direction, components=5, seed=1, drift=False)
    env = _row(waves)
    x0, y0, t = 0.7, -1.3, 4.2
    got = wave_loads(t, 0, x0, y0, psi, math.cos(psi), math.sin(psi), 0, 0, 0, 0, 0, env)
    want = _fk_quadrature(waves, "paper", 1.956, x0, y0, psi, t)
    scale = RHO * G * HS * waves.box("paper", 1.956)[0] * waves.box("paper", 1.956)[2]
    np.testing.assert_allclose(got, want, rtol=2e-3, atol=1e-3 * scale)
    assert max(abs(v) for v in got[:2]) > 0.05 * scale  # not trivially zero


def test_head_and_beam_seas_give_no_first_order_yaw_moment():
    for chi in (0.0, math.pi / 2, math.pi):
        waves = Waves(hs=HS, tp=1.0, direction=chi, components=4, drift=False)
        got = wave_loads(2.0, 0, 0.3, 0.1, 0.0, 1.0, 0.0, 0, 0, 0, 0, 0, _row(waves))
        assert abs(got[2]) < 1e-12 * max(1.0, abs(got[0]) + abs(got[1]))


def test_drift_force_closed_form_head_and_beam_seas():
    length, beam, rgm = 1.2, 0.3, 7.0  # rho g m0 [N/m]
    # head seas (waves from ahead, travelling aft): X = −ρ g m0 B, no side force
    np.testing.assert_allclose(drift_force(-1.0, 0.0, length, beam, rgm), (-rgm * beam, 0.0))
    # following seas: pushed forward
    np.testing.assert_allclose(drift_force(1.0, 0.0, length, beam, rgm), (rgm * beam, 0.0))
    # beam seas travelling to starboard: Y = ρ g m0 L
    np.testing.assert_allclose(drift_force(0.0, 1.0, length, beam, rgm), (0.0, rgm * length))
    # oblique: each struck wall with (n·k̂)²
    c, s = math.cos(2.5), math.sin(2.5)
    np.testing.assert_allclose(
        drift_force(c, s, length, beam, rgm), (-rgm * beam * c * c, rgm * length * s * s)
    )


def test_one_regular_wave_pushes_a_hull_with_half_rho_g_a_squared_b_on_average():
    # one component, head seas: over whole periods the first-order force averages out and
    # the mean is Faltinsen's ½ ρ g a² B (the box's bow wall, total reflection)
    waves = Waves(hs=HS, tp=1.0, direction=math.pi, components=1, seed=2)
    a, w, _ = waves.realise()[0]
    env = _row(waves)
    period = 2 * math.pi / w
    ts = np.arange(400) / 400 * 10 * period
    x = np.mean([wave_loads(t, 0, 0.0, 0.0, 0.0, 1.0, 0.0, 0, 0, 0, 0, 0, env)[0] for t in ts])
    beam = HULL_BOX["paper"][1]
    assert x == pytest.approx(-0.5 * RHO * G * a * a * beam, rel=1e-6)


def test_box_from_the_hull_and_user_hulls_must_give_theirs():
    length, beam, draft = Waves(hs=HS).box("cybership2", 25.8)
    assert (length, beam) == HULL_BOX["cybership2"]
    assert RHO * length * beam * draft == pytest.approx(25.8)
    with pytest.raises(ConfigError, match=r"waves.length and waves.beam: the hull 'mine:hull'"):
        Waves(hs=HS).box("mine:hull", 3.0)
    assert Waves(hs=HS, length=2.0, beam=0.5).box("mine:hull", 3.0)[:2] == (2.0, 0.5)
    with pytest.raises(ConfigError, match=r"gamma must be in \[1, 7\], got 9.0"):
        Waves(gamma=9.0)
    with pytest.raises(ConfigError, match="components"):
        Waves(components=33)


def test_calm_sea_is_the_option_off_and_waves_change_the_run():
    base = usvhunt.get_scenario("paper-constant").with_gains("tuned")
    base = replace(base, t_final=20.0)
    calm = replace(base, waves=Waves(hs=0.0, tp=1.0, seed=9))
    assert calm.kernel_config() == base.kernel_config()
    np.testing.assert_array_equal(calm.env_row(), base.env_row())
    a, b = usvhunt.simulate(base), usvhunt.simulate(calm)
    np.testing.assert_array_equal(a.hunters, b.hunters)
    sea = usvhunt.simulate(replace(base, waves=Waves(hs=0.03, tp=1.0, direction=1.0)))
    assert np.abs(sea.hunters - a.hunters).max() > 1e-3
    # the drift alone moves the ring: the run with drift differs from the one without
    nodrift = usvhunt.simulate(replace(base, waves=Waves(hs=0.03, tp=1.0, direction=1.0,
                                                         drift=False)))  # fmt: skip
    assert np.abs(sea.hunters - nodrift.hunters).max() > 1e-4


def test_the_builtin_reports_its_sea():
    from usvhunt.simulation.metrics import run_metrics

    sc = replace(usvhunt.get_scenario("waves"), t_final=5.0)
    m = run_metrics(usvhunt.simulate(sc))
    assert m["waves_hs_m"] == 0.03 and m["waves_tp_s"] == 1.0
    a = sc.waves.realise()[:, 0]
    assert m["waves_realised_hs_m"] == pytest.approx(4 * math.sqrt(0.5 * np.sum(a**2)))
    assert "waves" in sc.features
