"""The ``usvhunt`` command line: list, show, run and reproduce scenarios.

Errors in user input print one clear message (naming the field or file) and exit with
status 2; a run that diverges exits with status 3 after saying when and which vehicle.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from .autopilot import GAIN_PRESETS
from .errors import ConfigError, SimulationDiverged, UsvhuntError
from .scenario import BUILTINS, get_scenario, scenario_to_toml

EXIT_USAGE, EXIT_DIVERGED = 2, 3


def _cmd_list(args: argparse.Namespace) -> int:
    width = max(len(n) for n in BUILTINS)
    for name, sc in BUILTINS.items():
        print(f"{name:<{width}}  {sc.description}")
    return 0


def _chosen(args: argparse.Namespace):
    """The scenario named on the command line, with --gains / --autopilot applied."""
    sc = get_scenario(args.scenario)
    if getattr(args, "gains", None):
        sc = sc.with_gains(args.gains)
    if getattr(args, "autopilot", None):
        sc = sc.with_autopilot(args.autopilot)
    return sc


def _cmd_show(args: argparse.Namespace) -> int:
    sys.stdout.write(scenario_to_toml(_chosen(args)))
    return 0


def _cmd_run(args: argparse.Namespace) -> int:
    from .metrics import summary_text
    from .output import write_json
    from .simulation import simulate

    sc = _chosen(args)
    result = simulate(sc)
    metrics = result.metrics()
    out = Path(args.out)
    write_json(out / "metrics.json", metrics)
    written = [out / "metrics.json"]
    if not args.no_figures:
        from .plots import save_figures

        written += save_figures(result, out)
    if args.netcdf:
        result.to_netcdf(out / "trajectory.nc")
        written.append(out / "trajectory.nc")
    if args.csv:
        result.to_csv(out / "trajectory.csv")
        written.append(out / "trajectory.csv")
    print(summary_text(metrics))
    print(f"wrote {', '.join(str(p) for p in written)}")
    return 0


def _cmd_reproduce(args: argparse.Namespace) -> int:
    from .reproduce import reproduce

    reproduce(args.out, figures=not args.no_figures)
    print(Path(args.out) / "comparison.md")
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser (exposed for documentation and tests)."""
    parser = argparse.ArgumentParser(
        prog="usvhunt",
        description="Cooperative hunting with underactuated surface vehicles.",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    p = sub.add_parser("list", help="list the built-in scenarios")
    p.set_defaults(func=_cmd_list)

    gains_help = f"gain preset: {' | '.join(GAIN_PRESETS)} (default: the scenario's)"
    autopilot_help = "inner loop: the paper's PID or the model-based one (default: scenario's)"
    p = sub.add_parser("show", help="print a scenario as TOML (runs unchanged with `run`)")
    p.add_argument("scenario", help="built-in name or TOML file")
    p.add_argument("--gains", choices=sorted(GAIN_PRESETS), help=gains_help)
    p.add_argument("--autopilot", choices=("pid", "model"), help=autopilot_help)
    p.set_defaults(func=_cmd_show)

    p = sub.add_parser("run", help="simulate one scenario; write metrics.json and figures")
    p.add_argument("scenario", help="built-in name or TOML file")
    p.add_argument("--gains", choices=sorted(GAIN_PRESETS), help=gains_help)
    p.add_argument("--autopilot", choices=("pid", "model"), help=autopilot_help)
    p.add_argument("--out", default="results", help="output directory (default: results)")
    p.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    p.add_argument("--netcdf", action="store_true", help="also write trajectory.nc")
    p.add_argument("--csv", action="store_true", help="also write trajectory.csv")
    p.set_defaults(func=_cmd_run)

    p = sub.add_parser("reproduce", help="run the paper's three cases with both presets")
    p.add_argument("--out", default="results/reproduce", help="output directory")
    p.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    p.set_defaults(func=_cmd_reproduce)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``usvhunt`` script; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except SimulationDiverged as exc:
        print(f"usvhunt: run stopped: {exc}", file=sys.stderr)
        return EXIT_DIVERGED
    except (ConfigError, UsvhuntError) as exc:
        print(f"usvhunt: error: {exc}", file=sys.stderr)
        return EXIT_USAGE


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
