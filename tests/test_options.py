"""Every option of every part, simulated against the independent reference of conftest.py.

Each case below switches a set of options on and compares the compiled right-hand side
(``Kernel.deriv``, the function every RK4 stage calls) with :class:`ReferenceLoop` at random
states and times: all rates, the recorded signals and the saturation flag. A wrong,
ignored or mis-wired option changes at least one of them by far more than the tolerance.
Trajectory tests then integrate the reference with scipy's ``solve_ivp`` and compare with
the kernel's fixed-step RK4 run, which also checks the integration of every state
(invader, integrators) and the time dependence of each option.

Which option each case covers, and which wrong implementation it catches, is in
:data:`CASES` (``catches``).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

import usvhunt
from usvhunt.control.autopilot import AutopilotOptions, Gains, ModelGains, PIDGains
from usvhunt.engine import build_kernel
from usvhunt.hulls.paper import VesselParams
from usvhunt.invaders.motion import EvasiveMotion, PIDPair
from usvhunt.layout import INVADER_SIGNALS, SIGNALS, Rates
from usvhunt.options.current import Current
from usvhunt.options.disturbance import Disturbance
from usvhunt.options.limits import Limits
from usvhunt.options.safety import Safety
from usvhunt.options.sensing import ESTIMATE, Sensing
from usvhunt.scenario import Hunter, Settling
from usvhunt.simulation import run_batch, scenario_arrays

from .conftest import Estimate, ReferenceLoop, brute_force_assignment, wrap_ref

B = usvhunt.BUILTINS
TUNED = B["paper-constant"].with_gains("tuned")

#: Gains with every term non-zero (k_du too: the surge algebraic loop) and not a preset.
ALL_TERMS = Gains(
    k=0.15,
    surge=PIDGains(kp=10.0, ki=0.9, kd=0.6),
    heading=PIDGains(kp=0.4, ki=0.05, kd=0.3),
    model=ModelGains(k_u=1.7, omega=1.3, zeta=0.8),
)
#: A hull unlike the paper's, so that a hard-coded or mis-ordered vessel row shows.
HULL = VesselParams(m11=2.2, m22=2.9, m33=0.05, d11=2.0, d22=11.0, d33=0.07)
FOUR = tuple(
    Hunter(x=float(x), y=float(y), psi=0.3 * i, l_d=2.0 + 0.5 * i)
    for i, (x, y) in enumerate([(1.0, 7.0), (5.0, 1.0), (3.0, 12.0), (12.0, 3.0)])
)
SINE = usvhunt.SinusoidalVelocity(
    vx=0.3, vy=-0.1, ax=0.2, ay=0.4, wx=0.3, wy=0.5, phx=0.7, phy=-1.1
)


def _fn(t: float) -> tuple[float, float]:
    return 0.3 * math.cos(0.7 * t), 0.2 + 0.05 * t


@dataclasses.dataclass(frozen=True)
class Case:
    """A scenario, the kernel's ``control``, and what a wrong implementation would break."""

    name: str
    scenario: usvhunt.Scenario
    catches: str
    control: str = "law"
    kalman_belief: bool = False


CASES = [
    Case(
        "pid-speed-error",
        replace(
            TUNED,
            name="pid-speed-error",
            hunters=FOUR,
            gains=ALL_TERMS,
            vessel=HULL,
            autopilot=AutopilotOptions(kind="pid", surge_reference="speed", derivative="error"),
            invader=usvhunt.Invader(x=8.0, y=6.0, velocity=SINE),
            disturbance=Disturbance(u=0.3, v=0.2, r=0.4, psi=0.1, components=2, seed=5),
            current=Current(vx=0.1, vy=-0.08),
            limits=Limits(tau1=14.0),
            ring_rate=0.07,
            ring_phase=0.4,
            t_final=20.0,
        ),
        "surge_reference='speed' ignored (u_id used); derivative='error' losing ψ̇_id or "
        "u̇_ref; k_du's algebraic loop; sinusoidal ω/phase; multisine channels; drift; τ1 "
        "limit without τ3 limit; ring_rate and ring_phase; the vessel row.",
    ),
    Case(
        "pid-uid-error-evasive-nearest",
        replace(
            TUNED,
            name="evasive-nearest",
            gains=ALL_TERMS,
            autopilot=AutopilotOptions(derivative="error"),
            invader=usvhunt.Invader(
                x=8.0,
                y=6.0,
                heading=0.3,
                velocity=EvasiveMotion(
                    strategy="nearest",
                    max_speed=0.4,
                    gains=PIDPair(
                        surge=PIDGains(kp=8.0, ki=0.5, kd=0.2),
                        heading=PIDGains(kp=0.3, ki=0.02, kd=0.1),
                    ),
                ),
            ),
            limits=Limits(tau1=11.0, tau3=1.0),
            t_final=20.0,
        ),
        "derivative='error' with u_id (u̇_id = V̇·h + r v_d); the evasive invader's flight "
        "(nearest), own PID gains and acceleration fed to the law; both limits with "
        "anti-windup.",
    ),
    Case(
        "evasive-gap-kalman",
        replace(
            B["evasive"],
            name="evasive-gap",
            hunters=B["evasive"].hunters[:4],
            limits=Limits(tau1=17.0, tau3=0.45),
            t_final=20.0,
        ),
        "the gap strategy; Kalman belief (prediction x̂ + v̂ (t − t_fix), no acceleration) "
        "with true errors recorded; limits.",
        kalman_belief=True,
    ),
    Case(
        "model-speed-sampled-compensated",
        replace(
            TUNED,
            name="model-speed",
            gains=ALL_TERMS,
            vessel=HULL,
            autopilot=AutopilotOptions(kind="model", surge_reference="speed"),
            invader=usvhunt.Invader(x=8.0, y=6.0, velocity=usvhunt.FunctionVelocity(function=_fn)),
            current=Current(
                vx=0.1, vy=-0.05, ax=0.05, ay=0.08, omega=0.4, phase=0.3, compensate=True
            ),
            disturbance=Disturbance(u=0.2, v=0.1, r=0.3, psi=0.05, form="constant", seed=3),
            limits=Limits(tau3=0.24),
            slot_assignment="optimal",
            t_final=20.0,
        ),
        "the model autopilot with |V_id| (its u̇_ref = V·V̇/|V|); the sampled invader "
        "(interpolation and its slope); a time-varying compensated current (V_id − V_c "
        "and its rate); the constant disturbance; τ3 limit alone; optimal slots.",
    ),
    Case(
        "model-uid-rotating",
        replace(
            B["rotating-ring"],
            gains=ALL_TERMS,
            invader=usvhunt.Invader(velocity=SINE),
            ring_rate=-0.12,
            t_final=20.0,
        ),
        "the model autopilot with u_id (feed-forward of u̇_id and ψ̇_id, cancellation of "
        "Coriolis and damping); a rotating ring's feed-forward −ω l e_θ.",
    ),
    Case(
        "references",
        replace(TUNED, gains=ALL_TERMS, limits=Limits(tau1=8.0, tau3=0.8)),
        "control='references': PID on the external (u_ref, ψ_ref), derivative on the "
        "measurement only, signals u_d = u_ref, v_d = 0, ψ_d = ψ_ref; limits apply.",
        control="references",
    ),
    Case(
        "forces-current",
        replace(B["current"], current=Current(vx=0.1, vy=-0.08, ax=0.1, omega=0.3)),
        "control='forces': τ = inputs, integrators frozen; a time-varying current drifts "
        "the hunters and the invader.",
        control="forces",
    ),
    Case(
        "drift-current",
        replace(B["current"], current=Current(vx=0.1, vy=-0.08, ay=0.1, omega=0.5, phase=1.0)),
        "current='drift': the law sees the invader's ground velocity, the autopilot steers "
        "V_id through the water uncompensated.",
    ),
    Case(
        "barrier",
        replace(B["crossing"], safety=Safety(radius=1.9, gamma=0.7, margin=0.2)),
        "the barrier filter: inflated radius D(1 + margin), γ, the other hunters' ground "
        "velocities, projection onto each violated half-plane in turn.",
    ),
    Case(
        "kinematic-barrier-kalman",
        replace(
            TUNED,
            hunter_model="kinematic",
            hunters=FOUR,
            invader=usvhunt.Invader(velocity=SINE),
            safety=Safety(radius=3.0, gamma=0.4),
            ring_rate=0.05,
            sensing=Sensing(kind="kalman", noise=0.1),
        ),
        "hunter_model='kinematic': ṗ = V_id (filtered), ψ̇ = 10 wrap(course − ψ), no "
        "dynamics; its signals; Kalman belief and the safety filter on ideal hunters.",
        kalman_belief=True,
    ),
    Case(
        "kinematic",
        replace(TUNED, hunter_model="kinematic", invader=usvhunt.Invader(velocity=SINE)),
        "hunter_model='kinematic' alone (the configuration of Theorem 1's test).",
    ),
    Case(
        "noisy-sensing",
        B["noisy-sensing"],
        "sensing='kalman' on dynamic hunters: the law uses the prediction, not the truth.",
        kalman_belief=True,
    ),
    Case(
        "paper-disturbed",
        B["paper-disturbed"],
        "the multisine disturbance on u̇, v̇, ṙ and ψ̇ (the paper's gains).",
    ),
    Case(
        "saturated-wide",
        replace(B["saturated"], limits=Limits(tau1=8.0, tau3=0.3)),
        "limits that clip some inputs and not others.",
    ),
    Case(
        "saturated",
        B["saturated"],
        "the built-in's limits on both inputs (mostly saturated) with the u_id PID.",
    ),
]


def compiled(case: Case, t, hs, p, inputs, est: Estimate | None):
    """The kernel's rates at one state: (dh/dt, dp/dt, signals, saturated)."""
    sc = case.scenario
    config = replace(sc.kernel_config(), control=case.control)
    a = scenario_arrays(sc)
    n = sc.n_hunters
    row = a.estimate[0].copy()
    if est is not None:
        for name, value in (
            ("t_fix", est.t_fix),
            ("x", est.x),
            ("y", est.y),
            ("vx", est.vx),
            ("vy", est.vy),
        ):
            row[ESTIMATE.index(name)] = value
    out = Rates(
        np.empty((n, 8)), np.empty(8), np.empty((n, len(SIGNALS))),
        np.empty(len(INVADER_SIGNALS)), np.empty((n, 4)),
    )  # fmt: skip
    arrays = a._replace(
        hunters=hs.copy()[None],
        invader=p.copy()[None],
        inputs=np.ascontiguousarray(inputs)[None],
        estimate=row[None],
    )
    saturated = build_kernel(config).deriv(float(t), arrays, 0, out)
    return (out.hunters, out.invader, out.signals, bool(saturated))


def random_state(rng: np.random.Generator, case: Case):
    """A state around the scenario's invader: hunters 1–10 m away, any heading and speed."""
    sc = case.scenario
    n = sc.n_hunters
    # x, y, ψ, u, v, r, z_u, z_ψ (all but x, y matter only to an evasive invader)
    p = np.concatenate(
        [
            rng.uniform(-5, 5, 2),
            rng.uniform(-math.pi, math.pi, 1),
            rng.uniform(-0.4, 0.6, 1),
            rng.uniform(-0.2, 0.2, 2),
            rng.uniform(-1, 1, 2),
        ]
    )
    dist = rng.uniform(1.0, 10.0, n)
    bearing = rng.uniform(-math.pi, math.pi, n)
    hs = np.zeros((n, 8))
    hs[:, 0] = p[0] - dist * np.cos(bearing)
    hs[:, 1] = p[1] - dist * np.sin(bearing)
    hs[:, 2] = rng.uniform(-4, 4, n)
    hs[:, 3] = rng.uniform(-0.5, 1.5, n)
    hs[:, 4] = rng.uniform(-0.5, 0.5, n)
    hs[:, 5] = rng.uniform(-1, 1, n)
    hs[:, 6:] = rng.uniform(-2, 2, (n, 2))
    # strictly inside a segment of the sampled invader's table (its slope jumps at nodes)
    h = 0.5 * sc.dt
    t = (rng.integers(0, round(min(sc.t_final, 15.0) / h)) + rng.uniform(0.45, 0.55)) * h
    if case.control == "forces":
        inputs = np.stack([rng.uniform(-5, 5, n), rng.uniform(-0.5, 0.5, n)], axis=-1)
    else:  # references: a surge speed and any heading (also beyond ±π)
        inputs = np.stack([rng.uniform(-0.5, 1.5, n), rng.uniform(-5, 5, n)], axis=-1)
    est = None
    if case.kalman_belief:
        est = Estimate(
            t_fix=t - rng.uniform(0, 0.1),
            x=p[0] + rng.normal(0, 0.3),
            y=p[1] + rng.normal(0, 0.3),
            vx=rng.normal(0.2, 0.2),
            vy=rng.normal(0.1, 0.2),
        )
    return t, hs, p, inputs, est


def assert_rates_match(case: Case, seed: int) -> None:
    rng = np.random.default_rng(seed)
    ref = ReferenceLoop(case.scenario, control=case.control)
    t, hs, p, inputs, est = random_state(rng, case)
    want = ref.rates(t, hs, p, inputs=inputs, estimate=est)
    got = compiled(case, t, hs, p, inputs, est)
    scale = 1.0 + np.abs(want[0]).max()
    assert np.allclose(got[0], want[0], rtol=1e-7, atol=1e-8 * scale), got[0] - want[0]
    assert np.allclose(got[1], want[1], rtol=1e-9, atol=1e-10), (got[1], want[1])
    sig_got, sig_want = got[2].copy(), want[2]
    # ψ_d is an angle: compare modulo 2π
    turn = [wrap_ref(a - b) for a, b in zip(sig_got[:, 4], sig_want[:, 4], strict=True)]
    sig_got[:, 4] = sig_want[:, 4] + np.array(turn)
    assert np.allclose(sig_got, sig_want, rtol=1e-7, atol=1e-8 * (1 + np.abs(sig_want).max()))
    assert got[3] == want[3]


@pytest.mark.parametrize("case", CASES, ids=[c.name for c in CASES])
@settings(max_examples=12)
@given(seed=st.integers(0, 2**32 - 1))
def test_compiled_rates_match_the_reference(case, seed):
    """Every option's rates, signals and saturation flag at random states (see CASES)."""
    assert_rates_match(case, seed)


# ----------------------------------------------------------------------------------------
# Along trajectories: the kernel's RK4 against solve_ivp on the reference.


def initial_y(sc: usvhunt.Scenario) -> np.ndarray:
    """[hunters (N, 8), invader (8)] at t = 0, from the scenario's fields."""
    hunters = [[h.x, h.y, h.psi, h.u, h.v, h.r, 0.0, 0.0] for h in sc.hunters]
    inv = sc.invader
    invader = [inv.x, inv.y, 0.0 if inv.heading is None else inv.heading, 0, 0, 0, 0, 0]
    return np.concatenate([np.ravel(hunters), invader])


def moving(sc: usvhunt.Scenario) -> usvhunt.Scenario:
    """``sc`` with hunters that start moving and turning (Hunter.u, v, r are options too)."""
    hunters = tuple(
        replace(h, u=0.4 - 0.2 * i, v=0.1 * (-1) ** i, r=0.15 * (i - 1))
        for i, h in enumerate(sc.hunters)
    )
    return replace(sc, hunters=hunters)


WIDE = Limits(tau1=1e6, tau3=1e6)


def _linear(t: float) -> tuple[float, float]:
    return 0.3 - 0.02 * t, 0.2 + 0.05 * t


#: With limits that never act (``WIDE``: the same compiled kernel): a frozen integrator
#: switches its rate discontinuously, which fixed-step RK4 integrates to O(dt) only (5e-3
#: after 1.5 s here, converging at first order), so clipping is checked by the rates above.
#: The sampled invader follows a linear function, so that its interpolated velocity has no
#: kinks (the interpolation itself is checked by the rates above). The kinematic barrier
#: switches between free and filtered velocity: kinks again, hence its looser tolerance
#: (measured 1.3e-6, against 1e-8 for the smooth cases).
TRAJECTORIES = {
    # name: (scenario, duration [s], tolerance on the final state relative to its size)
    "pid-speed-error": (replace(CASES[0].scenario, limits=WIDE), 1.5, 1e-7),
    "pid-uid-error-evasive-nearest": (replace(CASES[1].scenario, limits=WIDE), 1.5, 1e-7),
    "model-speed-sampled-compensated": (
        replace(
            CASES[3].scenario,
            limits=WIDE,
            invader=usvhunt.Invader(
                x=8.0, y=6.0, velocity=usvhunt.FunctionVelocity(function=_linear)
            ),
        ),
        1.5,
        1e-7,
    ),
    "model-uid-rotating": (CASES[4].scenario, 1.5, 1e-7),
    "barrier": (replace(B["crossing"], safety=Safety(radius=1.9, margin=0.5)), 1.5, 1e-7),
    "kinematic-barrier": (replace(CASES[9].scenario, sensing=Sensing()), 1.5, 1e-5),
    "drift-current": (CASES[7].scenario, 1.5, 1e-7),
}


@pytest.mark.parametrize("name", list(TRAJECTORIES))
def test_rk4_run_matches_solve_ivp_on_the_reference(name):
    """The whole run: rates, integrators, invader and time dependence of every option.

    solve_ivp (DOP853, rtol 1e-10) on :class:`ReferenceLoop` against the kernel's RK4 with
    dt = 0.01 s, from hunters that start moving. Catches what a single state cannot: an
    integrator fed the wrong rate, an invader state integrated wrongly (evasive), a
    time-dependent term evaluated at the wrong stage time (ring rate, current phase,
    sinusoid phase, disturbance, sampled table).
    """
    scenario, duration, tol = TRAJECTORIES[name]
    sc = moving(replace(scenario, t_final=duration, record_every=10))
    res = usvhunt.simulate(sc)
    assert res.saturated_steps == 0
    ref = ReferenceLoop(sc)
    sol = solve_ivp(
        ref.flat, (0.0, duration), initial_y(sc), method="DOP853", rtol=1e-10, atol=1e-10
    )
    assert sol.success, sol.message
    n = sc.n_hunters
    want = sol.y[: 8 * n, -1].reshape(n, 8)
    got = res.hunters[-1]
    assert np.abs(got - want).max() < tol * (1 + np.abs(want).max()), np.abs(got - want).max()
    assert np.allclose(res.invader[-1, :2], sol.y[8 * n : 8 * n + 2, -1], atol=tol)
    moved = np.abs(want - initial_y(sc)[: 8 * n].reshape(n, 8)).max()
    assert moved > 1e3 * tol  # the comparison is not between two resting states


# ----------------------------------------------------------------------------------------
# Sensing: the Kalman filter against a textbook matrix implementation.

#: The prior standard deviation of the invader's velocity at the first fix [m/s]
#: (documented in options/sensing.py).
PRIOR_SPEED_STD = 1.0


def kalman_reference(times, fixes, sigma, q):
    """Constant-velocity Kalman filter in matrix form (Bar-Shalom et al. §6.2), per axis.

    ``times`` (K,) fix times, ``fixes`` (K, 2) measured positions. Returns one
    :class:`Estimate` and the covariances (2, 2, 2) after each fix.
    """
    r = sigma**2
    h = np.array([[1.0, 0.0]])
    out = []
    for k, (t, z) in enumerate(zip(times, fixes, strict=True)):
        if k == 0:
            xs = [np.array([z[a], 0.0]) for a in range(2)]
            ps = [np.diag([r, PRIOR_SPEED_STD**2]) for _ in range(2)]
        else:
            d = t - times[k - 1]
            f = np.array([[1.0, d], [0.0, 1.0]])
            qm = q * np.array([[d**3 / 3, d**2 / 2], [d**2 / 2, d]])
            for a in range(2):
                x_pred, p_pred = f @ xs[a], f @ ps[a] @ f.T + qm
                gain = p_pred @ h.T / (h @ p_pred @ h.T + r)
                xs[a] = x_pred + (gain * (z[a] - h @ x_pred)).ravel()
                ps[a] = (np.eye(2) - gain @ h) @ p_pred
        out.append((Estimate(t, xs[0][0], xs[1][0], xs[0][1], xs[1][1]), np.stack(ps)))
    return out


@pytest.mark.parametrize("name", ["noisy-sensing", "evasive"])
def test_kalman_filter_matches_the_matrix_form(name):
    """The kernel's scalar filter equals the matrix Kalman filter on the same fixes.

    The fixes are rebuilt from the recorded invader positions at the fix steps and the
    scenario's noise draws. Catches a wrong Q (Δ³/3, Δ²/2, Δ), gain, covariance update,
    prior, fix period or a fix taken at the wrong step.
    """
    sc = replace(
        B[name],
        t_final=3.0,
        sensing=replace(B[name].sensing, period=0.2, noise=0.15, process_noise=0.05, seed=7),
    )
    out = run_batch(sc.kernel_config(), scenario_arrays(sc), dt=sc.dt, n_steps=sc.n_steps)
    every = round(sc.sensing.period / sc.dt)
    steps = np.arange(0, sc.n_steps + 1, every)
    noise = np.random.default_rng(7).standard_normal((sc.n_steps // every + 1, 2))
    fixes = out.invader[steps, 0, :2] + sc.sensing.noise * noise[: steps.size]
    est, cov = kalman_reference(steps * sc.dt, fixes, sc.sensing.noise, 0.05)[-1]
    row = dict(zip(ESTIMATE, out.final.estimate[0], strict=True))
    assert math.isclose(row["t_fix"], est.t_fix, abs_tol=1e-12)
    got = [row["x"], row["y"], row["vx"], row["vy"]]
    assert np.allclose(got, [est.x, est.y, est.vx, est.vy], rtol=1e-10, atol=1e-12)
    got_cov = [[row["pxx"], row["pxv"], row["pvv"]], [row["pyy"], row["pyv"], row["pvv_y"]]]
    want_cov = [[c[0, 0], c[0, 1], c[1, 1]] for c in cov]
    assert np.allclose(got_cov, want_cov, rtol=1e-10, atol=1e-15)


def test_kalman_sensing_run_matches_piecewise_solve_ivp():
    """A whole Kalman-sensed run: the law uses the prediction of the latest fix.

    Between fixes the hunters' belief is fixed, so the run is a sequence of continuous
    problems, solved by solve_ivp on the reference with the matrix filter's estimates.
    Catches a prediction without the v̂ (t − t_fix) term, a belief lagging one fix, or
    believed errors recorded in place of the true ones.
    """
    sc = moving(replace(B["noisy-sensing"], t_final=1.0, record_every=10))
    every = round(sc.sensing.period / sc.dt)
    fix_steps = np.arange(0, sc.n_steps + 1, every)
    times = fix_steps * sc.dt
    truth = np.array([sc.invader.x, sc.invader.y]) + np.outer(times, [0.2, 0.1])
    noise = np.random.default_rng(sc.sensing.seed).standard_normal((fix_steps.size, 2))
    estimates = kalman_reference(
        times, truth + sc.sensing.noise * noise, sc.sensing.noise, sc.sensing.process_noise
    )
    ref = ReferenceLoop(sc)
    n = sc.n_hunters
    y = initial_y(sc)
    for (est, _), t0, t1 in zip(estimates[:-1], times[:-1], times[1:], strict=True):

        def f(t, y, est=est):
            dhs, dp, _, _ = ref.rates(t, y[: 8 * n].reshape(n, 8), y[8 * n :], estimate=est)
            return np.concatenate([dhs.ravel(), dp])

        sol = solve_ivp(f, (t0, t1), y, method="DOP853", rtol=1e-10, atol=1e-10)
        assert sol.success
        y = sol.y[:, -1]
    res = usvhunt.simulate(sc)
    assert np.allclose(res.hunters[-1], y[: 8 * n].reshape(n, 8), rtol=1e-7, atol=1e-7)
    # the recorded errors are the true ones (the reference records those)
    _, _, sig, _ = ref.rates(1.0, y[: 8 * n].reshape(n, 8), y[8 * n :], estimate=estimates[-1][0])
    assert np.allclose(res.signals[-1, :, :2], sig[:, :2], atol=1e-7)


# ----------------------------------------------------------------------------------------
# Online statistics, settling and capture, recomputed from every step's record.


def _settled(res) -> np.ndarray:
    """Per recorded sample: every hunter inside the band (strict inequalities)."""
    s = res.scenario.settling
    e_l, e_a = np.abs(res.signal("e_l")), np.abs(res.signal("e_alpha"))
    return ((e_l < s.distance) & (e_a < s.bearing)).all(axis=1)


def test_settling_time_is_when_the_band_holds_to_the_end():
    """noisy-sensing (tuned) enters the band at 43.0 s but stays in it only from 91.3 s.

    The settling time is recomputed from the signals recorded at every step: the first time
    after which the criterion holds at every step to t_final, reported only if that final
    interval lasts the hold. An implementation that takes the first entry into the band
    reports 43.0 s, one that ignores the hold reports 91.3 s with a 10 s hold: both fail.
    """
    sc = replace(B["noisy-sensing"], settling=Settling(hold=0.0))
    res = usvhunt.simulate(sc, record_every=1)
    ok = _settled(res)
    first_entry = res.time[np.argmax(ok)]
    last_out = np.flatnonzero(~ok)[-1]
    stays = res.time[last_out + 1]
    assert first_entry < stays - 10.0  # the case tells the two definitions apart
    assert math.isclose(res.metrics()["settling_time_s"], stays, abs_tol=1e-9)
    assert math.isclose(res.settling_time, stays, abs_tol=1e-9)
    assert math.isclose(first_entry, 43.0, abs_tol=0.05) and math.isclose(stays, 91.3, abs_tol=0.05)
    # the hold: settled only if that final interval lasts `hold` seconds (8.7 s here)
    held = sc.t_final - stays
    for hold in (held - 0.5, held + 0.5, 10.0):
        m = usvhunt.simulate(replace(sc, settling=Settling(hold=hold))).metrics()
        want = stays if hold <= held else None
        assert m["settling_time_s"] == pytest.approx(want, abs=1e-9), hold


def test_capture_is_the_first_time_the_band_has_held_for_the_hold():
    """The kernel's capture step: the first step at which the criterion has held at every
    step for ``hold`` seconds (hold/dt + 1 consecutive step points). Catches a capture
    taken at the first entry, a hold counted in samples instead of steps, or a hold that
    does not restart when the band is left."""
    sc = replace(
        B["evasive"], t_final=120.0, settling=Settling(distance=0.15, bearing=0.04, hold=5.0)
    )
    res = usvhunt.simulate(sc, record_every=1)
    ok = _settled(res)
    hold = round(5.0 / sc.dt)
    run = np.zeros(ok.size, dtype=int)  # length of the current run of settled steps
    for s in range(ok.size):
        run[s] = (run[s - 1] + 1 if s else 1) if ok[s] else 0
    captured = np.flatnonzero(run >= hold + 1)
    assert captured.size and np.argmax(ok) < captured[0] - hold  # the band was left once
    assert res.capture_step == captured[0]
    m = res.metrics()
    assert m["captured"] is True and math.isclose(m["capture_time_s"], captured[0] * sc.dt)


def test_online_statistics_equal_the_recorded_steps():
    """min separation, peak |τ1|, |τ3|, path length and saturated steps over every step.

    Recomputed from a record of every step. Catches statistics taken at RK4 stages or
    only at samples, a peak of τ before clipping, a path length that is a straight-line
    distance, or saturated steps counted per hunter.
    """
    sc = replace(B["saturated"], t_final=20.0, limits=Limits(tau1=6.0, tau3=0.2))
    res = usvhunt.simulate(sc, record_every=1)
    xy = res.hunters[:, :, :2]
    pair = [np.hypot(*(xy[:, i] - xy[:, j]).T) for i in range(3) for j in range(i + 1, 3)]
    assert math.isclose(res.min_separation, np.min(pair), rel_tol=1e-12)
    tau1, tau3 = np.abs(res.signal("tau1")), np.abs(res.signal("tau3"))
    assert res.peak_tau1 == tau1.max() == 6.0 and res.peak_tau3 == tau3.max() == 0.2
    steps = np.linalg.norm(np.diff(xy, axis=0), axis=-1).sum()
    assert math.isclose(res.path_length, steps, rel_tol=1e-10)
    clipped = ((tau1 == 6.0) | (tau3 == 0.2)).any(axis=1)
    assert 0 < clipped.sum() < clipped.size
    assert res.saturated_steps == clipped.sum()
    frac = res.metrics()["saturated_fraction"]
    assert math.isclose(frac, clipped.sum() / clipped.size)


# ----------------------------------------------------------------------------------------
# What is recorded of the invader, and the disturbance's parameters.


@pytest.mark.parametrize(
    "invader,current,heading",
    [
        (usvhunt.Invader(heading=0.4, velocity=SINE), Current(), lambda w: np.full(len(w), 0.4)),
        (usvhunt.Invader(velocity=SINE), Current(), lambda w: np.arctan2(w[:, 1], w[:, 0])),
        (
            usvhunt.Invader(velocity=usvhunt.ConstantVelocity(vx=0.2, vy=0.1)),
            Current(vx=-0.3, vy=0.25),
            lambda w: np.arctan2(w[:, 1], w[:, 0]),
        ),
    ],
)
def test_recorded_invader_heading_and_velocity(invader, current, heading):
    """ψ_p is the fixed ``heading`` or the course *through the water*; (vx, vy) over ground.

    A current turns the ground course but not the bow. Catches a heading taken from the
    ground velocity, a fixed heading ignored, or velocities recorded through the water.
    """
    sc = replace(TUNED, invader=invader, current=current, t_final=10.0, record_every=50)
    res = usvhunt.simulate(sc)
    ref = ReferenceLoop(sc)
    water = np.array([ref.invader_water_velocity(t)[0] for t in res.time])
    ground = water + np.array([ref.current(t)[0] for t in res.time])
    assert np.allclose(res.invader[:, 3:5], ground, atol=1e-12)
    assert np.allclose([wrap_ref(a) for a in res.invader[:, 2] - heading(water)], 0, atol=1e-12)
    # and the position is the integral of the ground velocity
    dense = np.linspace(0.0, 10.0, 20001)
    vel = np.array([ref.invader_water_velocity(t)[0] + ref.current(t)[0] for t in dense])
    from scipy.integrate import trapezoid

    assert np.allclose(
        res.invader[-1, :2] - [invader.x, invader.y], trapezoid(vel, dense, axis=0), atol=1e-6
    )


def test_disturbance_parameters_follow_the_documented_draw():
    """multisine: amplitude A/M, ω uniform in [ω_min, ω_max], φ in [0, 2π); constant: ±A.

    Catches a multisine whose amplitudes are not divided by M (bound exceeded), a
    frequency band ignored, or a constant bias that varies in time."""
    d = Disturbance(
        u=0.3, v=0.2, r=0.1, psi=0.05, components=4, omega_min=0.2, omega_max=0.6, seed=11
    )
    table = d.sample(50)
    assert table.shape == (50, 4, 4, 3)
    assert np.allclose(table[..., 0], d.amplitudes()[None, :, None] / 4)
    assert (table[..., 1] >= 0.2).all() and (table[..., 1] <= 0.6).all()
    assert table[..., 1].std() > 0.05  # spread over the band, not one value
    assert (table[..., 2] >= 0).all() and (table[..., 2] < 2 * math.pi).all()
    const = replace(d, form="constant").sample(50)
    assert const.shape == (50, 4, 1, 3)
    assert np.allclose(np.abs(const[..., 0]), d.amplitudes()[None, :, None])
    assert {-1.0, 1.0} == set(np.sign(const[..., 0]).ravel())
    assert np.all(const[..., 1] == 0) and np.allclose(const[..., 2], math.pi / 2)


def test_optimal_slots_are_the_brute_force_assignment():
    """slot_assignment='optimal' gives every hunter the slot of least total travel."""
    rng = np.random.default_rng(2)
    hunters = tuple(Hunter(x=float(x), y=float(y), l_d=3.0) for x, y in rng.uniform(-9, 9, (5, 2)))
    sc = replace(TUNED, hunters=hunters, ring_phase=0.9, slot_assignment="optimal")
    angles = 0.9 + 2 * math.pi * np.arange(5) / 5
    slots = np.array([sc.invader.x, sc.invader.y]) - 3.0 * np.stack(
        [np.cos(angles), np.sin(angles)], -1
    )
    perm = brute_force_assignment(np.array([[h.x, h.y] for h in hunters]), slots)
    assert np.allclose(sc.assigned_slots(), angles[list(perm)])
    assert list(perm) != list(range(5))  # index order would not do
    assert np.allclose(scenario_arrays(sc).slots[0, :, 1], angles[list(perm)])


# ----------------------------------------------------------------------------------------
# Found by the reference (fixed): the rate of a time-varying current.


@settings(max_examples=5)
@given(seed=st.integers(0, 2**32 - 1))
def test_drift_in_a_varying_current_feeds_the_exact_rate(seed):
    """Truth sensing gives the invader's ground velocity and acceleration; the law's V̇_id
    is then exact only if the current's rate is in the acceleration too."""
    case = CASES[0]
    sc = replace(case.scenario, current=Current(vx=0.1, vy=-0.08, ax=0.3, ay=0.2, omega=0.8))
    assert_rates_match(replace(case, scenario=sc), seed)
