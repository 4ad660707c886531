"""Train a residual PPO policy on ``usvhunt/Hunting-v1`` and export it as a law (Stable-Baselines3).

One policy is shared by every hunter (one row per hunter:
``HuntingVectorEnv(..., per_hunter=True)``) and acts through the residual action: its two
numbers move the desired speed and course of the paper's law (tuned gains), so the
untrained policy — whose last layer starts at zero — *is* the law. It is trained on a mix
of scenarios at once (one vector environment per scenario, side by side in one batch),
with staggered first episodes (every phase of an episode in every update), random starts
(hunters displaced by up to ±2 m, headings uniform, the start distance scaled by 0.6–1.6),
and the disturbance redrawn per episode, every start drawn from ``--seed``. Observations
are normalised (``VecNormalize``), and the statistics go with the exported policy.
Exploration is generalised state-dependent (gSDE, Raffin et al. 2022): the noise is a
linear function of the policy's last hidden layer with weights drawn once per rollout, so
a perturbation persists for a whole rollout (12.8 s), long enough to move the hunting
errors (the law's time constant is 10 s); independent noise per 0.1 s step is averaged
away by the dynamics and left PPO's gradient to chance (measured: docs/learning.md).

Writes to ``--out``:

- ``policy.npz``: the policy as a law (``[law] kind = "learned"`` with ``policy =
  "…/policy.npz"``; :mod:`usvhunt.laws.learned`);
- ``model.zip`` and ``vecnormalize.pkl``: the SB3 model and its normalisation;
- ``curve.csv``: one row per rollout: wall time [s], agent steps, episodes that ended,
  their mean team return, and the fraction of full-length episodes that ended settled
  (every hunter in the settling band for the final ``hold``), overall and per scenario;
- ``run.json``: the command, the settings, the wall time and the machine's load.

Usage (needs the ``rl`` extra; docs/learning.md)::

    python examples/train_ppo.py --seed 0 --minutes 9.5 --out runs/ppo-s0

Training stops at ``--minutes`` of wall time (or ``--timesteps``), whichever comes first.
PPO as in Schulman et al. 2017 (arXiv:1707.06347), Stable-Baselines3's implementation
(Raffin et al. 2021, JMLR 22(268)).
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import os
import sys
import time
from pathlib import Path

import numpy as np

from usvhunt.envs import EnvOptions, HuntingVectorEnv

#: The scenarios of the training mix (the paper's three and one where the law lags).
SCENARIOS = ("paper-constant", "paper-sinusoidal", "paper-disturbed", "current")
#: Residual action scales: speed [m/s] and course [rad] per unit of action.
DU_SCALE, DPSI_SCALE = 0.2, 0.5


def env_options(stagger: int = 4) -> EnvOptions:
    """The options of training (and of the evaluation's starts): Hunting-v1, random starts."""
    return EnvOptions.v1(
        substeps=10, position_noise=2.0, heading_noise=math.pi, start_scale=(0.6, 1.6),
        resample_disturbance=True, stagger=stagger, du_scale=DU_SCALE, dpsi_scale=DPSI_SCALE,
    )  # fmt: skip


def parse(argv: list[str] | None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--out", required=True, help="output directory")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--minutes", type=float, default=9.5, help="wall-time budget")
    p.add_argument("--timesteps", type=int, default=10**9, help="agent-step budget")
    p.add_argument("--envs", type=int, default=16, help="scenarios per mix entry")
    p.add_argument("--scenarios", default=",".join(SCENARIOS))
    p.add_argument("--n-steps", type=int, default=128, help="rollout length per row")
    p.add_argument("--batch-size", type=int, default=4096)
    p.add_argument("--epochs", type=int, default=5)
    p.add_argument("--lr", type=float, default=5e-5)
    p.add_argument("--gamma", type=float, default=0.995, help="discount (horizon 200 steps)")
    p.add_argument("--gae-lambda", type=float, default=0.98)
    p.add_argument("--target-kl", type=float, default=0.01, help="stop an update beyond it")
    p.add_argument(
        "--critic-warmup",
        type=int,
        default=15,
        help="rollouts that train the critic only (the actor frozen at the law)",
    )
    p.add_argument(
        "--log-std", type=float, default=-4.0, help="initial log σ of the gSDE exploration weights"
    )
    p.add_argument(
        "--no-sde", action="store_true", help="independent Gaussian noise per step instead of gSDE"
    )
    p.add_argument("--net", default="64,64", help="hidden layers of actor and critic")
    p.add_argument("--stagger", type=int, default=4)
    return p.parse_args(argv)


class Curve:
    """A learning curve against wall time, from the environments' infos (SB3 callback)."""

    def __init__(self, names: list[str], rows: list[int], hunters: int, t_final: float,
                 hold: float, start: float):  # fmt: skip
        from stable_baselines3.common.callbacks import BaseCallback

        self.names, self.hunters, self.t_final, self.hold = names, hunters, t_final, hold
        self.scenario_of_row = np.repeat(np.arange(len(names)), rows)
        self.returns = np.zeros(sum(rows))
        self.start = start
        self.rollouts, self.warmup = 0, 0
        self.records: list[dict] = []
        self._ended: list[tuple[int, float, bool]] = []
        curve = self

        class Callback(BaseCallback):
            def __init__(self, deadline: float):
                super().__init__()
                self.deadline = deadline

            def _on_step(self) -> bool:
                curve.on_step(self.locals, self.training_env)
                return time.perf_counter() < self.deadline

            def _on_rollout_end(self) -> None:
                curve.on_rollout(self.num_timesteps)
                curve.rollouts += 1
                if curve.rollouts == curve.warmup:  # the critic has a start: train both
                    for p in curve.actor_params(self.model):
                        p.requires_grad_(True)

        self.Callback = Callback

    @staticmethod
    def actor_params(model) -> list:
        """The parameters of the policy's mean and σ (not the critic's)."""
        pol = model.policy
        return [*pol.mlp_extractor.policy_net.parameters(), *pol.action_net.parameters(),
                pol.log_std]  # fmt: skip

    def on_step(self, local: dict, venv) -> None:
        """Add the step's raw rewards to each row's return; note the episodes that ended."""
        rewards = venv.get_original_reward()
        self.returns += rewards
        for k in np.flatnonzero(local["dones"]):
            info = local["infos"][k]
            if k % self.hunters == 0:  # one record per scenario (its first hunter's row)
                full = bool(info.get("episode_time", 0.0) >= self.t_final - 1e-9)
                band = float(info.get("band_time", 0.0))
                self._ended.append((int(self.scenario_of_row[k]), self.returns[k],
                                    full, full and band >= self.hold))  # fmt: skip
            self.returns[k] = 0.0

    def on_rollout(self, timesteps: int) -> None:
        """One record of the curve: the episodes that ended since the last one."""
        rec = {"wall_s": round(time.perf_counter() - self.start, 2), "timesteps": timesteps}
        ended = self._ended
        rec["episodes"] = len(ended)
        rec["mean_return"] = float(np.mean([e[1] for e in ended])) if ended else math.nan
        full = [e for e in ended if e[2]]
        rec["settled"] = float(np.mean([e[3] for e in full])) if full else math.nan
        for s, name in enumerate(self.names):
            mine = [e for e in full if e[0] == s]
            rec[f"settled_{name}"] = float(np.mean([e[3] for e in mine])) if mine else math.nan
        self.records.append(rec)
        self._ended = []
        print(json.dumps(rec), flush=True)


def main(argv: list[str] | None = None) -> int:
    args = parse(argv)
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecNormalize

    from usvhunt.envs.sb3 import SB3ConcatVecEnv, SB3VecEnv, export_policy
    from usvhunt.scenario import get_scenario

    torch.set_num_threads(1)
    start = time.perf_counter()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    names = args.scenarios.split(",")
    opts = env_options(args.stagger)
    parts = []
    for name in names:
        env = HuntingVectorEnv(args.envs, name, opts, per_hunter=True,
                               autoreset_mode="SameStep", threads=1)  # fmt: skip
        parts.append(SB3VecEnv(env))
    venv = VecNormalize(SB3ConcatVecEnv(parts), norm_obs=True, norm_reward=True, gamma=args.gamma)
    venv.seed(args.seed)
    sc0 = get_scenario(names[0])
    hunters = sc0.n_hunters
    curve = Curve(names, [p.num_envs for p in parts], hunters, sc0.t_final,
                  sc0.settling.hold, start)  # fmt: skip
    net = [int(v) for v in args.net.split(",")]
    model = PPO(
        "MlpPolicy", venv, n_steps=args.n_steps, batch_size=args.batch_size,
        n_epochs=args.epochs, learning_rate=args.lr, gamma=args.gamma, gae_lambda=args.gae_lambda,
        clip_range=0.2, ent_coef=0.0, target_kl=args.target_kl, seed=args.seed, device="cpu",
        verbose=0,
        use_sde=not args.no_sde, sde_sample_freq=-1,
        policy_kwargs={"net_arch": {"pi": net, "vf": net}, "log_std_init": args.log_std},
    )  # fmt: skip
    with torch.no_grad():  # a zero last layer: the untrained policy is the law
        model.policy.action_net.weight.zero_()
        model.policy.action_net.bias.zero_()
    # The critic learns the law's values first: an untrained critic's advantages would
    # move the actor away from the law at random.
    curve.warmup = args.critic_warmup
    if curve.warmup > 0:
        for p in curve.actor_params(model):
            p.requires_grad_(False)
    setup_s = time.perf_counter() - start
    deadline = start + 60.0 * args.minutes
    model.learn(args.timesteps, callback=curve.Callback(deadline), progress_bar=False)
    wall = time.perf_counter() - start
    given = sys.argv[1:] if argv is None else argv
    info = {
        "command": " ".join(["python examples/train_ppo.py", *given]),
        "seed": args.seed, "scenarios": names, "timesteps": int(model.num_timesteps),
        "wall_s": round(wall, 1), "setup_s": round(setup_s, 1),
    }  # fmt: skip
    export_policy(model, venv, out / "policy.npz", du_scale=DU_SCALE, dpsi_scale=DPSI_SCALE,
                  speed_scale=opts.speed_max, info=info)  # fmt: skip
    model.save(out / "model.zip")
    venv.save(str(out / "vecnormalize.pkl"))
    with open(out / "curve.csv", "w", newline="") as f:
        fields = list(curve.records[0]) if curve.records else ["wall_s", "timesteps"]
        w = csv.DictWriter(f, fieldnames=fields)
        w.writeheader()
        w.writerows(curve.records)
    run = {**info, "args": vars(args), "load_average": os.getloadavg(),
           "cpus": os.cpu_count(), "torch": torch.__version__,
           "log_std_final_mean": float(model.policy.log_std.detach().mean())}  # fmt: skip
    (out / "run.json").write_text(json.dumps(run, indent=2) + "\n")
    print(f"wrote {out} ({model.num_timesteps} agent steps in {wall:.0f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
