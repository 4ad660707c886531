"""docs/extending.md: every code block runs, top to bottom, in a fresh directory, and the
output it shows is the output the code prints. The section "Add an option" runs in a copy
of the package with only the file it writes added."""

from __future__ import annotations

import os
import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from usvhunt.cli import main

DOC = Path(__file__).resolve().parents[1] / "docs" / "extending.md"
FENCE = re.compile(r"^```(\w*)\n(.*?)^```", re.S | re.M)


OPTION_SECTION = "## 7. Add an option"


def blocks(option: bool = False) -> list[tuple[str, str]]:
    """The code blocks before the option section, or (``option``) those of that section."""
    before, _, after = DOC.read_text("utf-8").partition(OPTION_SECTION)
    text = after.partition("\n## ")[0] if option else before
    return [(m.group(1), m.group(2)) for m in FENCE.finditer(text)]


def test_the_law_takes_at_most_40_lines():
    files = [b for k, b in blocks() if k == "python" and b.startswith("# file: my_laws.py")]
    assert len(files) == 1
    code = [line for line in files[0].splitlines()[1:] if line.strip()]
    assert len(code) <= 40, len(code)


@pytest.mark.slow
def test_every_code_block_runs(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    monkeypatch.syspath_prepend(str(tmp_path))
    namespace: dict = {"__name__": "extending"}
    printed = ""
    try:
        for number, (kind, body) in enumerate(blocks(), start=1):
            where = f"docs/extending.md block {number} ({kind})"
            first = body.partition("\n")[0]
            if kind in ("python", "toml") and first.startswith("# file: "):
                Path(first.removeprefix("# file: ").strip()).write_text(body, encoding="utf-8")
            elif kind == "python":
                capsys.readouterr()  # what earlier blocks printed
                exec(compile(body, where, "exec"), namespace)
                printed = capsys.readouterr().out
            elif kind == "text":
                # the output the page shows is the output of the block before it
                shown = f"{where}: the page shows\n{body}\nthe code printed\n{printed}"
                assert printed == body, shown
            elif kind == "console":
                for line in body.splitlines():
                    assert line.startswith("$ usvhunt "), f"{where}: only usvhunt commands"
                    assert main(shlex.split(line)[2:]) == 0, f"{where}: {line}"
            else:
                assert kind == "", f"{where}: unexpected block kind {kind!r}"
    finally:
        sys.modules.pop("my_laws", None)
    assert (tmp_path / "results/spaced/metrics.json").is_file()
    assert (tmp_path / "results/laws/runs.parquet").is_file()


@pytest.mark.slow
def test_add_an_option_in_one_file(tmp_path):
    """The option section's module, dropped into a pristine copy of the package, is a new
    option end to end (scenario field, TOML, kernel, metrics) with no other file changed."""
    import usvhunt

    package = Path(usvhunt.__file__).parent
    copy = tmp_path / "pkg"
    shutil.copytree(package, copy / "usvhunt", ignore=shutil.ignore_patterns("__pycache__"))
    kinds = [k for k, _ in blocks(option=True)]
    assert kinds == ["python", "python", "text"], kinds
    (_, module), (_, code), (_, shown) = blocks(option=True)
    first = module.partition("\n")[0]
    assert first == "# file: src/usvhunt/options/fouling.py"
    (copy / "usvhunt/options/fouling.py").write_text(module, encoding="utf-8")
    env = {
        **os.environ,
        "PYTHONPATH": str(copy),
        "NUMBA_CACHE_DIR": str(tmp_path / "cache"),  # the copy's parts compile afresh
    }
    run = subprocess.run(
        [sys.executable, "-c", code], cwd=tmp_path, env=env, capture_output=True, text=True,
        timeout=900,
    )  # fmt: skip
    assert run.returncode == 0, run.stderr
    assert run.stdout == shown, f"the page shows\n{shown}\nthe code printed\n{run.stdout}"
    # the option was this copy's (not the installed package's), and changes the run
    assert "fouled: final" in run.stdout and (tmp_path / "fouled.toml").is_file()
    none, fouled = run.stdout.splitlines()[:2]
    assert none.split(":")[1] != fouled.split(":")[1]
