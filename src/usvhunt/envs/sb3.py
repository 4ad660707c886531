"""Stable-Baselines3 adapter: a usvhunt vector environment as an SB3 ``VecEnv``.

Stable-Baselines3 is optional: this module imports it only when :data:`SB3VecEnv` is first
asked for (``from usvhunt.envs.sb3 import SB3VecEnv``), and says how to install it if it
is missing. Example (PPO on the parameter-sharing form, one policy for every hunter)::

    from stable_baselines3 import PPO
    from usvhunt.envs import HuntingSharedVectorEnv
    from usvhunt.envs.sb3 import SB3VecEnv

    venv = SB3VecEnv(HuntingSharedVectorEnv(256, "paper-constant", autoreset_mode="SameStep"))
    PPO("MlpPolicy", venv).learn(100_000)

SB3's ``VecEnv`` restarts an ended episode in the step that ended it and hands the last
observation over in ``infos[i]["terminal_observation"]``, with
``infos[i]["TimeLimit.truncated"]`` set for a truncation (``DummyVecEnv``'s contract), and
the ended episode's length ``infos[i]["episode_time"]`` [s] (with v1 also ``band_time``,
how long it ended in the settling band [s]): the
wrapped environment must therefore use ``AutoresetMode.SAME_STEP``. ``seed(s)`` before
``reset()`` seeds the scenarios ``s, s + 1, …`` (the environment's ``reset(seed=s)``; with
the shared form one seed per scenario, not per hunter row).

Source of the interface: ``stable_baselines3/common/vec_env/base_vec_env.py`` and
``dummy_vec_env.py`` (DLR-RM/stable-baselines3, 2.x).
"""

from __future__ import annotations

from functools import cache
from typing import Any

import numpy as np
from gymnasium.vector import AutoresetMode

from ..errors import ConfigError


@cache
def _adapter_class() -> type:
    """Build the adapter class (subclassing SB3's ``VecEnv``): imports stable_baselines3."""
    try:
        from stable_baselines3.common.vec_env import VecEnv
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise ImportError(
            "usvhunt.envs.sb3 needs Stable-Baselines3 (and PyTorch): pip install "
            f"stable-baselines3 ({exc})"
        ) from None

    class SB3VecEnv(VecEnv):
        """A :class:`~usvhunt.envs.HuntingVectorEnv` or ``HuntingSharedVectorEnv`` for SB3.

        ``env``: the vector environment, with ``autoreset_mode`` ``SAME_STEP``. Rows are
        the environment's rows (scenarios, or hunters for the shared form); rewards come
        back as float32, as SB3's ``DummyVecEnv`` returns them.
        """

        def __init__(self, env: Any):
            mode = getattr(env, "metadata", {}).get("autoreset_mode")
            if mode != AutoresetMode.SAME_STEP:
                raise ConfigError(
                    f"env: SB3 restarts episodes in the step that ends them; build the "
                    f"environment with autoreset_mode='SameStep' (it has {mode!r})"
                )
            self.env = env
            self._actions: np.ndarray | None = None
            super().__init__(env.num_envs, env.single_observation_space, env.single_action_space)

        def reset(self) -> np.ndarray:
            """Start every episode (seeded by an earlier :meth:`seed`); observations (rows, obs)."""
            seed = self._seeds[0] if self._seeds and self._seeds[0] is not None else None
            obs, _ = self.env.reset(seed=seed)
            self._reset_seeds()
            if hasattr(self, "_reset_options"):  # SB3 >= 2.1: options are used once, too
                self._reset_options()
            self.reset_infos = [{} for _ in range(self.num_envs)]
            return obs

        def step_async(self, actions: np.ndarray) -> None:
            """Keep the actions (rows, act) for :meth:`step_wait`."""
            self._actions = np.asarray(actions)

        def step_wait(self):
            """Step; returns ``(obs, rewards, dones, infos)`` in SB3's layout."""
            if self._actions is None:
                raise ConfigError("step_wait: call step_async(actions) first")
            obs, rewards, terminated, truncated, vinfos = self.env.step(self._actions)
            self._actions = None
            dones = terminated | truncated
            cut = truncated & ~terminated
            infos: list[dict[str, Any]] = [{"TimeLimit.truncated": bool(c)} for c in cut]
            final = vinfos.get("final_obs")
            ended = vinfos.get("final_info", {})
            for k in np.flatnonzero(dones):
                infos[k]["terminal_observation"] = final[k]
                # the ended episode's length [s] and, for v1, its time in the band [s]
                infos[k]["episode_time"] = float(ended["time"][k])
                if "band_time" in ended:
                    infos[k]["band_time"] = float(ended["band_time"][k])
            return obs, rewards.astype(np.float32), dones, infos

        def close(self) -> None:
            """Close the wrapped environment."""
            self.env.close()

        def get_attr(self, attr_name: str, indices=None) -> list[Any]:
            """The wrapped environment's attribute, once per row asked for."""
            value = getattr(self.env, attr_name)
            return [value for _ in self._get_indices(indices)]

        def set_attr(self, attr_name: str, value: Any, indices=None) -> None:
            """Set an attribute of the wrapped environment (shared by every row)."""
            setattr(self.env, attr_name, value)

        def env_method(self, method_name: str, *method_args, indices=None, **method_kwargs):
            """Call a method of the wrapped environment once; its result for every row."""
            result = getattr(self.env, method_name)(*method_args, **method_kwargs)
            return [result for _ in self._get_indices(indices)]

        def env_is_wrapped(self, wrapper_class: type, indices=None) -> list[bool]:
            """No row is wrapped (one vector environment underneath)."""
            return [False for _ in self._get_indices(indices)]

    class SB3ConcatVecEnv(VecEnv):
        """Several SB3 ``VecEnv`` side by side as one (a mix of scenarios in one batch).

        ``envs``: vector environments with the same observation and action spaces (e.g.
        :class:`SB3VecEnv` over one usvhunt scenario each: each scenario keeps its own
        kernel). Rows are the environments' rows in order; :meth:`seed` gives each
        environment its own seeds (``seed``, ``seed + 10_000``, ...).
        """

        def __init__(self, envs: list[Any]):
            if not envs:
                raise ConfigError("envs: at least one vector environment")
            first = envs[0]
            for e in envs[1:]:
                if e.observation_space != first.observation_space:
                    raise ConfigError("envs: every environment must have the same spaces")
            self.envs = list(envs)
            self._bounds = np.cumsum([0] + [e.num_envs for e in envs])
            total = int(self._bounds[-1])
            super().__init__(total, first.observation_space, first.action_space)

        def _split(self, values: np.ndarray) -> list[np.ndarray]:
            return [values[a:b] for a, b in zip(self._bounds[:-1], self._bounds[1:], strict=True)]

        def reset(self) -> np.ndarray:
            """Reset every environment (seeded by an earlier :meth:`seed`)."""
            seed = self._seeds[0] if self._seeds and self._seeds[0] is not None else None
            for k, e in enumerate(self.envs):
                if seed is not None:
                    e.seed(int(seed) + 10_000 * k)
            obs = np.concatenate([e.reset() for e in self.envs])
            self._reset_seeds()
            if hasattr(self, "_reset_options"):
                self._reset_options()
            self.reset_infos = [{} for _ in range(self.num_envs)]
            return obs

        def step_async(self, actions: np.ndarray) -> None:
            """Hand each environment its rows of ``actions``."""
            for e, a in zip(self.envs, self._split(np.asarray(actions)), strict=True):
                e.step_async(a)

        def step_wait(self):
            """Step every environment; their rows concatenated."""
            parts = [e.step_wait() for e in self.envs]
            obs = np.concatenate([p[0] for p in parts])
            rewards = np.concatenate([p[1] for p in parts])
            dones = np.concatenate([p[2] for p in parts])
            infos = [info for p in parts for info in p[3]]
            return obs, rewards, dones, infos

        def close(self) -> None:
            """Close every environment."""
            for e in self.envs:
                e.close()

        def get_attr(self, attr_name: str, indices=None) -> list[Any]:
            """The first environment's attribute, once per row asked for."""
            return self.envs[0].get_attr(attr_name, [0]) * len(self._get_indices(indices))

        def set_attr(self, attr_name: str, value: Any, indices=None) -> None:
            """Set the attribute in every environment."""
            for e in self.envs:
                e.set_attr(attr_name, value)

        def env_method(self, method_name: str, *method_args, indices=None, **method_kwargs):
            """Call a method of every environment; the first one's result for every row."""
            results = [e.env_method(method_name, *method_args, **method_kwargs) for e in self.envs]
            return [results[0][0] for _ in self._get_indices(indices)]

        def env_is_wrapped(self, wrapper_class: type, indices=None) -> list[bool]:
            """No row is wrapped."""
            return [False for _ in self._get_indices(indices)]

    return SB3VecEnv, SB3ConcatVecEnv


def __getattr__(name: str) -> Any:
    if name == "SB3VecEnv":
        return _adapter_class()[0]
    if name == "SB3ConcatVecEnv":
        return _adapter_class()[1]
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def export_policy(
    model: Any,
    vecnormalize: Any,
    path: Any,
    *,
    du_scale: float,
    dpsi_scale: float,
    speed_scale: float = 2.0,
    info: dict | None = None,
) -> Any:
    """Write an SB3 PPO policy (and its ``VecNormalize`` statistics) as a policy file.

    ``model``: a PPO ``MlpPolicy`` with two tanh hidden layers for the actor, trained on
    the v1 observations of one hunter (the per-hunter vector env); ``vecnormalize``: the
    ``VecNormalize`` it was trained through (None: no normalisation); ``du_scale``,
    ``dpsi_scale``, ``speed_scale``: the env's ``EnvOptions`` (the action scales and the
    features' speed scale). The file is read by the ``"learned"`` law
    (:mod:`usvhunt.laws.learned`), whose compiled network gives SB3's deterministic action
    (``tests/test_learned_law.py``). Returns the path.
    """
    import torch

    from ..laws.learned import N_FEATURES, Policy

    policy = model.policy
    layers = list(policy.mlp_extractor.policy_net)
    linear = [m for m in layers if isinstance(m, torch.nn.Linear)]
    acts = [m for m in layers if not isinstance(m, torch.nn.Linear)]
    if len(linear) != 2 or not all(isinstance(m, torch.nn.Tanh) for m in acts):
        raise ConfigError(
            f"export_policy: the actor must have two tanh hidden layers, got {layers}"
        )
    weights = tuple(
        (m.weight.detach().cpu().double().numpy(), m.bias.detach().cpu().double().numpy())
        for m in (*linear, policy.action_net)
    )
    if vecnormalize is None or not getattr(vecnormalize, "norm_obs", False):
        mean, std, clip = np.zeros(N_FEATURES), np.ones(N_FEATURES), 1e9
    else:
        rms = vecnormalize.obs_rms
        mean = np.asarray(rms.mean, dtype=np.float64)
        std = np.sqrt(np.asarray(rms.var, dtype=np.float64) + vecnormalize.epsilon)
        clip = float(vecnormalize.clip_obs)
    pol = Policy(mean, std, weights, speed_scale, du_scale, dpsi_scale, clip, info)
    return pol.save(path)
