"""User parts: a hunting law, a vessel and an invader motion written in a module outside the
package, used from files and from Python, through `run`, a 2-worker Dask sweep and the
PettingZoo environment; their errors are named."""

from __future__ import annotations

import json
import math
import textwrap
from dataclasses import replace

import numpy as np
import pytest

import usvhunt
from usvhunt.cli import main
from usvhunt.errors import ConfigError, SimulationDiverged
from usvhunt.parts import Choice, resolve

from ._user_law import BOOSTED_LAW, scenario_toml
from ._user_law import user_module as written_module

MODULE = BOOSTED_LAW + textwrap.dedent(
    """
    import math
    from dataclasses import dataclass

    from usvhunt.parts import HuntingLaw, InvaderMotion, VesselModel
    from usvhunt.hulls.paper import VesselParams


    @dataclass(frozen=True)
    class Hull:
        m11: float = 1.956
        m22: float = 2.405
        m33: float = 0.043
        d11: float = 2.436
        d22: float = 12.992
        d33: float = 0.0564
        quadratic: float = 0.0


    def hull_kinetics(u, v, r, tau1, tau3, p):
        du = (tau1 + p[1] * v * r - p[3] * u - p[6] * abs(u) * u) / p[0]
        dv = (-p[0] * u * r - p[4] * v) / p[1]
        dr = (tau3 - (p[1] - p[0]) * u * v - p[5] * r) / p[2]
        return du, dv, dr


    def hull_nominal(h):
        return VesselParams(m11=h.m11, m22=h.m22, m33=h.m33, d11=h.d11, d22=h.d22, d33=h.d33)


    vessel = VesselModel("hull", params=Hull, kinetics=hull_kinetics, nominal=hull_nominal)


    @dataclass(frozen=True)
    class Circle:
        radius: float = 5.0
        speed: float = 0.2


    def circle_rates(t, p, others, q, nominal, dp, out):
        w = q[2] / q[1]
        s, c = math.sin(w * t), math.cos(w * t)
        for k in range(dp.shape[0]):
            dp[k] = 0.0
        dp[0], dp[1] = -q[2] * s, q[2] * c
        out[0], out[1], out[2], out[3] = -q[2] * s, q[2] * c, -q[2] * w * c, -q[2] * w * s
        out[4], out[5], out[6] = math.nan, out[0], out[1]


    circle = InvaderMotion("circle", params=Circle, rates=circle_rates, min_params=3)


    def no_compile(t, i, x, y, vx, vy, target, l_d, alpha_d, alpha_rate, others, p):
        return [object()], 0.0, 0.0, 0.0


    broken = HuntingLaw("broken", params=Gain, velocity=no_compile)


    def nan_after_one_second(t, i, x, y, vx, vy, target, l_d, alpha_d, alpha_rate, others, p):
        bad = math.nan if t > 1.0 else 0.0
        return bad, bad, 0.0, 0.0


    nan_law = HuntingLaw("nan", params=Gain, velocity=nan_after_one_second)


    def reads_too_far(t, i, x, y, vx, vy, target, l_d, alpha_d, alpha_rate, others, p):
        return p[5], 0.0, 0.0, 0.0


    too_far = HuntingLaw("too_far", params=Gain, velocity=reads_too_far)
    """
)

SCENARIO = scenario_toml(
    "mine",
    30.0,
    tables=(
        '[law]\nkind = "user_parts_mod:law"\nboost = 2.0\n\n'
        '[vessel]\nkind = "user_parts_mod:vessel"\nquadratic = 0.5\n\n'
        '[invader.velocity]\nkind = "user_parts_mod:circle"\nradius = 4.0\n'
    ),
)


@pytest.fixture(scope="module")
def user_module(tmp_path_factory):
    """The user module, written outside the package and imported once for this file (a
    module imported anew holds new part objects, whose kernels compile anew)."""
    where = tmp_path_factory.mktemp("user")
    with written_module(where, "user_parts_mod", MODULE):
        yield where


@pytest.fixture
def user_dir(user_module, tmp_path, monkeypatch):
    """A scenario file naming the user parts, in the working directory."""
    (tmp_path / "mine.toml").write_text(SCENARIO, encoding="utf-8")
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("PYTHONPATH", str(user_module))  # for Dask worker processes
    return tmp_path


def test_user_parts_and_closures_composed_with_them_are_cached_under_their_digest(user_dir):
    # A user part is cached in a directory of its own source digest, and the closures
    # composed with it (the hunter, its kernel) key on that digest: an edit of the user's
    # module gives new keys (tests/test_user_identity.py edits one between processes).
    from usvhunt._jit import _PartCache
    from usvhunt.engine.compose import make_drive, make_hunter, make_invader
    from usvhunt.parts import source_digest_of

    config = usvhunt.load_scenario("mine.toml").kernel_config().covering
    builtin = replace(config, law="paper", vessel="paper", invader="harmonic")
    for make in (make_hunter, make_drive, make_invader):
        assert isinstance(make(builtin).disk_cache(), _PartCache), make.__name__
        assert isinstance(make(config).disk_cache(), _PartCache), make.__name__
    velocity = config.law.compiled_velocity
    cache = velocity.disk_cache()
    assert isinstance(cache, _PartCache)
    assert "usvhunt-user-user_parts_mod-" in cache.cache_path
    digest = source_digest_of(config.law)
    assert config.law.key.endswith(digest[:12]) and digest[:12] in config.key


def test_a_file_names_user_parts_and_validates_their_parameters(user_dir):
    sc = usvhunt.load_scenario("mine.toml")
    assert sc.law.params.boost == 2.0 and sc.law.params.k == 0.1
    assert sc.vessel.params.quadratic == 0.5
    assert sc.invader.model == "user_parts_mod:circle"
    config = sc.kernel_config()
    assert not config.builtin and "user-user_parts_mod:law" in config.key
    # the file written back names the parts and loads to an equal scenario
    text = usvhunt.scenario.scenario_to_toml(sc)
    assert 'kind = "user_parts_mod:law"' in text and "quadratic = 0.5" in text
    (user_dir / "again.toml").write_text(text, encoding="utf-8")
    assert usvhunt.load_scenario("again.toml") == sc
    bad = SCENARIO.replace("boost = 2.0", "bost = 2.0")
    (user_dir / "bad.toml").write_text(bad, encoding="utf-8")
    with pytest.raises(ConfigError, match=r"law\.bost: unknown key"):
        usvhunt.load_scenario("bad.toml")
    (user_dir / "bad.toml").write_text(bad.replace("bost = 2.0", 'boost = "2"'), "utf-8")
    with pytest.raises(ConfigError, match=r"law\.boost: Input should be a valid number"):
        usvhunt.load_scenario("bad.toml")
    for kind, match in (
        ("nowhere_mod:law", r"law\.kind: cannot import 'nowhere_mod'"),
        ("user_parts_mod:nothing", r"has no attribute 'nothing'"),
        ("user_parts_mod:Gain", r"is a type, not a usvhunt\.parts\.HuntingLaw"),
        ("papr", r"unknown law 'papr' \(did you mean 'paper'\?\)"),
    ):
        (user_dir / "bad.toml").write_text(bad.replace("user_parts_mod:law", kind), "utf-8")
        with pytest.raises(ConfigError, match=match):
            usvhunt.load_scenario("bad.toml")


@pytest.mark.slow
def test_a_user_law_equal_to_the_papers_gives_the_papers_run_to_the_bit(user_dir):
    """boost = 1 makes the user law the paper's; the user hull with no quadratic drag is
    the paper's: the run must be the built-in one, bit for bit (the engine special-cases
    nothing)."""
    mod = __import__("user_parts_mod")
    paper = usvhunt.get_scenario("paper-constant").with_gains("tuned")
    paper = replace(paper, t_final=20.0)
    mine = replace(
        paper,
        law=Choice("law", mod.law, mod.Gain(k=paper.gains.k, boost=1.0)),
        vessel=Choice("vessel", "user_parts_mod:vessel", mod.Hull()),
    )
    a, b = usvhunt.simulate(paper), usvhunt.simulate(mine)
    for name in ("hunters", "invader", "signals"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    boosted = usvhunt.simulate(replace(mine, law=Choice("law", mod.law, mod.Gain(boost=3.0))))
    assert not np.array_equal(boosted.hunters, a.hunters)  # the parameter is used


@pytest.mark.slow
def test_run_sweep_and_pettingzoo_env_take_user_parts(user_dir):
    assert main(["run", "mine.toml", "--out", "results/mine", "--no-figures"]) == 0
    metrics = json.loads((user_dir / "results/mine/metrics.json").read_text())
    assert metrics["scenario"] == "mine" and len(metrics["final_distance_error_m"]) == 3

    from usvhunt.envs import HuntingParallelEnv, PaperController

    env = HuntingParallelEnv(usvhunt.load_scenario("mine.toml"))
    policy = PaperController.from_env(env)
    obs, _ = env.reset(seed=0)
    steps = 0
    while env.agents and steps < 20:
        obs, rewards, *_ = env.step(policy(obs))
        steps += 1
    assert steps == 20 and all(math.isfinite(r) for r in rewards.values())


@pytest.mark.slow
def test_a_two_worker_dask_sweep_runs_user_parts(user_dir):
    from usvhunt import sweep

    spec = sweep.spec_from_dict(
        {"base": "mine.toml", "runs": 4, "seed": 1, "overrides": {"t_final": 5.0},
         "parameters": {"law.boost": {"dist": "grid", "values": [1.0, 2.0]}}}
    )  # fmt: skip
    done = sweep.run_sweep(
        spec, sweep.base_scenario_data("mine.toml"), "results/sweep", workers=2, figures=False
    )
    runs = done.table
    assert len(runs) == 8 and (runs.status == "ok").all()
    assert sorted(runs["param.law.boost"].unique()) == [1.0, 2.0]


def test_a_part_numba_cannot_compile_is_named_with_numbas_reason(user_dir):
    sc = replace(usvhunt.get_scenario("paper-constant"), law=Choice("law", "user_parts_mod:broken"))
    with pytest.raises(ConfigError, match=r"law 'broken': user_parts_mod\.no_compile") as err:
        sc.kernel_config()
    assert "does not compile" in str(err.value) or "must return" in str(err.value)


@pytest.mark.slow
def test_nan_from_a_user_part_is_caught_and_names_it(user_dir):
    sc = replace(
        usvhunt.get_scenario("paper-constant"), t_final=3.0,
        law=Choice("law", "user_parts_mod:nan_law"),
    )  # fmt: skip
    with pytest.raises(SimulationDiverged, match=r"user parts \(law user_parts_mod:nan_law\)"):
        usvhunt.simulate(sc)


@pytest.mark.slow
def test_an_index_beyond_the_parameter_row_is_an_error_not_a_stray_read(user_dir):
    sc = replace(
        usvhunt.get_scenario("paper-constant"), t_final=1.0,
        law=Choice("law", "user_parts_mod:too_far"),
    )  # fmt: skip
    with pytest.raises(
        ConfigError, match=r"indexed beyond an array \(law user_parts_mod:too_far\)"
    ):
        usvhunt.simulate(sc)


def test_resolve_returns_one_object_per_name(user_dir):
    assert resolve("law", "user_parts_mod:law") is resolve("law", "user_parts_mod:law")
    assert resolve("law", "paper") is usvhunt.laws.paper.PAPER_LAW
    with pytest.raises(ConfigError, match="unknown part kind"):
        resolve("hull", "paper")
