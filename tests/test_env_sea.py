"""The sea options in the RL environments: waves, wind, obstacles, faults, limited sensing.

A vector environment (``usvhunt/Hunting-v1``'s :class:`HuntingVectorEnv`, zero residual: the
law itself) built on each option's built-in steps through a whole episode, and the option
is felt: its observations differ from those of the same environment without it (for the
faults, only from the loss on). The environments report no option metrics in their infos
(time, failure and band time only); what they hold is the kernel's statistics and estimate
rows, from which :func:`usvhunt.simulation.metrics.metrics_of_run` gives the option's
metrics, checked here against the trajectory the environment returned.

Kernel configurations compiled: the residual (v1) per-scenario kernel of ``paper-constant``
with tuned gains, and of each of ``waves``, ``wind``, ``obstacles``, ``lost-hunter`` and
``bearing-only`` (one group: one worker compiles them).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import usvhunt
from usvhunt.envs import EnvOptions, HuntingVectorEnv
from usvhunt.layout import STATS
from usvhunt.options.faults import Faults
from usvhunt.options.obstacles import Obstacles
from usvhunt.options.sensing import Sensing
from usvhunt.options.waves import Waves
from usvhunt.options.wind import Wind
from usvhunt.simulation.metrics import metrics_of_run

pytestmark = pytest.mark.xdist_group("env-sea")

#: option field → (its built-in, the option off).
SEA = {
    "waves": ("waves", Waves()),
    "wind": ("wind", Wind()),
    "obstacles": ("obstacles", Obstacles()),
    "faults": ("lost-hunter", Faults()),
    "sensing": ("bearing-only", Sensing()),
}
#: RK4 steps per environment step (a 100 s episode in 100 steps).
SUBSTEPS = 100
BATCH = 2


def _episode(sc: usvhunt.Scenario) -> tuple[HuntingVectorEnv, np.ndarray, np.ndarray]:
    """A whole episode with zero residuals: the env, observations (steps, B, ...), times."""
    env = HuntingVectorEnv(BATCH, sc, EnvOptions.v1(substeps=SUBSTEPS, gains=None))
    obs, _ = env.reset(seed=0)
    seen, times, positions = [obs], [0.0], [env.core.last_hunters[:, :, :2].copy()]
    action = np.zeros((BATCH, env.single_action_space.shape[0]))
    for _ in range(sc.n_steps // SUBSTEPS):
        obs, _, terminated, truncated, info = env.step(action)
        assert not terminated.any(), info["failure"]
        seen.append(obs)
        times.append(float(info["time"][0]))
        positions.append(env.core.last_hunters[:, :, :2].copy())
    assert truncated.all()  # the episode ran to t_final
    env.positions = np.asarray(positions)
    return env, np.asarray(seen), np.asarray(times)


def _metrics(env: HuntingVectorEnv, b: int) -> dict:
    core = env.core
    return metrics_of_run(core.scenario, core.stats[b], core.status[b], core.last_hunters[b],
                          core.last_signals[b], core.last_invader[b],
                          core.arrays.estimate[b])  # fmt: skip


@pytest.mark.parametrize("option", list(SEA))
def test_a_vector_env_on_each_sea_built_in_steps_and_feels_its_option(option):
    name, off = SEA[option]
    sc = usvhunt.get_scenario(name)
    assert getattr(sc, option) != off  # the built-in has the option on
    env, on, times = _episode(sc)
    _, without, _ = _episode(dataclasses.replace(sc, **{option: off}))
    assert np.isfinite(on).all()
    np.testing.assert_array_equal(on[:, 0], on[:, 1])  # no start noise: the rows agree
    differs = np.any(on != without, axis=(1, 2))
    if option == "faults":  # nothing changes before the hunter is lost, everything after
        lost = sc.faults.loss_time()
        assert not differs[times < lost].any()
        assert differs[times > lost + 1.0].all()
    else:
        assert differs[-10:].all(), f"{option} left the observations as without it"
    metrics = _metrics(env, 0)
    if option == "faults":
        assert metrics["fault_lost_hunter"] == sc.faults.lost
        assert metrics["reformed"] is True
        assert 0.0 < metrics["reform_time_s"] < sc.t_final - sc.faults.loss_time()
    elif option == "waves":
        assert metrics["waves_hs_m"] == sc.waves.hs
    elif option == "wind":
        assert metrics["wind_speed_m_per_s"] == sc.wind.speed


def test_the_obstacle_metrics_of_an_env_are_those_of_its_trajectory():
    sc = usvhunt.get_scenario("obstacles")
    env, _, _ = _episode(sc)
    clearance = env.core.stats[:, STATS.index("obstacle_clearance")]
    # the clearance at the environment's steps (every SUBSTEPS RK4 steps) of each hunter
    xy = env.positions.reshape(-1, 2)
    sampled = min(float(sc.obstacles.signed_distance(x, y)) for x, y in xy)
    # the kernel watches every RK4 step: at most what the samples show, and within the
    # distance a hunter sails in one environment step (|v| ≤ 2 m/s here)
    assert np.all(clearance <= sampled + 1e-12)
    assert np.all(clearance >= sampled - 2.0 * SUBSTEPS * sc.dt)
    assert 0.0 < clearance[0] < sc.obstacles.margin + 0.1  # the filter held the hunters off
    metrics = _metrics(env, 0)
    assert metrics["obstacle_clearance_m"] == clearance[0]
    assert metrics["obstacle_contacts"] == 0
    # without the option the same hunters pass nearer (the filter is what kept them clear)
    bare, _, _ = _episode(dataclasses.replace(sc, obstacles=Obstacles()))
    nearest = min(float(sc.obstacles.signed_distance(x, y)) for x, y in
                  bare.positions.reshape(-1, 2))  # fmt: skip
    assert nearest < sampled - 0.05


def test_the_bearing_only_env_follows_an_estimate_not_the_truth():
    sc = usvhunt.get_scenario("bearing-only")
    env, _, _ = _episode(sc)
    metrics = _metrics(env, 0)
    assert metrics["first_detection_s"] == 0.0  # the cue is ahead of the bows at t = 0
    assert metrics["tracked_fraction"] > 0.9
    # the track's error: well below the cue's σ (5 m), never zero (bearings are noisy)
    assert 0.01 < metrics["estimate_error_final_m"] < 1.0
    assert 0.01 < metrics["estimate_error_rms_m"] < 5.0
