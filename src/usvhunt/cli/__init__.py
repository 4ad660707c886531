"""The ``usvhunt`` command line: list, show, run, reproduce, sweep, speed, animate, report.

Every mistake in the input (a misspelt option, a bad value, an ``--out`` that cannot be
written) prints one line ``usvhunt: error: ...`` naming the option or field and exits with
status 2, checked before anything runs; a run that diverges exits with status 3 after
saying when and which vehicle; Ctrl-C exits with status 130 and one line. Outputs are
written whole or not at all: an output directory is built beside its final name and
renamed into place at the end.
"""

from __future__ import annotations

import argparse
import difflib
import os
import re
import shlex
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

from .. import __version__
from ..control.autopilot import GAIN_PRESETS
from ..errors import ConfigError, SimulationDiverged, UsvhuntError

# The compile notice, shared with the RL environments.
from ..output import COMPILE_ESTIMATE  # noqa: F401  (named here as before)
from ..output import CompileNotice as _CompileNotice
from ..scenario import BUILTINS, get_scenario, scenario_to_toml
from ..studies import manoeuvre

EXIT_USAGE, EXIT_DIVERGED, EXIT_INTERRUPTED, EXIT_BROKEN_PIPE = 2, 3, 130, 141


class _InterruptWhileCompiling:
    """Ctrl-C during a compilation ends the process at once, leaving nothing half-written.

    A KeyboardInterrupt raised while numba compiles can land in a callback that LLVM makes
    into Python, where it is printed and swallowed, and the command then ran on for many
    minutes; and LLVM's long passes do not return to Python for seconds. So SIGINT is also
    written to a wake-up socket (:func:`signal.set_wakeup_fd`, done by the interpreter's C
    handler, whatever the main thread is doing), and a watcher thread that reads it ends
    the process when a compilation is under way: it removes the temporary outputs
    (:func:`usvhunt.output.discard_pending`; nothing is written to a final name during a
    compilation), prints one line and exits with 130. Outside compilations it does nothing
    and the main thread's KeyboardInterrupt does the usual work.
    """

    def __init__(self, notice: _CompileNotice, message: Callable[[], str]) -> None:
        self.notice = notice
        self.message = message
        self.previous: int | None = None
        self.sockets = None
        self.thread = None
        self.stopping = False

    def __enter__(self) -> _InterruptWhileCompiling:
        import signal
        import socket
        import threading

        if threading.current_thread() is not threading.main_thread():
            return self  # set_wakeup_fd works in the main thread only
        self.sockets = socket.socketpair()
        for s in self.sockets:
            s.setblocking(False)
        self.previous = signal.set_wakeup_fd(self.sockets[1].fileno(), warn_on_full_buffer=False)
        self.thread = threading.Thread(target=self._watch, daemon=True, name="usvhunt-sigint")
        self.thread.start()
        return self

    def _watch(self) -> None:
        import select
        import signal

        reader = self.sockets[0]
        while True:
            try:
                select.select([reader], [], [])
                data = reader.recv(64)
            except (OSError, ValueError):
                return
            if not data or self.stopping:
                return
            if signal.SIGINT in data and self.notice.depth > 0:
                from ..output import discard_pending

                discard_pending()
                sys.stderr.write(f"usvhunt: interrupted while compiling{self.message()}\n")
                sys.stderr.flush()
                os._exit(EXIT_INTERRUPTED)

    def __exit__(self, *exc) -> None:
        import signal

        if self.sockets is None:
            return
        signal.set_wakeup_fd(self.previous if self.previous is not None else -1)
        self.stopping = True
        try:
            self.sockets[1].send(b"\0")  # wake the watcher so that it ends
        except OSError:
            pass
        self.thread.join(timeout=1.0)
        for s in self.sockets:
            s.close()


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


def _default_out(args: argparse.Namespace) -> str:
    """``--out``, or ``results/<scenario>`` (a file's stem for a TOML file)."""
    if args.out is not None:
        return args.out
    name = Path(args.scenario).stem if args.scenario.endswith(".toml") else args.scenario
    return str(Path("results") / name)


def _tuned_hint(args: argparse.Namespace, sc, metrics: dict, out: str) -> str | None:
    """When the paper's printed gains do not settle, the same run with ``tuned`` gains.

    A real second simulation (only the gains change, so the compiled kernel is reused);
    returns the lines to print, naming both results and the command that gives the second.
    """
    from ..simulation import simulate

    if metrics["settling_time_s"] is not None or sc.gains_label != "paper":
        return None
    command = ["usvhunt", "run", args.scenario, "--gains", "tuned"]
    if args.autopilot:
        command += ["--autopilot", args.autopilot]
    command += ["--out", f"{out}-tuned"]
    try:
        tuned = simulate(sc.with_gains("tuned")).metrics()
    except SimulationDiverged as exc:
        found = f"with --gains tuned the run diverges too ({exc})"
    else:
        settle = tuned["settling_time_s"]
        found = (
            f"with --gains tuned the same scenario settles at {settle:.2f} s"
            if settle is not None
            else "with --gains tuned it does not settle either "
            f"(criterion held for the last {tuned['final_hold_s']:.2f} s)"
        )
    return (
        f"note: the paper's printed gains do not settle this run in {sc.t_final:g} s "
        f"(docs/errata.md §10 says why);\n      {found}:\n      {shlex.join(command)}"
    )


def _cmd_run(args: argparse.Namespace) -> int:
    from ..output import atomic_dir, check_output_dir, write_json
    from ..simulation import simulate
    from ..simulation.metrics import summary_text

    sc = _chosen(args)
    out = check_output_dir(_default_out(args), force=args.force, marker="metrics.json")
    result = simulate(sc)
    metrics = result.metrics()
    hint = _tuned_hint(args, sc, metrics, str(out))
    with atomic_dir(out) as tmp:
        write_json(tmp / "metrics.json", metrics)
        written = [tmp / "metrics.json"]
        if not args.no_figures:
            from ..viz.plots import save_figures

            written += save_figures(result, tmp)
        if args.netcdf:
            result.to_netcdf(tmp / "trajectory.nc")
            written.append(tmp / "trajectory.nc")
        if args.csv:
            result.to_csv(tmp / "trajectory.csv")
            written.append(tmp / "trajectory.csv")
        names = [str(p.relative_to(tmp)) for p in written]
    print(summary_text(metrics))
    if hint:
        print(hint)
    print(f"wrote {out}: {', '.join(names)}")
    return 0


def _cmd_reproduce(args: argparse.Namespace) -> int:
    from ..output import atomic_dir, check_output_dir
    from ..studies.reproduce import reproduce

    out = check_output_dir(args.out, force=args.force, marker="comparison.md")
    with atomic_dir(out) as tmp:
        reproduce(tmp, figures=not args.no_figures)
    print(f"wrote {out / 'comparison.md'} and the runs beside it")
    return 0


def _cmd_sweep(args: argparse.Namespace) -> int:
    from .. import sweep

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
    out = _sweep_out(args)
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
            if args.gains is not None or args.autopilot is not None:
                spec = sweep.with_choices(spec, gains=args.gains, autopilot=args.autopilot)
            progress = progress_bar(spec.total_runs)
            result = sweep.run_sweep(
                spec, base, out, chunk_size=args.chunk_size, progress=progress, **options
            )
    except KeyboardInterrupt:
        if bar is not None:
            bar.close()
            bar = None
        print(f"usvhunt: sweep interrupted{_sweep_left(out)}", file=sys.stderr)
        return EXIT_INTERRUPTED
    finally:
        if bar is not None:
            bar.close()
    s = result.summary
    rate = "n/a" if s["success_rate"] is None else f"{100 * s['success_rate']:.1f} %"
    if s["small_sample"]:
        low, high = s["success_rate_ci95"]
        rate += f", small sample: 95 % interval {100 * low:.0f}-{100 * high:.0f} %"
    print(
        f"{s['runs']} runs ({result.computed} chunks computed, {result.skipped} resumed): "
        f"{s['settled']} settled ({rate}), {s['failed']} failed, {s['invalid']} invalid"
    )
    from ..analysis.compare import comparison_lines

    for c in s["comparisons"]:
        label = f"{_point_label(c['candidate'])} vs {_point_label(c['reference'])}"
        print("\n".join(comparison_lines(c, label)))
    chunks = len(list((out / "chunks").glob("chunk-*.parquet")))
    files = ", ".join(str(p) for p in result.files)
    print(f"wrote {files} and {chunks} chunk{'s' * (chunks != 1)} in {out / 'chunks'}")
    return 0


def _point_label(values: dict) -> str:
    return ", ".join(f"{k}={v}" for k, v in values.items())


def _cmd_benchmark(args: argparse.Namespace) -> int:
    from . import benchmark

    if args.map:  # failure maps instead of the leaderboard
        from . import failure_map

        return failure_map.command(args)

    out = Path(args.out)
    lists = (args.laws, args.vessels, args.scenarios)
    # No lists on a benchmark directory: rebuild its leaderboard from the cells it holds.
    rebuild = all(v is None for v in lists) and (out / benchmark.MANIFEST).is_file()
    collision = args.collision
    if collision is None and not rebuild:
        collision = benchmark.recorded_collision(out) if out.is_dir() else None
    spec = None
    if not rebuild:
        spec = benchmark.spec_from_args(*lists, args.runs, args.seed, collision)
    bar = None
    if not args.quiet and sys.stderr.isatty():
        from tqdm import tqdm

        total = None if spec is None else len(spec.cells) * spec.runs
        bar = tqdm(total=total, unit="run", file=sys.stderr)

    def progress(cell: str, n: int) -> None:
        if bar is not None:
            bar.set_description(cell)
            bar.update(n)

    try:
        board = benchmark.run_benchmark(
            spec, out, workers=args.workers, scheduler=args.scheduler, threads=args.threads,
            progress=progress, figures=not args.no_figures, reference=args.reference,
            collision_m=collision, runs=args.runs if rebuild else None,
            seed=args.seed if rebuild else None,
        )  # fmt: skip
    except KeyboardInterrupt:
        print(
            f"usvhunt: benchmark interrupted; finished cells are kept: run the same command "
            f"again to finish it in {out}",
            file=sys.stderr,
        )
        return EXIT_INTERRUPTED
    finally:
        if bar is not None:
            bar.close()
    frame = board.cells
    what = "rebuilt from its cells" if rebuild else f"{len(spec.cells)} cells run or reused"
    print(f"benchmark: {len(frame)} cells ({what}) -> {out / 'leaderboard.md'}")
    best = frame.sort_values(["success_rate"], ascending=False, kind="stable")
    for r in best.groupby("family", sort=False).head(1).itertuples():
        rate = benchmark.rate_text(r.successes, r.runs, r.success_ci_low, r.success_ci_high)
        if r.successes:
            print(f"  {r.family:11} best success: {r.law} / {r.vessel} {rate}")
        else:
            n = int((frame["family"] == r.family).sum())
            print(
                f"  {r.family:11} no success in any of its {n} cells ({r.law} / {r.vessel} {rate})"
            )
    if board.unfinished:
        names = ", ".join(c.label for c in board.unfinished)
        print(f"  unfinished (benchmark --out {out} finishes them): {names}")
    print(f"paired on common draws, each law against {board.reference} (p < {benchmark.ALPHA}):")
    print("\n".join(benchmark.comparison_summary(board)))
    return 0


def _cmd_speed(args: argparse.Namespace) -> int:
    import json

    if args.command == "bench":  # the former name, kept as an alias
        print("usvhunt: 'bench' is now 'usvhunt speed' (the old name still works)", file=sys.stderr)

    if args.env:
        from ..envs.speed import env_bench, env_bench_text

        result = env_bench(
            batch=args.batch, threads=args.threads, scenario=args.scenario, lanes=args.lanes,
            substeps=args.substeps, steps=args.steps or 250,
        )  # fmt: skip
        print(json.dumps(result) if args.json else env_bench_text(result))
        return 0
    from .speed import bench, bench_text

    result = bench(
        batch=args.batch,
        steps=args.steps or 1000,
        threads=args.threads,
        lanes=args.lanes,
        scenario=args.scenario,
    )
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
    """``--out`` as a path, refused unless it ends in one of ``suffixes`` and can be written."""
    from ..output import check_output_file

    out = Path(args.out)
    if out.suffix.lower() not in suffixes:
        raise ConfigError(
            f"--out: {what} file must end in {' or '.join(suffixes)}, got {args.out!r}"
        )
    return check_output_file(out)


def _cmd_animate(args: argparse.Namespace) -> int:
    from ..simulation import simulate
    from ..viz.animation import animate, check_animation_options, frame_count

    sc = _chosen(args)
    out = _out_file(args, (".gif", ".mp4"), "animation")
    # fps, speed and size are checked before the run, not after it.
    check_animation_options(out, fps=args.fps, speed=args.speed, size=args.size,
                            t_final=sc.t_final, polar=args.polar)  # fmt: skip
    result = simulate(sc)
    n_frames = frame_count(sc.t_final, fps=args.fps, speed=args.speed)
    progress = None if args.quiet or n_frames < 50 else _progress_bar("frames")
    written = animate(result, out, fps=args.fps, speed=args.speed, size=args.size,
                      polar=args.polar, progress=progress)  # fmt: skip
    if written != out:
        print(f"usvhunt: ffmpeg not found, wrote a GIF instead of {out}", file=sys.stderr)
    print(f"wrote {written} ({n_frames} frames)")
    return 0


def _cmd_report(args: argparse.Namespace) -> int:
    from ..simulation import simulate
    from ..viz.report import write_report

    sc = _chosen(args)
    out = _out_file(args, (".html", ".htm"), "report")
    if args.animation:  # its options are checked before the run, not after it
        from ..viz.animation import check_animation_options

        check_animation_options(out.with_suffix(".gif"), fps=args.fps, speed=args.speed)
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


class _HelpFormatter(argparse.ArgumentDefaultsHelpFormatter):
    """Help text with "(default: ...)" on every option that has a default value.

    Left as written: help that already says what the default is, flags (off unless
    given) and options without a default value.
    """

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        if "default" in text or action.default in (None, False, argparse.SUPPRESS):
            return text
        if not action.option_strings:
            return text
        return f"{text} (default: %(default)s)"


class _Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line: ``usvhunt: error: ...``, exit 2."""

    def __init__(self, *args, **kwargs) -> None:
        kwargs.setdefault("formatter_class", _HelpFormatter)
        super().__init__(*args, **kwargs)

    def error(self, message: str):
        match = re.search(r"invalid choice: '([^']*)' \(choose from (.*)\)", message)
        if match:
            choices = re.findall(r"'([^']*)'", match.group(2))
            close = difflib.get_close_matches(match.group(1), choices, n=1)
            if close:
                message += f"; did you mean {close[0]!r}?"
        where = self.prog.removeprefix("usvhunt").strip()
        prefix = f"{where}: " if where else ""
        self.exit(EXIT_USAGE, f"usvhunt: error: {prefix}{message} (see `{self.prog} --help`)\n")


def _scenario_arguments(p: argparse.ArgumentParser) -> None:
    """The scenario and the two changes to it that show, run, animate and report take."""
    gains_help = f"gain preset: {' | '.join(GAIN_PRESETS)} (default: the scenario's)"
    autopilot_help = "inner loop: the paper's PID or the model-based one (default: scenario's)"
    p.add_argument("scenario", help="built-in name or TOML file")
    p.add_argument("--gains", choices=sorted(GAIN_PRESETS), help=gains_help)
    p.add_argument("--autopilot", choices=("pid", "model"), help=autopilot_help)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser (exposed for documentation and tests)."""
    force_help = (
        "replace a non-empty --out directory an earlier run wrote; the old one is removed "
        "only once the new output is complete"
    )
    parser = _Parser(
        prog="usvhunt",
        description="Cooperative hunting with underactuated surface vehicles.",
    )
    parser.add_argument("--version", action="version", version=f"usvhunt {__version__}")
    sub = parser.add_subparsers(
        dest="command", required=True, metavar="COMMAND", parser_class=_Parser
    )

    p = sub.add_parser("list", help="list the built-in scenarios")
    p.set_defaults(func=_cmd_list)

    p = sub.add_parser("show", help="print a scenario as TOML (runs unchanged with `run`)")
    _scenario_arguments(p)
    p.set_defaults(func=_cmd_show)

    p = sub.add_parser("run", help="simulate one scenario; write metrics.json and figures")
    _scenario_arguments(p)
    p.add_argument("--out", help="output directory, new or empty (default: results/SCENARIO)")
    p.add_argument("--force", action="store_true", help=force_help)
    p.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    p.add_argument("--netcdf", action="store_true", help="also write trajectory.nc")
    p.add_argument("--csv", action="store_true", help="also write trajectory.csv")
    p.set_defaults(func=_cmd_run)

    p = sub.add_parser("reproduce", help="run the paper's three cases with both presets")
    p.add_argument("--out", default="results/reproduce", help="output directory, new or empty")
    p.add_argument("--force", action="store_true", help=force_help)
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
    p.add_argument(
        "--runs", type=_positive_int, help="number of runs (default: 100, or the spec's)"
    )
    p.add_argument("--seed", type=_nonnegative_int, help="root seed (default: 0, or the spec's)")
    p.add_argument(
        "--gains",
        choices=sorted(GAIN_PRESETS),
        help="gain preset for every run: " + " | ".join(GAIN_PRESETS) + " (default: the base's)",
    )
    p.add_argument(
        "--autopilot",
        choices=("pid", "model"),
        help="inner loop of every run: the paper's PID or the model-based one (default: base's)",
    )
    p.add_argument(
        "--out",
        default="results/sweep",
        help="output directory, new or empty (default: %(default)s)",
    )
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
    p.add_argument(
        "--chunk-size",
        type=_positive_int,
        help="runs per chunk (default: about four chunks per worker, at most 1000)",
    )
    p.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_cmd_sweep)

    p = sub.add_parser(
        "benchmark",
        help="laws x vessels x scenario families on one leaderboard (docs/benchmark.md)",
    )
    p.add_argument(
        "--laws",
        nargs="+",
        metavar="LAW",
        help="controllers: hunting laws (built-in names or module:attr, heading autopilot), "
        "or LAW@course with the course autopilot (default: every built-in and paper@course)",
    )
    p.add_argument(
        "--vessels",
        nargs="+",
        metavar="VESSEL",
        help="vessel models: built-in names or module:attr (default: every built-in)",
    )
    p.add_argument("--scenarios", nargs="+", metavar="FAMILY",
                   help="scenario families (default: constant, sinusoidal, evasive, "
                   "current, noisy, limits, hunters-8; the group 'default' names these); "
                   "the sea's: waves, wind, obstacles, faults, bearing-only (the group "
                   "'sea' names these five)")  # fmt: skip
    p.add_argument("--runs", type=_positive_int,
                   help="runs per cell (default: 200)")  # fmt: skip
    p.add_argument("--seed", type=_nonnegative_int, help="root seed (default: 0)")
    p.add_argument("--collision", type=_positive_float, metavar="M",
                   help="hunters nearer than this [m] collide (default: the directory's "
                   "last, else 1.0; recomputes nothing)")  # fmt: skip
    p.add_argument("--reference", default="paper", metavar="LAW",
                   help="the law every other law is compared with, pair by pair "
                   "(default: paper)")  # fmt: skip
    p.add_argument("--out", required=True,
                   help="output directory: new, or a benchmark's to resume or extend it; "
                   "with no --laws/--vessels/--scenarios its leaderboard is rebuilt from "
                   "the cells it holds")  # fmt: skip
    p.add_argument("--workers", type=_nonnegative_int, default=0,
                   help="Dask LocalCluster workers (default 0: run in this process)")  # fmt: skip
    p.add_argument("--scheduler", metavar="tcp://HOST:PORT", help="use this Dask cluster")
    p.add_argument("--threads", type=_positive_int,
                   help="numba threads per chunk (default: all cores in-process)")  # fmt: skip
    p.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    from . import failure_map

    failure_map.add_arguments(p)
    p.set_defaults(func=_cmd_benchmark)

    p = sub.add_parser(
        "speed", aliases=["bench"],
        help="measure the engine's throughput (vehicle-steps/s); 'bench' is its former name",
    )  # fmt: skip
    p.add_argument(
        "--scenario",
        default="paper-constant",
        metavar="NAME_OR_FILE",
        help="built-in scenario or scenario TOML file whose kernel is measured, its own "
        "law, vessel and invader included (default: paper-constant)",
    )
    p.add_argument("--batch", type=_positive_int, default=1000, help="scenarios B")
    p.add_argument(
        "--steps", type=_positive_int,
        help="RK4 steps S (default 1000); with --env, env steps per repeat (default 250)",
    )  # fmt: skip
    p.add_argument(
        "--env", action="store_true",
        help="the batched RL environment (usvhunt.envs) against the kernel alone, same physics",
    )  # fmt: skip
    p.add_argument(
        "--substeps", type=_positive_int, default=10, help="with --env: RK4 steps per env step"
    )
    p.add_argument("--threads", type=_positive_int, help="numba threads (default: all cores)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument(
        "--lanes",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="force (--lanes) or forbid (--no-lanes) the kernel vectorised across scenarios "
        "(default: used from 128 scenarios on, one full block; same results either way)",
    )
    p.set_defaults(func=_cmd_speed)

    p = sub.add_parser("animate", help="simulate a scenario and write a GIF or MP4 animation")
    _scenario_arguments(p)
    p.add_argument("--out", required=True, help="FILE.gif, or FILE.mp4 (needs ffmpeg; else a GIF)")
    p.add_argument("--fps", type=_positive_float, default=15.0, help="frames per second")
    p.add_argument(
        "--speed", type=_positive_float, default=10.0, help="simulated seconds per second"
    )
    p.add_argument("--size", type=_positive_int, default=480, help="frame size in pixels")
    p.add_argument("--polar", action="store_true",
                   help="add the invader-frame panel (range and angle round the invader) "
                   "beside the world view; frames twice as wide")  # fmt: skip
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
    manoeuvre.add_parser(sub)
    return parser


def _unrecognized(parser: argparse.ArgumentParser, command: str, extra: list[str]) -> None:
    """Exit through the subcommand's parser, suggesting the option meant if one is close."""
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction)).choices[
        command
    ]
    message = f"unrecognized arguments: {' '.join(extra)}"
    flag = next((e.split("=")[0] for e in extra if e.startswith("-")), None)
    if flag is not None:
        options = [
            o
            for a in sub._actions
            for o in a.option_strings
            if o.startswith("--") and o != "--help"
        ]
        close = difflib.get_close_matches(flag, options, n=1)
        if close:
            message += f"; did you mean {close[0]}?"
    sub.error(message)


#: Commands that write their outputs whole at the end: nothing of a failed run remains.
_WRITERS = ("run", "reproduce", "animate", "report")


def _sweep_out(args: argparse.Namespace) -> Path:
    """The sweep directory of a ``sweep`` command line."""
    return Path(args.resume if args.resume is not None else args.out)


def _sweep_left(out: Path) -> str:
    """What an interrupted sweep in ``out`` leaves, as the tail of its one-line message."""
    from ..sweep import MANIFEST

    if not (out / MANIFEST).is_file():
        return " before it started; nothing written"
    kept = len(list((out / "chunks").glob("chunk-*.parquet")))
    return (
        f"; {kept} finished chunk{'s' * (kept != 1)} kept, resume with "
        f"`usvhunt sweep --resume {out}`"
    )


def _nothing_written(args: argparse.Namespace) -> str:
    if args.command == "sweep":
        return _sweep_left(_sweep_out(args))
    if args.command not in _WRITERS:
        return ""
    out = _default_out(args) if args.command == "run" else args.out
    kept = f" ({out} is as it was)" if Path(out).exists() else ""
    return f"; nothing written{kept}"


def _end_if_broken(notice: _CompileNotice | None) -> None:
    """End an interrupted process at once if the interrupt cut a compilation short.

    That leaves LLVM's state half-built, and the interpreter's normal shutdown then crashed
    now and then (SIGSEGV, seen once in 60 interrupted runs); the writers' clean-up has run
    by now, and the one-line message is printed.
    """
    if notice is not None and notice.broken:
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(EXIT_INTERRUPTED)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``usvhunt`` script; returns the exit status.

    0 success, 2 a mistake in the input or an output that cannot be written (one line
    ``usvhunt: error: ...``), 3 a run that diverged, 130 interrupted (Ctrl-C), 141 the
    reader of stdout went away.
    """
    from numba.core import event

    args = None
    notice = None
    try:
        parser = build_parser()
        args, extra = parser.parse_known_args(argv)
        if extra:
            _unrecognized(parser, args.command, extra)
        notice = _CompileNotice(args.command)
        listener = notice.listener()
        event.register("numba:compile", listener)
        try:
            # A sweep's chunks are renamed into place whole and its lock (flock) goes with
            # the process, so ending it during a compilation leaves it resumable.
            with _InterruptWhileCompiling(notice, lambda: _nothing_written(args)):
                code = args.func(args)
            if code == EXIT_INTERRUPTED:  # a sweep reports its own interruption
                _end_if_broken(notice)
            return code
        finally:
            event.unregister("numba:compile", listener)
    except SimulationDiverged as exc:
        print(f"usvhunt: run stopped: {exc}{_nothing_written(args)}", file=sys.stderr)
        return EXIT_DIVERGED
    except (ConfigError, UsvhuntError) as exc:
        print(f"usvhunt: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        where = _nothing_written(args) if args is not None else ""
        print(f"usvhunt: interrupted{where}", file=sys.stderr)
        _end_if_broken(notice)
        return EXIT_INTERRUPTED
    except BrokenPipeError:
        # The reader (``| head``) has gone: say nothing more, and let the interpreter's
        # final flush of stdout go to /dev/null instead of raising again.
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return EXIT_BROKEN_PIPE
    except MemoryError:
        print("usvhunt: error: out of memory; choose a smaller run", file=sys.stderr)
        return EXIT_USAGE
    except OSError as exc:
        name = f" {exc.filename}" if exc.filename else ""
        print(f"usvhunt: error: cannot write{name}: {exc.strerror or exc}", file=sys.stderr)
        return EXIT_USAGE


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
