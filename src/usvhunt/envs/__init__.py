"""Reinforcement-learning environments over the compiled simulation.

- :class:`HuntingParallelEnv` — PettingZoo ``ParallelEnv``, one agent per hunter;
- :class:`HuntingEnv` — Gymnasium ``Env``, one centralised agent, registered as
  ``"usvhunt/Hunting-v0"`` and ``"usvhunt/Hunting-v1"`` when this package is imported
  (``gymnasium.make("usvhunt/Hunting-v1", scenario=..., options=...)``; v1 is the task
  of :meth:`EnvOptions.v1`: residual actions on the law, the policy features, the team
  reward);
- :class:`HuntingVectorEnv` — Gymnasium ``VectorEnv`` of B of those, stepped by one
  compiled call (``gymnasium.make_vec("usvhunt/Hunting-v1", num_envs=B)``), autoreset
  ``NEXT_STEP`` by default; ``per_hunter=True`` gives one row per hunter (B·N rows) for one
  policy shared by every hunter (:class:`HuntingSharedVectorEnv` is that form);
  :mod:`usvhunt.envs.sb3` adapts it to Stable-Baselines3 (optional);
- :class:`BatchCore` — the core all of them wrap (:class:`HuntingCore` is one of B = 1);
- :class:`PaperController` — the paper's controller as a baseline policy (v0 observations).

Every environment steps the same compiled RK4 kernel as :func:`usvhunt.simulate`; spaces,
action scaling and the reward are documented in :mod:`usvhunt.envs.core`, the batched
environments in ``docs/learning.md``. ``step()`` or
``render()`` before ``reset()``, and ``step()`` after the episode ended, raise
:class:`EpisodeError` (a :class:`gymnasium.error.ResetNeeded`). ``render_mode="human"``
opens a matplotlib window; in a headless process it warns once and shows nothing.

Example::

    from usvhunt.envs import EnvOptions, HuntingParallelEnv, PaperController

    env = HuntingParallelEnv("paper-constant", EnvOptions(substeps=10))
    policy = PaperController.from_env(env)
    obs, infos = env.reset(seed=0)
    while env.agents:
        obs, rewards, terminations, truncations, infos = env.step(policy(obs))
"""

from __future__ import annotations

import gymnasium

from .baseline import PaperController
from .core import (
    OBS_NAMES,
    BatchCore,
    EnvOptions,
    EpisodeError,
    HuntingCore,
    RewardWeights,
    TeamReward,
)
from .gym_env import HuntingEnv, HuntingSharedVectorEnv, HuntingVectorEnv
from .parallel import HuntingParallelEnv

#: The Gymnasium id of :class:`HuntingEnv` with the first observations and reward.
ENV_ID = "usvhunt/Hunting-v0"
#: The Gymnasium id of the task aligned with the settling criterion (EnvOptions.v1).
ENV_ID_V1 = "usvhunt/Hunting-v1"

if ENV_ID not in gymnasium.registry:
    gymnasium.register(
        id=ENV_ID,
        entry_point="usvhunt.envs.gym_env:HuntingEnv",
        vector_entry_point="usvhunt.envs.gym_env:HuntingVectorEnv",
    )
if ENV_ID_V1 not in gymnasium.registry:
    gymnasium.register(
        id=ENV_ID_V1,
        entry_point="usvhunt.envs.gym_env:make_v1",
        vector_entry_point="usvhunt.envs.gym_env:make_vec_v1",
    )

__all__ = [
    "ENV_ID",
    "ENV_ID_V1",
    "OBS_NAMES",
    "BatchCore",
    "EnvOptions",
    "EpisodeError",
    "HuntingCore",
    "HuntingEnv",
    "HuntingParallelEnv",
    "HuntingSharedVectorEnv",
    "HuntingVectorEnv",
    "PaperController",
    "RewardWeights",
    "TeamReward",
]
