"""PettingZoo ``ParallelEnv``: one agent per hunter, all acting at once.

Agents are named ``"hunter_0"`` … ``"hunter_{N-1}"`` in the scenario's hunter order.
Observations, actions and rewards are described in :mod:`usvhunt.envs.core`; every agent's
spaces are identical: observation ``Box(OBS_LOW, OBS_HIGH, (17,), float32)`` and action
``Box(-1, 1, (2,), float32)``. When the episode ends (failure or ``t_final``) every agent
terminates or truncates at once and ``agents`` becomes empty.
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from pettingzoo import ParallelEnv

from ..errors import ConfigError
from ..scenario import Scenario
from ._render import RENDER_MODES, RenderMixin
from .core import EnvOptions, EpisodeError, HuntingCore, real_actions


class HuntingParallelEnv(RenderMixin, ParallelEnv):
    """Cooperative hunting as a PettingZoo parallel environment.

    ``scenario``: a :class:`~usvhunt.scenario.Scenario`, built-in name or TOML path
    (default ``"paper-constant"``); ``options``: :class:`~usvhunt.envs.core.EnvOptions`
    (action mode, scales, substeps, reset noise, reward weights); ``render_mode``: None,
    ``"rgb_array"`` (``render()`` returns a (size, size, 3) uint8 image) or ``"human"``.
    """

    metadata: ClassVar[dict[str, Any]] = {
        "name": "usvhunt_hunting_v0",
        "render_modes": list(RENDER_MODES),
        "render_fps": 10,
    }

    def __init__(
        self,
        scenario: Scenario | str = "paper-constant",
        options: EnvOptions | None = None,
        *,
        render_mode: str | None = None,
    ):
        self._setup(HuntingCore(scenario, options), render_mode)
        # PettingZoo versions an environment in its name: v1 observations, v1 task.
        version = self.core.options.observation
        self.metadata = {**self.metadata, "name": f"usvhunt_hunting_{version}"}
        self.possible_agents = [f"hunter_{i}" for i in range(self.core.n_hunters)]
        self.agents: list[str] = []
        low, high = self.core.options.obs_bounds()
        self._obs_space = spaces.Box(low, high, (self.core.core.n_obs,), np.float32)
        self._act_space = spaces.Box(-1.0, 1.0, (2,), np.float32)
        self._np_random, _ = seeding.np_random(None)

    def observation_space(self, agent: str) -> spaces.Box:
        """The (shared) observation space of ``agent``."""
        self._index(agent)
        return self._obs_space

    def action_space(self, agent: str) -> spaces.Box:
        """The (shared) action space of ``agent``: Box(−1, 1, (2,), float32)."""
        self._index(agent)
        return self._act_space

    def _index(self, agent: str) -> int:
        try:
            return self.possible_agents.index(agent)
        except ValueError:
            raise ConfigError(
                f"agent: unknown agent {agent!r}; the agents are {self.possible_agents}"
            ) from None

    def _obs(self) -> dict[str, np.ndarray]:
        obs = self.core.observations()
        return {a: obs[i] for i, a in enumerate(self.possible_agents) if a in self.agents}

    def _infos(self) -> dict[str, dict[str, Any]]:
        info = self.core.info()
        return {a: dict(info) for a in self.agents}

    def reset(
        self, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, dict[str, Any]]]:
        """Start an episode; ``seed`` reseeds the reset-noise generator (reproducible).

        ``options`` is accepted for API compatibility and not used.
        """
        if seed is not None:
            self._np_random, _ = seeding.np_random(seed)
        self.core.reset(self._np_random)
        self.agents = list(self.possible_agents)
        if self.render_mode == "human":
            self.render()
        return self._obs(), self._infos()

    def step(self, actions: dict[str, np.ndarray]):
        """Apply every live agent's action (a missing agent's action counts as zeros).

        Returns ``(observations, rewards, terminations, truncations, infos)``, dicts
        keyed by the agents alive before the step.
        """
        if not self.agents:  # before reset, or after every agent terminated/truncated
            self.core.require_episode("step")
            raise EpisodeError("step: no live agents; call reset() first")
        a = np.zeros((self.core.n_hunters, 2))
        for agent, act in actions.items():
            i = self._index(agent)
            arr = real_actions(f"actions[{agent!r}]", act)
            if arr.shape != (2,):
                raise ConfigError(f"actions[{agent!r}] must have shape (2,), got {arr.shape}")
            a[i] = arr
        rewards = self.core.step(a)
        obs, infos = self._obs(), self._infos()
        failed, over = self.core.failed, self.core.done_steps
        rew = {ag: float(rewards[i]) for i, ag in enumerate(self.possible_agents) if ag in obs}
        term = {ag: failed for ag in obs}
        trunc = {ag: over and not failed for ag in obs}
        if failed or over:
            self.agents = []
        if self.render_mode == "human":
            self.render()
        return obs, rew, term, trunc, infos

    def state(self) -> np.ndarray:
        """Global state: hunters (N, 8) then the invader record (5,), flattened, float64."""
        return np.concatenate([self.core.hunters.ravel(), self.core.invader])


def hunting_v1(
    scenario: Scenario | str = "paper-constant", options: EnvOptions | None = None, **kwargs: Any
) -> HuntingParallelEnv:
    """The ``Hunting-v1`` task as a PettingZoo ``ParallelEnv`` (:meth:`EnvOptions.v1`)."""
    return HuntingParallelEnv(scenario, EnvOptions.v1() if options is None else options, **kwargs)
