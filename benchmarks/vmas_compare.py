"""usvhunt's batched environment against VMAS ``simple_spread`` and ``simple_tag``, side by side.

It measures, at the default substeps, how many sub-environments per second the batched
environment steps against VMAS ``simple_spread`` and ``simple_tag`` at the same B on the
same machine, in one run (docs/performance.md). VMAS pulls in torch, which the project does
not depend on, so VMAS runs in its own virtual environment, whose interpreter is the only
argument this script needs; it starts one worker process there (the snippet ``VMAS_WORKER``
below, passed with ``-c``) and asks it for one timed run at a time, while
:func:`usvhunt.envs.speed.env_bench` runs in this process. The two never run at the same
time: each round measures, for each thread count, usvhunt and then each VMAS case (the order
reversed every other round), so a change in host load hits both. Creating the VMAS
environment once, in a directory ``$VMAS_VENV`` of your choice outside the repository (torch
first, so that pip keeps the CPU build)::

    python3 -m venv "$VMAS_VENV"
    "$VMAS_VENV"/bin/pip install torch==2.13.0
    "$VMAS_VENV"/bin/pip install vmas==1.5.2     # needs numpy, pyglet<=1.5.27, gym, six

and measuring::

    python benchmarks/vmas_compare.py --vmas-python "$VMAS_VENV"/bin/python

Prints one JSON object per measurement (``"kind": "run"``), one summary object
(``"kind": "summary"``: best and median of each case over the rounds, and the median over
rounds of usvhunt's figure divided by VMAS's in the same round), then a table. Figures:
``env_steps_per_s`` (sub-environment steps per second), ``agent_steps_per_s`` (× agents:
hunters for usvhunt, all agents for VMAS), and for usvhunt ``physics_fraction`` (see
:mod:`usvhunt.envs.speed`). VMAS: ``vmas.make_env(scenario, num_envs=B, device="cpu",
continuous_actions=True, seed=...)``, ``env.step(actions)`` with a list of (B, 2) action
tensors, torch limited to each of ``--threads`` in turn (``torch.set_num_threads``; on a
busy 2-core host VMAS ``simple_spread`` at B = 1024 runs several times faster on one
thread than on two, so both are measured by default, and usvhunt on the same counts of
numba threads); sources: VMAS 1.5.2 from PyPI
(``vmas/make_env.py``, ``vmas/simulator/environment/environment.py``), Bettini et al.,
"VMAS: A Vectorized Multi-Agent Simulator for Collective Robot Learning", DARS 2022.
Nothing is downloaded; no figure here is a test.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
from typing import Any

from usvhunt.envs.speed import env_bench

# Runs in the VMAS interpreter. Protocol: one JSON line out when ready (versions) or on a
# failed import; then per request line in, one JSON line out. Environments are built, reset
# and warmed up once per (scenario, B) and then stepped on; VMAS's scenarios here have no
# horizon (max_steps=None), so no sub-environment is ever reset during timing.
VMAS_WORKER = r"""
import json, sys, time
try:
    import importlib.metadata as md
    import torch
    import vmas
except Exception as exc:
    print(json.dumps({"error": f"{type(exc).__name__}: {exc}"}), flush=True)
    sys.exit(3)
print(json.dumps({"ready": True, "torch": torch.__version__, "vmas": md.version("vmas"),
                  "python": sys.version.split()[0], "torch_max_threads": torch.get_num_threads()}),
      flush=True)
cache = {}
for line in sys.stdin:
    q = json.loads(line)
    key = (q["scenario"], q["batch"], q["policy"], q["steps"])
    if key not in cache:
        t0 = time.perf_counter()
        env = vmas.make_env(q["scenario"], num_envs=q["batch"], device="cpu",
                            continuous_actions=True, seed=q["seed"])
        obs = env.reset()
        g = torch.Generator().manual_seed(q["seed"])
        sizes = [env.get_agent_action_size(a) for a in env.agents]
        if q["policy"] == "zero":
            acts = [[torch.zeros(q["batch"], s) for s in sizes]]
        else:  # uniform in each agent's action range, drawn before timing
            acts = [[(2.0 * torch.rand(q["batch"], s, generator=g) - 1.0) * a.u_range
                     for s, a in zip(sizes, env.agents)] for _ in range(q["steps"])]
        for k in range(q["warmup"]):
            env.step(acts[k % len(acts)])
        cache[key] = (env, acts, time.perf_counter() - t0, obs[0].shape[-1])
    env, acts, setup_s, obs_size = cache[key]
    torch.set_num_threads(q["threads"])
    t0 = time.perf_counter()
    for k in range(q["steps"]):
        env.step(acts[k % len(acts)])
    rate = q["batch"] * q["steps"] / (time.perf_counter() - t0)
    print(json.dumps({"env_steps_per_s": rate, "agent_steps_per_s": rate * env.n_agents,
                      "agents": env.n_agents, "obs_size": int(obs_size),
                      "dt": env.world.dt, "substeps": env.world._substeps,
                      "setup_s": setup_s}), flush=True)
"""

SETUP_HINT = (
    "create it once, in a directory $VMAS_VENV outside the repository (torch first, so that "
    "pip keeps the CPU build):\n"
    '  python3 -m venv "$VMAS_VENV"\n'
    '  "$VMAS_VENV"/bin/pip install torch==2.13.0\n'
    '  "$VMAS_VENV"/bin/pip install vmas==1.5.2\n'
    'then pass --vmas-python "$VMAS_VENV"/bin/python'
)


class VmasWorker:
    """One VMAS worker process in another interpreter, asked for one timed run at a time."""

    def __init__(self, python: str, threads: int) -> None:
        # The thread pool's size is fixed at start: the largest count asked for.
        env = dict(os.environ, OMP_NUM_THREADS=str(threads), MKL_NUM_THREADS=str(threads))
        self.proc = subprocess.Popen(
            [python, "-c", VMAS_WORKER],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            text=True,
            env=env,
        )
        self.info = self._read()
        if "error" in self.info:
            self.close()
            raise SystemExit(f"{python} cannot import torch and vmas ({self.info['error']});\n"
                             + SETUP_HINT)  # fmt: skip

    def _read(self) -> dict[str, Any]:
        line = self.proc.stdout.readline()
        if not line:
            code = self.proc.wait()
            raise SystemExit(f"the VMAS worker exited (code {code}) without answering")
        return json.loads(line)

    def run(self, **request: Any) -> dict[str, Any]:
        """Send one request (scenario, batch, steps, warmup, policy, seed); its result."""
        self.proc.stdin.write(json.dumps(request) + "\n")
        self.proc.stdin.flush()
        return self._read()

    def close(self) -> None:
        """End the worker: closing its input ends its request loop."""
        if self.proc.stdin:
            self.proc.stdin.close()
        self.proc.wait(timeout=60)


def check_interpreter(python: str | None) -> str:
    """The VMAS interpreter's path, or exit with how to create it (nothing is downloaded)."""
    if python is None:
        raise SystemExit("--vmas-python is required: the interpreter of a virtual environment "
                         "with torch and vmas;\n" + SETUP_HINT)  # fmt: skip
    if not (os.path.isfile(python) and os.access(python, os.X_OK)):
        raise SystemExit(f"VMAS interpreter not found or not executable: {python};\n" + SETUP_HINT)
    return python


def summarise(runs: list[dict[str, Any]]) -> dict[str, Any]:
    """Best and median env-steps/s per case, and usvhunt/VMAS ratios within each round.

    The ratio of a VMAS case is usvhunt's env-steps/s at the same thread count in the same
    round over the VMAS case's, median over rounds (figures taken minutes apart on a shared
    host are not compared).
    """
    cases: dict[str, list[dict[str, Any]]] = {}
    for r in runs:
        cases.setdefault(r["case"], []).append(r)
    out: dict[str, Any] = {}
    for case, rs in cases.items():
        rates = [r["env_steps_per_s"] for r in rs]
        best = max(rs, key=lambda r: r["env_steps_per_s"])
        out[case] = {
            "sim": best["sim"],
            "batch": best["batch"],
            "threads": best["threads"],
            "agents": best["agents"],
            "env_steps_per_s_best": best["env_steps_per_s"],
            "env_steps_per_s_median": statistics.median(rates),
            "env_steps_per_s_runs": rates,
            "agent_steps_per_s_best": best["agent_steps_per_s"],
        }
        if best["sim"] == "usvhunt":
            kern = [r["kernel_vehicle_steps_per_s"] for r in rs]
            n, sub = best["agents"], best["substeps"]
            out[case]["physics_fraction"] = max(rates) * n * sub / max(kern)
            out[case]["physics_fraction_runs"] = [r["physics_fraction"] for r in rs]
    usv = {(r["round"], r["threads"]): r["env_steps_per_s"] for r in runs if r["sim"] == "usvhunt"}
    for case, rs in cases.items():
        ratios = [
            usv[r["round"], r["threads"]] / r["env_steps_per_s"]
            for r in rs
            if r["sim"] == "vmas" and (r["round"], r["threads"]) in usv
        ]
        if ratios:
            out[case]["usvhunt_over_this_median"] = statistics.median(ratios)
    return out


def table(summary: dict[str, Any]) -> str:
    """A readable table of :func:`summarise`'s result."""
    lines = [
        "| case | B | threads | agents | env-steps/s best (median) | agent-steps/s best "
        "| usvhunt / this, same threads and round (median) |",
        "|---|---|---|---|---|---|---|",
    ]
    for case, s in summary.items():
        ratio = s.get("usvhunt_over_this_median")
        if s["sim"] == "usvhunt":
            last = f"physics fraction {s['physics_fraction']:.2f}"
        else:
            last = f"{ratio:.3g}" if ratio is not None else ""
        lines.append(
            f"| {case} | {s['batch']} | {s['threads']} | {s['agents']} | "
            f"{s['env_steps_per_s_best']:.3g} ({s['env_steps_per_s_median']:.3g}) | "
            f"{s['agent_steps_per_s_best']:.3g} | {last} |"
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--vmas-python", help="interpreter of a virtual environment with vmas")
    p.add_argument("--batch", type=int, default=1024, help="sub-environments B")
    p.add_argument(
        "--threads", type=int, nargs="+", default=[2, 1], help="numba and torch thread counts"
    )
    p.add_argument("--rounds", type=int, default=3, help="alternating rounds")
    p.add_argument("--steps", type=int, default=250, help="usvhunt env steps per round")
    p.add_argument("--vmas-steps", type=int, default=200, help="VMAS env steps per round")
    p.add_argument("--warmup", type=int, default=30, help="untimed VMAS steps after reset")
    p.add_argument("--substeps", type=int, default=10, help="usvhunt RK4 steps per env step")
    p.add_argument("--policy", choices=("zero", "random"), default="zero", help="actions")
    p.add_argument("--seed", type=int, default=0, help="starts and random actions")
    p.add_argument(
        "--single",
        action=argparse.BooleanOptionalAction,
        default=True,
        help="also VMAS with one environment (--vmas-steps // 4 steps)",
    )
    args = p.parse_args(argv)
    python = check_interpreter(args.vmas_python)
    worker = VmasWorker(python, max(args.threads))
    print(json.dumps({"kind": "vmas_worker", **worker.info}), flush=True)
    batches = [args.batch, 1] if args.single and args.batch > 1 else [args.batch]
    order: list[tuple[str, int, int]] = []
    for t in args.threads:
        order.append(("usvhunt", args.batch, t))
        order += [(sc, b, t) for b in batches for sc in ("simple_spread", "simple_tag")]
    runs: list[dict[str, Any]] = []
    try:
        for rnd in range(args.rounds):
            for sim, b, t in order if rnd % 2 == 0 else order[::-1]:
                if sim == "usvhunt":
                    r = env_bench(
                        batch=b, threads=t, substeps=args.substeps, steps=args.steps,
                        repeats=1, seed=args.seed, policy=args.policy,
                    )  # fmt: skip
                    r.update(sim="usvhunt", case=f"usvhunt B={b} T={t}", agents=r["hunters"])
                else:
                    steps = args.vmas_steps if b > 1 else max(args.vmas_steps // 4, 1)
                    r = worker.run(
                        scenario=sim, batch=b, steps=steps, warmup=args.warmup,
                        policy=args.policy, seed=args.seed, threads=t,
                    )  # fmt: skip
                    r.update(sim="vmas", case=f"vmas {sim} B={b} T={t}", scenario=sim,
                             batch=b, steps=steps, threads=t, policy=args.policy)  # fmt: skip
                runs.append({"kind": "run", "round": rnd, **r})
                print(json.dumps(runs[-1]), flush=True)
    finally:
        worker.close()
    summary = summarise(runs)
    print(json.dumps({"kind": "summary", "policy": args.policy, "cases": summary}), flush=True)
    print(table(summary))
    return 0


if __name__ == "__main__":
    sys.exit(main())
