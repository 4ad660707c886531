"""PPO (Stable-Baselines3) on the shared batched environment: a few hundred steps, save, reload.

Skipped unless Stable-Baselines3 (and PyTorch) are installed; the project's CI does not
install them. Run with an environment that has them::

    pip install torch==2.13.0 stable-baselines3 && python -m pytest tests/test_ppo.py -q

Kernel configuration compiled: the per-scenario kernel with ``control="references"`` (as
tests/test_envs.py), B = 2 scenarios.
"""

from __future__ import annotations

import csv
import importlib.util
import math
from pathlib import Path

import numpy as np
import pytest

sb3 = pytest.importorskip("stable_baselines3")

from usvhunt.envs import EnvOptions, HuntingSharedVectorEnv  # noqa: E402
from usvhunt.envs.sb3 import SB3VecEnv  # noqa: E402

OPTIONS = EnvOptions(action="references", substeps=10, position_noise=1.0, heading_noise=math.pi)


def _venv(batch: int = 2) -> SB3VecEnv:
    return SB3VecEnv(
        HuntingSharedVectorEnv(batch, "paper-constant", OPTIONS, autoreset_mode="SameStep")
    )


def test_ppo_learns_saves_and_reloads_the_same_policy(tmp_path):
    venv = _venv()
    model = sb3.PPO(
        "MlpPolicy", venv, n_steps=64, batch_size=128, n_epochs=2, seed=3, device="cpu",
        policy_kwargs=dict(net_arch=[16, 16]),
    )  # fmt: skip
    before = {k: v.clone() for k, v in model.policy.state_dict().items()}
    model.learn(2 * 64 * venv.num_envs)  # two rollouts of 64 steps x 6 hunter rows
    assert model.num_timesteps == 2 * 64 * 6
    changed = [k for k, v in model.policy.state_dict().items() if not (v == before[k]).all()]
    assert any("action_net" in k for k in changed)  # the updates reached the policy head

    model.save(tmp_path / "policy.zip")
    loaded = sb3.PPO.load(tmp_path / "policy.zip", device="cpu")
    venv.seed(11)
    obs = venv.reset()
    assert obs.shape == (6, 17)
    for _ in range(5):  # observations met along a trajectory, not only the starts
        a, _ = model.predict(obs, deterministic=True)
        b, _ = loaded.predict(obs, deterministic=True)
        np.testing.assert_array_equal(a, b)
        assert a.shape == (6, 2) and np.all(np.abs(a) <= 1.0)
        obs, _, _, _ = venv.step(a)
    # A freshly initialised network (another seed) acts differently on the same rows.
    other = sb3.PPO(
        "MlpPolicy", _venv(), seed=4, device="cpu", policy_kwargs=dict(net_arch=[16, 16])
    )
    assert not np.allclose(other.predict(obs, deterministic=True)[0], a)


def test_train_example_writes_a_policy_that_runs_as_a_law(tmp_path):
    """A tiny run of examples/train_ppo.py: its files, and its policy.npz as the learned law."""
    import dataclasses

    import usvhunt
    from usvhunt.laws.learned import LearnedLawParams, load_policy
    from usvhunt.parts import Choice

    path = Path(__file__).resolve().parents[1] / "examples" / "train_ppo.py"
    spec = importlib.util.spec_from_file_location("train_ppo", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    out = tmp_path / "run"
    args = ["--timesteps", "192", "--envs", "1", "--n-steps", "32", "--batch-size", "96",
            "--scenarios", "paper-constant", "--stagger", "1"]  # fmt: skip
    assert mod.main([*args, "--out", str(out), "--seed", "1"]) == 0
    for name in ("policy.npz", "model.zip", "vecnormalize.pkl", "curve.csv", "run.json"):
        assert (out / name).stat().st_size > 0
    with open(out / "curve.csv") as f:
        assert next(csv.reader(f))[:4] == ["wall_s", "timesteps", "episodes", "mean_return"]
    policy = load_policy(out / "policy.npz")
    assert "train_ppo.py" in policy.info["command"] and policy.info["timesteps"] == 192
    loaded = sb3.PPO.load(out / "model.zip", device="cpu")
    assert loaded.num_timesteps == 192
    law = Choice("law", "learned", LearnedLawParams(policy=str(out / "policy.npz")))
    sc = usvhunt.get_scenario("paper-constant").with_gains("tuned")
    res = usvhunt.simulate(dataclasses.replace(sc, law=law, t_final=1.0))
    assert np.isfinite(res.hunters).all()
