"""The sea families of the benchmark: each hull at its own scale, their success criteria.

``scale_scenario`` scales every field of the sea options by its class in
``benchmark.OPTION_SCALES``; the table must name every field of each option (a new field
not classified fails here), and each class's rule is checked against factors written out
here from the hulls' own numbers. No kernel runs in this file.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pandas as pd
import pytest

from usvhunt import ConfigError
from usvhunt.cli import benchmark as bm
from usvhunt.cli import build_parser
from usvhunt.options.faults import Faults
from usvhunt.options.obstacles import Obstacles
from usvhunt.options.sensing import Sensing
from usvhunt.options.waves import Waves
from usvhunt.options.wind import Wind
from usvhunt.parts import Choice
from usvhunt.scenario import BUILTINS

#: Every option of the sea with every field set (not its default, not None where it may be).
FULL = {
    "waves": Waves(hs=0.03, tp=1.0, direction=0.3, gamma=2.0, components=8, seed=3,
                   drift=False, length=1.1, beam=0.3),
    "wind": Wind(speed=3.0, direction=0.2, gusts=False, kappa=0.003, scale=1500.0,
                 components=8, f_min=0.002, f_max=0.5, seed=2, cx=0.6, cy=0.7, cn=0.05,
                 frontal_area=0.03, lateral_area=0.1, length=1.2),
    "obstacles": Obstacles(circles=((1.0, 2.0, 0.5), (-3.0, 4.0, 1.5)),
                           polygons=(((0.0, 0.0), (1.0, 0.0), (0.0, 1.0)),),
                           margin=0.4, gamma=0.6),
    "faults": Faults(lost=1, lost_window=(50.0, 90.0), degraded=2, thrust_scale=0.5,
                     yaw_limit=0.1, dropout=(20.0, 30.0), dropout_mode="coast", seed=4),
    "sensing": Sensing(kind="bearing", period=0.2, process_noise=0.02, seed=3, range=30.0,
                       fov=1.0, bearing_noise=0.01, pose_noise=0.5, heading_noise=0.02,
                       cue_noise=5.0),
}  # fmt: skip
#: The lost hunter at a given time (the other branch of Faults).
TIMED = Faults(lost=0, lost_time=80.0)
#: Which built-in each sea family runs, by option field.
SEA_FAMILIES = {"waves": "waves", "wind": "wind", "obstacles": "obstacles",
                "faults": "faults", "sensing": "bearing-only"}  # fmt: skip

OTTER = Choice("vessel", "otter")


def _otter_factors() -> dict[str, float]:
    """Each class's factor on the Otter, from its own numbers (Fossen's otter.py)."""
    ll, lu = 2.0 / 1.255, 3.0864 / 1.0  # L and top speed over the paper hull's
    own = bm.hull_scale(OTTER)
    return {"length": ll, "speed": lu, "rate": lu / ll, "period": ll / lu,
            "moment": own.tau3_max / 0.3}  # fmt: skip


def _numbers(value) -> list:
    """The numbers of a field: itself, or those of its nested tuples (bool and str kept)."""
    if isinstance(value, tuple | list):
        return [x for v in value for x in _numbers(v)]
    return [value]


def test_the_scale_table_names_every_field_of_every_sea_option_once():
    assert set(bm.OPTION_SCALES) == set(SEA_FAMILIES)
    for name, table in bm.OPTION_SCALES.items():
        params = type(FULL[name])
        assert set(table) == {f.name for f in dataclasses.fields(params)}, name
        assert set(table.values()) <= set(bm.SCALE_RULES), name
    # ... and the sea families' built-ins carry these options
    for option, family in SEA_FAMILIES.items():
        assert isinstance(getattr(BUILTINS[bm.FAMILIES[family].builtin], option),
                          type(FULL[option]))  # fmt: skip


@pytest.mark.parametrize("option", list(FULL))
def test_on_the_paper_hull_every_option_value_is_the_built_ins_to_the_bit(option):
    assert bm.scale_factors(Choice("vessel", "paper")) == (1.0, 1.0)
    moment = bm.hull_scale(Choice("vessel", "paper")).tau3_max / bm.PAPER_SCALE.tau3_max
    assert moment == 1.0
    for params in (FULL[option], TIMED) if option == "faults" else (FULL[option],):
        assert bm.scale_option(option, params, 1.0, 1.0, 1.0) == params
    family = SEA_FAMILIES[option]
    built = getattr(BUILTINS[bm.FAMILIES[family].builtin], option)
    assert getattr(bm.family_scenario(family, "paper", "paper"), option) == built


@pytest.mark.parametrize("option", list(FULL))
def test_on_the_otter_each_option_field_follows_its_rule(option):
    factors = _otter_factors()
    ll, lu = bm.scale_factors(OTTER)
    moment = factors["moment"]
    cases = [FULL[option]] + ([TIMED] if option == "faults" else [])
    family = SEA_FAMILIES[option]
    cases.append(getattr(BUILTINS[bm.FAMILIES[family].builtin], option))
    scaled = [bm.scale_option(option, p, ll, lu, moment) for p in cases[:-1]]
    scaled.append(getattr(bm.family_scenario(family, "paper", OTTER), option))
    for params, got in zip(cases, scaled, strict=True):
        for field, rule in bm.OPTION_SCALES[option].items():
            old, new = getattr(params, field), getattr(got, field)
            if rule not in factors or old is None:  # kept: to the bit
                assert new == old, (option, field)
                continue
            want = [x * factors[rule] for x in _numbers(old)]
            assert _numbers(new) == pytest.approx(want, rel=1e-12), (option, field)
            assert factors[rule] != 1.0 and _numbers(new) != _numbers(old), (option, field)


def test_the_sea_quantities_on_the_otter_by_hand():
    ll, lu = 2.0 / 1.255, 3.0864
    waves = bm.family_scenario("waves", "paper", OTTER).waves
    assert (waves.hs, waves.tp) == pytest.approx((0.03 * ll, 1.0 * ll / lu))
    assert waves.direction == math.pi / 2
    wind = bm.family_scenario("wind", "paper", OTTER).wind
    assert wind.speed == pytest.approx(3.0 * lu) and wind.direction == math.pi / 2
    obstacles = bm.family_scenario("obstacles", "paper", OTTER).obstacles
    assert obstacles.circles[0] == pytest.approx(tuple(c * ll for c in (16.9, 13.2, 1.5)))
    assert obstacles.margin == pytest.approx(0.5 * ll)
    sensing = bm.family_scenario("bearing-only", "paper", OTTER).sensing
    assert (sensing.range, sensing.pose_noise) == pytest.approx((30.0 * ll, 0.5 * ll))
    assert sensing.bearing_noise == math.radians(1.0) and sensing.period == 0.1
    faults = bm.family_scenario("faults", "paper", OTTER).faults
    assert faults.lost_time == 80.0  # a time of the run: kept


def test_a_scale_class_not_in_the_rules_is_refused():
    with pytest.raises(ConfigError, match="scale class 'volume'"):
        bm.scale_factor("volume", 2.0, 3.0)


def test_the_sea_families_are_not_in_the_default_leaderboard_but_sea_names_them():
    sea = ("waves", "wind", "obstacles", "faults", "bearing-only")
    assert bm.default_spec().families == bm.DEFAULT_FAMILIES
    assert bm.DEFAULT_FAMILIES == ("constant", "sinusoidal", "evasive", "current", "noisy",
                                   "limits", "hunters-8")  # fmt: skip
    assert bm.spec_from_args(None, None, None, 2, 0).families == bm.DEFAULT_FAMILIES
    assert bm.spec_from_args(None, None, ["sea"], 2, 0).families == sea
    assert bm.spec_from_args(None, None, ["constant", "sea"], 2, 0).families == ("constant", *sea)
    assert set(sea) <= set(bm.FAMILIES)
    sub = next(a for a in build_parser()._actions if getattr(a, "choices", None))
    help_text = " ".join(sub.choices["benchmark"].format_help().split())
    assert "sea" in help_text and "bearing-only" in help_text


def _frame(**columns) -> pd.DataFrame:
    n = len(next(iter(columns.values())))
    base = {"status": ["ok"] * n, "min_separation_m": [2.0] * n,
            "max_final_distance_error_m": [0.01] * n, "max_final_bearing_error_rad": [0.01] * n,
            "control_effort": [1.0] * n, "saturated_fraction": [None] * n}  # fmt: skip
    return pd.DataFrame({**base, **columns})


def test_the_obstacles_family_succeeds_only_settled_and_without_contact():
    frame = bm.with_success(_frame(
        settled=[True, True, False], settling_time_s=[30.0, 40.0, None],
        obstacle_contacts=[0, 1, 0], obstacle_clearance_m=[0.4, -0.1, 0.6],
    ))  # fmt: skip
    assert frame["settled_clear"].tolist() == [True, False, False]
    row = bm.cell_row(frame, "obstacles", "paper", "paper", 1.0, 0)
    assert (row["successes"], row["settling_median_s"]) == (1, None)  # 1 of 3: median never
    assert row["obstacle_clearance_m"] == -0.1 and row["obstacle_contact_runs"] == 1
    # the same runs judged as a plain settling family count the contact as a success
    assert bm.cell_row(frame, "constant", "paper", "paper", 1.0, 0)["successes"] == 2


def test_the_faults_family_succeeds_by_re_forming_timed_from_the_loss():
    frame = _frame(settled=[True, True, False], settling_time_s=[103.0, 110.0, None],
                   reformed=[True, True, False], reform_time_s=[23.0, 30.0, None])  # fmt: skip
    row = bm.cell_row(frame, "faults", "paper", "paper", 1.0, 0)
    assert row["successes"] == 2
    assert row["settling_median_s"] == 30.0  # of 23, 30, never: the re-formation time
    # a cell whose runs all diverged has no reformed column: no success, no error
    failed = _frame(settled=[False], settling_time_s=[None]).assign(status=["diverged"])
    assert bm.cell_row(failed, "faults", "paper", "paper", 1.0, 0)["successes"] == 0


def test_the_bearing_only_family_judges_by_a_band_of_its_own_pose_noise():
    paper = bm.family_scenario("bearing-only", "paper", "paper")
    sigma = BUILTINS["bearing-only"].sensing.pose_noise
    assert sigma == 0.5 and BUILTINS["bearing-only"].sensing.noise == 0.0
    assert paper.settling.distance == pytest.approx(1.5 * sigma) == pytest.approx(0.75)
    assert paper.settling.bearing == pytest.approx(0.75 / 3.0)
    otter = bm.family_scenario("bearing-only", "paper", OTTER)
    ll = 2.0 / 1.255
    assert otter.settling.distance == pytest.approx(0.75 * ll)  # σ_p × λ_L
    assert otter.settling.bearing == pytest.approx(0.75 / 3.0)  # band and ring both × λ_L
    # the noisy family keeps the invader's fixes' σ
    assert bm.family_scenario("noisy", "paper", "paper").settling.distance == pytest.approx(0.3)


def test_the_leaderboard_shows_the_option_metrics_of_a_family():
    obstacles = bm.with_success(_frame(
        settled=[True, True], settling_time_s=[30.0, 40.0], obstacle_contacts=[0, 0],
        obstacle_clearance_m=[0.4, 0.45], score_in_band_fraction=[1.0, 1.0],
    ))  # fmt: skip
    bearing = _frame(
        settled=[False, True],
        settling_time_s=[None, 50.0],
        estimate_error_rms_m=[0.3, 0.5],
        estimate_error_final_m=[0.2, 0.4],
    )
    rows = [bm.cell_row(obstacles, "obstacles", "paper", "paper", 1.0, 0),
            bm.cell_row(bearing, "bearing-only", "paper", "paper", 1.0, 0)]  # fmt: skip
    board = bm.Leaderboard(cells=pd.DataFrame(rows, columns=list(bm.COLUMNS)),
                           comparisons=pd.DataFrame(columns=list(bm.COMPARISON_COLUMNS)),
                           reference="paper", collision_m=1.0)  # fmt: skip
    text = bm.leaderboard_markdown(board)
    part = text.split("## bearing-only")
    assert "least clearance [m] | runs with contact |" in part[0]
    assert "| 0.400 | 0 |" in part[0] and "estimate error" not in part[0]
    assert "estimate error RMS [m] | final estimate error [m] |" in part[1]
    assert "| 0.4 | 0.3 |" in part[1] and "least clearance" not in part[1]
    assert np.isnan(float(rows[1]["obstacle_clearance_m"] or np.nan))
