"""Beyond the paper (issue 4): each option tested against a property that a bug would break."""

import dataclasses
import itertools
import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import usvhunt
from usvhunt.control.autopilot import model_track
from usvhunt.engine import KernelConfig
from usvhunt.geometry.ring import assign_slots, even_slots, random_starts, starts_clear_of
from usvhunt.hulls.paper import VesselParams, vessel_rates
from usvhunt.invaders.motion import EvasiveMotion, _flee_direction
from usvhunt.options import ENV
from usvhunt.options.current import Current
from usvhunt.options.limits import Limits, saturate
from usvhunt.options.safety import AT as SAFETY
from usvhunt.options.safety import Safety, barrier_filter
from usvhunt.options.sensing import Sensing
from usvhunt.simulation import run_batch, scenario_arrays

B = usvhunt.BUILTINS


@pytest.fixture(scope="module")
def metrics():
    """Each beyond-the-paper built-in, run once (full length)."""
    names = (
        "ring-12",
        "ring-12-assigned",
        "rotating-ring",
        "evasive",
        "noisy-sensing",
        "saturated",
        "current",
        "current-compensated",
        "crossing",
    )
    return {n: usvhunt.simulate(B[n]).metrics() for n in names}


# --- 1. any number of hunters -------------------------------------------------------


def test_even_slots_and_random_starts():
    a = even_slots(5, 0.3)
    assert np.allclose(np.diff(a), 2 * np.pi / 5) and a[0] == 0.3
    s1 = random_starts(7, np.random.default_rng(3))
    assert np.array_equal(s1, random_starts(7, np.random.default_rng(3)))
    r = np.hypot(s1[:, 0], s1[:, 1])
    assert np.all((r >= 4) & (r <= 15))


def test_starts_clear_of_an_obstacle_keep_their_clearance_and_their_seed():
    def disc(x, y):  # a disc of radius 6 m at (5, 0): most of the annulus is inside it
        return np.hypot(x - 5.0, y) - 6.0

    s1 = starts_clear_of(disc, 0.5, 4, np.random.default_rng(0), r_min=4.0, r_max=15.0)
    assert s1.shape == (4, 3) and disc(s1[:, 0], s1[:, 1]).min() > 0.5
    rng = np.random.default_rng(0)
    assert np.array_equal(s1, starts_clear_of(disc, 0.5, 4, rng, r_min=4.0, r_max=15.0))
    # the first draw of that seed is not clear: the function drew again
    assert disc(*random_starts(4, np.random.default_rng(0))[:, :2].T).min() <= 0.5
    with pytest.raises(usvhunt.ConfigError, match="no start 30 m clear of the obstacles in 5"):
        starts_clear_of(disc, 30.0, 4, np.random.default_rng(1), tries=5)


def test_ring_12_forms_an_even_ring(metrics):
    m = metrics["ring-12"]
    assert m["hunters"] == 12 and m["settling_time_s"] is not None
    assert np.allclose(m["final_spacing_rad"], 2 * np.pi / 12, atol=0.02)
    assert "path_length_m" in m


def test_fifty_hunters_run():
    sc = usvhunt.scenario.random_ring("ring-50", "", 50, 1, t_final=5.0)
    res = usvhunt.simulate(sc)
    assert res.hunters.shape[1] == 50 and np.isfinite(res.hunters).all()


# --- 2. slot assignment -------------------------------------------------------------


@given(st.integers(2, 6), st.integers(0, 10_000))
def test_assignment_is_the_brute_force_optimum(n, seed):
    rng = np.random.default_rng(seed)
    starts, slots = rng.uniform(-10, 10, (n, 2)), rng.uniform(-10, 10, (n, 2))
    perm = assign_slots(starts, slots)
    cost = np.linalg.norm(starts - slots[perm], axis=1).sum()
    best = min(
        np.linalg.norm(starts - slots[list(p)], axis=1).sum()
        for p in itertools.permutations(range(n))
    )
    assert sorted(perm) == list(range(n)) and math.isclose(cost, best, rel_tol=1e-12)


def test_assignment_shortens_travel_and_settling(metrics):
    plain, assigned = metrics["ring-12"], metrics["ring-12-assigned"]
    assert assigned["path_length_m"] < 0.95 * plain["path_length_m"]
    assert assigned["settling_time_s"] < plain["settling_time_s"]
    assert assigned["min_separation_m"] > plain["min_separation_m"]


# --- 3. rotating ring ---------------------------------------------------------------


def test_rotating_ring_follows_its_slots(metrics):
    sc = B["rotating-ring"]
    m = metrics["rotating-ring"]
    assert m["settling_time_s"] is not None and m["settling_time_s"] < 60
    res = usvhunt.simulate(dataclasses.replace(sc, record_every=100))
    # the bearing error is measured against α_id(0) + ω t: the ring really turned
    x, y = res.state("x")[-1], res.state("y")[-1]
    alpha = np.arctan2(res.invader[-1, 1] - y, res.invader[-1, 0] - x)
    turned = sc.slot_angles() + sc.ring_rate * sc.t_final
    assert np.allclose(usvhunt.geometry.wrap(alpha - turned), 0, atol=0.05)


# --- 4. evasive invader -------------------------------------------------------------


def test_flee_directions():
    p = np.array([0.0, 0, 0, 0, 0, 0, 0, 0])
    # The hunters as the kernels pass them: (8, N), one column per hunter.
    one_side = np.zeros((8, 3))
    one_side[0] = [5.0, 6.0, 5.5]
    one_side[1] = [-0.5, 0.0, 0.5]
    assert abs(usvhunt.geometry.wrap(_flee_direction(p, one_side, 0.0) - np.pi)) < 0.05
    assert abs(usvhunt.geometry.wrap(_flee_direction(p, one_side, 1.0) - np.pi)) < 0.2
    ring = np.zeros((8, 4))
    angles = np.array([0.0, 1.0, 2.0, 4.0])  # widest gap from 4 to 2π
    ring[0], ring[1] = 3 * np.cos(angles), 3 * np.sin(angles)
    want = 4.0 + (2 * np.pi - 4.0) / 2
    assert abs(usvhunt.geometry.wrap(_flee_direction(p, ring, 1.0) - want)) < 1e-12


def test_evasive_invader_is_a_speed_limited_vessel():
    sc = dataclasses.replace(B["evasive"], t_final=60.0)
    res = usvhunt.simulate(sc)
    speed = np.hypot(res.invader[:, 3], res.invader[:, 4])
    assert speed.max() < 0.3 * 1.1 and speed[-1] > 0.2
    # the hunters stay within their actuator limit: τ1 ≤ 2.436 N ⇒ u ≤ 1 m/s through the water
    assert np.abs(res.signal("tau1")).max() <= 2.436 + 1e-12
    assert res.state("u").max() < 1.0 + 1e-6


def test_capture_depends_on_the_speed_ratio(metrics):
    m = metrics["evasive"]
    assert {"captured", "capture_time_s", "capture_hold_s"} <= set(m)
    assert m["captured"] and 0 < m["capture_time_s"] < 200
    fast = dataclasses.replace(
        B["evasive"],
        invader=dataclasses.replace(
            B["evasive"].invader, velocity=EvasiveMotion(strategy="gap", max_speed=0.9)
        ),
    )
    assert usvhunt.simulate(fast).metrics()["captured"] is False


# --- 5. sensing ---------------------------------------------------------------------


def test_kalman_estimate_converges_to_a_constant_velocity():
    sc = dataclasses.replace(
        B["noisy-sensing"], t_final=30.0, sensing=Sensing(kind="kalman", noise=0.2, seed=3)
    )
    a = scenario_arrays(sc)
    out = run_batch(sc.kernel_config(), a, dt=sc.dt, n_steps=sc.n_steps, record_every=None)
    est = out.final.estimate[0]
    v_err = np.array([est[2] - 0.2, est[7] - 0.1])
    p_err = np.array([est[1] - out.final.invader[0, 0], est[6] - out.final.invader[0, 1]])
    assert np.hypot(*v_err) < 0.1 and np.hypot(*p_err) < 0.2
    # the errors are consistent with the filter's own variances (within 3σ)
    assert np.all(np.abs(v_err) < 3 * np.sqrt([est[5], est[10]]))
    assert np.all(np.abs(p_err) < 3 * np.sqrt([est[3], est[8]]))
    assert est[5] < 0.2**2  # and it did learn: the prior velocity std was 1 m/s


def test_errors_grow_with_sensing_noise(metrics):
    base = B["noisy-sensing"]
    finals = []
    for sigma in (0.0, 0.2, 1.0):
        sc = dataclasses.replace(base, sensing=Sensing(kind="kalman", noise=sigma, seed=1))
        finals.append(max(usvhunt.simulate(sc).metrics()["final_distance_error_m"]))
    assert finals[0] < finals[1] < finals[2]
    truth = usvhunt.simulate(dataclasses.replace(base, sensing=Sensing())).metrics()
    assert max(truth["final_distance_error_m"]) < finals[1]
    assert metrics["noisy-sensing"]["sensing_noise_m"] == 0.2


# --- 6. actuator limits -------------------------------------------------------------


@given(st.floats(-10, 10), st.floats(-10, 10), st.floats(-1, 1), st.floats(-1, 1))
def test_saturation_clips_and_freezes_the_pushing_integrator(t1, t3, eu, ep):
    c1, c3, zu, zp, sat = saturate(t1, t3, eu, ep, 2.0, 0.5)
    if abs(t3) <= 0.5:
        assert zp == ep
    assert abs(c1) <= 2.0 and abs(c3) <= 0.5
    assert sat == (abs(t1) > 2.0 or abs(t3) > 0.5)
    if abs(t1) > 2.0 and np.sign(eu) == np.sign(t1):
        assert zu == 0.0
    elif abs(t1) <= 2.0:
        assert zu == eu


def test_saturated_builtin(metrics):
    m = metrics["saturated"]
    assert m["peak_surge_force"] <= 2.0 + 1e-12 and m["peak_yaw_moment"] <= 0.05 + 1e-12
    assert 0.0 < m["saturated_fraction"] < 1.0
    assert m["settling_time_s"] is not None


# --- 7. ocean current ---------------------------------------------------------------


def test_an_unpowered_vessel_drifts_with_the_current():
    sc = dataclasses.replace(B["current"], t_final=10.0)
    a = scenario_arrays(sc)
    cfg = dataclasses.replace(sc.kernel_config(), control="forces")
    out = run_batch(cfg, a, dt=sc.dt, n_steps=sc.n_steps, record_every=None)
    start, end = a.hunters[0, :, :2], out.final.hunters[0, :, :2]
    assert np.allclose(end - start, [0.1 * 10, -0.08 * 10], atol=1e-12)


def test_compensated_current_equals_still_water_in_the_moving_frame():
    """A constant current with compensation is still water seen from a frame moving with it.

    Every vessel, the invader included (its prescribed velocity is through the water),
    drifts by V_c t; relative positions and all signals match the calm run.
    """
    sc = dataclasses.replace(B["current-compensated"], t_final=30.0)
    calm = dataclasses.replace(sc, current=Current())
    a, b = usvhunt.simulate(sc), usvhunt.simulate(calm)
    rel_a = a.hunters[:, :, :2] - a.invader[:, None, :2]
    rel_b = b.hunters[:, :, :2] - b.invader[:, None, :2]
    assert np.allclose(rel_a, rel_b, atol=1e-9)
    assert np.allclose(a.signals, b.signals, atol=1e-9)
    assert np.allclose(a.invader[-1, :2] - b.invader[-1, :2], [0.1 * 30, -0.08 * 30], atol=1e-9)


def test_current_degrades_the_paper_law_and_compensation_fixes_it(metrics):
    drift, fixed = metrics["current"], metrics["current-compensated"]
    assert drift["settling_time_s"] is None and max(drift["final_distance_error_m"]) > 0.5
    assert fixed["settling_time_s"] is not None and max(fixed["final_distance_error_m"]) < 0.1


# --- 8. collision avoidance ---------------------------------------------------------


def test_barrier_filter_projects_onto_the_safe_half_plane():
    env = np.zeros(len(ENV))
    env[SAFETY], env[SAFETY + 1] = 1.0, 0.5
    hs = np.zeros((2, 8))
    hs[1, 0] = 1.2  # 1.2 m apart, inside the comfort zone of D = 1
    # As the kernels pass them: states (8, N) and ground (4, N) = (vx, vy, cos ψ, sin ψ),
    # both hunters at rest heading east (only rows 0, 1 of ground may enter the bound).
    vg = np.zeros((4, 2))
    vg[2] = 1.0
    vx, vy = barrier_filter(0, hs.T, vg, 1.0, 0.3, env)  # wants to drive into hunter 1
    a = 2 * (hs[0, :2] - hs[1, :2])
    h = 1.2**2 - 1.0
    assert a @ [vx, vy] >= -0.5 * h - 1e-12  # constraint holds
    assert math.isclose(vy, 0.3)  # tangential part untouched
    far = barrier_filter(0, np.array([[0.0] * 8, [50.0] + [0.0] * 7]).T, vg, 1.0, 0.3, env)
    assert far == (1.0, 0.3)


def test_crossing_needs_the_filter(metrics):
    m = metrics["crossing"]
    assert m["min_separation_m"] >= 1.0 and m["settling_time_s"] is not None
    unsafe = dataclasses.replace(B["crossing"], safety=Safety())
    assert usvhunt.simulate(unsafe).metrics()["min_separation_m"] < 1.0


# --- 9. model-based autopilot -------------------------------------------------------


@given(*(st.floats(-2, 2) for _ in range(8)))
def test_model_autopilot_linearises_the_error_dynamics(psi, u, v, r, u_ref, du_ref, psi_ref, dpsi):
    p = VesselParams().as_array()
    gains = usvhunt.Gains().as_array()
    k_u, w, z = gains[6], gains[7], gains[8]
    tau1, tau3, e_u, e_psi = model_track(psi, u, v, r, u_ref, du_ref, psi_ref, dpsi, gains, p)
    _, _, _, du, _, dr = vessel_rates(psi, u, v, r, tau1, tau3, p)
    # ė_u = u̇_ref − u̇ = −k_u e_u ; ë_ψ = ψ̈_ref − ṙ with ψ̈_ref = 0
    assert math.isclose(du_ref - du, -k_u * e_u, rel_tol=1e-9, abs_tol=1e-9)
    assert math.isclose(-dr, -(w * w * e_psi + 2 * z * w * (dpsi - r)), rel_tol=1e-9, abs_tol=1e-9)


def test_model_autopilot_beats_pid_on_the_paper_cases():
    for name in ("paper-constant", "paper-sinusoidal", "paper-disturbed"):
        pid = usvhunt.simulate(B[name].with_gains("tuned")).metrics()
        model = usvhunt.simulate(B[name].with_autopilot("model")).metrics()
        assert model["settling_time_s"] < pid["settling_time_s"]
        assert model["peak_surge_force"] < pid["peak_surge_force"]


def test_options_are_off_by_default():
    cfg = KernelConfig()
    assert (cfg.current, cfg.limits, cfg.safety, cfg.sensing) == ("none",) * 3 + ("truth",)
    for name in ("paper-constant", "paper-sinusoidal", "paper-disturbed"):
        assert B[name].features == ()


def test_new_options_reject_bad_values():
    with pytest.raises(usvhunt.ConfigError, match="tau1"):
        Limits(tau1=0.0)
    with pytest.raises(usvhunt.ConfigError, match="radius"):
        Safety(radius=-1.0)
    with pytest.raises(usvhunt.ConfigError, match="period"):
        dataclasses.replace(B["noisy-sensing"], sensing=Sensing(kind="kalman", period=0.015))
    with pytest.raises(usvhunt.ConfigError, match="max_speed"):
        EvasiveMotion(max_speed=0.0)
    with pytest.raises(usvhunt.ConfigError, match="omega"):
        Current(omega=-1.0)
