"""The host side under a hostile machine: no writable cache, a corrupt cache entry.

Each test runs the command of the failure it guards against in a subprocess (a fresh
numba, its own cache directory) and checks that the run succeeds, says what happened in
one line, and gives the same result as a normal run.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

RUN = ["run", "paper-constant", "--no-figures"]


def _python(code: str, *args: str, env: dict[str, str], cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-c", code, *args],
        capture_output=True, text=True, env=env, cwd=cwd, timeout=600,
    )  # fmt: skip


#: ``usvhunt ARGS`` with numba's in-tree locator pointed at ``sys.argv[1]``: a path under a
#: regular file, which no process can create (root included, who ignores chmod).
_BLOCKED_MAIN = """
import sys
from numba.core import caching
blocked = sys.argv.pop(1)
caching.InTreeCacheLocator.get_cache_path = lambda self: blocked
from usvhunt.cli import main
sys.exit(main(sys.argv[1:]))
"""

_MAIN = "import sys\nfrom usvhunt.cli import main\nsys.exit(main(sys.argv[1:]))\n"


def _env(**changes: str | None) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CACHE_DIR", "XDG_CACHE_HOME")}
    for key, value in changes.items():
        if value is None:
            env.pop(key, None)
        else:
            env[key] = value
    return env


def _metrics(out: Path) -> dict:
    return json.loads((out / "metrics.json").read_text(encoding="utf-8"))


@pytest.mark.slow  # compiles cold in a subprocess, by design
def test_kernels_compile_uncached_when_no_cache_directory_is_writable(tmp_path):
    # A shared read-only install: the package's __pycache__ unusable, HOME read-only
    # (here: both under a regular file), NUMBA_CACHE_DIR unset.
    wall = tmp_path / "file"
    wall.write_text("not a directory\n")
    env = _env(HOME=str(wall / "home"))
    out = tmp_path / "run"
    proc = _python(
        _BLOCKED_MAIN, str(wall / "__pycache__"), *RUN, "--out", str(out), env=env, cwd=tmp_path
    )
    assert proc.returncode == 0, proc.stderr
    assert "Traceback" not in proc.stderr
    notices = [line for line in proc.stderr.splitlines() if "NUMBA_CACHE_DIR" in line]
    assert len(notices) == 1 and notices[0].startswith("usvhunt: "), proc.stderr
    assert "no writable cache directory" in notices[0]
    # the compile notice says what is true: nothing will be cached
    (compiling,) = [line for line in proc.stderr.splitlines() if "compiling kernels" in line]
    assert "not cached: no writable cache directory" in compiling, compiling
    metrics = _metrics(out)
    assert metrics["final_distance_error_m"] is not None


@pytest.mark.slow  # compiles cold in a subprocess, by design
def test_a_corrupt_cache_entry_is_moved_aside_and_recompiled(tmp_path):
    cache = tmp_path / "cache"
    env = _env(NUMBA_CACHE_DIR=str(cache))
    first = _python(_MAIN, *RUN, "--out", str(tmp_path / "a"), env=env, cwd=tmp_path)
    assert first.returncode == 0, first.stderr
    assert "corrupt" not in first.stderr
    # the serial kernel's data file truncated, every part's index overwritten (which
    # parts the recompiled kernel loads is the engine's business)
    kernel = max(cache.rglob("*serial*.nbc"), key=lambda p: p.stat().st_size)
    kernel.write_bytes(kernel.read_bytes()[:1000])
    indexes = sorted(cache.rglob("usvhunt-parts-*/*.nbi"))
    for index in indexes:
        index.write_bytes(b"garbage\n")

    second = _python(_MAIN, *RUN, "--out", str(tmp_path / "b"), env=env, cwd=tmp_path)
    assert second.returncode == 0, second.stderr
    assert "Traceback" not in second.stderr
    notices = [line for line in second.stderr.splitlines() if "corrupt kernel cache" in line]
    assert all(line.startswith("usvhunt: ") and "recompiling" in line for line in notices)
    # one line per entry, each naming its index file (where the cache is)
    on_kernel = [line for line in notices if str(kernel.parent / kernel.name[:-6]) in line]
    assert len(on_kernel) == 1 and "UnpicklingError" in on_kernel[0], second.stderr
    on_parts = [i for i in indexes if any(f"{i} (" in line for line in notices)]
    assert on_parts and len(notices) == 1 + len(on_parts), second.stderr
    for index in on_parts:
        assert (index.parent / (index.name + ".corrupt")).is_file()
    assert _metrics(tmp_path / "b") == _metrics(tmp_path / "a")

    # recompiled entries were saved again: a third run loads them, silently
    third = _python(_MAIN, *RUN, "--out", str(tmp_path / "c"), env=env, cwd=tmp_path)
    assert third.returncode == 0 and "corrupt" not in third.stderr, third.stderr
    assert "compiling kernels" not in third.stderr
    assert _metrics(tmp_path / "c") == _metrics(tmp_path / "a")


NOMINAL_RAISES = """
from usvhunt.parts import VesselModel
from usvhunt.hulls.paper import VesselParams


def kinetics(u, v, r, tau1, tau3, p):
    du = (tau1 + p[1] * v * r - p[3] * u) / p[0]
    dv = (-p[0] * u * r - p[4] * v) / p[1]
    dr = (tau3 - (p[1] - p[0]) * u * v - p[5] * r) / p[2]
    return du, dv, dr


def nominal(params):
    raise ValueError("no diagonal model for this hull")


hull = VesselModel("nomraise", params=VesselParams, kinetics=kinetics, nominal=nominal,
                   pack=lambda p: p.as_array())
"""


def test_a_vessel_whose_nominal_raises_is_one_error_line_in_run(tmp_path, capsys):
    import usvhunt
    from usvhunt.cli import main
    from usvhunt.scenario import scenario_to_toml

    from ._user_law import user_module

    text = scenario_to_toml(usvhunt.get_scenario("paper-constant"))
    assert "[vessel]\n" in text
    path = tmp_path / "nom.toml"
    path.write_text(text.replace("[vessel]\n", '[vessel]\nkind = "uv_nom:hull"\n'))
    out = tmp_path / "out"
    with user_module(tmp_path, "uv_nom", NOMINAL_RAISES):
        code = main(["run", str(path), "--no-figures", "--out", str(out)])
    err = [line for line in capsys.readouterr().err.splitlines() if "error" in line]
    assert code == 2 and not out.exists()
    assert len(err) == 1, err
    assert err[0].startswith("usvhunt: error: vessel 'uv_nom:hull': nominal(VesselParams(")
    assert err[0].endswith(") raised ValueError: no diagonal model for this hull")


@pytest.mark.slow  # compiles cold in a subprocess, by design
def test_a_kernel_numba_will_not_cache_runs_with_numbas_warning(tmp_path):
    # Unoptimised (NUMBA_OPT=0), numba refuses to cache the kernels ("uses dynamic
    # globals") and warns naming the source file: the run goes on uncached, the same.
    env = _env(NUMBA_CACHE_DIR=str(tmp_path / "cache"), NUMBA_OPT="0")
    proc = _python(_MAIN, *RUN, "--out", str(tmp_path / "run"), env=env, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "Traceback" not in proc.stderr
    assert "Cannot cache compiled function" in proc.stderr
    usual = _python(_MAIN, *RUN, "--out", str(tmp_path / "usual"), env=_env(), cwd=tmp_path)
    assert usual.returncode == 0, usual.stderr
    assert _metrics(tmp_path / "run") == _metrics(tmp_path / "usual")
