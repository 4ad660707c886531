"""Gymnasium ``Env``: one centralised agent commanding every hunter.

Registered as ``"usvhunt/Hunting-v0"`` when :mod:`usvhunt.envs` is imported. With N hunters
the observation is the N per-hunter observations of :mod:`usvhunt.envs.core` stacked,
``Box((N·17,), float32)``, the action is ``Box(-1, 1, (N·2,), float32)`` laid out
``[a_0[0], a_0[1], a_1[0], …]``, and the reward is the sum of the hunters' rewards.
"""

from __future__ import annotations

from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from ..errors import ConfigError
from ..scenario import Scenario
from ._render import RENDER_MODES, RenderMixin
from .core import N_OBS, OBS_HIGH, OBS_LOW, EnvOptions, HuntingCore


class HuntingEnv(RenderMixin, gym.Env):
    """Cooperative hunting as a single-agent Gymnasium environment.

    Arguments as for :class:`~usvhunt.envs.HuntingParallelEnv`. ``info`` carries ``time``
    [s], ``failure`` (None or a sentence) and ``rewards`` (N,), the per-hunter terms.
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": list(RENDER_MODES), "render_fps": 10}

    def __init__(
        self,
        scenario: Scenario | str = "paper-constant",
        options: EnvOptions | None = None,
        *,
        render_mode: str | None = None,
    ):
        self._setup(HuntingCore(scenario, options), render_mode)
        n = self.core.n_hunters
        self.observation_space = spaces.Box(
            np.tile(OBS_LOW, n), np.tile(OBS_HIGH, n), (n * N_OBS,), np.float32
        )
        self.action_space = spaces.Box(-1.0, 1.0, (n * 2,), np.float32)

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Start an episode; ``seed`` reseeds :attr:`np_random` (reproducible resets).

        ``options`` is accepted for API compatibility and not used.
        """
        super().reset(seed=seed)
        self.core.reset(self.np_random)
        if self.render_mode == "human":
            self.render()
        return self.core.observations().ravel(), self.core.info()

    def step(self, action: np.ndarray):
        """Apply ``action`` (N·2,) in [−1, 1].

        Returns ``(observation, reward, terminated, truncated, info)``.
        """
        a = np.asarray(action, dtype=np.float64)
        n = self.core.n_hunters
        if a.shape != (2 * n,):
            raise ConfigError(f"action must have shape ({2 * n},), got {a.shape}")
        a = a.reshape(n, 2)
        rewards = self.core.step(a)
        failed = self.core.failed
        info = {**self.core.info(), "rewards": rewards}
        if self.render_mode == "human":
            self.render()
        obs = self.core.observations().ravel()
        return obs, float(rewards.sum()), failed, self.core.done_steps and not failed, info
