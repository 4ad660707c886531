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
from usvhunt.simulation.metrics import METRIC_KEYS
from usvhunt.viz.report import build_report, write_report

from ._artifacts import keep

FIGURE_IDS = {"fig-trajectories", "fig-errors", "fig-headings", "fig-inputs", "fig-invader_frame"}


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
    assert len(page.srcs) == 6 and all(s.startswith("data:image/") for s in page.srcs)
    assert not page.hrefs
    text = re.sub(r"data:image/[a-z]+;base64,[A-Za-z0-9+/=]+", "", report_html)
    assert "http" not in text and "//" not in text and "url(" not in text
    assert page.rows == 1 + len(METRIC_KEYS)
    assert 'name = "paper-sinusoidal"' in html.unescape(report_html)  # the scenario as TOML
    # Click to enlarge without script: one hidden checkbox + label per image.
    assert "<script" not in report_html
    for name in ("trajectories", "errors", "headings", "inputs", "invader_frame", "animation"):
        assert f'<input type="checkbox" class="zoom" id="zoom-{name}">' in report_html
        assert f'<label for="zoom-{name}"' in report_html
    assert "input.zoom:checked + label" in report_html


class Rows(HTMLParser):
    """The metrics table as [metric, value, unit] rows."""

    def __init__(self):
        super().__init__()
        self.rows, self._in = [], False

    def handle_starttag(self, tag, attrs):
        if tag == "tr":
            self.rows.append([])
        if tag == "td":
            self._in = True
            self.rows[-1].append("")

    def handle_endtag(self, tag):
        if tag == "td":
            self._in = False

    def handle_data(self, data):
        if self._in:
            self.rows[-1][-1] += data


def test_every_metric_has_a_unit(report_html):
    table = report_html[report_html.index('<table id="metrics"') : report_html.index("</table>")]
    parser = Rows()
    parser.feed(table)
    units = {row[0]: row[2] for row in parser.rows if row}
    assert len(units) == len(METRIC_KEYS)
    assert all(u.strip() for u in units.values()), units
    assert units["settling_time_s"] == "s" and units["min_separation_m"] == "m"
    assert units["peak_surge_force"] == "N" and units["peak_yaw_moment"] == "N m"
    assert units["final_bearing_error_rad"] == "rad" and units["t_final"] == "s"
    assert units["scenario"] == "— (label)" and units["hunters"] == "— (count)"


def test_feature_metrics_have_units():
    from usvhunt.viz.report import metric_unit

    assert metric_unit("capture_time_s", None) == "s"
    assert metric_unit("captured", True) == "— (yes/no)"
    assert metric_unit("saturated_fraction", 0.25) == "1 (ratio)"
    assert metric_unit("safety_radius_m", 1.0) == "m"
    assert metric_unit("something_new_m", 2.0) == "m"  # by its suffix, if METRIC_UNITS lacks it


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


@pytest.mark.slow  # a browser in a subprocess
@pytest.mark.skipif(
    chromium() is None, reason="Debian's chromium is not installed (.ci/run installs it)"
)
def test_report_renders_in_headless_chromium(result, report_html, tmp_path):
    # The report plus a probe that, after load, counts the images the browser decoded and
    # measures the laid-out width of each figure (the probe is the test's, not the report's).
    probe = (
        "<script>window.addEventListener('load', () => {const d = document.body.dataset;"
        " d.decoded = [...document.images].filter(i => i.naturalWidth > 0).length;"
        " d.widths = [...document.querySelectorAll('figure img')].map("
        "i => Math.round(i.getBoundingClientRect().width)).join(',');"
        " d.column = Math.round(document.body.getBoundingClientRect().width);});</script></body>"
    )
    path = tmp_path / "report.html"
    path.write_text(report_html.replace("</body>", probe), encoding="utf-8")
    shot = tmp_path / "report_screenshot.png"
    dom = run_chromium(
        tmp_path, "--window-size=1200,2600", "--virtual-time-budget=10000",
        f"--screenshot={shot}", "--dump-dom", path.as_uri(),
    )  # fmt: skip
    page = Collect()
    page.feed(dom.stdout)
    assert FIGURE_IDS | {"metrics", "animation", "scenario-toml"} <= page.ids
    assert page.rows == 1 + len(METRIC_KEYS)
    # every figure and the animation were decoded
    assert f'data-decoded="{len(FIGURE_IDS) + 1}"' in dom.stdout
    widths = [int(w) for w in re.search(r'data-widths="([0-9,]+)"', dom.stdout)[1].split(",")]
    column = int(re.search(r'data-column="([0-9]+)"', dom.stdout)[1])
    # The figures are laid out across the text column (1024 px of 1056 with padding).
    figures = len(FIGURE_IDS)
    assert column > 900 and all(w >= 0.95 * column for w in widths[:figures]), (widths, column)
    with Image.open(shot) as img:
        pixels = np.asarray(img.convert("RGB"))
    assert pixels.shape[:2] == (2600, 1200)
    assert len(np.unique(pixels.reshape(-1, 3), axis=0)) > 200  # figures, not a blank page
    print(f"report screenshot: {keep(shot)}")


@pytest.mark.skipif(
    chromium() is None, reason="Debian's chromium is not installed (.ci/run installs it)"
)
def test_clicked_figure_fills_the_window(report_html, tmp_path):
    # What a click does (it checks the figure's box): the same page with the box of the
    # errors figure checked shows that figure over a dark overlay filling the window.
    zoomed = report_html.replace('id="zoom-errors">', 'id="zoom-errors" checked>')
    assert zoomed != report_html
    path = tmp_path / "zoomed.html"
    path.write_text(zoomed, encoding="utf-8")
    shot = tmp_path / "zoomed.png"
    run_chromium(
        tmp_path, "--window-size=1600,1000", "--virtual-time-budget=5000",
        f"--screenshot={shot}", path.as_uri(),
    )  # fmt: skip
    with Image.open(shot) as img:
        pixels = np.asarray(img.convert("RGB")).astype(int)
    overlay = np.all(np.abs(pixels - 20) < 3, axis=-1)  # the overlay, rgb(20, 20, 20)
    white = np.all(pixels > 245, axis=-1)
    assert overlay[:, :5].mean() > 0.95 or overlay[:5].mean() > 0.95  # an edge is overlay
    rows, cols = np.nonzero(white)
    # The figure (white background) spans at least 95 % of the window's height or width.
    assert np.ptp(rows) > 0.95 * 1000 or np.ptp(cols) > 0.95 * 1600, (np.ptp(rows), np.ptp(cols))
    print(f"zoomed screenshot: {keep(shot)}")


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
