"""The ``usvhunt`` command line: list, show, run, reproduce, sweep and bench.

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

EXIT_USAGE, EXIT_DIVERGED, EXIT_INTERRUPTED = 2, 3, 130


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


def _cmd_sweep(args: argparse.Namespace) -> int:
    from . import sweep

    bar = None

    def progress_bar(total: int):
        nonlocal bar
        if args.quiet or not sys.stderr.isatty():
            return None
        from tqdm import tqdm

        bar = tqdm(total=total, unit="run", file=sys.stderr, smoothing=0.1)
        return bar.update

    options = {
        "workers": args.workers,
        "scheduler": args.scheduler,
        "threads": args.threads,
        "figures": not args.no_figures,
    }
    out = Path(args.resume if args.resume is not None else args.out)
    try:
        if args.resume is not None:
            if args.target is not None:
                raise ConfigError("give either SCENARIO_OR_SPEC or --resume DIR, not both")
            given = {"--runs": args.runs, "--seed": args.seed, "--chunk-size": args.chunk_size}
            for flag, value in given.items():
                if value is not None:
                    raise ConfigError(
                        f"{flag} {value}: a resumed sweep keeps the runs, seed and chunking "
                        f"recorded in {out / 'sweep.json'}"
                    )
            progress = progress_bar(sweep.resume_total(out))
            result = sweep.resume_sweep(out, progress=progress, **options)
        else:
            if args.target is None:
                raise ConfigError("SCENARIO_OR_SPEC is required (or --resume DIR)")
            if sweep.is_spec_file(args.target):
                spec, base = sweep.load_spec(args.target)
                given = {"runs": args.runs, "seed": args.seed}
                changes = {k: v for k, v in given.items() if v is not None}
                if changes:
                    spec = sweep.spec_from_dict({**spec.model_dump(), **changes})
            else:
                spec, base = sweep.spec_for_scenario(
                    args.target, runs=args.runs or 100, seed=args.seed or 0
                )
            progress = progress_bar(spec.total_runs)
            result = sweep.run_sweep(
                spec, base, out, chunk_size=args.chunk_size, progress=progress, **options
            )
    except KeyboardInterrupt:
        print(
            f"usvhunt: sweep interrupted; finished chunks are kept, resume with "
            f"`usvhunt sweep --resume {out}`",
            file=sys.stderr,
        )
        return EXIT_INTERRUPTED
    finally:
        if bar is not None:
            bar.close()
    s = result.summary
    rate = "n/a" if s["success_rate"] is None else f"{100 * s['success_rate']:.1f} %"
    print(
        f"{s['runs']} runs ({result.computed} chunks computed, {result.skipped} resumed): "
        f"{s['settled']} settled ({rate}), {s['failed']} failed, {s['invalid']} invalid"
    )
    print(f"wrote {out / 'runs.parquet'}, {out / 'summary.json'}")
    return 0


def _cmd_bench(args: argparse.Namespace) -> int:
    import json

    from .bench import bench, bench_text

    result = bench(batch=args.batch, steps=args.steps, threads=args.threads, lanes=args.lanes)
    print(json.dumps(result) if args.json else bench_text(result))
    return 0


def _progress_bar(label: str):
    """A one-line text progress bar on stderr (when it is a terminal), or None."""
    if not sys.stderr.isatty():
        return None

    def update(done: int, total: int) -> None:
        width = 30
        filled = round(width * done / total)
        end = "\n" if done == total else ""
        print(
            f"\r{label} [{'#' * filled}{'.' * (width - filled)}] {done}/{total}",
            end=end, file=sys.stderr, flush=True,
        )  # fmt: skip

    return update


def _out_file(args: argparse.Namespace, suffixes: tuple[str, ...], what: str) -> Path:
    """``--out`` as a path, refused unless it ends in one of ``suffixes``."""
    out = Path(args.out)
    if out.suffix.lower() not in suffixes:
        raise ConfigError(
            f"--out: {what} file must end in {' or '.join(suffixes)}, got {args.out!r}"
        )
    return out


def _cmd_animate(args: argparse.Namespace) -> int:
    from .animation import animate, frame_times
    from .simulation import simulate

    sc = _chosen(args)
    out = _out_file(args, (".gif", ".mp4"), "animation")
    result = simulate(sc)
    n_frames = frame_times(sc.t_final, fps=args.fps, speed=args.speed).size
    progress = None if args.quiet or n_frames < 50 else _progress_bar("frames")
    written = animate(result, out, fps=args.fps, speed=args.speed, size=args.size,
                      progress=progress)  # fmt: skip
    if written != out:
        print(f"usvhunt: ffmpeg not found, wrote a GIF instead of {out}", file=sys.stderr)
    print(f"wrote {written} ({n_frames} frames)")
    return 0


def _cmd_report(args: argparse.Namespace) -> int:
    from .report import write_report
    from .simulation import simulate

    sc = _chosen(args)
    out = _out_file(args, (".html", ".htm"), "report")
    result = simulate(sc)
    options = {"fps": args.fps, "speed": args.speed}
    write_report(result, out, animation=args.animation, animation_options=options)
    print(f"wrote {out}")
    return 0


def _positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not value > 0 or value == float("inf"):
        raise argparse.ArgumentTypeError(f"expected a finite number > 0, got {text!r}")
    return value


def _int_at_least(minimum: int):
    """An argparse type: an integer >= ``minimum``."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
        if value < minimum:
            raise argparse.ArgumentTypeError(f"expected an integer >= {minimum}, got {text!r}")
        return value

    return parse


_positive_int, _nonnegative_int = _int_at_least(1), _int_at_least(0)


def _scenario_arguments(p: argparse.ArgumentParser) -> None:
    """The scenario and the two changes to it that show, run, animate and report take."""
    gains_help = f"gain preset: {' | '.join(GAIN_PRESETS)} (default: the scenario's)"
    autopilot_help = "inner loop: the paper's PID or the model-based one (default: scenario's)"
    p.add_argument("scenario", help="built-in name or TOML file")
    p.add_argument("--gains", choices=sorted(GAIN_PRESETS), help=gains_help)
    p.add_argument("--autopilot", choices=("pid", "model"), help=autopilot_help)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser (exposed for documentation and tests)."""
    parser = argparse.ArgumentParser(
        prog="usvhunt",
        description="Cooperative hunting with underactuated surface vehicles.",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    p = sub.add_parser("list", help="list the built-in scenarios")
    p.set_defaults(func=_cmd_list)

    p = sub.add_parser("show", help="print a scenario as TOML (runs unchanged with `run`)")
    _scenario_arguments(p)
    p.set_defaults(func=_cmd_show)

    p = sub.add_parser("run", help="simulate one scenario; write metrics.json and figures")
    _scenario_arguments(p)
    p.add_argument("--out", default="results", help="output directory (default: results)")
    p.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    p.add_argument("--netcdf", action="store_true", help="also write trajectory.nc")
    p.add_argument("--csv", action="store_true", help="also write trajectory.csv")
    p.set_defaults(func=_cmd_run)

    p = sub.add_parser("reproduce", help="run the paper's three cases with both presets")
    p.add_argument("--out", default="results/reproduce", help="output directory")
    p.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    p.set_defaults(func=_cmd_reproduce)

    p = sub.add_parser(
        "sweep",
        help="Monte Carlo sweep: runs.parquet, summary.json and figures (docs/sweeps.md)",
    )
    p.add_argument(
        "target",
        nargs="?",
        metavar="SCENARIO_OR_SPEC",
        help="built-in name, scenario TOML, or sweep spec TOML (a file with a `base` key)",
    )
    p.add_argument("--runs", type=_positive_int, help="number of runs (default 100)")
    p.add_argument("--seed", type=_nonnegative_int, help="root seed (default 0)")
    p.add_argument("--out", default="results/sweep", help="output directory")
    p.add_argument("--resume", metavar="DIR", help="finish the interrupted sweep in DIR")
    p.add_argument(
        "--workers",
        type=_nonnegative_int,
        help="Dask LocalCluster workers (default: one per core; 0: run in this process)",
    )
    p.add_argument("--scheduler", metavar="tcp://HOST:PORT", help="use this Dask cluster")
    p.add_argument(
        "--threads",
        type=_positive_int,
        help="numba threads per chunk (default: all cores in-process, 1 per Dask worker)",
    )
    p.add_argument("--chunk-size", type=_positive_int, help="runs per chunk")
    p.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_cmd_sweep)

    p = sub.add_parser("bench", help="measure the engine's throughput (vehicle-steps/s)")
    p.add_argument("--batch", type=_positive_int, default=1000, help="scenarios B")
    p.add_argument("--steps", type=_positive_int, default=1000, help="RK4 steps S")
    p.add_argument("--threads", type=_positive_int, help="numba threads (default: all cores)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument(
        "--lanes",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="force (--lanes) or forbid (--no-lanes) the kernel vectorised across scenarios "
        "(default: used from 16 scenarios on)",
    )
    p.set_defaults(func=_cmd_bench)

    p = sub.add_parser("animate", help="simulate a scenario and write a GIF or MP4 animation")
    _scenario_arguments(p)
    p.add_argument("--out", required=True, help="FILE.gif, or FILE.mp4 (needs ffmpeg; else a GIF)")
    p.add_argument("--fps", type=_positive_float, default=15.0, help="frames per second")
    p.add_argument(
        "--speed", type=_positive_float, default=10.0, help="simulated seconds per second"
    )
    p.add_argument("--size", type=_positive_int, default=480, help="frame size in pixels")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_cmd_animate)

    p = sub.add_parser("report", help="simulate a scenario and write a one-file HTML report")
    _scenario_arguments(p)
    p.add_argument("--out", required=True, help="FILE.html")
    p.add_argument("--animation", action="store_true", help="embed the GIF animation")
    p.add_argument("--fps", type=_positive_float, default=15.0, help="animation frames per second")
    p.add_argument(
        "--speed", type=_positive_float, default=10.0, help="simulated seconds per second"
    )
    p.set_defaults(func=_cmd_report)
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
