"""`usvhunt benchmark`: the cells, the common random numbers, the leaderboard's definitions."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from usvhunt.cli import benchmark as bm
from usvhunt.cli import main
from usvhunt.errors import ConfigError
from usvhunt.hulls.paper import VesselParams
from usvhunt.parts import Choice
from usvhunt.scenario import BUILTINS, preset_gains
from usvhunt.sweep import wilson_interval

from ._user_law import BOOSTED_LAW, user_module

# --- the leaderboard's definitions, on frames made by hand (no simulation) --------------


def _frame(settled, times, seps, *, captured=None, capture=None, sat=None, status=None):
    n = len(settled)
    return pd.DataFrame(
        {
            "draw": np.arange(n),
            "status": status or ["ok"] * n,
            "settled": settled,
            "settling_time_s": times,
            "captured": captured if captured is not None else [None] * n,
            "capture_time_s": capture if capture is not None else [None] * n,
            "min_separation_m": seps,
            "max_final_distance_error_m": np.linspace(0.1, 0.5, n),
            "max_final_bearing_error_rad": np.linspace(0.01, 0.05, n),
            "control_effort": np.arange(1.0, n + 1.0),
            "saturated_fraction": sat if sat is not None else [None] * n,
        }
    )


def test_a_cell_row_counts_successes_with_their_wilson_interval_and_collisions():
    settled = [True, True, True, False, True]
    times = [10.0, 30.0, 20.0, None, 40.0]
    frame = _frame(settled, times, [2.0, 0.99, 1.0, 3.0, 0.5])
    row = bm.cell_row(frame, "constant", "paper", "paper", collision_m=1.0)
    assert list(row) == list(bm.COLUMNS)
    assert (row["runs"], row["successes"], row["failed"]) == (5, 4, 0)
    assert row["success_rate"] == 0.8
    assert (row["success_ci_low"], row["success_ci_high"]) == wilson_interval(4, 5)
    # the unsettled run counts as "never": median of (10, 20, 30, 40, ∞) is 30, p90 is ∞
    assert row["settling_median_s"] == 30.0 and row["settling_p90_s"] is None
    assert row["collisions"] == 2  # strictly nearer than 1 m: 0.99 and 0.5, not 1.0
    assert row["min_separation_m"] == 0.5
    assert row["final_distance_error_m"] == pytest.approx(0.3)
    assert row["control_effort"] == 3.0
    assert row["saturated_fraction"] is None


def test_a_settling_time_of_a_run_that_did_not_settle_is_not_counted():
    # settled False with a time (the criterion held, but not for the hold): not a success
    frame = _frame([False, True, False], [5.0, 50.0, None], [2.0, 2.0, 2.0])
    row = bm.cell_row(frame, "constant", "paper", "paper", collision_m=1.0)
    # (50, ∞, ∞): the median is "never"; counting the 5 s would have made it 50 s
    assert row["successes"] == 1 and row["settling_median_s"] is None


def test_the_evasive_family_counts_captures_and_saturation_is_averaged():
    frame = _frame(
        [True, True, True],
        [1.0, 2.0, 3.0],
        [2.0, 2.0, 2.0],
        captured=[True, False, True],
        capture=[60.0, None, 80.0],
        sat=[0.1, 0.2, 0.6],
        status=["ok", "ok", "failed"],
    )
    row = bm.cell_row(frame, "evasive", "paper", "paper", collision_m=1.0)
    assert row["successes"] == 2 and row["settling_median_s"] == 80.0
    assert row["failed"] == 1
    assert row["saturated_fraction"] == pytest.approx(0.3)


# --- families and specs --------------------------------------------------------------


def test_family_scenarios_take_the_hulls_tuned_gains_and_own_limits():
    hull = Choice("vessel", "cybership2")
    sc = bm.family_scenario("limits", "paper", hull)
    assert sc.gains == preset_gains("tuned", hull) != preset_gains("tuned")
    own, paper = bm.hull_scale(hull), bm.PAPER_SCALE
    assert (own.tau1_max, own.tau3_max) == (2.0, 1.5)  # CommonOcean's CyberShip II limits
    base = BUILTINS["saturated"].limits
    assert sc.limits.tau1 == pytest.approx(base.tau1 * 2.0 / paper.tau1_max)
    assert sc.limits.tau3 == pytest.approx(base.tau3 * 1.5 / paper.tau3_max)
    # the paper's hull keeps the built-in's limits exactly
    assert bm.family_scenario("limits", "paper", "paper").limits == base
    eight = bm.family_scenario("hunters-8", "standoff", "paper")
    assert eight.n_hunters == 8 and eight.law.part.name == "standoff"
    assert np.allclose(np.diff(eight.slot_angles()), 2 * math.pi / 8)


def test_a_user_hull_without_a_scale_keeps_the_paper_geometry_and_damping_scaled_limits():
    from usvhunt.hulls.paper import kinetics
    from usvhunt.parts import VesselModel

    nominal = VesselParams(d11=2 * 2.436, d33=2 * 0.0564)
    doubled = VesselModel("damped", params=VesselParams, kinetics=kinetics,
                          nominal=lambda p: nominal)  # fmt: skip
    hull = Choice("vessel", doubled)
    own = bm.hull_scale(hull)
    assert (own.length, own.top_speed) == (bm.PAPER_SCALE.length, bm.PAPER_SCALE.top_speed)
    assert own.tau1_max == pytest.approx(2 * bm.PAPER_SCALE.tau1_max)
    assert own.tau3_max == pytest.approx(2 * bm.PAPER_SCALE.tau3_max)


def _without_name(sc):
    from dataclasses import replace

    return replace(sc, name="x", description="")


@pytest.mark.parametrize("family", list(bm.FAMILIES))
def test_the_paper_hulls_cells_are_the_built_ins_themselves(family):
    """Scaling to the paper's hull changes no value: its cells run today's scenarios.

    The scale factors are exactly 1 (λ_L = λ_U = 1.0, limits × 1.0), the start annulus is
    the sweep's default; only the noisy and bearing-only families' bands are their own.
    """
    from dataclasses import replace

    from usvhunt.scenario import scenario_data

    fam = bm.FAMILIES[family]
    assert bm.scale_factors(Choice("vessel", "paper")) == (1.0, 1.0)
    sc = bm.family_scenario(family, "paper", "paper")
    want = replace(BUILTINS[fam.builtin], law=Choice("law", "paper"),
                   vessel=Choice("vessel", "paper"), gains=preset_gains("tuned"))  # fmt: skip
    if fam.hunters is not None:
        want = replace(want, hunters=bm._even_hunters(want, fam.hunters))
    if fam.band == "sensing":  # the invader's fixes' σ, or (bearing-only) the own pose's
        sensing = want.sensing
        sigma = sensing.pose_noise if sensing.kind == "bearing" else sensing.noise
        ring = want.hunters[0].l_d
        band = replace(want.settling, distance=1.5 * sigma, bearing=1.5 * sigma / ring)
        want = replace(want, settling=band)
    assert scenario_data(_without_name(sc)) == scenario_data(_without_name(want))
    spec, _ = bm._cell_sweep(bm.Cell(family, "paper", "paper", 3, 0))
    assert spec.initial.r_min == 1.0 and spec.initial.r_max == 10.0


def test_the_otter_hunts_at_its_own_length_speed_and_limits():
    otter = Choice("vessel", "otter")
    own = bm.hull_scale(otter)
    ll, lu = own.length / 1.255, own.top_speed / 1.0
    assert (own.length, own.top_speed) == (2.0, 3.0864)  # Fossen's otter.py: L, 6 kn
    sc = bm.family_scenario("sinusoidal", "paper", otter)
    base = BUILTINS["paper-sinusoidal"]
    assert sc.hunters[0].l_d == pytest.approx(base.hunters[0].l_d * ll)
    assert sc.settling.distance == pytest.approx(base.settling.distance * ll)
    assert sc.settling.bearing == base.settling.bearing
    v, v0 = sc.invader.velocity, base.invader.velocity
    assert (v.vx, v.ax) == pytest.approx((v0.vx * lu, v0.ax * lu))
    assert v.wx == pytest.approx(v0.wx * lu / ll)
    current = bm.family_scenario("current", "paper", otter).current
    assert current.vx == pytest.approx(BUILTINS["current"].current.vx * lu)
    evasive = bm.family_scenario("evasive", "paper", otter)
    limits = (evasive.limits.tau1, evasive.limits.tau3)
    assert limits == pytest.approx((own.tau1_max, own.tau3_max))
    assert own.tau1_max == pytest.approx(2 * 119.682, abs=1e-3)
    spec, _ = bm._cell_sweep(bm.Cell("constant", "otter", "paper", 3, 0))
    assert (spec.initial.r_min, spec.initial.r_max) == pytest.approx((ll, 10 * ll))


def test_the_noisy_family_judges_by_a_band_matched_to_its_sensing():
    sc = bm.family_scenario("noisy", "paper", "paper")
    sigma = BUILTINS["noisy-sensing"].sensing.noise
    assert sc.settling.distance == pytest.approx(bm.SENSING_BAND * sigma) == pytest.approx(0.3)
    assert sc.settling.bearing == pytest.approx(bm.SENSING_BAND * sigma / 3.0)
    assert bm.family_scenario("constant", "paper", "paper").settling.distance == 0.1


def test_a_controller_is_a_law_with_its_steering():
    assert bm.split_controller("paper") == ("paper", "heading")
    assert bm.split_controller("paper@course") == ("paper", "course")
    assert bm.split_controller("my_laws:spaced@course") == ("my_laws:spaced", "course")
    for bad in ("paper@heading", "paper@sideways", "@course"):
        with pytest.raises(ConfigError, match="LAW@STEER"):
            bm.split_controller(bad)
    assert bm.family_scenario("constant", "paper@course", "paper").autopilot.steer == "course"
    assert bm.family_scenario("constant", "paper", "paper").autopilot.steer == "heading"
    spec = bm.BenchmarkSpec(laws=("paper", "paper@course"), vessels=("paper",),
                            families=("constant",), runs=2)  # fmt: skip
    assert spec.laws == ("paper", "paper@course")
    assert "paper@course" in bm.default_spec().laws
    assert sorted(["paper@course", "standoff", "paper"], key=lambda n: bm._order("law", n)) == [
        "paper", "paper@course", "standoff"]  # fmt: skip


def test_a_spec_refuses_unknown_names_and_duplicates():
    with pytest.raises(ConfigError, match="families: unknown family 'calm'"):
        bm.BenchmarkSpec(laws=("paper",), vessels=("paper",), families=("calm",), runs=1)
    with pytest.raises(ConfigError, match=r"laws: .* names one twice"):
        bm.BenchmarkSpec(laws=("paper", "paper"), vessels=("paper",), families=("constant",),
                         runs=1)  # fmt: skip
    with pytest.raises(ConfigError, match="law"):
        bm.BenchmarkSpec(laws=("nope",), vessels=("paper",), families=("constant",), runs=1)
    with pytest.raises(ConfigError, match="runs"):
        bm.BenchmarkSpec(laws=("paper",), vessels=("paper",), families=("constant",), runs=0)


# --- a real benchmark: two laws (one a user's), common random numbers, resume -------------


@pytest.fixture(scope="module")
def user_law(tmp_path_factory):
    with user_module(tmp_path_factory.mktemp("user"), "bench_user_laws", BOOSTED_LAW):
        yield "bench_user_laws:law"


@pytest.fixture(scope="module")
def small(tmp_path_factory, user_law):
    out = tmp_path_factory.mktemp("bench") / "out"
    argv = [
        "benchmark", "--laws", "paper", user_law, "--vessels", "paper", "--scenarios",
        "constant", "--runs", "3", "--seed", "5", "--out", str(out), "--quiet",
    ]  # fmt: skip
    assert main(argv) == 0
    return out, argv


@pytest.mark.slow
def test_every_law_sees_the_same_starts(small):
    out, _ = small
    a = pd.read_parquet(bm.cell_dir(out, "constant", "paper", "paper") / "runs.parquet")
    b = pd.read_parquet(
        bm.cell_dir(out, "constant", "paper", "bench_user_laws:law") / "runs.parquet"
    )
    for column in ("init_x", "init_y", "init_psi"):
        assert a[column].map(tuple).tolist() == b[column].map(tuple).tolist()
    # ... and different runs have different starts
    assert len(set(a["init_x"].map(tuple))) == 3


@pytest.mark.slow
def test_the_leaderboard_has_one_row_per_cell_in_its_schema(small):
    out, _ = small
    frame = pd.read_parquet(out / "leaderboard.parquet")
    assert list(frame.columns) == list(bm.COLUMNS)
    assert sorted(frame["law"]) == ["bench_user_laws:law", "paper"]
    assert set(frame["runs"]) == {3}
    # the user law with boost 1 is the paper's law: the same results, cell for cell
    paper, user = (frame[frame["law"] == name].iloc[0] for name in ("paper", "bench_user_laws:law"))
    for column in ("successes", "settling_median_s", "control_effort", "min_separation_m"):
        assert paper[column] == user[column]
    text = (out / "leaderboard.md").read_text(encoding="utf-8")
    assert "## constant" in text and "bench_user_laws:law" in text
    for name in ("success.png", "settling.png", "effort_vs_settling.png"):
        assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    manifest = json.loads((out / bm.MANIFEST).read_text(encoding="utf-8"))
    assert manifest["spec"]["runs"] == 3 and manifest["spec"]["seed"] == 5


@pytest.mark.slow
def test_the_same_command_resumes_and_another_is_refused(small, capsys):
    out, argv = small
    cell = bm.cell_dir(out, "constant", "paper", "paper")
    before = pd.read_parquet(out / "leaderboard.parquet")
    (cell / "runs.parquet").unlink()  # as if interrupted after the sweep's chunks
    assert main(argv) == 0
    pd.testing.assert_frame_equal(pd.read_parquet(out / "leaderboard.parquet"), before)
    capsys.readouterr()
    other = [a if a != "5" else "6" for a in argv]
    assert main(other) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "cell constant/paper/paper was run with seed 5 (not 6)" in err[0]
    assert "(and 1 more cells)" in err[0] and "--runs 3 --seed 5" in err[0]
    # fewer laws: the finished cell is reused (nothing runs) and the leaderboard still
    # covers every cell of the directory
    paper_only = [a for a in argv if a != argv[3]]
    mtime = (cell / "runs.parquet").stat().st_mtime_ns
    assert main(paper_only) == 0
    assert (cell / "runs.parquet").stat().st_mtime_ns == mtime
    pd.testing.assert_frame_equal(pd.read_parquet(out / "leaderboard.parquet"), before)


def test_a_refused_benchmark_leaves_nothing_and_the_corrected_command_runs(tmp_path, capsys):
    out = tmp_path / "huge"
    argv = ["benchmark", "--laws", "paper", "--vessels", "paper", "--scenarios", "constant",
            "--out", str(out), "--quiet", "--no-figures", "--workers", "0"]  # fmt: skip
    assert main([*argv, "--runs", "1000000000"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("usvhunt: error: runs: 1000000000 runs")
    assert not out.exists()  # no benchmark.json, no cell folder

    assert main([*argv, "--runs", "2"]) == 0
    frame = pd.read_parquet(out / "leaderboard.parquet")
    assert frame["runs"].tolist() == [2]
    assert json.loads((out / bm.MANIFEST).read_text())["spec"]["runs"] == 2


# --- paired comparisons, the grown directory, figures: hand-made cells (no simulation) ----


def _runs(settled, times, effort, *, draws=None, captured=None):
    """A cell's runs table: runs in ``draws`` order (default 0..n-1)."""
    n = len(settled)
    frame = _frame(list(settled), list(times), [2.0] * n, captured=captured,
                   capture=None if captured is None else list(times))  # fmt: skip
    frame["control_effort"] = np.asarray(effort, dtype=float)
    frame["draw"] = np.arange(n) if draws is None else np.asarray(draws)
    return frame


def _write_cells(out, cells):
    """A benchmark directory holding ``cells``: {(family, vessel, law): (frame, seed)}."""
    out.mkdir(parents=True, exist_ok=True)
    (out / bm.MANIFEST).write_text(json.dumps({"format": bm.FORMAT, "cells": []}))
    for (family, vessel, law), (frame, seed) in cells.items():
        where = bm.cell_dir(out, family, vessel, law)
        where.mkdir(parents=True)
        (where / "sweep.json").write_text(json.dumps({"spec": {"runs": len(frame), "seed": seed}}))
        frame.to_parquet(where / "runs.parquet", index=False)  # rows as given: paired by draw
    return out


T_REF = np.array([30.0, 45.0, 20.0, 60.0, 35.0, 50.0, 25.0, 40.0, 55.0, 65.0])
E_REF = np.array([10.0, 30.0, 20.0, 50.0, 40.0, 15.0, 35.0, 25.0, 45.0, 5.0])


def _paired_cells():
    d = -(2.0 + 0.1 * np.arange(10))  # the faster law's paired time differences
    fast = _runs([True] * 10, T_REF + d, 2.0 * E_REF)
    fast = fast.iloc[::-1]  # rows in reverse order: pairing must go by draw
    weak = _runs([True, True] + [False] * 8, list(T_REF[:2]) + [None] * 8, E_REF)
    return {
        ("constant", "paper", "paper"): (_runs([True] * 10, T_REF, E_REF), 0),
        ("constant", "paper", "mine:fast"): (fast, 0),
        ("constant", "paper", "standoff"): (weak, 0),
    }, d


def test_comparisons_pair_each_law_with_the_reference_draw_by_draw(tmp_path):
    from scipy import stats

    cells, d = _paired_cells()
    board = bm.leaderboard(_write_cells(tmp_path / "b", cells))
    assert board.cells["law"].tolist() == ["paper", "standoff", "mine:fast"]  # folder → name
    comp = board.comparisons.set_index("law")
    assert list(board.comparisons.columns) == list(bm.COMPARISON_COLUMNS)
    assert sorted(comp.index) == ["mine:fast", "standoff"] and set(comp["pairs"]) == {10}
    fast = comp.loc["mine:fast"]
    # paired by draw (its rows are reversed): every difference is −2 − 0.1 k
    assert fast["time_shift"] == pytest.approx(np.median(d))
    assert fast["time_p"] == pytest.approx(stats.wilcoxon(d).pvalue)  # exact: 2/1024
    assert fast["time_p"] == pytest.approx(2 / 1024)
    assert fast["effort_shift"] > 0 and fast["effort_p"] == pytest.approx(2 / 1024)
    assert fast["success_difference"] == 0 and fast["success_p"] == 1.0
    weak = comp.loc["standoff"]
    # 8 discordant pairs, all for the reference: exact McNemar p = 2 · 0.5^8
    assert (weak["success_only_reference"], weak["success_only_candidate"]) == (8, 0)
    assert weak["success_p"] == pytest.approx(stats.binomtest(0, 8, 0.5).pvalue)
    assert weak["success_difference"] == pytest.approx(-0.8)
    assert weak["success_ci_low"] < -0.5 < weak["success_ci_high"] < 0
    assert weak["time_n"] == 2 and weak["time_shift"] == 0  # both settled only on draws 0, 1
    text = bm.leaderboard_markdown(board)
    assert "Against `paper` on the same hull" in text
    assert "| standoff | paper | 10 | -80 [" in text and "p 0.0078 *" in text
    assert "2/10 = 20 % [6 %, 51 %] (small sample)" in text
    lines = bm.comparison_summary(board)
    assert len(lines) == 2 and "standoff vs paper (10 pairs): success -80 points" in lines[0]
    assert "mine:fast vs paper (10 pairs): time to success -2.45 s" in lines[1]
    # another reference: paper is now compared with mine:fast, signs reversed
    other = bm.leaderboard(tmp_path / "b", reference="mine:fast").comparisons.set_index("law")
    assert other.loc["paper", "time_shift"] == pytest.approx(-np.median(d))


def test_cells_of_other_run_counts_pair_on_their_common_draws_and_other_seeds_not(tmp_path):
    cells, _ = _paired_cells()
    six = _runs([True] * 6, T_REF[:6] + 1.0, E_REF[:6])
    cells[("constant", "paper", "mine:fast")] = (six, 0)
    cells[("constant", "paper", "standoff")] = (cells[("constant", "paper", "standoff")][0], 1)
    board = bm.leaderboard(_write_cells(tmp_path / "b", cells))
    comp = board.comparisons
    assert comp["law"].tolist() == ["mine:fast"]  # standoff ran from seed 1: other draws
    assert comp["pairs"].tolist() == [6] and comp["time_shift"].tolist() == [1.0]
    assert sorted(board.cells["seed"]) == [0, 0, 1]
    assert "seeds 0, 1" in bm.leaderboard_markdown(board)


def test_the_evasive_family_compares_captures_not_settling():
    ref = _runs([True] * 6, [50.0] * 6, E_REF[:6], captured=[True] * 6)
    cand = _runs([True] * 6, [40.0] * 6, E_REF[:6], captured=[False] * 6)
    frames = {
        bm.Cell("evasive", "paper", "paper", 6, 0): ref,
        bm.Cell("evasive", "paper", "standoff", 6, 0): cand,
    }
    row = bm.compare_cells(frames).iloc[0]
    assert row["success_difference"] == -1.0 and row["success_only_reference"] == 6
    assert row["time_n"] == 0  # no pair where both captured (settling does not count)


def test_a_cell_folder_maps_back_to_its_part_names():
    for ref in ("paper", "fixed-time", "my_laws:spaced", "pkg.mod:Law_2", "m:ünï+%",
                "paper@course", "my_laws:spaced@course"):  # fmt: skip
        assert bm._unslug(bm._slug(ref)) == ref
    assert bm._slug("paper@course") != bm._slug("paper")


def _figures(board, tmp_path, monkeypatch):
    """The figures of ``board`` as matplotlib Figures (saved too)."""
    import usvhunt.viz.plots as plots

    made = {}
    save = plots.save_figure

    def keep(fig, path, dpi=120):
        made[Path(path).name] = fig
        return save(fig, path, dpi=dpi)

    monkeypatch.setattr(plots, "save_figure", keep)
    bm.leaderboard_figures(board, tmp_path)
    return made


def test_figures_draw_where_nothing_succeeded_with_legends_off_the_axes(tmp_path, monkeypatch):
    never = _runs([False] * 4, [None] * 4, [0.0] * 4)  # no success, no effort
    cells = {("constant", "cybership2", "paper"): (never, 0),
             ("constant", "cybership2", "standoff"): (never.copy(), 0)}  # fmt: skip
    board = bm.leaderboard(_write_cells(tmp_path / "b", cells))
    figs = _figures(board, tmp_path, monkeypatch)
    assert sorted(figs) == ["effort_vs_settling.png", "settling.png", "success.png"]
    for name, fig in figs.items():
        assert (tmp_path / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert all(ax.get_legend() is None for ax in fig.axes) and len(fig.legends) == 1
    effort = figs["effort_vs_settling.png"].axes[0]
    assert effort.get_yscale() == "linear"  # nothing to put on a log axis
    assert any("no cell" in t.get_text() for t in effort.texts)


def test_colours_are_fixed_by_name_and_effort_is_relative_to_the_reference(tmp_path, monkeypatch):
    from matplotlib.colors import to_rgba

    cells, _ = _paired_cells()
    cells[("sinusoidal", "otter", "paper")] = (_runs([True] * 4, [9.0] * 4, [1e5] * 4), 0)
    cells[("sinusoidal", "otter", "standoff")] = (_runs([True] * 4, [8.0] * 4, [3e5] * 4), 0)
    board = bm.leaderboard(_write_cells(tmp_path / "b", cells))
    ratio = bm.relative_effort(board)
    at = board.cells.assign(ratio=ratio).set_index(["family", "vessel", "law"])["ratio"]
    assert at["sinusoidal", "otter", "standoff"] == pytest.approx(3.0)  # 3e5 / 1e5
    assert at["constant", "paper", "mine:fast"] == pytest.approx(2.0)  # 2 E / E
    assert at["constant", "paper", "paper"] == 1.0
    figs = _figures(board, tmp_path, monkeypatch)
    effort = figs["effort_vs_settling.png"]
    assert "paper's" in effort.axes[0].get_ylabel() and effort.axes[0].get_yscale() == "log"
    assert [ax.get_title() for ax in effort.axes] == ["vessel otter", "vessel paper"]
    # one marker per family: the otter panel's points are sinusoidal squares
    assert "one point per cell" in effort._suptitle.get_text()
    sinusoidal = figs["success.png"].axes[1]
    otter = [p.get_facecolor() for p in sinusoidal.patches if p.get_height() > 0]
    assert otter and all(c == to_rgba(bm.HULL_COLORS["otter"]) for c in otter)
    # a user part's colour comes from its name, the same in another process (no salted hash)
    import subprocess
    import sys

    code = "from usvhunt.cli.benchmark import part_color; print(part_color('law', 'mine:fast'))"
    seen = {
        subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                       env={**__import__("os").environ, "PYTHONHASHSEED": seed}).stdout.strip()
        for seed in ("1", "2")
    }  # fmt: skip
    assert seen == {bm.part_color("law", "mine:fast")}
    assert bm.part_color("law", "mine:fast") not in bm.LAW_COLORS.values()


# --- a directory that grows, and a rebuild from its cells (real runs) ----------------------


def test_the_directory_grows_and_a_call_without_lists_rebuilds_it(small, user_law, capsys):
    out, _ = small
    common = ["--scenarios", "constant", "--seed", "5", "--out", str(out), "--quiet"]
    paper_cell = bm.cell_dir(out, "constant", "paper", "paper") / "runs.parquet"
    mtime = paper_cell.stat().st_mtime_ns
    # a hull added for the paper's law (3 runs), then the user's law on it with 5 runs
    argv = ["benchmark", "--laws", "paper", "--vessels", "cybership2", "--runs", "3"]
    assert main([*argv, *common]) == 0
    assert main(["benchmark", "--laws", user_law, "--vessels", "cybership2", "--runs", "5",
                 *common]) == 0  # fmt: skip
    capsys.readouterr()
    frame = pd.read_parquet(out / "leaderboard.parquet")
    assert sorted(zip(frame["vessel"], frame["law"], frame["runs"], strict=True)) == [
        ("cybership2", "bench_user_laws:law", 5), ("cybership2", "paper", 3),
        ("paper", "bench_user_laws:law", 3), ("paper", "paper", 3),
    ]  # fmt: skip
    assert paper_cell.stat().st_mtime_ns == mtime  # the first cells were not run again
    comp = pd.read_parquet(out / "comparisons.parquet").set_index("vessel")
    # the user law with boost 1 is the paper's law: on the 3 draws both ran, every pair
    # is equal (draw k's starts depend on the seed and k only, not on the run count)
    assert comp.loc["cybership2", "pairs"] == 3 and comp.loc["paper", "pairs"] == 3
    for vessel in ("paper", "cybership2"):
        row = comp.loc[vessel]
        assert row["success_only_reference"] == row["success_only_candidate"] == 0
        assert row["effort_shift"] == 0.0 and row["final_distance_error_shift"] == 0.0
    # no lists: the leaderboard is rebuilt from the cells, nothing is computed
    before = frame
    assert main(["benchmark", "--out", str(out), "--no-figures"]) == 0
    text = capsys.readouterr().out
    assert "4 cells (rebuilt from its cells)" in text
    assert "(small sample)" in text and "no law differs significantly from paper" in text
    pd.testing.assert_frame_equal(pd.read_parquet(out / "leaderboard.parquet"), before)
    assert paper_cell.stat().st_mtime_ns == mtime
    # a cell asked again with other settings is refused, by name; a rebuild with other runs too
    assert main(["benchmark", "--laws", "paper", "--vessels", "cybership2", "--runs", "4",
                 *common]) == 2  # fmt: skip
    err = capsys.readouterr().err
    assert "cell constant/cybership2/paper was run with runs 3 (not 4)" in err
    assert main(["benchmark", "--out", str(out), "--runs", "3"]) == 2
    assert "constant/cybership2/bench_user_laws:law has runs 5" in capsys.readouterr().err
    # a directory of the first layout (benchmark.json: one spec) is rebuilt the same way
    legacy = {"format": 1, "spec": {"laws": ["paper"], "vessels": ["paper"],
                                    "families": ["constant"], "runs": 3, "seed": 5}}  # fmt: skip
    (out / bm.MANIFEST).write_text(json.dumps(legacy))
    board = bm.run_benchmark(None, out, figures=False)
    pd.testing.assert_frame_equal(board.cells, before)
    assert json.loads((out / bm.MANIFEST).read_text())["format"] == bm.FORMAT


def test_a_benchmark_where_nothing_succeeds_still_writes_its_figures(tmp_path, capsys):
    out = tmp_path / "c"
    argv = ["benchmark", "--laws", "paper", "--vessels", "cybership2", "--scenarios",
            "constant", "--runs", "2", "--out", str(out), "--quiet"]  # fmt: skip
    assert main(argv) == 0
    frame = pd.read_parquet(out / "leaderboard.parquet")
    assert frame["successes"].tolist() == [0]  # the case that once crashed the log axis
    for name in ("success.png", "settling.png", "effort_vs_settling.png"):
        assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    text = capsys.readouterr().out
    assert "constant    no success in any of its 1 cells" in text
    assert "0/2 = 0 % [0 %, 66 %] (small sample)" in text
    assert "no law to compare with paper" in text


def test_an_unfinished_cell_is_named_and_not_in_the_tables(tmp_path):
    cells, _ = _paired_cells()
    out = _write_cells(tmp_path / "b", cells)
    # a cell started and not finished: left out of the tables, named in leaderboard.md
    (bm.cell_dir(out, "constant", "paper", "standoff") / "runs.parquet").unlink()
    board = bm.leaderboard(out)
    assert [c.label for c in board.unfinished] == ["constant/paper/standoff"]
    assert board.cells["law"].tolist() == ["paper", "mine:fast"]
    assert board.comparisons["law"].tolist() == ["mine:fast"]
    assert "Unfinished cells" in bm.leaderboard_markdown(board)
    with pytest.raises(ConfigError, match="holds no benchmark to rebuild"):
        bm.run_benchmark(None, tmp_path / "empty", figures=False)
    with pytest.raises(ConfigError, match=r"reference: law\.kind: unknown law 'nope'"):
        bm.run_benchmark(None, out, reference="nope", figures=False)
