import json
import re
import subprocess
import sys

import pytest

import usvhunt
from usvhunt.cli import main
from usvhunt.scenario import load_scenario
from usvhunt.simulation.metrics import METRIC_KEYS


def test_run_writes_metrics_and_figures(tmp_path, capsys):
    out = tmp_path / "tmp"
    assert main(["run", "paper-constant", "--out", str(out), "--netcdf"]) == 0
    metrics = json.loads((out / "metrics.json").read_text())
    required = {
        "scenario", "hunters", "t_final", "final_distance_error_m", "final_bearing_error_rad",
        "settling_time_s", "final_spacing_rad", "heading_spread_rad", "course_error_rad",
        "min_separation_m", "peak_surge_force", "peak_yaw_moment", "autopilot",
        "surge_reference", "derivative", "settling_hold_s", "final_hold_s",
    }  # fmt: skip
    assert required <= set(metrics) and list(METRIC_KEYS) == list(metrics)
    assert metrics["scenario"] == "paper-constant" and metrics["hunters"] == 3
    assert len(metrics["final_distance_error_m"]) == 3
    assert abs(sum(metrics["final_spacing_rad"]) - 2 * 3.141592653589793) < 1e-9
    for name in ("trajectories", "errors", "headings", "inputs", "invader_frame"):
        png = (out / f"{name}.png").read_bytes()
        assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10_000
    assert (out / "trajectory.nc").stat().st_size > 0
    stdout = capsys.readouterr().out
    assert "settling time" in stdout and "metrics.json" in stdout
    assert "trajectory.nc" in stdout and "errors.png" in stdout


def test_show_prints_toml_that_runs_unchanged(tmp_path, capsys):
    for name, builtin in usvhunt.BUILTINS.items():
        assert main(["show", name]) == 0
        path = tmp_path / f"{name}.toml"
        path.write_text(capsys.readouterr().out)
        assert load_scenario(path) == builtin
    assert (
        main(
            [
                "run",
                str(tmp_path / "paper-disturbed.toml"),
                "--gains",
                "tuned",
                "--out",
                str(tmp_path / "o"),
                "--no-figures",
            ]
        )
        == 0
    )
    metrics = json.loads((tmp_path / "o" / "metrics.json").read_text())
    assert metrics["gains"] == "tuned" and metrics["settling_time_s"] < 65


def test_list_names_the_builtins(capsys):
    assert main(["list"]) == 0
    out = capsys.readouterr().out
    for name in ("paper-constant", "paper-sinusoidal", "paper-disturbed"):
        assert name in out


def test_reproduce_writes_comparison(tmp_path):
    assert main(["reproduce", "--out", str(tmp_path), "--no-figures"]) == 0
    text = (tmp_path / "comparison.md").read_text()
    assert text.count("| paper-") == 6
    assert "not settled" in text
    for name in ("paper-constant", "paper-sinusoidal", "paper-disturbed"):
        for g in ("paper", "tuned"):
            assert (tmp_path / name / g / "metrics.json").is_file()


def test_first_run_shows_the_finding_and_the_fix(tmp_path, capsys):
    # the README's first command: the printed gains do not settle; the summary says so and
    # runs the same scenario with the tuned gains (a real second simulation)
    out = tmp_path / "paper-constant"
    assert main(["run", "paper-constant", "--out", str(out), "--no-figures"]) == 0
    stdout = capsys.readouterr().out
    paper = json.loads((out / "metrics.json").read_text())
    assert paper["gains"] == "paper" and paper["settling_time_s"] is None
    assert "not settled" in stdout
    tuned = usvhunt.simulate(usvhunt.get_scenario("paper-constant").with_gains("tuned")).metrics()
    assert tuned["settling_time_s"] is not None
    match = re.search(r"with --gains tuned the same scenario settles at ([0-9.]+) s", stdout)
    assert match and match.group(1) == f"{tuned['settling_time_s']:.2f}"
    assert f"usvhunt run paper-constant --gains tuned --out {out}-tuned" in stdout
    # the run with tuned gains settles and gives no hint
    assert main(["run", "paper-constant", "--gains", "tuned", "--out", str(tmp_path / "t"),
                 "--no-figures"]) == 0  # fmt: skip
    stdout = capsys.readouterr().out
    assert "note:" not in stdout and f"{tuned['settling_time_s']:.2f} s" in stdout


def test_summary_names_what_ran(tmp_path, capsys):
    assert main(["run", "paper-constant", "--autopilot", "model", "--out", str(tmp_path / "m"),
                 "--no-figures"]) == 0  # fmt: skip
    stdout = capsys.readouterr().out
    metrics = json.loads((tmp_path / "m" / "metrics.json").read_text())
    assert metrics["autopilot"] == "model" and "autopilot model" in stdout
    assert "surge reference u_id" in stdout and "derivative on measurement" in stdout
    assert f"held >= {metrics['settling_hold_s']:g} s" in stdout


def test_default_out_is_results_scenario(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["run", "paper-constant", "--gains", "tuned", "--no-figures"]) == 0
    assert (tmp_path / "results" / "paper-constant" / "metrics.json").is_file()
    capsys.readouterr()
    assert main(["run", "paper-constant", "--gains", "tuned", "--no-figures"]) == 2  # not empty
    assert "--force" in capsys.readouterr().err


@pytest.mark.slow
def test_console_script_entry_point(tmp_path):
    proc = subprocess.run(
        [sys.executable, "-m", "usvhunt.cli", "list"], capture_output=True, text=True, check=True
    )
    assert "paper-sinusoidal" in proc.stdout
    proc = subprocess.run(
        [sys.executable, "-m", "usvhunt", "list"], capture_output=True, text=True, check=True
    )
    assert "paper-sinusoidal" in proc.stdout
