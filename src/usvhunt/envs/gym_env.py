"""Gymnasium environments: one centralised agent commanding every hunter, one or B at a time.

Registered as ``"usvhunt/Hunting-v0"`` when :mod:`usvhunt.envs` is imported:
``gymnasium.make`` gives a :class:`HuntingEnv`, ``gymnasium.make_vec(...,
vectorization_mode="vector_entry_point")`` a :class:`HuntingVectorEnv` of B of them stepped
by one compiled call. With N hunters the observation is the N per-hunter observations of
:mod:`usvhunt.envs.core` stacked, ``Box((N·17,), float32)``, the action is ``Box(-1, 1,
(N·2,), float32)`` laid out ``[a_0[0], a_0[1], a_1[0], …]``, and the reward is the sum of
the hunters' rewards. :class:`HuntingSharedVectorEnv` is the parameter-sharing form: one
row per hunter, (B·N, 17) observations.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from ..engine import OK
from ..errors import ConfigError
from ..scenario import Scenario
from ._render import RENDER_MODES, RenderMixin
from .core import (
    BatchCore,
    EnvOptions,
    HuntingCore,
    check_batch_size,
    real_actions,
)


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
        n, n_obs = self.core.n_hunters, self.core.core.n_obs
        low, high = self.core.options.obs_bounds()
        self.observation_space = spaces.Box(
            np.tile(low, n), np.tile(high, n), (n * n_obs,), np.float32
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
        a = real_actions("action", action)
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
        reward = float(rewards.mean() if self.core.core._team else rewards.sum())
        return obs, reward, failed, self.core.done_steps and not failed, info


def _seeds(seed: Any, batch: int) -> list | None:
    """Per-sub-environment seeds of a vector ``reset(seed=...)``.

    None keeps every sub-environment's generator; an int ``s`` gives sub-environment i the
    seed ``s + i`` (Gymnasium's ``SyncVectorEnv`` convention, so sub-environment i starts
    as ``HuntingEnv.reset(seed=s + i)``); a sequence gives one entry per sub-environment
    (an int, a :class:`numpy.random.SeedSequence`, a generator or None). Anything else (a
    float, a bool, a string, a negative int) is a :class:`ConfigError` naming ``seed``.
    """
    if seed is None:
        return None
    if _is_seed_int(seed):
        return [int(seed) + i for i in range(batch)]
    if isinstance(seed, np.random.SeedSequence):
        return list(seed.spawn(batch))
    if isinstance(seed, str | bytes) or not isinstance(seed, Iterable):
        raise ConfigError(
            f"seed must be None, an int >= 0 or a list of {batch} of them (one per "
            f"sub-environment), got {type(seed).__name__} {seed!r}",
            field="seed",
        )
    seeds = list(seed)
    for i, item in enumerate(seeds):
        kinds = (np.random.SeedSequence, np.random.Generator)
        if not (item is None or _is_seed_int(item) or isinstance(item, kinds)):
            raise ConfigError(
                f"seed[{i}] must be None or an int >= 0, got {type(item).__name__} {item!r}",
                field="seed",
            )
    if len(seeds) != batch:
        raise ConfigError(f"seed: {len(seeds)} seeds for {batch} sub-environments", field="seed")
    return seeds


def _is_seed_int(value: Any) -> bool:
    """Whether ``value`` is a Gymnasium seed: an int >= 0 (a bool is not one)."""
    integer = isinstance(value, int | np.integer) and not isinstance(value, bool | np.bool_)
    if integer and value < 0:
        raise ConfigError(f"seed must be an int >= 0, got {value!r}", field="seed")
    return integer


class HuntingVectorEnv(VectorEnv):
    """B sub-environments of cooperative hunting stepped by one compiled call (Gymnasium 1.x).

    ``gymnasium.make_vec("usvhunt/Hunting-v0", num_envs=B,
    vectorization_mode="vector_entry_point", scenario=..., options=...)`` returns one (and
    ``"usvhunt/Hunting-v1"`` one with :meth:`EnvOptions.v1`). All B are stepped by one
    compiled kernel call per step (:class:`~usvhunt.envs.core.BatchCore`).

    ``per_hunter`` picks the row layout:

    - False (default): row b is scenario b with one centralised agent, a
      :class:`HuntingEnv`: observation ``Box((N·n_obs,), float32)``, action
      ``Box(-1, 1, (N·2,), float32)``, reward the sum of its hunters' rewards (v0) or the
      team reward (v1);
    - True: the parameter-sharing form of multi-agent training (one network acting for
      every hunter, as SuperSuit's PettingZoo-to-vector conversion): ``num_envs`` = B·N
      rows, row ``b·N + i`` hunter i of scenario b, with the per-hunter spaces of
      :class:`~usvhunt.envs.HuntingParallelEnv` and its reward. The N rows of a scenario
      terminate, truncate and restart together; :attr:`batch` is B.

    ``autoreset_mode``: :class:`gymnasium.vector.AutoresetMode` (``metadata
    ["autoreset_mode"]``), ``NEXT_STEP`` by default: the step after a sub-environment
    terminated or truncated ignores its action and returns its first observation, reward 0,
    ``terminated = truncated = False``. ``SAME_STEP``: the ending step already returns the
    new episode's first observation; the final one is ``infos["final_obs"]`` (and
    ``infos["final_info"]``). ``DISABLED``: an ended sub-environment must be reset with
    ``reset(options={"reset_mask": mask})`` (per scenario) before the next step.
    ``reset(seed=s)`` seeds scenario b with ``s + b``; a list seeds each. With
    ``per_hunter=False`` the results, infos included, are those of
    ``gymnasium.vector.SyncVectorEnv`` over B :class:`HuntingEnv` to the bit
    (``tests/test_vector_env.py``).

    ``threads``: numba threads of the kernel (default: all for B ≥ 128, else 1,
    :func:`usvhunt.simulation.default_threads`); ``lanes``: see
    :meth:`usvhunt.simulation.BatchStepper.entry`.
    """

    metadata: ClassVar[dict[str, Any]] = {
        "autoreset_mode": AutoresetMode.NEXT_STEP,
        "render_modes": [],
    }

    def __init__(
        self,
        num_envs: int = 1,
        scenario: Scenario | str = "paper-constant",
        options: EnvOptions | None = None,
        *,
        per_hunter: bool = False,
        autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
        threads: int | None = None,
        lanes: bool | None = None,
        render_mode: str | None = None,
        size_name: str = "num_envs",
    ):
        if render_mode is not None:
            raise ConfigError(
                f"render_mode: the vector environments do not render (got {render_mode!r}); "
                "render a HuntingEnv or HuntingParallelEnv"
            )
        if not isinstance(per_hunter, bool):
            raise ConfigError(f"per_hunter must be True or False, got {per_hunter!r}")
        try:
            mode = AutoresetMode(autoreset_mode)
        except ValueError:
            choices = [m.value for m in AutoresetMode]
            raise ConfigError(
                f"autoreset_mode must be one of {choices}, got {autoreset_mode!r}"
            ) from None
        # Refused with its estimate before anything of size B is made (10**9 envs reached
        # 21 GB before failing), named as the caller's argument.
        check_batch_size(scenario, num_envs, name=size_name)
        self.core = BatchCore(
            scenario, options, batch=num_envs, autoreset=mode, threads=threads, lanes=lanes
        )
        self.metadata = {**self.metadata, "autoreset_mode": mode}
        self.render_mode = None
        self.per_hunter = per_hunter
        core = self.core
        n, n_obs = core.n_hunters, core.n_obs
        low, high = core.options.obs_bounds()
        #: The scenarios B (``num_envs`` is B·N rows with ``per_hunter``).
        self.batch = num_envs
        if per_hunter:
            self.num_envs = num_envs * n
            self.single_observation_space = spaces.Box(low, high, (n_obs,), np.float32)
            self.single_action_space = spaces.Box(-1.0, 1.0, (2,), np.float32)
        else:
            self.num_envs = num_envs
            self.single_observation_space = spaces.Box(
                np.tile(low, n), np.tile(high, n), (n * n_obs,), np.float32
            )
            self.single_action_space = spaces.Box(-1.0, 1.0, (n * 2,), np.float32)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)

    # -- layout ------------------------------------------------------------------------
    def _obs(self, obs: np.ndarray) -> np.ndarray:
        """(B, N, n_obs) as this env's rows, a copy."""
        return obs.reshape(self.num_envs, -1).copy()

    def _rows(self, per_scenario: np.ndarray) -> np.ndarray:
        """A (B, ...) array per row: repeated per hunter with ``per_hunter``."""
        if self.per_hunter:
            return np.repeat(per_scenario, self.core.n_hunters, axis=0)
        return per_scenario.copy()

    def _rewards(self, rewards: np.ndarray) -> np.ndarray:
        """Row rewards from the per-hunter (B, N) ones."""
        if self.per_hunter:
            return rewards.ravel().copy()
        if self.core._team:
            return rewards.mean(axis=1)  # the same team reward for every hunter
        return rewards.sum(axis=1)

    def _time_failure(self, rows: np.ndarray, *, final: bool = False) -> dict[str, Any]:
        """``time`` [s] and ``failure`` (None or a sentence) of the scenarios ``rows``, masked.

        ``final``: of the episodes that ended in this step (``SAME_STEP``).
        """
        core = self.core
        time = np.where(rows, core.final_time if final else core.time, 0.0)
        status = core.final_status if final else core.status
        failure = np.full(core.batch, None, dtype=object)
        for b in np.flatnonzero(rows & (status[:, 0] != OK)):  # only rows that failed
            failure[b] = core.failure(int(b), final=final)
        info = {"time": time, "_time": rows.copy(), "failure": failure, "_failure": rows.copy()}
        if core.options.observation == "v1":  # v0's infos stay as they were
            band = core.final_band_time if final else core.band_time
            info.update(band_time=np.where(rows, band, 0.0), _band_time=rows.copy())
        return {k: self._rows(v) for k, v in info.items()} if self.per_hunter else info

    # -- the environment ---------------------------------------------------------------
    def reset(
        self, *, seed: Any = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Start episodes in every scenario (or those of ``options["reset_mask"]``, (B,)).

        Returns the observations of every row, float32, and infos (``time``, ``failure``,
        masked).
        """
        seeds = _seeds(seed, self.core.batch)  # checked before anything changes
        if seed is not None and _is_seed_int(seed):
            super().reset(seed=int(seed))  # VectorEnv.np_random, for API symmetry
        mask = None
        if options is not None and "reset_mask" in options:
            mask = np.asarray(options["reset_mask"])
            if mask.dtype != np.bool_ or mask.shape != (self.core.batch,) or not mask.any():
                raise ConfigError(
                    f"options['reset_mask'] must be a ({self.core.batch},) bool array with a "
                    "True entry"
                )
        self.core.reset(seeds, mask)
        return self._obs(self.core.obs), self._time_failure(self.core.fresh)

    def step(self, actions: np.ndarray):
        """Apply ``actions`` (rows, action); returns obs, rewards, flags and infos.

        The tuple is ``(obs, rewards, terminations, truncations, infos)``. ``infos``:
        ``time`` [s], ``failure`` (object: None or why the run failed), with v1
        ``band_time`` [s] (how long every hunter has been in the settling band), and
        without ``per_hunter`` ``rewards`` (B, N) the per-hunter terms (masked off for rows
        that restarted), with Gymnasium's ``_key`` masks; with ``SAME_STEP``,
        ``final_obs`` and ``final_info``.
        """
        core, b, n = self.core, self.core.batch, self.core.n_hunters
        a = real_actions("actions", actions)
        shape = (self.num_envs, *self.single_action_space.shape)
        if a.shape != shape:
            raise ConfigError(f"actions must have shape {shape}, got {a.shape}")
        obs, rewards, terminated, truncated = core.step(a.reshape(b, n, 2))
        stepped = ~core.fresh
        ended = core.final_mask
        infos: dict[str, Any] = {}
        if ended.any():  # SAME_STEP: the last observation and info of the ended episodes
            rows = self._rows(ended)
            final_obs = np.full(self.num_envs, None, dtype=object)
            final = core.final_obs.reshape(self.num_envs, -1)
            for k in np.flatnonzero(rows):
                final_obs[k] = final[k].copy()
            final_info = self._time_failure(ended, final=True)
            if not self.per_hunter:
                final_info["rewards"] = np.where(ended[:, None], rewards, 0.0)
                final_info["_rewards"] = ended.copy()
            infos.update(final_obs=final_obs, _final_obs=rows)
            infos.update(final_info=final_info, _final_info=rows.copy())
            stepped = ~ended
        infos.update(self._time_failure(np.ones(b, dtype=bool)))
        if not self.per_hunter and stepped.any():  # (a key only some row has, as Gymnasium's)
            infos["rewards"] = np.where(stepped[:, None], rewards, 0.0)
            infos["_rewards"] = stepped
        return (
            self._obs(obs), self._rewards(rewards), self._rows(terminated),
            self._rows(truncated), infos,
        )  # fmt: skip


class HuntingSharedVectorEnv(HuntingVectorEnv):
    """:class:`HuntingVectorEnv` with ``per_hunter=True``: ``batch`` scenarios, B·N rows."""

    def __init__(
        self,
        batch: int = 1,
        scenario: Scenario | str = "paper-constant",
        options: EnvOptions | None = None,
        **kwargs: Any,
    ):
        super().__init__(batch, scenario, options, per_hunter=True, size_name="batch", **kwargs)


def make_v1(scenario: Scenario | str = "paper-constant", options: EnvOptions | None = None,
            **kwargs: Any) -> HuntingEnv:  # fmt: skip
    """``usvhunt/Hunting-v1``'s entry point: a :class:`HuntingEnv` with v1 options."""
    return HuntingEnv(scenario, EnvOptions.v1() if options is None else options, **kwargs)


def make_vec_v1(num_envs: int = 1, scenario: Scenario | str = "paper-constant",
                options: EnvOptions | None = None, **kwargs: Any) -> HuntingVectorEnv:  # fmt: skip
    """``usvhunt/Hunting-v1``'s vector entry point: a :class:`HuntingVectorEnv`, v1 options."""
    opts = EnvOptions.v1() if options is None else options
    return HuntingVectorEnv(num_envs, scenario, opts, **kwargs)
