"""A learned policy against the analytic laws, run as laws, paired on the same seeded starts.

Every controller is a hunting law part run by the compiled kernel (``usvhunt.simulate``'s
closed loop): the paper's law (``paper``, tuned gains), the other analytic laws given with
``--laws``, and the learned residual policy (``learned``, :mod:`usvhunt.laws.learned`,
the policy file given). For each scenario, ``--runs`` starts are drawn as the training
environment draws them (``examples/train_ppo.py``'s ``env_options``: hunters displaced by
up to ±2 m, headings uniform, start distance scaled by 0.6–1.6, the disturbance redrawn),
start b from child b of ``numpy.random.SeedSequence(--seed)`` — a seed that no training
run used — and every controller runs from the same starts (common random numbers).

Measures per run (``usvhunt.simulation.metrics.metrics_of_run``, the ``metrics.json`` of
``usvhunt run``): settled (the scenario's criterion), settling time [s], final distance and
bearing errors (max over hunters), control effort ∫(τ1² + τ3²)dt per hunter [N²·s]. The
learned policy is compared with each law by ``usvhunt.analysis``: the exact McNemar test on
success, the Wilcoxon signed-rank test and the Hodges–Lehmann shift (95 % interval) on
settling time (pairs where both settled), final errors and effort.

Writes ``evaluation.json`` (every table) and ``evaluation.md`` (the tables of
docs/learning.md) to ``--out``. Usage::

    python examples/evaluate_policy.py src/usvhunt/laws/policies/residual-ppo.npz --out DIR
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
from pathlib import Path

import numpy as np

from usvhunt.analysis import mcnemar, signed_rank
from usvhunt.envs.core import BatchCore
from usvhunt.laws.learned import LearnedLawParams
from usvhunt.parts import Choice
from usvhunt.scenario import get_scenario
from usvhunt.simulation import run_batch, scenario_arrays, stack_arrays
from usvhunt.simulation.metrics import metrics_of_run

sys.path.insert(0, str(Path(__file__).resolve().parent))
from train_ppo import env_options

#: The scenarios: the paper's three, then families where the paper's law lags.
SCENARIOS = ("paper-constant", "paper-sinusoidal", "paper-disturbed", "current",
             "noisy-sensing", "saturated")  # fmt: skip
#: The evaluation seed (training uses seeds 0, 1, 2, ... with SeedSequence(seed + b)).
EVAL_SEED = 20261225


def starts(sc, runs: int, seed: int):
    """The ``runs`` start states (B, N, 8) and disturbances, drawn as the training env does."""
    core = BatchCore(sc, dataclasses.replace(env_options(), gains=None), batch=runs)
    core.reset(list(np.random.SeedSequence(seed).spawn(runs)))
    return core.arrays.hunters.copy(), core.arrays.disturbance.copy()


def run_law(sc, law: Choice, hunters, disturbance) -> list[dict]:
    """Every start run with ``law``: one metrics dictionary per run."""
    sc = dataclasses.replace(sc, law=law)
    one = scenario_arrays(sc)
    arrays = stack_arrays([one] * hunters.shape[0])
    arrays.hunters[:] = hunters
    arrays.disturbance[:] = disturbance
    tol = (sc.settling.distance, sc.settling.bearing, sc.settling.hold)
    out = run_batch(sc.kernel_config(), arrays, dt=sc.dt, n_steps=sc.n_steps,
                    record_every=None, tol=tol, parallel=True)  # fmt: skip
    return [
        metrics_of_run(
            sc,
            out.stats[b],
            out.status[b],
            out.hunters[-1, b],
            out.signals[-1, b],
            out.invader[-1, b],
        )
        for b in range(hunters.shape[0])
    ]


def columns(metrics: list[dict]) -> dict[str, np.ndarray]:
    """The measures of a list of runs as arrays."""

    def get(key):
        return np.array([np.nan if m[key] is None else m[key] for m in metrics], dtype=float)

    t = get("settling_time_s")

    def worst(key):
        return np.array([max(np.abs(m[key])) for m in metrics])

    return {
        "settled": np.isfinite(t),
        "settling_time_s": t,
        "final_distance_error_m": worst("final_distance_error_m"),
        "final_bearing_error_rad": worst("final_bearing_error_rad"),
        "control_effort": get("control_effort"),
    }


def summary(c: dict[str, np.ndarray]) -> dict:
    t = c["settling_time_s"]
    return {
        "settled": float(c["settled"].mean()),
        "settling_time_median_s": float(np.nanmedian(t)) if np.isfinite(t).any() else None,
        "final_distance_error_median_m": float(np.median(c["final_distance_error_m"])),
        "final_bearing_error_median_rad": float(np.median(c["final_bearing_error_rad"])),
        "control_effort_median": float(np.median(c["control_effort"])),
    }


def paired(ref: dict[str, np.ndarray], cand: dict[str, np.ndarray]) -> dict:
    out = {"success": mcnemar(ref["settled"], cand["settled"]).as_dict()}
    for key in ("settling_time_s", "final_distance_error_m", "final_bearing_error_rad",
                "control_effort"):  # fmt: skip
        out[key] = signed_rank(ref[key], cand[key]).as_dict()
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("policy", help="a policy file (.npz) of the learned law")
    p.add_argument("--out", required=True)
    p.add_argument("--runs", type=int, default=100)
    p.add_argument("--seed", type=int, default=EVAL_SEED)
    p.add_argument("--scenarios", default=",".join(SCENARIOS))
    p.add_argument("--laws", default="paper,standoff,fixed-time,distributed",
                   help="analytic laws to compare with (the first is the reference)")  # fmt: skip
    p.add_argument(
        "--other-laws-on",
        default="current,noisy-sensing,saturated",
        help="scenarios on which the laws after the first also run",
    )
    args = p.parse_args(argv)
    t0 = time.perf_counter()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    laws = args.laws.split(",")
    others_on = set(args.other_laws_on.split(","))
    result: dict = {"policy": str(args.policy), "runs": args.runs, "seed": args.seed,
                    "scenarios": {}}  # fmt: skip
    learned = Choice("law", "learned", LearnedLawParams(policy=str(args.policy)))
    for name in args.scenarios.split(","):
        sc = get_scenario(name).with_gains("tuned")
        hunters, disturbance = starts(sc, args.runs, args.seed)
        cols = {"learned": columns(run_law(sc, learned, hunters, disturbance))}
        for law in laws if name in others_on else laws[:1]:
            cols[law] = columns(run_law(sc, Choice("law", law), hunters, disturbance))
        entry = {"summary": {k: summary(c) for k, c in cols.items()}}
        others = [law for law in cols if law != "learned"]
        entry["paired"] = {law: paired(cols[law], cols["learned"]) for law in others}
        result["scenarios"][name] = entry
        print(name, json.dumps(entry["summary"]), flush=True)
    result["wall_s"] = round(time.perf_counter() - t0, 1)
    (out / "evaluation.json").write_text(json.dumps(result, indent=1) + "\n")
    (out / "evaluation.md").write_text(markdown(result))
    print(f"wrote {out} in {result['wall_s']} s")
    return 0


def _f(v, fmt=".3g"):
    return "—" if v is None else format(v, fmt)


def markdown(result: dict) -> str:
    """The tables of docs/learning.md from ``evaluation.json``'s dictionary."""
    lines = [
        "| scenario | controller | settled | t_settle median [s] | final max e_l [m] | "
        "final max e_α [rad] | effort [N²·s] |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    for name, entry in result["scenarios"].items():
        for ctrl, s in entry["summary"].items():
            lines.append(
                f"| {name} | {ctrl} | {100 * s['settled']:.0f} % | "
                f"{_f(s['settling_time_median_s'], '.1f')} | "
                f"{_f(s['final_distance_error_median_m'])} | "
                f"{_f(s['final_bearing_error_median_rad'])} | {_f(s['control_effort_median'])} |"
            )
    lines += ["", "| scenario | learned against | success: only law / only learned, p (McNemar) | "
              "Δ t_settle [s] (HL, 95 % CI), p | Δ final e_l [m], p | Δ effort, p |",
              "| --- | --- | --- | --- | --- | --- |"]  # fmt: skip
    for name, entry in result["scenarios"].items():
        for law, pr in entry["paired"].items():
            s, t = pr["success"], pr["settling_time_s"]
            e, f = pr["final_distance_error_m"], pr["control_effort"]

            def hl(d):
                if d["shift"] is None:
                    return "—"
                return (f"{d['shift']:.3g} ({d['ci_low']:.3g}, {d['ci_high']:.3g}), "
                        f"p = {d['p_value']:.2g}")  # fmt: skip

            lines.append(
                f"| {name} | {law} | {s['only_reference']} / {s['only_candidate']}, "
                f"p = {s['p_value']:.2g} | {hl(t)} | {hl(e)} | {hl(f)} |"
            )
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    raise SystemExit(main())
