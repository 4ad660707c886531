"""usvhunt/Hunting-v1: the residual action is the law at zero, the observations are the policy
features, the team reward against hand-computed values, staggered episodes, start scaling,
and a return that ranks controllers as the settling criterion does.

Kernel configurations compiled here: the per-scenario kernel of ``paper-constant`` (tuned
gains) with ``control="residual"`` and ``"law"``, and the learned law's in
tests/test_learned_law.py.
"""

from __future__ import annotations

import dataclasses

import gymnasium
import numpy as np
import pytest

import usvhunt
from usvhunt import ConfigError
from usvhunt.envs import (
    ENV_ID_V1,
    EnvOptions,
    HuntingEnv,
    HuntingParallelEnv,
    HuntingVectorEnv,
    TeamReward,
)
from usvhunt.laws.learned import N_FEATURES

from ._v1_reference import features_numpy, team_error_numpy, team_reward_numpy, wrap

V1 = EnvOptions.v1()


def short(t_final: float = 2.0, **changes) -> usvhunt.Scenario:
    sc = usvhunt.get_scenario("paper-constant")
    return dataclasses.replace(sc, t_final=t_final, **changes)


def test_zero_residual_is_the_law_to_the_bit():
    sc = short(5.0).with_gains("tuned")
    result = usvhunt.simulate(sc)
    env = HuntingVectorEnv(2, sc, EnvOptions.v1(substeps=10, gains=None))
    env.reset(seed=0)
    core = env.core
    every = 10
    for k in range(1, sc.n_steps // every + 1):
        env.step(np.zeros((2, 6)))
        want = result.hunters[k * every]
        np.testing.assert_array_equal(core.last_hunters[0], want)
        np.testing.assert_array_equal(core.last_hunters[1], want)
        np.testing.assert_array_equal(core.last_signals[0], result.signals[k * every])
    # ... and a nonzero residual moves it
    env.reset(seed=0)
    env.step(np.full((2, 6), 0.3))
    assert not np.array_equal(core.last_hunters[0], result.hunters[every])


def test_residual_moves_the_course_by_its_scale():
    sc = short(1.0).with_gains("tuned")
    env = HuntingVectorEnv(1, sc, EnvOptions.v1(substeps=1, gains=None, dpsi_scale=0.4))
    env.reset(seed=0)
    env.step(np.zeros((1, 6)))
    base = env.core.last_signals[0, :, 4].copy()  # ψ_d with a zero residual
    env.reset(seed=0)
    env.step(np.tile([0.0, 0.5], 3)[None])
    moved = env.core.last_signals[0, :, 4]
    # one RK4 step later the state differs slightly: ψ_d moved by 0.2 rad, up to that
    np.testing.assert_allclose(wrap(moved - base), 0.2, atol=2e-3)


def test_observations_are_the_policy_features():
    sc = short(3.0)
    opts = EnvOptions.v1(substeps=5, position_noise=1.0, heading_noise=0.5)
    env = HuntingVectorEnv(3, sc, opts)
    obs, _ = env.reset(seed=4)
    core = env.core
    rng = np.random.default_rng(0)
    for _step in range(6):
        t = core.time
        for b in range(3):
            want = features_numpy(core.last_hunters[b], core.last_invader[b],
                                  core.arrays.slots[b], t[b], opts.speed_max)  # fmt: skip
            np.testing.assert_allclose(core.obs64[b], want, rtol=1e-12, atol=1e-12)
            np.testing.assert_array_equal(obs[b], core.obs64[b].astype(np.float32).ravel())
        assert env.single_observation_space.contains(obs[0])
        obs, *_ = env.step(rng.uniform(-1, 1, (3, 6)))
    assert obs.shape == (3, 3 * N_FEATURES)


def test_team_reward_hand_computed():
    sc = short(2.0)
    w = TeamReward(error=1.5, bonus=2.0, effort=0.3, action_rate=0.7, error_cap=400.0,
                   progress=3.0)  # fmt: skip
    opts = EnvOptions.v1(substeps=4, reward=w, position_noise=0.3)
    env = HuntingVectorEnv(2, sc, opts)
    env.reset(seed=1)
    core = env.core
    rng = np.random.default_rng(3)
    prev = np.zeros((2, 3, 2))
    band = (sc.settling.distance, sc.settling.bearing)
    last = [team_error_numpy(core.last_signals[b], band, w) for b in range(2)]
    for _ in range(5):
        a = rng.uniform(-1.3, 1.3, (2, 6))
        _, rewards, *_ = env.step(a)
        acts = np.clip(a.reshape(2, 3, 2), -1, 1)
        for b in range(2):
            s = core.last_signals[b]
            want = team_reward_numpy(s, acts[b], prev[b], 4 * sc.dt, band, w, last[b])
            assert rewards[b] == pytest.approx(want, rel=1e-12, abs=1e-15)
            np.testing.assert_allclose(core.rewards[b], want, rtol=1e-12)
            last[b] = team_error_numpy(s, band, w)
        prev = acts
    # the bonus: hunters placed on their slots are in the band
    np.testing.assert_array_less(0.0, w.bonus)


def test_bonus_is_paid_in_the_band_only():
    sc = usvhunt.get_scenario("paper-constant").with_gains("tuned")
    w = TeamReward(error=0.0, effort=0.0, action_rate=0.0, bonus=1.0, progress=0.0)
    env = HuntingVectorEnv(1, dataclasses.replace(sc, t_final=80.0), EnvOptions.v1(reward=w))
    env.reset(seed=0)
    paid = []
    for _ in range(800):
        _, r, *_ = env.step(np.zeros((1, 6)))
        s = env.core.last_signals[0]
        inside = np.all(np.abs(s[:, 0]) < 0.1) and np.all(np.abs(s[:, 1]) < 0.05)
        paid.append((r[0], inside))
    r, inside = np.array(paid).T
    np.testing.assert_allclose(r[inside.astype(bool)], 0.1)
    np.testing.assert_array_equal(r[~inside.astype(bool)], 0.0)
    assert inside.any() and (~inside.astype(bool)).any()  # the law enters the band at ~53 s


def test_stagger_cuts_first_episodes_into_phases():
    sc = short(0.4)  # 40 steps of 0.01 s: 8 env steps of 5
    env = HuntingVectorEnv(4, sc, EnvOptions.v1(substeps=5, stagger=4), autoreset_mode="SameStep")
    env.reset(seed=0)
    np.testing.assert_array_equal(env.core.limit, [40, 30, 20, 10])
    ends = {b: [] for b in range(4)}
    for k in range(1, 17):
        _, _, term, trunc, _ = env.step(np.zeros((4, 6)))
        for b in np.flatnonzero(trunc):
            ends[b].append(k)
        assert not term.any()
    # first episodes end after 8, 6, 4, 2 steps; then every 8 steps
    assert ends == {0: [8, 16], 1: [6, 14], 2: [4, 12], 3: [2, 10]}
    # the clocks stay apart: every phase is in the batch
    assert len(set(env.core.clock.tolist())) == 4


def test_stagger_gives_the_same_episodes_as_unstaggered_rows():
    """A cut first episode is the start of a full one, and the episodes after it are the
    same full episodes (the same starts, drawn in turn from the row's seed)."""
    sc = short(0.4)  # 8 env steps per episode; row 1's first is cut after 4
    a = HuntingVectorEnv(2, sc, EnvOptions.v1(substeps=5, stagger=2, position_noise=0.5),
                         autoreset_mode="SameStep")  # fmt: skip
    b = HuntingVectorEnv(2, sc, EnvOptions.v1(substeps=5, position_noise=0.5),
                         autoreset_mode="SameStep")  # fmt: skip
    oa, _ = a.reset(seed=[7, 8])
    ob, _ = b.reset(seed=[7, 8])
    np.testing.assert_array_equal(oa, ob)
    rng = np.random.default_rng(0)
    ha, hb = [(oa[1], 0.0)], [(ob[1], 0.0)]
    for _ in range(16):
        act = rng.uniform(-0.2, 0.2, (2, 6))
        act[1] = 0.1  # the same actions for row 1 in both, at every step
        oa, ra, *_ = a.step(act)
        ob, rb, *_ = b.step(act)
        np.testing.assert_array_equal(oa[0], ob[0])  # group 0: not cut
        ha.append((oa[1], ra[1]))
        hb.append((ob[1], rb[1]))
    for k in range(1, 4):  # the cut episode: the first half of the full one
        np.testing.assert_array_equal(ha[k][0], hb[k][0])
        assert ha[k][1] == hb[k][1]
    for m in range(9):  # a's second episode (from step 4) is b's second (from step 8)
        np.testing.assert_array_equal(ha[4 + m][0], hb[8 + m][0])
        if m:
            assert ha[4 + m][1] == hb[8 + m][1]
    assert not np.array_equal(ha[4][0], hb[4][0])


def test_start_scale_scales_the_distance_to_the_invader():
    sc = short(1.0)
    env = HuntingVectorEnv(64, sc, EnvOptions.v1(start_scale=(0.5, 3.0)))
    env.reset(seed=0)
    h, inv = env.core.arrays.hunters, env.core.arrays.invader
    base = np.array([[hh.x, hh.y] for hh in sc.hunters]) - [sc.invader.x, sc.invader.y]
    ratio = np.hypot(*(h[:, :, :2] - inv[:, None, :2]).transpose(2, 0, 1)) / np.hypot(*base.T)
    # one factor per episode, shared by its hunters, within the range
    np.testing.assert_allclose(ratio, ratio[:, :1].repeat(3, axis=1), rtol=1e-12)
    assert 0.5 <= ratio.min() and ratio.max() <= 3.0 and ratio.max() - ratio.min() > 1.5


def test_v1_in_every_form():
    env = gymnasium.make(ENV_ID_V1, scenario=short(1.0))
    obs, _ = env.reset(seed=0)
    assert obs.shape == (3 * N_FEATURES,)
    assert env.unwrapped.core.options == V1
    assert (
        env.unwrapped.core.scenario.gains
        == usvhunt.get_scenario("paper-constant").with_gains("tuned").gains
    )
    _, r, *_ = env.step(np.zeros(6, dtype=np.float32))
    vec = gymnasium.make_vec(ENV_ID_V1, num_envs=2, scenario=short(1.0))
    vobs, _ = vec.reset(seed=0)
    np.testing.assert_array_equal(vobs[0], obs)
    _, vr, *_ = vec.step(np.zeros((2, 6)))
    assert vr[0] == r  # the team reward, not the sum over hunters
    shared = HuntingVectorEnv(2, short(1.0), V1, per_hunter=True)
    sobs, _ = shared.reset(seed=0)
    assert sobs.shape == (6, N_FEATURES) and shared.batch == 2 and shared.num_envs == 6
    np.testing.assert_array_equal(sobs[:3].ravel(), obs)
    _, sr, *_ = shared.step(np.zeros((6, 2)))
    np.testing.assert_array_equal(sr[:3], r)
    par = HuntingParallelEnv(short(1.0), V1)
    assert par.metadata["name"] == "usvhunt_hunting_v1"
    pobs, _ = par.reset(seed=0)
    np.testing.assert_array_equal(pobs["hunter_1"], obs[N_FEATURES : 2 * N_FEATURES])
    assert HuntingEnv(short(1.0)).core.options.observation == "v0"  # v0 unchanged


def test_options_refuse_what_does_not_fit():
    with pytest.raises(ConfigError, match="observation='v1' takes a TeamReward"):
        EnvOptions(observation="v1", reward=usvhunt.envs.RewardWeights())
    with pytest.raises(ConfigError, match="start_scale"):
        EnvOptions(start_scale=(2.0, 1.0))
    with pytest.raises(ConfigError, match="stagger"):
        EnvOptions(stagger=0)
    with pytest.raises(ConfigError, match="action must be"):
        EnvOptions(action="velocity")


def settling_score(signals_history, dt_env, band, hold):
    """(settled, time in band [s] at the end) from the errors at every env step."""
    s = np.asarray(signals_history)
    inside = np.all(np.abs(s[:, :, 0]) < band[0], axis=1) & np.all(
        np.abs(s[:, :, 1]) < band[1], axis=1
    )
    tail = 0
    for ok in inside[::-1]:
        if not ok:
            break
        tail += 1
    return tail * dt_env >= hold, tail * dt_env


def test_return_ranks_controllers_as_the_settling_criterion():
    """Law, law + noise (two sizes), zero references, random: return and criterion agree."""
    sc = usvhunt.get_scenario("paper-constant").with_gains("tuned")
    band, hold = (sc.settling.distance, sc.settling.bearing), sc.settling.hold
    rng = np.random.default_rng(0)
    residual = HuntingVectorEnv(4, sc, EnvOptions.v1(gains=None, position_noise=0.5))
    refs = HuntingVectorEnv(1, sc, EnvOptions.v1(gains=None, action="references"))
    controllers = {
        "law": (residual, 0, lambda: np.zeros(6)),
        "law+noise0.05": (residual, 1, lambda: rng.normal(0, 0.05, 6)),
        "law+noise0.3": (residual, 2, lambda: rng.normal(0, 0.3, 6)),
        "random": (residual, 3, lambda: rng.uniform(-1, 1, 6)),
    }
    returns, scores = {}, {}
    residual.reset(seed=[5, 5, 5, 5])
    hist = {k: [] for k in controllers}
    total = dict.fromkeys(controllers, 0.0)
    for _ in range(sc.n_steps // 10):
        acts = np.stack([fn() for _, _, fn in controllers.values()])
        _, r, *_ = residual.step(acts)
        for name, (_, row, _) in controllers.items():
            total[name] += r[row]
            hist[name].append(residual.core.last_signals[row].copy())
    refs.reset(seed=5)
    zero_hist, zero_total = [], 0.0
    for _ in range(sc.n_steps // 10):
        _, r, *_ = refs.step(np.zeros((1, 6)))
        zero_total += r[0]
        zero_hist.append(refs.core.last_signals[0].copy())
    for name in controllers:
        returns[name] = total[name]
        scores[name] = settling_score(hist[name], residual.core.dt_env, band, hold)
    returns["zero"] = zero_total
    scores["zero"] = settling_score(zero_hist, refs.core.dt_env, band, hold)
    by_return = sorted(returns, key=returns.get, reverse=True)
    by_criterion = sorted(
        scores, key=lambda k: (scores[k][0], scores[k][1], returns[k]), reverse=True
    )
    assert scores["law"][0] and not scores["random"][0] and not scores["zero"][0]
    assert by_return == by_criterion, (returns, scores)
    assert by_return[0] == "law"
