"""The Gymnasium and PettingZoo environments: official API checks, seeding, the baseline."""

from __future__ import annotations

import dataclasses
import json
import math
import os
import subprocess
import sys

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from pettingzoo.test import parallel_api_test, parallel_seed_test

import usvhunt
from usvhunt import ConfigError
from usvhunt.envs import (
    ENV_ID,
    OBS_NAMES,
    EnvOptions,
    EpisodeError,
    HuntingCore,
    HuntingEnv,
    HuntingParallelEnv,
    PaperController,
    RewardWeights,
    _render,
)


def short(name: str = "paper-constant", t_final: float = 1.0, **changes) -> usvhunt.Scenario:
    return dataclasses.replace(usvhunt.get_scenario(name), t_final=t_final, **changes)


NOISY = EnvOptions(substeps=5, position_noise=0.5, heading_noise=0.2)


# The official checkers run with their default arguments (num_cycles, render checks).
def test_parallel_api():
    parallel_api_test(HuntingParallelEnv(short(), NOISY))


def test_parallel_seed():
    parallel_seed_test(lambda: HuntingParallelEnv(short(), NOISY))


@pytest.fixture
def headless(monkeypatch):
    """Make ``render_mode="human"`` find no interactive backend, whatever this machine has.

    (The real headless process is checked in a subprocess below; in this process a test
    must neither open a window on a desktop nor depend on which backend pyplot resolved.)
    """
    monkeypatch.setattr(_render, "interactive_backend", lambda: None)


@pytest.mark.parametrize("action", ["references", "forces"])
def test_gymnasium_check_env(action, headless):
    env = gymnasium.make(
        ENV_ID, scenario=short(), options=dataclasses.replace(NOISY, action=action)
    )
    # check_env also makes a render_mode="human" copy and renders it: headless, that warns
    # once (expected, hence pytest.warns; any other warning still fails the test).
    with pytest.warns(UserWarning, match="render_mode='human' shows nothing") as caught:
        check_env(env.unwrapped)
    assert len(caught) == 1, [str(w.message) for w in caught]


HEADLESS_CHECK = """
import json, warnings
import gymnasium as gym
from gymnasium.utils.env_checker import check_env
import usvhunt.envs
with warnings.catch_warnings(record=True) as caught:
    warnings.simplefilter("always")
    check_env(gym.make("usvhunt/Hunting-v0").unwrapped)
    env = gym.make("usvhunt/Hunting-v0", render_mode="human").unwrapped
    env.reset(seed=0)
    for _ in range(3):
        env.step(env.action_space.sample())
    env.close()
import matplotlib
print(json.dumps([[w.category.__name__, str(w.message)] for w in caught]))
print(matplotlib.get_backend())
"""


@pytest.mark.slow
def test_check_env_defaults_in_a_headless_process():
    # The exact call, in a process with no display and no MPLBACKEND: no exception;
    # each human-mode env warns once (check_env's own copy, then ours over four renders).
    env = {
        k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY", "MPLBACKEND")
    }
    proc = subprocess.run(
        [sys.executable, "-c", HEADLESS_CHECK], capture_output=True, text=True, env=env,
        timeout=300,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.strip().splitlines()
    caught = json.loads(lines[-2])
    # Gymnasium tells a user of v0 that v1 exists, each time the id is made
    told = [m for c, m in caught if c == "DeprecationWarning"]
    assert told and all("Hunting-v0 is out of date" in m and "`v1`" in m for m in told)
    rendering = [(c, m) for c, m in caught if c != "DeprecationWarning"]
    assert [c for c, _ in rendering] == ["UserWarning", "UserWarning"], caught
    assert all("render_mode='human' shows nothing" in m and "'agg'" in m for _, m in rendering)
    assert lines[-1].lower() == "agg"


def test_registered_and_make():
    env = gymnasium.make(ENV_ID, scenario=short(t_final=0.5), options=EnvOptions(substeps=10))
    obs, info = env.reset(seed=1)
    assert obs.shape == (3 * len(OBS_NAMES),) and obs.dtype == np.float32
    done, steps = False, 0
    while not done:
        obs, _, terminated, truncated, info = env.step(env.action_space.sample())
        done = terminated or truncated
        steps += 1
    assert steps == 5 and truncated and not terminated
    assert info["time"] == pytest.approx(0.5)
    env.close()


def test_reset_is_reproducible_and_seed_matters():
    env = HuntingParallelEnv(short(), NOISY)
    a, _ = env.reset(seed=7)
    b, _ = env.reset(seed=7)
    c, _ = env.reset(seed=8)
    for agent in env.possible_agents:
        np.testing.assert_array_equal(a[agent], b[agent])
    assert not all(np.array_equal(a[g], c[g]) for g in env.possible_agents)
    # Without noise, any seed gives the scenario's exact start.
    quiet = HuntingParallelEnv(short(), EnvOptions(substeps=5))
    d, _ = quiet.reset(seed=1)
    e, _ = quiet.reset(seed=2)
    np.testing.assert_array_equal(d["hunter_0"], e["hunter_0"])


CACHE_HINT = (
    "max gap {:.3g} m. A gap of metres that disappears with a fresh NUMBA_CACHE_DIR means the "
    "numba disk cache served one control variant's code for another (kernels of different "
    "KernelConfigs compiled in different processes share LLVM symbol names)"
)


def run_baseline(scenario, options):
    env = HuntingParallelEnv(scenario, options)
    policy = PaperController.from_env(env)
    obs, _ = env.reset(seed=0)
    positions = [env.core.hunters[:, :2].copy()]
    signals = [env.core.signals.copy()]
    while env.agents:
        obs, *_ = env.step(policy(obs))
        positions.append(env.core.hunters[:, :2].copy())
        signals.append(env.core.signals.copy())
    return np.array(positions), np.array(signals)


# Measured (paper-constant, paper gains): the largest hunter-position difference from
# `usvhunt.simulate` is 1.70 mm with substeps=1 (over 20 s and over the full 100 s; it
# peaks at t ≈ 10.6 s, during the turn-in) and 17.0 mm with substeps=10. The cause: the
# baseline computes the hunting law once per env step and the kernel holds u_ref and ψ_ref
# over that step, whereas `simulate` re-evaluates the law at every RK4 stage — a
# zero-order hold, so the gap grows linearly with the env step. Float32 observations add
# ~1e-9 m. The tolerances leave about 2x headroom over the measurements.
@pytest.mark.parametrize(("substeps", "tol_m"), [(1, 4e-3), (10, 4e-2)])
def test_baseline_reproduces_simulate(substeps, tol_m):
    sc = short(t_final=20.0)
    ref = usvhunt.simulate(sc, record_every=substeps)
    positions, signals = run_baseline(sc, EnvOptions(substeps=substeps))
    assert positions.shape == ref.hunters[..., :2].shape
    gap = np.hypot(*(positions - ref.hunters[..., :2]).transpose(2, 0, 1))
    assert gap.max() < tol_m, CACHE_HINT.format(gap.max())
    assert gap.max() > 0  # a held reference is not the law itself: not bit-identical
    np.testing.assert_allclose(signals[..., 0], ref.signal("e_l"), atol=tol_m)
    # The hunters really moved (several metres), so the agreement is not trivial.
    assert np.hypot(*(ref.hunters[-1, :, :2] - ref.hunters[0, :, :2]).T).min() > 1.0


def test_baseline_in_force_mode():
    # Forces held over the step and the PID integrators advanced by Euler in the policy:
    # measured 4.3 mm over 100 s with substeps=1 (paper gains); 1.4 mm over these 20 s.
    sc = short(t_final=20.0)
    ref = usvhunt.simulate(sc)
    positions, _ = run_baseline(sc, EnvOptions(substeps=1, action="forces"))
    gap = np.hypot(*(positions - ref.hunters[..., :2]).transpose(2, 0, 1))
    assert gap.max() < 1e-2, CACHE_HINT.format(gap.max())


def test_observation_layout_by_hand():
    sc = usvhunt.Scenario(
        t_final=0.1,
        hunters=(
            usvhunt.Hunter(x=0.0, y=0.0, psi=0.0, u=0.5, l_d=3.0),
            usvhunt.Hunter(x=6.0, y=0.0, psi=math.pi / 2, l_d=3.0),
        ),
        invader=usvhunt.Invader(x=3.0, y=4.0, velocity=usvhunt.ConstantVelocity(vx=1.0)),
    )
    core = HuntingCore(sc, EnvOptions(substeps=1))
    core.reset(np.random.default_rng(0))
    obs = core.observations(np.float64)
    named = dict(zip(OBS_NAMES, obs[0], strict=True))
    assert named["invader_range"] == pytest.approx(5.0)
    assert named["invader_bearing"] == pytest.approx(math.atan2(4.0, 3.0))
    assert named["invader_rel_u"] == pytest.approx(0.5)  # 1.0 - 0.5 along the bow
    assert named["invader_rel_v"] == pytest.approx(0.0)
    assert named["u"] == pytest.approx(0.5)
    assert named["e_l"] == pytest.approx(2.0)
    # Hunter 1 (heading north) sees the invader at (−3, 4) → body (4, 3), bearing atan2(3, 4).
    assert obs[1, 1] == pytest.approx(math.atan2(3.0, 4.0))
    # With two hunters both ring neighbours are the other one: 6 m away.
    assert obs[0, 4] == pytest.approx(6.0) and obs[0, 8] == pytest.approx(6.0)
    assert obs[0, 5] == pytest.approx(0.0)  # hunter 1 is dead ahead of hunter 0
    # Hunter 1 faces north; hunter 0 lies west of it, i.e. on its port side: +π/2.
    assert obs[1, 5] == pytest.approx(math.pi / 2)
    assert core.observations().dtype == np.float32


def test_reward_follows_documented_formula():
    weights = RewardWeights(distance=2.0, bearing=3.0, effort=0.5)
    opts = EnvOptions(substeps=4, reward=weights)
    core = HuntingCore(short(), opts)
    core.reset(np.random.default_rng(0))
    r = core.step(np.full((3, 2), 0.3))
    s = core.signals
    effort = (s[:, 5] / opts.tau1_max) ** 2 + (s[:, 6] / opts.tau3_max) ** 2
    expected = -4 * 0.01 * (2.0 * s[:, 0] ** 2 + 3.0 * s[:, 1] ** 2 + 0.5 * effort)
    np.testing.assert_allclose(r, expected)
    assert np.all(r < 0)


def test_reward_of_a_truncating_partial_step_uses_its_own_duration():
    """t_final = 0.1 s at dt = 0.01 s is 10 RK4 steps; with 4 per env step the last env
    step is 2 RK4 steps long (0.02 s), truncates the episode, and its reward is −0.02 s ·
    (the cost rate at its end), not −0.04 s · it."""
    weights = RewardWeights(distance=2.0, bearing=3.0, effort=0.5)
    opts = EnvOptions(substeps=4, reward=weights)
    core = HuntingCore(short(t_final=0.1), opts)
    core.reset(np.random.default_rng(0))
    steps = 0
    for n in (4, 4, 2):  # RK4 steps in each env step
        r = core.step(np.full((3, 2), 0.3))
        steps += n
        assert core.step_count == steps
        s = core.signals
        effort = (s[:, 5] / opts.tau1_max) ** 2 + (s[:, 6] / opts.tau3_max) ** 2
        rate = 2.0 * s[:, 0] ** 2 + 3.0 * s[:, 1] ** 2 + 0.5 * effort
        np.testing.assert_allclose(r, -n * 0.01 * rate)
    assert core.done_steps and not core.failed
    assert core.time == pytest.approx(0.1)


def test_action_scaling_reaches_the_kernel():
    core = HuntingCore(short(), EnvOptions(action="forces", tau1_max=7.0, tau3_max=0.2))
    core.reset(np.random.default_rng(0))
    core.step(np.array([[1.0, -1.0], [0.5, 0.0], [2.0, -3.0]]))  # the last row is clipped
    np.testing.assert_allclose(core.signals[:, 5], [7.0, 3.5, 7.0])
    np.testing.assert_allclose(core.signals[:, 6], [-0.2, 0.0, -0.2])
    ref = HuntingCore(short(), EnvOptions(action="references", speed_max=1.5))
    ref.reset(np.random.default_rng(0))
    psi0 = ref.hunters[:, 2].copy()
    ref.set_actions(np.array([[1.0, 0.5], [0.0, -1.0], [-1.0, 0.0]]))
    np.testing.assert_allclose(ref.arrays.inputs[0, :, 0], [1.5, 0.0, -1.5])
    turn = np.array([math.pi / 2, -math.pi, 0.0])
    np.testing.assert_allclose(ref.arrays.inputs[0, :, 1], psi0 + turn)


def test_rgb_render(tmp_path):
    from PIL import Image

    env = HuntingParallelEnv(short(t_final=2.0), EnvOptions(substeps=10), render_mode="rgb_array")
    policy = PaperController.from_env(env)
    obs, _ = env.reset(seed=0)
    while env.agents:
        obs, *_ = env.step(policy(obs))
    frame = env.render()
    assert frame.shape == (480, 480, 3) and frame.dtype == np.uint8
    assert len(np.unique(frame.reshape(-1, 3), axis=0)) > 10  # not a blank image
    Image.fromarray(frame).save(tmp_path / "env_frame.png")
    gym_env = HuntingEnv(short(), render_mode="rgb_array")
    gym_env.reset(seed=0)
    assert gym_env.render().shape == (480, 480, 3)
    assert HuntingEnv(short()).render() is None


@pytest.mark.parametrize(
    ("make", "field"),
    [
        (lambda: EnvOptions(substeps=0), "substeps"),
        (lambda: EnvOptions(action="thrust"), "action"),
        (lambda: EnvOptions(tau1_max=-1.0), "tau1_max"),
        (lambda: EnvOptions(position_noise=math.nan), "position_noise"),
        (lambda: RewardWeights(effort=-1.0), "reward.effort"),
        (lambda: HuntingParallelEnv(short(), render_mode="video"), "render_mode"),
        (lambda: HuntingParallelEnv(short(hunter_model="kinematic")), "hunter_model"),
        (lambda: HuntingParallelEnv(short()).action_space("hunter_9"), "agent"),
        (lambda: HuntingParallelEnv("no-such-scenario"), "no-such-scenario"),
    ],
)
def test_bad_input_names_the_field(make, field):
    with pytest.raises(ConfigError, match=field):
        make()


def test_bad_actions():
    env = HuntingParallelEnv(short(), EnvOptions(substeps=5))
    env.reset(seed=0)
    with pytest.raises(ConfigError, match="hunter_0"):
        env.step({"hunter_0": np.zeros(3)})
    with pytest.raises(ConfigError, match="finite"):
        env.step({"hunter_0": np.array([np.nan, 0.0])})
    genv = HuntingEnv(short())
    genv.reset(seed=0)
    with pytest.raises(ConfigError, match="action must have shape"):
        genv.step(np.zeros(2))


def test_human_mode_without_a_display_warns_once_and_degrades(headless):
    env = HuntingParallelEnv(short(), EnvOptions(substeps=5), render_mode="human")
    with pytest.warns(UserWarning, match="render_mode='human' shows nothing") as caught:
        obs, _ = env.reset(seed=0)
    assert len(caught) == 1
    policy = PaperController.from_env(env)
    steps = 0
    while env.agents:  # filterwarnings=error: a second warning would fail here
        obs, *_ = env.step(policy(obs))
        steps += 1
    assert steps == 20 and env.render() is None
    env.close()


def test_human_mode_falls_back_when_the_gui_fails(monkeypatch):
    # An interactive backend named but unusable (e.g. TkAgg without a display): warn, go on.
    import matplotlib.pyplot as plt

    monkeypatch.setattr(_render, "interactive_backend", lambda: "tkagg")
    monkeypatch.setattr(
        plt, "subplots", lambda *a, **k: (_ for _ in ()).throw(ImportError("no tk"))
    )
    env = HuntingEnv(short(), EnvOptions(substeps=5), render_mode="human")
    with pytest.warns(UserWarning, match=r"could not be opened \(ImportError: no tk\)"):
        env.reset(seed=0)
    env.step(env.action_space.sample())  # no second warning
    env.close()


@pytest.mark.parametrize("make", [HuntingParallelEnv, HuntingEnv])
def test_step_and_render_before_reset(make):
    env = make(short(), EnvOptions(substeps=5), render_mode="rgb_array")
    action = (
        {a: np.zeros(2, np.float32) for a in env.possible_agents}
        if isinstance(env, HuntingParallelEnv)
        else np.zeros(6, np.float32)
    )
    with pytest.raises(gymnasium.error.ResetNeeded, match=r"call reset\(\) before step"):
        env.step(action)
    with pytest.raises(EpisodeError, match=r"call reset\(\) before render"):
        env.render()
    assert issubclass(EpisodeError, usvhunt.UsvhuntError)


@pytest.mark.parametrize("make", [HuntingParallelEnv, HuntingEnv])
def test_step_after_the_episode_ended(make):
    env = make(short(t_final=0.5), EnvOptions(substeps=10))
    parallel = isinstance(env, HuntingParallelEnv)
    zeros = {a: np.zeros(2) for a in env.possible_agents} if parallel else np.zeros(6)
    env.reset(seed=0)
    for _ in range(5):
        *_, truncated, _ = env.step(zeros)
    assert (all(truncated.values()) if parallel else truncated) and env.core.done_steps
    with pytest.raises(EpisodeError, match=r"truncated at t_final = 0.5 s; call reset\(\)"):
        env.step(zeros)
    env.reset(seed=0)  # and a reset starts again
    env.step(zeros)
    # Termination: the kernel's status reports a failure (as after a runaway state).
    env.core.status[0, 0] = usvhunt.engine.DIVERGED
    with pytest.raises(EpisodeError, match=r"terminated at t = 0.1 s .*call reset\(\)"):
        env.step(zeros)
