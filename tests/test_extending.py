"""docs/extending.md: every code block runs, top to bottom, in a fresh directory, and the
output it shows is the output the code prints."""

from __future__ import annotations

import re
import shlex
import sys
from pathlib import Path

import pytest

from usvhunt.cli import main

DOC = Path(__file__).resolve().parents[1] / "docs" / "extending.md"
FENCE = re.compile(r"^```(\w*)\n(.*?)^```", re.S | re.M)


def blocks() -> list[tuple[str, str]]:
    return [(m.group(1), m.group(2)) for m in FENCE.finditer(DOC.read_text("utf-8"))]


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
