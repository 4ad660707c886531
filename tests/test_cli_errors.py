"""The command line's ordinary mistakes, interruptions and output rules, as a stranger meets them.

Each mistake gets one line ``usvhunt: error: ...`` naming the option or field and exit
status 2, found before anything is simulated (the in-process cases replace ``simulate`` by
a function that fails the test). The cases that end a process (a real SIGINT, ``python -m
usvhunt``, a diverged run, an unreadable output place) run in a subprocess.
"""

from __future__ import annotations

import errno
import importlib.metadata
import json
import os
import signal
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

import pytest

import usvhunt
from usvhunt.cli import main
from usvhunt.scenario import scenario_to_toml

from ._timing import assert_prompt, process_start


def cli(*args: str, cwd: Path | None = None, env: dict | None = None, timeout: float = 120):
    """Run ``python -m usvhunt ARGS`` in a subprocess; return (exit code, stdout, stderr)."""
    proc = subprocess.run(
        [sys.executable, "-m", "usvhunt", *args],
        capture_output=True, text=True, cwd=cwd, env=env, timeout=timeout,
    )  # fmt: skip
    return proc.returncode, proc.stdout, proc.stderr


def in_process(capsys, *args: str) -> tuple[int, str, str]:
    """Run :func:`main` here (argparse's exits included); return (status, stdout, stderr)."""
    try:
        code = main(list(args))
    except SystemExit as exc:
        code = exc.code
    out, err = capsys.readouterr()
    return code, out, err


def one_error_line(err: str, *words: str) -> None:
    lines = err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("usvhunt: error: "), err
    for w in words:
        assert w in lines[0], (w, lines[0])


@pytest.fixture
def no_simulation(monkeypatch):
    """Fail the test if anything is simulated: the error must come first."""

    def refuse(*args, **kwargs):
        raise AssertionError("simulated before the input was checked")

    # reproduce.py binds ``simulate`` when it is imported: import it now (so that a later
    # test never binds the stand-in) and patch its name too.
    import usvhunt.studies.reproduce

    monkeypatch.setattr(usvhunt.simulation, "simulate", refuse)
    monkeypatch.setattr(usvhunt.studies.reproduce, "simulate", refuse)


def snapshot(directory: Path) -> dict[str, bytes]:
    return {
        str(p.relative_to(directory)): p.read_bytes()
        for p in sorted(directory.rglob("*"))
        if p.is_file()
    }


def earlier_run(out: Path) -> dict[str, bytes]:
    """A directory as an earlier run left it: metrics.json, a figure and a trajectory."""
    out.mkdir(parents=True)
    (out / "metrics.json").write_text('{"scenario": "earlier"}\n')
    (out / "errors.png").write_bytes(b"old figure")
    (out / "trajectory.nc").write_bytes(b"old trajectory")
    return snapshot(out)


# --- --out of run and reproduce -----------------------------------------------------------


@pytest.mark.parametrize("command", [["run", "paper-constant"], ["reproduce"]])
def test_out_that_is_a_file_or_under_a_file(tmp_path, capsys, no_simulation, command):
    f = tmp_path / "file"
    f.write_text("mine")
    code, _, err = in_process(capsys, *command, "--out", str(f))
    assert code == 2
    one_error_line(err, "--out", str(f), "is a file")
    code, _, err = in_process(capsys, *command, "--out", str(f / "sub" / "dir"))
    assert code == 2
    one_error_line(err, "--out", "cannot be created", str(f))
    assert f.read_text() == "mine" and sorted(tmp_path.iterdir()) == [f]


@pytest.mark.parametrize("command", [["run", "paper-constant"], ["reproduce"]])
def test_non_empty_out_is_refused_without_force(tmp_path, capsys, no_simulation, command):
    out = tmp_path / "out"
    before = earlier_run(out)
    code, _, err = in_process(capsys, *command, "--out", str(out))
    assert code == 2
    one_error_line(err, "--out", "not empty", "--force")
    assert snapshot(out) == before


def test_force_refuses_a_directory_usvhunt_did_not_write(tmp_path, capsys, no_simulation):
    out = tmp_path / "thesis"
    out.mkdir()
    (out / "chapter1.tex").write_text("precious")
    code, _, err = in_process(capsys, "run", "paper-constant", "--out", str(out), "--force")
    assert code == 2
    one_error_line(err, "--force", "metrics.json")
    assert (out / "chapter1.tex").read_text() == "precious"


def test_force_never_deletes_the_current_directory(tmp_path, capsys, no_simulation,
                                                   monkeypatch):  # fmt: skip
    out = tmp_path / "out"
    before = earlier_run(out)
    (out / "sub").mkdir()
    for cwd, arg in ((out, "."), (out / "sub", str(out))):
        monkeypatch.chdir(cwd)
        code, _, err = in_process(capsys, "run", "paper-constant", "--out", arg, "--force")
        assert code == 2
        one_error_line(err, "current directory")
    assert snapshot(out) == before


def test_force_replaces_the_directory_whole(tmp_path, capsys):
    out = tmp_path / "out"
    earlier_run(out)
    args = ["run", "paper-constant", "--gains", "tuned", "--out", str(out), "--no-figures"]
    code, stdout, _ = in_process(capsys, *args, "--force")
    assert code == 0
    assert sorted(p.name for p in out.iterdir()) == ["metrics.json"]  # old files gone
    assert json.loads((out / "metrics.json").read_text())["scenario"] == "paper-constant"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]  # no temporary left
    assert f"wrote {out}: metrics.json" in stdout


def test_out_in_a_place_that_cannot_be_written(tmp_path):
    # /proc and /sys refuse new entries even to root (who may write in a chmod-555 dir)
    code, _, err = cli("run", "paper-constant", "--out", "/proc/usvhunt-test-out")
    assert code == 2
    one_error_line(err, "--out", "/proc/usvhunt-test-out", "cannot write")


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes in read-only directories")
def test_out_in_a_read_only_directory(tmp_path, capsys, no_simulation):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    try:
        code, _, err = in_process(capsys, "run", "paper-constant", "--out", str(ro / "x"))
    finally:
        ro.chmod(0o755)
    assert code == 2
    one_error_line(err, "--out", "cannot write")


@pytest.mark.slow
def test_a_diverged_run_leaves_the_earlier_output_as_it_was(tmp_path):
    # dt = 0.1 s is beyond RK4's stability with the paper's fast yaw pole (-117 1/s)
    sc = replace(usvhunt.get_scenario("paper-constant"), dt=0.1, t_final=20.0)
    toml = tmp_path / "unstable.toml"
    toml.write_text(scenario_to_toml(sc))
    out = tmp_path / "out"
    before = earlier_run(out)
    code, stdout, err = cli("run", str(toml), "--out", str(out), "--force")
    assert code == 3 and stdout == ""
    lines = err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("usvhunt: run stopped: ")
    assert "diverged" in lines[0] and "nothing written" in lines[0]
    assert snapshot(out) == before
    new = tmp_path / "new"
    assert cli("run", str(toml), "--out", str(new))[0] == 3 and not new.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out", "unstable.toml"]


def test_an_error_while_writing_is_one_line_and_leaves_nothing(tmp_path, capsys, monkeypatch):
    import usvhunt.output

    def disk_full(path, data):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(path))

    monkeypatch.setattr(usvhunt.output, "write_json", disk_full)
    out = tmp_path / "out"
    code, stdout, err = in_process(capsys, "run", "paper-constant", "--out", str(out))
    assert code == 2 and stdout == ""
    one_error_line(err, "cannot write", "metrics.json", "No space left")
    assert list(tmp_path.iterdir()) == []


# --- animate and report --out ---------------------------------------------------------


@pytest.mark.parametrize(("command", "name"), [("animate", "a.gif"), ("report", "r.html")])
def test_file_out_that_is_a_directory_or_unwritable(tmp_path, capsys, no_simulation, command,
                                                    name):  # fmt: skip
    d = tmp_path / name
    d.mkdir()
    code, _, err = in_process(capsys, command, "paper-constant", "--out", str(d))
    assert code == 2
    one_error_line(err, "--out", "is a directory")
    f = tmp_path / "file"
    f.write_text("x")
    code, _, err = in_process(capsys, command, "paper-constant", "--out", str(f / name))
    assert code == 2
    one_error_line(err, "--out", "cannot be created")
    code, _, err = in_process(capsys, command, "paper-constant", "--out", str(tmp_path / "a.txt"))
    assert code == 2
    one_error_line(err, "--out", "must end in")


# --- options and values a stranger mistypes ---------------------------------------------


@pytest.mark.parametrize(
    ("args", "words"),
    [
        ([], ["required", "COMMAND"]),
        (["rn", "paper-constant"], ["invalid choice", "did you mean 'run'"]),
        (["run", "paper-constant", "--out"], ["--out", "expected one argument"]),
        (["run", "paper-constant", "--gians", "tuned"], ["--gians", "did you mean --gains"]),
        (["run", "paper-constant", "--gains", "fast"], ["--gains", "invalid choice"]),
        (["run", "paper-constant", "--autopilot", "mpc"], ["--autopilot", "invalid choice"]),
        (["run"], ["scenario", "required"]),
        (["run", "paper-constnt"], ["paper-constnt"]),
        (["run", "missing.toml"], ["missing.toml"]),
        (["show", "paper-constant", "extra"], ["unrecognized", "extra"]),
        (["list", "--all"], ["unrecognized", "--all"]),
        (["animate", "paper-constant"], ["--out", "required"]),
        (["animate", "paper-constant", "--out", "a.gif", "--fps", "0"], ["--fps", "'0'"]),
        (["animate", "paper-constant", "--out", "a.gif", "--fps", "nan"], ["--fps", "'nan'"]),
        (["animate", "paper-constant", "--out", "a.gif", "--size", "1.5"], ["--size", "'1.5'"]),
        (["report", "paper-constant", "--out", "r.html", "--speed", "-1"], ["--speed", "'-1'"]),
        # Values argparse accepts but the animation cannot use: refused before the run too.
        (["animate", "paper-constant", "--out", "a.gif", "--fps", "60"], ["fps", "60"]),
        (["animate", "paper-constant", "--out", "a.gif", "--size", "100"], ["size", "100"]),
        (
            ["report", "paper-constant", "--out", "r.html", "--animation", "--fps", "60"],
            ["fps", "60"],
        ),
        (["speed", "--batch", "0"], ["--batch", "'0'"]),
        (["speed", "--steps", "ten"], ["--steps", "'ten'"]),
        (["speed", "--threads", "99"], ["threads", "99"]),
        (["speed", "--batch", "1000000000"], ["batch", "GiB"]),
        (["speed", "--steps", "100000000000"], ["too long"]),
        (["reproduce", "--out"], ["--out", "expected one argument"]),
    ],
)
def test_mistakes_give_one_line_and_status_2(tmp_path, capsys, no_simulation, monkeypatch,
                                             args, words):  # fmt: skip
    monkeypatch.chdir(tmp_path)
    code, stdout, err = in_process(capsys, *args)
    assert code == 2 and stdout == ""
    one_error_line(err, *words)
    assert list(tmp_path.iterdir()) == []  # nothing created


def test_unreadable_scenarios(tmp_path, capsys, no_simulation):
    binary = tmp_path / "binary.toml"
    binary.write_bytes(b"\xff\xfe\x00")
    broken = tmp_path / "broken.toml"
    broken.write_text("dt = [\n")
    for path in (binary, broken, tmp_path):
        code, _, err = in_process(capsys, "run", str(path), "--out", str(tmp_path / "o"))
        assert code == 2
        one_error_line(err, str(path))


@pytest.mark.slow
def test_python_m_usvhunt_and_version():
    code, out, err = cli("--version")
    assert code == 0 and out.strip() == f"usvhunt {usvhunt.__version__}" and err == ""
    assert usvhunt.__version__ == importlib.metadata.version("usvhunt")  # one version
    code, out, _ = cli("list")
    assert code == 0 and "paper-sinusoidal" in out


def test_help_of_every_command_shows_its_defaults():
    from usvhunt.cli import build_parser

    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, type(parser._subparsers._actions[-1])))
    assert set(sub.choices) >= {"list", "show", "run", "reproduce", "sweep", "speed", "bench",
                                "animate", "report"}  # fmt: skip
    for name, p in sub.choices.items():
        text = " ".join(p.format_help().split())
        for action in p._actions:
            if not action.option_strings or action.default in (None, False, "==SUPPRESS=="):
                continue
            assert f"(default: {action.default})" in text or "default" in (action.help or ""), (
                name, action.option_strings,
            )  # fmt: skip
    run_help = " ".join(sub.choices["run"].format_help().split())
    assert "(default: results/SCENARIO)" in run_help and "--force" in run_help
    assert "(default: 15.0)" in " ".join(sub.choices["animate"].format_help().split())


# --- Ctrl-C --------------------------------------------------------------------------------


def sigint_and_wait(proc: subprocess.Popen) -> tuple[str, str, float]:
    """Send SIGINT to ``proc``; return its (stdout, stderr, seconds until it ended)."""
    t_int = time.perf_counter()
    proc.send_signal(signal.SIGINT)
    try:
        stdout, stderr = proc.communicate(timeout=30)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.communicate()
        pytest.fail("still running 30 s after SIGINT")
    return stdout, stderr, time.perf_counter() - t_int


def interrupt_while_compiling(tmp_path: Path, args: list[str], wait: float):
    """Start ``python -m usvhunt ARGS`` with an empty kernel cache, send SIGINT ``wait`` s
    after its first compilation began; return (exit code, stdout, stderr, seconds to exit,
    seconds a process start took just before: the baseline of :func:`~tests._timing.prompt`).

    The interrupt lands in numba's Python code (a KeyboardInterrupt) or in LLVM (the
    watcher ends the process), whichever the compilation is in at that moment.
    """
    startup = process_start()
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache")}  # empty: compiles
    proc = subprocess.Popen(
        [sys.executable, "-m", "usvhunt", *args],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env,
    )  # fmt: skip
    first = proc.stderr.readline()  # printed when the first compilation starts
    assert first.startswith("usvhunt: compiling kernels (first run"), first
    time.sleep(wait)
    stdout, stderr, stopped = sigint_and_wait(proc)
    return proc.returncode, stdout, stderr, stopped, startup


@pytest.mark.slow
@pytest.mark.parametrize("command", ["run", "run --force", "speed"])
def test_sigint_stops_a_long_run_at_once_and_leaves_nothing(tmp_path, command):
    # ~10^8 steps: minutes of work; records only every 10^6 steps
    sc = replace(usvhunt.get_scenario("paper-constant"), t_final=1.0e6, record_every=1_000_000)
    toml = tmp_path / "long.toml"
    toml.write_text(scenario_to_toml(sc))
    out = tmp_path / "out"
    existing = command == "run --force"
    before = earlier_run(out) if existing else None
    startup = process_start()  # how long this machine takes to start the command, now
    args = ["run", str(toml), "--out", str(out), "--no-figures"] + (["--force"] if existing else [])
    if command == "speed":  # 3 * 10^10 hunter-steps: many seconds of work
        args = ["speed", "--batch", "1000", "--steps", "10000000"]
    proc = subprocess.Popen(
        [sys.executable, "-m", "usvhunt", *args],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    time.sleep(1.3 * startup + 1.0)  # past the imports, inside main(), simulating
    assert proc.poll() is None, "the long run ended before it was interrupted"
    stdout, stderr, stopped = sigint_and_wait(proc)
    assert proc.returncode == 130, stderr
    lines = [ln for ln in stderr.splitlines() if not ln.startswith("usvhunt: compiling kernels")]
    assert len(lines) == 1 and lines[0].startswith("usvhunt: interrupted"), stderr  # one line
    assert ("nothing written" in stderr) == (command != "speed") and stdout == ""
    assert_prompt(stopped, startup)  # the run itself would take minutes
    if existing:
        assert snapshot(out) == before
        assert sorted(p.name for p in tmp_path.iterdir()) == ["long.toml", "out"]
    else:
        assert sorted(p.name for p in tmp_path.iterdir()) == ["long.toml"]


@pytest.mark.slow
@pytest.mark.parametrize("command", ["run", "speed"])
def test_sigint_while_compiling_ends_at_once(tmp_path, command):
    # An interrupt during numba's compilation can land in a callback LLVM makes into Python,
    # where it used to be printed and swallowed, and the command ran on; it must end now.
    out = tmp_path / "out"
    args = ["run", "paper-constant", "--out", str(out)]
    if command == "speed":  # four kernels of one configuration: long compilations
        args = ["speed", "--batch", "100", "--steps", "10"]
    code, stdout, rest, stopped, startup = interrupt_while_compiling(
        tmp_path, args, 10.0 if command == "speed" else 0.5
    )
    assert code == 130 and stdout == "", rest
    lines = rest.splitlines()
    assert len(lines) == 1 and lines[0].startswith("usvhunt: interrupted"), rest
    assert ("nothing written" in lines[0]) == (command == "run")
    assert_prompt(stopped, startup)  # not after the rest of the cold compilation
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cache"]


def test_discard_pending_removes_writes_under_way(tmp_path):
    from usvhunt.output import atomic_dir, atomic_path, discard_pending

    with pytest.raises(SystemExit):
        with atomic_dir(tmp_path / "d") as tmp, atomic_path(tmp_path / "f.txt") as f:
            (tmp / "metrics.json").write_text("{}")
            f.write_text("half")
            discard_pending()  # what the process does before it ends at once
            assert not tmp.exists() and not f.exists()
            assert sorted(tmp_path.iterdir()) == []
            raise SystemExit(130)
    assert sorted(tmp_path.iterdir()) == []


@pytest.mark.slow
def test_sigint_while_a_sweep_compiles_ends_at_once_and_the_sweep_resumes(tmp_path):
    # The same swallowed interrupt in an in-process sweep: it ends now, and what it leaves
    # (a manifest, no half-written chunk, no stale lock) resumes to a complete table.
    out = tmp_path / "sweep"
    args = ["sweep", "paper-constant", "--runs", "3", "--workers", "0", "--quiet"]
    code, stdout, rest, stopped, startup = interrupt_while_compiling(
        tmp_path, [*args, "--out", str(out)], 0.5
    )
    assert code == 130 and stdout == "", rest
    lines = rest.splitlines()
    # The interrupt lands in numba's Python code (the sweep's own message) or in LLVM (the
    # watcher's): one line either way, saying how to resume.
    assert len(lines) == 1, rest
    assert lines[0].startswith(
        ("usvhunt: interrupted while compiling;", "usvhunt: sweep interrupted;")
    )
    assert_prompt(stopped, startup)
    assert f"usvhunt sweep --resume {out}" in lines[0]
    assert not [p for p in out.rglob("*") if p.name.startswith(".") and p.suffix == ".parquet"]
    code, stdout, err = cli("sweep", "--resume", str(out), "--workers", "0", "--quiet")
    assert code == 0, err
    assert "3 runs" in stdout
