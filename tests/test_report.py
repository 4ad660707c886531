"""The HTML report: self-contained, and rendered by headless Chromium."""

from __future__ import annotations

import dataclasses
import html
import re
import shutil
import subprocess
from html.parser import HTMLParser

import numpy as np
import pytest
from PIL import Image

import usvhunt
from usvhunt import ConfigError
from usvhunt.cli import main
from usvhunt.metrics import METRIC_KEYS
from usvhunt.report import build_report, write_report

from ._artifacts import keep

FIGURE_IDS = {"fig-trajectories", "fig-errors", "fig-headings", "fig-inputs"}


class Collect(HTMLParser):
    def __init__(self):
        super().__init__()
        self.srcs, self.ids, self.hrefs, self.rows = [], set(), [], 0

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if "id" in a:
            self.ids.add(a["id"])
        if "src" in a:
            self.srcs.append(a["src"])
        if "href" in a:
            self.hrefs.append(a["href"])
        if tag == "tr":
            self.rows += 1


@pytest.fixture(scope="module")
def result():
    sc = dataclasses.replace(usvhunt.get_scenario("paper-sinusoidal"), t_final=5.0)
    return usvhunt.simulate(sc)


@pytest.fixture(scope="module")
def report_html(result):
    return build_report(result, animation=True, animation_options={"fps": 2, "speed": 2.5})


def test_report_is_self_contained(report_html):
    page = Collect()
    page.feed(report_html)
    assert FIGURE_IDS | {"metrics", "scenario-toml", "animation", "summary"} <= page.ids
    assert len(page.srcs) == 5 and all(s.startswith("data:image/") for s in page.srcs)
    assert not page.hrefs
    text = re.sub(r"data:image/[a-z]+;base64,[A-Za-z0-9+/=]+", "", report_html)
    assert "http" not in text and "//" not in text and "url(" not in text
    assert page.rows == 1 + len(METRIC_KEYS)
    assert 'name = "paper-sinusoidal"' in html.unescape(report_html)  # the scenario as TOML


def test_write_report_checks_suffix(result, tmp_path):
    with pytest.raises(ConfigError, match="html"):
        write_report(result, tmp_path / "report.pdf")


def chromium():
    for name in ("chromium", "chromium-browser"):
        path = shutil.which(name)
        if path:
            return path
    return None


def run_chromium(tmp_path, *args):
    cmd = [
        chromium(), "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
        "--no-first-run", "--disable-background-networking", "--disable-component-update",
        "--disable-sync", "--hide-scrollbars", f"--user-data-dir={tmp_path / 'profile'}",
        *args,
    ]  # fmt: skip
    return subprocess.run(cmd, capture_output=True, text=True, timeout=120, check=True)


@pytest.mark.skipif(
    chromium() is None, reason="Debian's chromium is not installed (.ci/run installs it)"
)
def test_report_renders_in_headless_chromium(result, report_html, tmp_path):
    # The report plus a probe that, after load, counts the images the browser decoded.
    path = tmp_path / "report.html"
    path.write_text(
        report_html.replace(
            "</body>",
            "<script>window.addEventListener('load', () => {document.body.dataset.decoded ="
            " [...document.images].filter(i => i.naturalWidth > 0).length;});</script></body>",
        ),
        encoding="utf-8",
    )
    shot = tmp_path / "report_screenshot.png"
    dom = run_chromium(
        tmp_path, "--window-size=1200,2600", "--virtual-time-budget=10000",
        f"--screenshot={shot}", "--dump-dom", path.as_uri(),
    )  # fmt: skip
    page = Collect()
    page.feed(dom.stdout)
    assert FIGURE_IDS | {"metrics", "animation", "scenario-toml"} <= page.ids
    assert page.rows == 1 + len(METRIC_KEYS)
    assert 'data-decoded="5"' in dom.stdout  # 4 figures and the animation were decoded
    with Image.open(shot) as img:
        pixels = np.asarray(img.convert("RGB"))
    assert pixels.shape[:2] == (2600, 1200)
    assert len(np.unique(pixels.reshape(-1, 3), axis=0)) > 200  # figures, not a blank page
    print(f"report screenshot: {keep(shot)}")


def test_cli_report(result, tmp_path, capsys):
    from usvhunt.scenario import scenario_to_toml

    src = tmp_path / "s.toml"
    src.write_text(scenario_to_toml(result.scenario))
    out = tmp_path / "r.html"
    assert main(["report", str(src), "--out", str(out)]) == 0
    text = out.read_text(encoding="utf-8")
    assert "fig-trajectories" in text and 'id="animation"' not in text
    assert main(["report", str(src), "--out", str(tmp_path / "r.txt")]) == 2
    assert "html" in capsys.readouterr().err
