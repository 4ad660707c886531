"""The course autopilot (crab angle and drift compensated) and the continuous scores.

The course autopilot steers the velocity over ground: heading error wrap(χ_d − β_c − ψ)
with β_c = atan2(v_g, max(u_g, COURSE_MIN_SPEED)), surge error u_ref − u_g
(:func:`usvhunt.control.autopilot.make_autopilot`). The scores are the fraction of the last
30 s's step points in the settling band and the RMS of e_l, e_α over them, accumulated in
the kernels (:func:`usvhunt.engine.observe.score`).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

import usvhunt
from usvhunt.cli import benchmark as bm
from usvhunt.control.autopilot import (
    COURSE_MIN_SPEED,
    GAIN_PRESETS,
    AutopilotOptions,
    make_autopilot,
)
from usvhunt.engine import LANES
from usvhunt.errors import ConfigError
from usvhunt.hulls.paper import VesselParams
from usvhunt.scenario import get_scenario
from usvhunt.simulation import run_batch, score_from_step
from usvhunt.simulation.metrics import SCORE_WINDOW_S, score_metrics

from .test_lanes import assert_same, random_batch

GAINS = GAIN_PRESETS["tuned"].as_array()
HULL = VesselParams().as_array()


def _autopilot(steer, psi, u, v, vdx, vdy, ug, vg):
    ap = make_autopilot(AutopilotOptions(steer=steer))
    c, s = math.cos(psi), math.sin(psi)
    return ap(psi, c, s, u, v, 0.0, 0.0, 0.0, vdx, vdy, 0.0, 0.0, ug, vg, GAINS, HULL)


def test_the_course_autopilot_subtracts_the_crab_angle_and_tracks_the_ground_surge():
    psi, u, v, vdx, vdy = 0.3, 0.2, 0.05, 0.2, 0.1
    ug, vg = 0.25, 0.02  # ground velocity in body axes (water-relative + a current)
    heading = _autopilot("heading", psi, u, v, vdx, vdy, ug, vg)
    course = _autopilot("course", psi, u, v, vdx, vdy, ug, vg)
    u_d = vdx * math.cos(psi) + vdy * math.sin(psi)
    v_d = -vdx * math.sin(psi) + vdy * math.cos(psi)
    chi_err = math.atan2(v_d, u_d)
    assert heading[3] == pytest.approx(chi_err, abs=1e-15)  # the heading autopilot: no β
    assert course[3] == pytest.approx(chi_err - math.atan2(vg, ug), abs=1e-15)
    assert heading[2] == pytest.approx(u_d - u, abs=1e-15)
    assert course[2] == pytest.approx(u_d - ug, abs=1e-15)
    # ψ_d = χ_d − β_c, recorded as the heading reference
    assert course[6] == pytest.approx(math.atan2(vdy, vdx) - math.atan2(vg, ug), abs=1e-14)
    # the heading autopilot never reads the ground velocity
    assert heading == _autopilot("heading", psi, u, v, vdx, vdy, -3.0, 7.0)


def test_the_crab_angle_is_not_trusted_at_rest_or_backing():
    psi, vdx, vdy = 0.0, 0.0, 0.1
    for ug in (0.0, -0.3, 0.5 * COURSE_MIN_SPEED):
        out = _autopilot("course", psi, ug, 0.01, vdx, vdy, ug, 0.01)
        beta = math.atan2(0.01, COURSE_MIN_SPEED)
        assert out[3] == pytest.approx(math.pi / 2 - beta, abs=1e-14)


def test_steer_is_checked_and_keys_the_kernel():
    with pytest.raises(ConfigError, match="steer"):
        AutopilotOptions(steer="crab")
    assert AutopilotOptions().key == "pid-u_id-measurement"  # the heading kernels' keys
    assert AutopilotOptions(steer="course").key == "pid-u_id-measurement-course"
    sc = get_scenario("current")
    course = dataclasses.replace(sc, autopilot=AutopilotOptions(steer="course"))
    assert course.kernel_config().key != sc.kernel_config().key


def test_a_scenario_file_selects_the_course_autopilot(tmp_path):
    from usvhunt.scenario import scenario_to_toml

    text = scenario_to_toml(get_scenario("current"))
    assert 'steer = "heading"' in text
    path = tmp_path / "course.toml"
    path.write_text(text.replace('steer = "heading"', 'steer = "course"'), encoding="utf-8")
    assert get_scenario(path).autopilot.steer == "course"


def _current_run(steer: str):
    sc = bm.family_scenario("current", "paper", "paper", steer=steer)
    return usvhunt.simulate(dataclasses.replace(sc, record_every=100))


def test_the_course_autopilot_hunts_in_a_current_the_heading_autopilot_cannot():
    """The current the law ignores leaves a ~1.1 m offset; over ground it is gone.

    Same scenario, law and gains; only ``steer`` differs. The integrators of the course
    loop remove the steady error of the velocity over ground that the drift causes.
    """
    heading = _current_run("heading").metrics()
    course = _current_run("course").metrics()
    assert heading["settling_time_s"] is None
    assert max(heading["final_distance_error_m"]) > 0.5
    assert course["settling_time_s"] is not None
    assert max(course["final_distance_error_m"]) < 0.02
    assert course["score_in_band_fraction"] == 1.0 > heading["score_in_band_fraction"]
    assert course["score_rms_distance_m"] < 0.1 * heading["score_rms_distance_m"]


@pytest.mark.parametrize("name", ["current", "noisy-sensing"])
def test_the_course_autopilot_runs_the_same_in_both_kernel_layouts(name):
    course = AutopilotOptions(steer="course")
    config, arrays, dt = random_batch(name, LANES + 3, seed=7, autopilot=course)
    assert config.autopilot.steer == "course"
    kw = {"dt": dt, "n_steps": 400, "record_every": 9, "tol": (0.1, 0.05, 1.0),
          "score_window": 2.0}  # fmt: skip
    row = run_batch(config, arrays, lanes=False, **kw)
    lanes = run_batch(config, arrays, lanes=True, **kw)
    assert_same(row, lanes)
    # the window of 2 s holds the last 201 of the 401 step points, in both layouts
    assert (lanes.stats[:, 6] == 201).all()
    assert (lanes.stats[:, 8] > 0).all()


# --- the scores, pinned against a hand computation from a recorded run ------------------


def _recorded(t_final: float):
    sc = dataclasses.replace(get_scenario("paper-constant"), gains="tuned", t_final=t_final)
    return sc, usvhunt.simulate(sc)


def _by_hand(sc, result, window: float):
    t, sig = result.time, result.signals
    n = sc.n_steps
    inside = np.arange(n + 1) >= n - round(window / sc.dt)
    el, ea = sig[inside, :, 0], sig[inside, :, 1]
    band = (np.abs(el) < sc.settling.distance) & (np.abs(ea) < sc.settling.bearing)
    return {
        "points": int(inside.sum()),
        "score_in_band_fraction": band.all(axis=1).mean(),
        "score_rms_distance_m": math.sqrt(np.mean(el**2)),
        "score_rms_bearing_rad": math.sqrt(np.mean(ea**2)),
        "t0": t[inside][0],
    }


def test_the_scores_are_the_last_30_s_in_band_and_the_rms_of_the_errors_there():
    """paper-constant (tuned) settles at 53.22 s: a 70 s run is in the band part of its window."""
    sc, result = _recorded(70.0)
    m = result.metrics()
    hand = _by_hand(sc, result, SCORE_WINDOW_S)
    assert hand["t0"] == pytest.approx(70.0 - SCORE_WINDOW_S)
    assert result.score_sums[0] == hand["points"] == round(SCORE_WINDOW_S / sc.dt) + 1
    assert 0.4 < hand["score_in_band_fraction"] < 0.7  # the window straddles the settling
    for key in ("score_in_band_fraction", "score_rms_distance_m", "score_rms_bearing_rad"):
        assert m[key] == pytest.approx(hand[key], rel=1e-12), key
    # A window one step longer or shorter gives other numbers: the definition is pinned.
    for other in (SCORE_WINDOW_S + sc.dt, SCORE_WINDOW_S - sc.dt):
        moved = _by_hand(sc, result, other)
        assert moved["score_rms_distance_m"] != pytest.approx(m["score_rms_distance_m"],
                                                              rel=1e-9)  # fmt: skip
    # the in-band count agrees with the settling time: in band from 53.22 s to the end
    assert result.score_sums[1] == round((70.0 - m["settling_time_s"]) / sc.dt) + 1


def test_a_run_shorter_than_the_window_is_scored_over_the_whole_run():
    assert score_from_step(1000, 0.01, 30.0) == 0
    assert score_from_step(10_000, 0.01, 30.0) == 7000
    sc, result = _recorded(20.0)
    hand = _by_hand(sc, result, SCORE_WINDOW_S)
    assert result.score_sums[0] == hand["points"] == sc.n_steps + 1
    assert result.metrics()["score_rms_distance_m"] == pytest.approx(
        hand["score_rms_distance_m"], rel=1e-12
    )


def test_score_metrics_divide_the_sums_and_have_none_without_a_window():
    # 4 points × 3 hunters, e_l² = 0.04 and e_α² = 1e-4 at each: RMS 0.2 m and 0.01 rad
    out = score_metrics(4.0, 1.0, 12 * 0.04, 12 * 1e-4, 3)
    assert out["score_in_band_fraction"] == 0.25
    assert out["score_rms_distance_m"] == pytest.approx(0.2, rel=1e-14)
    assert out["score_rms_bearing_rad"] == pytest.approx(0.01, rel=1e-14)
    assert set(score_metrics(0.0, 0.0, 0.0, 0.0, 3).values()) == {None}


def test_the_leaderboard_scores_count_a_diverged_run_as_out_of_the_band():
    import pandas as pd

    frame = pd.DataFrame({
        "draw": [0, 1, 2, 3], "status": ["ok", "ok", "ok", "failed"],
        "settled": [True, False, False, False], "settling_time_s": [50.0, None, None, None],
        "captured": [None] * 4, "capture_time_s": [None] * 4,
        "min_separation_m": [2.0] * 4, "max_final_distance_error_m": [0.01, 0.5, 0.4, None],
        "max_final_bearing_error_rad": [0.001, 0.1, 0.2, None],
        "control_effort": [1.0, 2.0, 3.0, None], "saturated_fraction": [None] * 4,
        "score_in_band_fraction": [1.0, 0.5, 0.0, None],
        "score_rms_distance_m": [0.01, 0.2, 0.3, None],
        "score_rms_bearing_rad": [0.001, 0.02, 0.03, None],
    })  # fmt: skip
    row = bm.cell_row(frame, "constant", "paper", "paper", 1.0)
    assert row["in_band_fraction"] == pytest.approx(1.5 / 4)  # not 1.5 / 3
    assert row["rms_distance_m"] == pytest.approx(0.2)
    assert row["rms_bearing_rad"] == pytest.approx(0.02)
    # a cell with no success is ranked by its score in the leaderboard
    worse = frame.assign(score_in_band_fraction=[0.0, 0.0, 0.0, None], settled=False)
    frames = {
        bm.Cell("constant", "paper", "paper", 4, 0): worse.assign(settled=False),
        bm.Cell("constant", "paper", "standoff", 4, 0): frame.assign(settled=False),
    }
    board = bm.Leaderboard(
        cells=pd.DataFrame([bm.cell_row(f, c.family, c.vessel, c.law, 1.0, 0)
                            for c, f in frames.items()], columns=list(bm.COLUMNS)),
        comparisons=bm.compare_cells(frames), reference="paper", collision_m=1.0,
    )  # fmt: skip
    text = bm.leaderboard_markdown(board)
    assert text.index("| standoff | paper |") < text.index("| paper | paper |")
    comp = board.comparisons.iloc[0]
    assert comp["in_band_n"] == 3 and comp["in_band_shift"] > 0
