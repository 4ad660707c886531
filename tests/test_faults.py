"""Faults (usvhunt.options.faults): a lost hunter, a degraded actuator, a sensing dropout.

Each test checks a property that ignoring the fault, or shifting its definition, breaks:
the survivors' ring is the closed-form reassigned one, the slot-free law spaces the hunters
left and not the lost one, the degraded inputs are the scaled and bounded ones, the hunters
circle the held estimate in a dropout and the true invader when it coasts.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

import usvhunt
from usvhunt.engine import LANES, build_kernel
from usvhunt.errors import ConfigError
from usvhunt.layout import SIGNALS
from usvhunt.options import ENV
from usvhunt.options.faults import AT, Faults
from usvhunt.options.sensing import Sensing
from usvhunt.parts import Choice
from usvhunt.scenario import Hunter, load_scenario, scenario_to_toml
from usvhunt.simulation import run_batch
from usvhunt.simulation.metrics import run_metrics

from .test_lanes import ALL_SCALAR_PARTS, assert_same, random_batch

B = usvhunt.BUILTINS
LOST = B["lost-hunter"]
TAU1, TAU3 = SIGNALS.index("tau1"), SIGNALS.index("tau3")
E_L, E_A = SIGNALS.index("e_l"), SIGNALS.index("e_alpha")


def polar_angles(result, k=-1):
    """Each hunter's polar angle [rad] seen from the invader at record k."""
    h, p = result.hunters[k], result.invader[k]
    return np.arctan2(h[:, 1] - p[1], h[:, 0] - p[0])


def wrap(a):
    return (np.asarray(a) + math.pi) % (2.0 * math.pi) - math.pi


def test_faults_are_off_by_default():
    assert not Faults().active
    assert B["paper-constant"].kernel_config().faults == "none"
    assert LOST.kernel_config().faults == "faulty" and "faults" in LOST.features
    row = LOST.env_row()
    assert row[ENV.index("fault_lost")] == 1.0 and row[ENV.index("fault_lost_time")] == 80.0
    assert ENV.index("fault_lost") == AT


def test_kinematic_paper_law_takes_the_reassigned_slots():
    """Ideal hunters converge onto their slots exactly, so the final ring is the slot set:
    after hunter 1 of 4 is lost, the three left sit at α_k + (N δ − π)/(N − 1) (bearing
    from the hunter to the invader, so the polar angle seen from the invader is α + π)."""
    sc = replace(LOST, hunter_model="kinematic", faults=Faults(lost=1, lost_time=20.0),
                 t_final=150.0)  # fmt: skip
    res = usvhunt.simulate(sc)
    slots = sc.slot_rows()[:, 1]
    n, k = sc.n_hunters, 1
    d = (slots - slots[k]) % (2.0 * math.pi)
    expected = slots[k] + (n * d - math.pi) / (n - 1) + math.pi  # polar angle = α + π
    left = [i for i in range(n) if i != k]
    got = polar_angles(res)[left]
    assert np.abs(wrap(got - expected[left])).max() < 1e-4
    gaps = np.sort(got % (2.0 * math.pi))
    assert np.diff(np.append(gaps, gaps[0] + 2.0 * math.pi)) == pytest.approx(
        [2.0 * math.pi / 3.0] * 3, abs=1e-4
    )
    # The lost hunter stopped where it was at 20 s, and counts for no error after it.
    t = res.time
    after = t >= 20.0 + sc.dt
    assert np.ptp(res.hunters[after, k, 0]) < 1e-12 and np.ptp(res.hunters[after, k, 1]) < 1e-12
    assert not res.signals[after, k, E_L].any() and not res.signals[after, k, E_A].any()
    assert np.abs(res.signals[t < 20.0, k, E_L]).max() > 0.0
    m = res.metrics()
    assert m["reformed"] and m["reform_time_s"] == pytest.approx(m["settling_time_s"] - 20.0)


def test_a_slot_free_law_spaces_the_hunters_left_not_the_lost_one():
    """The standoff law spaces hunters by their angular gaps: with the lost hunter out of
    the team the three left end 120° apart; were it still counted, four gaps would be held
    at 90° (the lost hull stays in the water, left behind by the invader)."""
    sc = replace(LOST, law=Choice("law", "standoff"), hunter_model="kinematic",
                 faults=Faults(lost=1, lost_time=20.0), t_final=120.0)  # fmt: skip
    res = usvhunt.simulate(sc)
    left = np.sort(np.delete(polar_angles(res), 1) % (2.0 * math.pi))
    gaps = np.diff(np.append(left, left[0] + 2.0 * math.pi))
    assert gaps == pytest.approx([2.0 * math.pi / 3.0] * 3, abs=1e-2)
    assert res.metrics()["reformed"]


def test_the_lost_builtin_re_forms_and_its_metrics_say_when():
    res = usvhunt.simulate(LOST)
    m = run_metrics(res)
    base = run_metrics(usvhunt.simulate(replace(LOST, faults=Faults())))
    assert base["settling_time_s"] < 80.0  # the ring of four had formed before the loss
    assert m["fault_lost_hunter"] == 1 and m["fault_lost_time_s"] == 80.0
    assert m["reformed"] is True
    assert m["reform_time_s"] == pytest.approx(m["settling_time_s"] - 80.0)
    assert 0.0 < m["reform_time_s"] < 60.0
    # Dynamic hunter: its inputs are cut at the loss and it coasts to rest.
    t = res.time
    after = t >= 80.0
    assert not res.signals[after, 1, TAU1].any() and not res.signals[after, 1, TAU3].any()
    assert np.abs(res.signals[(t > 70.0) & (t < 80.0), 1, TAU1]).max() > 0.0
    u = res.hunters[:, 1, 3]
    assert abs(u[-1]) < 0.05 * abs(u[np.searchsorted(t, 80.0)])
    # Cut short after the loss, the ring has not re-formed: reformed False, no time.
    short = run_metrics(usvhunt.simulate(replace(LOST, t_final=85.0)))
    assert short["reformed"] is False and short["reform_time_s"] is None


def test_a_random_loss_time_is_seeded_and_used():
    f = Faults(lost=0, lost_window=(10.0, 30.0), seed=3)
    t_lost = f.loss_time()
    assert 10.0 <= t_lost <= 30.0
    assert Faults(lost=0, lost_window=(10.0, 30.0), seed=3).loss_time() == t_lost
    assert Faults(lost=0, lost_window=(10.0, 30.0), seed=4).loss_time() != t_lost
    sc = replace(LOST, faults=f, t_final=40.0)
    res = usvhunt.simulate(sc)
    tau = res.signals[:, 0, TAU1]
    first_cut = res.time[np.flatnonzero(tau == 0.0)[0]]
    assert first_cut == pytest.approx(math.ceil(t_lost / sc.dt) * sc.dt, abs=1e-9)
    assert res.metrics()["fault_lost_time_s"] == t_lost


def test_a_degraded_actuator_is_scaled_and_bounded_and_the_others_are_not():
    sc = replace(B["paper-constant"].with_gains("tuned"), t_final=0.5)
    healthy = usvhunt.simulate(sc).signals[0]
    faulty = replace(sc, faults=Faults(degraded=2, thrust_scale=0.6, yaw_limit=0.01))
    s = usvhunt.simulate(faulty).signals[0]
    assert abs(healthy[2, TAU3]) > 0.01  # the bound binds at t = 0
    assert s[2, TAU1] == 0.6 * healthy[2, TAU1]
    assert s[2, TAU3] == math.copysign(0.01, healthy[2, TAU3])
    assert np.array_equal(s[:2], healthy[:2])
    # Over a run the bound holds at every step, and the degraded hunter lags.
    long = replace(faulty, t_final=60.0)
    res = usvhunt.simulate(long)
    assert np.abs(res.signals[:, 2, TAU3]).max() <= 0.01
    assert np.abs(res.signals[:, :2, TAU3]).max() > 0.01


@pytest.mark.parametrize("sensing", ["truth", "kalman"])
def test_in_a_dropout_the_hunters_circle_the_held_estimate_or_the_coasted_one(sensing):
    """Ideal hunters around an invader at constant velocity, blind on [10, 40) s: held,
    the ring's centre stays where the invader was at 10 s (it moved 6.7 m since); coasted,
    it follows the invader. With the Kalman filter this also shows that no fix is taken in
    the dropout (a fix would move the held estimate on)."""
    base = replace(B["paper-constant"].with_gains("tuned"), hunter_model="kinematic",
                   t_final=40.0)  # fmt: skip
    if sensing == "kalman":
        base = replace(base, sensing=Sensing(kind="kalman", period=0.1, noise=0.01, seed=1))
    centre = {}
    for mode in ("hold", "coast"):
        res = usvhunt.simulate(replace(base, faults=Faults(dropout=(10.0, 40.0),
                                                           dropout_mode=mode)))  # fmt: skip
        centre[mode] = res.hunters[-1, :, :2].mean(axis=0)
        at_10 = res.invader[np.searchsorted(res.time, 10.0), :2]
        end = res.invader[-1, :2]
    assert np.linalg.norm(centre["hold"] - at_10) < 0.1
    # Coasting carries the estimate's velocity error for 30 s: the filter's (its velocity
    # estimate after 10 s of fixes is off by ~0.02 m/s) drifts by ~0.7 m.
    assert np.linalg.norm(centre["coast"] - end) < (0.1 if sensing == "truth" else 1.0)
    assert np.linalg.norm(end - at_10) > 6.0


def test_both_kernel_layouts_give_the_same_bits_with_per_lane_loss_times():
    """Every fault on, on the composition of every part that does not vectorise, with a
    loss time that differs per scenario of the block."""
    config, arrays, dt = random_batch("evasive", LANES + 5, seed=11, **ALL_SCALAR_PARTS)
    assert config.faults == "faulty"
    rng = np.random.default_rng(0)
    arrays.env[:, AT + 1] = rng.uniform(0.5, 2.5, arrays.batch)  # the loss time per lane
    kw = {"dt": dt, "n_steps": 300, "record_every": 7, "tol": (0.1, 0.05, 1.0)}
    row = run_batch(config, arrays, lanes=False, **kw)
    lanes = run_batch(config, arrays, lanes=True, **kw)
    assert_same(row, lanes)
    assert np.isfinite(lanes.final.hunters).all()
    kernel = build_kernel(config)
    assert kernel.run_lanes_serial is not None


def test_faults_read_back_from_toml(tmp_path):
    sc = replace(LOST, faults=Faults(lost=2, lost_window=(5.0, 9.0), seed=7, degraded=0,
                                     thrust_scale=0.5, yaw_limit=0.2, dropout=(1.0, 2.0),
                                     dropout_mode="coast"))  # fmt: skip
    path = tmp_path / "f.toml"
    path.write_text(scenario_to_toml(sc), encoding="utf-8")
    assert load_scenario(path) == sc


@pytest.mark.parametrize(
    ("changes", "match"),
    [
        ({"lost": 4, "lost_time": 1.0}, "faults.lost = 4: there are 4 hunters"),
        ({"lost": 1}, "give either lost_time or lost_window"),
        ({"lost": 1, "lost_time": 1.0, "lost_window": (0.0, 2.0)}, "give either"),
        ({"lost_time": 1.0}, "without faults.lost"),
        ({"degraded": 0, "thrust_scale": 1.5}, "thrust_scale must be in"),
        ({"thrust_scale": 0.5}, "without faults.degraded"),
        ({"degraded": 0, "yaw_limit": -1.0}, "yaw_limit"),
        ({"dropout": (5.0, 2.0)}, "the end is before the start"),
        ({"dropout": (1.0, 2.0), "dropout_mode": "freeze"}, "dropout_mode"),
    ],
)
def test_bad_faults_are_refused_by_name(changes, match):
    with pytest.raises(ConfigError, match=match):
        replace(LOST, faults=Faults(**changes))


def test_a_loss_needs_an_even_ring():
    uneven = replace(
        LOST,
        faults=Faults(),
        hunters=tuple(replace(h, alpha_d=0.3 * i) for i, h in enumerate(LOST.hunters)),
    )
    with pytest.raises(ConfigError, match="even ring"):
        replace(uneven, faults=Faults(lost=0, lost_time=1.0))
    one = replace(LOST, faults=Faults(), hunters=(Hunter(x=1.0, y=1.0),))
    with pytest.raises(ConfigError, match="no one left"):
        replace(one, faults=Faults(lost=0, lost_time=1.0))
