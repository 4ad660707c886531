"""No part of a user's can silently corrupt a run or crash the kernels.

- Every scratch array handed to a user's invader is filled with NaN before each call: an
  entry it never writes is named before the run (``rates left dp[3] (u) unwritten``), one
  it leaves unwritten later stops the run, identically whatever the chunking.
- An exception raised by a user's compiled code ends in the same ConfigError on every
  kernel layout (serial, lanes, on all cores, the vector env), and in one line of the CLI.
- A user law's non-finite ``errors`` stop the run naming the law, hunter and time, before
  any file is written.
- Complex returns are refused when the part is compiled; ``1 // 0`` raises.
"""

from __future__ import annotations

import textwrap
from dataclasses import replace

import numpy as np
import pyarrow.parquet as pq
import pytest

import usvhunt
from usvhunt import sweep
from usvhunt.cli import main
from usvhunt.errors import ConfigError
from usvhunt.parts import Choice
from usvhunt.simulation import run_batch, scenario_arrays, stack_arrays

from ._user_law import scenario_toml
from ._user_law import user_module as written_module

MODULE = textwrap.dedent(
    """
    import math
    from dataclasses import dataclass

    from usvhunt.laws.slots import slot_errors
    from usvhunt.parts import HuntingLaw, InvaderMotion, VesselModel
    from usvhunt.hulls.paper import VesselParams


    @dataclass(frozen=True)
    class Drift:
        vx: float = 0.1


    def drift_rates(t, p, others, q, nominal, dp, out):
        # "A prescribed motion uses x, y only": dp[3] (u) is never written.
        dp[0], dp[1], dp[2] = q[1], 0.0, 0.0
        for k in range(4, 8):
            dp[k] = 0.0
        out[0], out[1], out[2], out[3] = q[1], 0.0, 0.0, 0.0
        out[4], out[5], out[6] = math.nan, q[1], 0.0


    drift = InvaderMotion("drift", params=Drift, rates=drift_rates, min_params=2)


    def late_rates(t, p, others, q, nominal, dp, out):
        # Every entry at first; dp[3] (u) no longer from t = 0.5 s.
        dp[0], dp[1], dp[2] = q[1], 0.0, 0.0
        if t < 0.5:
            dp[3] = 0.0
        for k in range(4, 8):
            dp[k] = 0.0
        out[0], out[1], out[2], out[3] = q[1], 0.0, 0.0, 0.0
        out[4], out[5], out[6] = math.nan, q[1], 0.0


    late = InvaderMotion("late", params=Drift, rates=late_rates, min_params=2)


    @dataclass(frozen=True)
    class Gain:
        k: float = 0.1


    def raises_late(t, i, x, y, vx, vy, target, l_d, alpha_d, alpha_rate, others, p):
        if t > 0.3:
            raise ValueError("my law gave up")
        return 0.1, 0.0, 0.0, 0.0


    raising = HuntingLaw("raising", params=Gain, velocity=raises_late)


    def divides_late(t, i, x, y, vx, vy, target, l_d, alpha_d, alpha_rate, others, p):
        late = 1 if t > 0.3 else 0
        return 0.1 * (1 // (1 - late)), 0.0, 0.0, 0.0


    dividing = HuntingLaw("dividing", params=Gain, velocity=divides_late)


    def complex_velocity(t, i, x, y, vx, vy, target, l_d, alpha_d, alpha_rate, others, p):
        return 1j * x, 0.0, 0.0, 0.0


    complexed = HuntingLaw("complexed", params=Gain, velocity=complex_velocity)


    def steady(t, i, x, y, vx, vy, target, l_d, alpha_d, alpha_rate, others, p):
        return 0.1, 0.0, 0.0, 0.0


    def nan_once_moving(i, x, y, px, py, l_d, alpha_d, others, p):
        # Finite at t = 0 (the integrator state z_u is 0 there), NaN once they move.
        e_l, e_a = slot_errors(i, x, y, px, py, l_d, alpha_d, others, p)
        return e_l, (math.nan if others[6, 0] != 0.0 else e_a)


    nan_errors = HuntingLaw("nan_errors", params=Gain, velocity=steady, errors=nan_once_moving)


    @dataclass(frozen=True)
    class Hull:
        m11: float = 1.956
        d11: float = 2.436


    def hull_kinetics(u, v, r, tau1, tau3, p):
        return (tau1 - p[1] * u) / p[0], -v, tau3 - r


    def hull_nominal(h):
        return VesselParams(m11=h.m11, d11=h.d11)


    hull = VesselModel("hull", params=Hull, kinetics=hull_kinetics, nominal=hull_nominal)
    """
)

SCENARIO = scenario_toml("mine", 2.0, gains=None)

SPEC = """
base = "mine.toml"
runs = 12
seed = 3
[parameters."gains.k"]
dist = "uniform"
low = 0.05
high = 0.2
"""


@pytest.fixture(scope="module")
def module_dir(tmp_path_factory):
    where = tmp_path_factory.mktemp("safety")
    with written_module(where, "safety_mod", MODULE):
        yield where


@pytest.fixture
def folder(module_dir, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    return tmp_path


def scenario_file(folder, table: str) -> None:
    (folder / "mine.toml").write_text(SCENARIO + textwrap.dedent(table), encoding="utf-8")
    (folder / "spec.toml").write_text(SPEC, encoding="utf-8")


def base(**kw):
    return replace(usvhunt.get_scenario("paper-constant"), t_final=2.0, **kw)


def last_error(err: str) -> str:
    """The one error line (a compile notice may come before it)."""
    lines = [line for line in err.splitlines() if not line.startswith("usvhunt: compiling")]
    assert len(lines) == 1 and lines[0].startswith("usvhunt: error: "), err
    return lines[0]


# --- defined memory ---------------------------------------------------------------------


def test_an_invader_entry_never_written_is_named_whatever_the_chunk_size(folder, capsys):
    scenario_file(folder, '[invader.velocity]\nkind = "safety_mod:drift"\n')
    errors = []
    for chunk in ("1", "12"):
        args = ["--workers", "0", "--threads", "1", "--chunk-size", chunk, "--quiet"]
        code = main(["sweep", "spec.toml", "--out", f"s{chunk}", *args, "--no-figures"])
        assert code == 2
        errors.append(last_error(capsys.readouterr().err))
        assert not (folder / f"s{chunk}" / "runs.parquet").exists()
    assert errors[0] == errors[1]
    assert (
        "invader 'safety_mod:drift': rates left dp[3] (u) unwritten (NaN) at t = 0.00 s"
        in (errors[0])
    )
    assert main(["run", "mine.toml", "--out", "run", "--no-figures"]) == 2
    assert last_error(capsys.readouterr().err) == errors[0]
    assert not (folder / "run").exists()


def test_an_entry_left_unwritten_later_stops_every_run_alike_whatever_the_chunking(folder):
    # The kernels fill a user invader's buffers with NaN before each call: the entry it
    # stops writing at 0.5 s is NaN there, not what the buffer held (which depended on
    # the chunk size and on what ran before).
    scenario_file(folder, '[invader.velocity]\nkind = "safety_mod:late"\n')
    spec, data = sweep.load_spec(folder / "spec.toml")
    tables = []
    for chunk in (1, 12):
        done = sweep.run_sweep(spec, data, folder / f"s{chunk}", workers=0, threads=1,
                               chunk_size=chunk, figures=False)  # fmt: skip
        tables.append(pq.read_table(done.out / "runs.parquet").to_pandas())
    one, twelve = tables
    assert (one.status == "failed").all()
    assert one.failure.tolist() == twelve.failure.tolist()
    assert one.failure[0].startswith(
        "the invader diverged (non-finite or runaway state) at t = 0.50 s"
    )
    assert "user parts (invader safety_mod:late)" in one.failure[0]
    assert "leaves unwritten is NaN" in one.failure[0]


# --- exceptions in every layout ---------------------------------------------------------


@pytest.mark.parametrize(
    ("lanes", "parallel"), [(False, False), (False, True), (True, False), (True, True)]
)
def test_a_user_part_that_raises_is_one_error_on_every_kernel_layout(module_dir, lanes, parallel):
    sc = base(law=Choice("law", "safety_mod:raising"))
    arrays = stack_arrays([scenario_arrays(sc)] * 16)
    with pytest.raises(ConfigError) as err:
        run_batch(sc.kernel_config(), arrays, dt=sc.dt, n_steps=sc.n_steps, record_every=None,
                  parallel=parallel, threads=2, lanes=lanes)  # fmt: skip
    assert str(err.value) == (
        "a user part raised ValueError in the kernel (law safety_mod:raising): my law gave up"
    )


def test_a_user_part_that_raises_is_one_cli_line_and_writes_nothing(folder, capsys):
    scenario_file(folder, '[law]\nkind = "safety_mod:raising"\n')
    assert main(["run", "mine.toml", "--out", "run", "--no-figures"]) == 2
    line = last_error(capsys.readouterr().err)
    assert "raised ValueError in the kernel (law safety_mod:raising): my law gave up" in line
    assert not (folder / "run").exists()


def test_a_user_part_that_raises_in_a_threaded_vector_env_is_the_same_error(module_dir):
    from usvhunt.envs import HuntingVectorEnv

    # 16 sub-envs on two threads: the per-scenario parallel kernel (the parallel lane
    # kernel's raise is the (True, True) case above, at a fraction of a compile less).
    env = HuntingVectorEnv(16, base(law=Choice("law", "safety_mod:raising")), threads=2)
    env.reset(seed=0)
    action = np.zeros(env.action_space.shape, dtype=np.float32)
    with pytest.raises(ConfigError, match=r"raised ValueError in the kernel \(law safety_mod"):
        for _ in range(100):
            env.step(action)


def test_a_division_by_zero_in_a_user_part_raises_not_zero(module_dir):
    # Compiled with numpy's error model 1 // 0 would be 0 and the run would go on.
    sc = base(law=Choice("law", "safety_mod:dividing"))
    with pytest.raises(ConfigError, match=r"raised ZeroDivisionError in the kernel \(law safety"):
        usvhunt.simulate(sc)


def test_a_complex_return_is_refused_when_the_part_compiles(module_dir):
    sc = base(law=Choice("law", "safety_mod:complexed"))
    with pytest.raises(ConfigError, match=r"must return a tuple of 4 real numbers") as err:
        sc.kernel_config()
    assert "complex128" in str(err.value) and "\n" not in str(err.value)


# --- non-finite errors ------------------------------------------------------------------


def test_non_finite_law_errors_stop_the_run_naming_law_hunter_and_time(folder, capsys):
    sc = base(law=Choice("law", "safety_mod:nan_errors"))
    with pytest.raises(ConfigError) as err:
        usvhunt.simulate(sc)
    assert str(err.value).startswith(
        "law 'safety_mod:nan_errors': errors gave e_alpha = nan for hunter 0 of scenario 0 "
        f"at t = {sc.dt * sc.record_every:.2f} s"
    )
    scenario_file(folder, '[law]\nkind = "safety_mod:nan_errors"\n')
    assert main(["run", "mine.toml", "--out", "run", "--no-figures"]) == 2
    assert "errors gave e_alpha = nan for hunter 0" in last_error(capsys.readouterr().err)
    assert not (folder / "run").exists()  # no metrics.json with nulls
    code = main(["sweep", "spec.toml", "--out", "sw", "--workers", "0", "--threads", "1",
                 "--quiet", "--no-figures"])  # fmt: skip
    assert code == 2
    assert "errors gave e_alpha = nan" in last_error(capsys.readouterr().err)
    assert not (folder / "sw" / "runs.parquet").exists()


def test_non_finite_law_errors_in_a_vector_env_are_an_error_not_a_zero_reward(module_dir):
    from usvhunt.envs import HuntingVectorEnv

    env = HuntingVectorEnv(2, base(law=Choice("law", "safety_mod:nan_errors")))
    env.reset(seed=0)
    with pytest.raises(ConfigError, match=r"errors gave e_alpha = nan for hunter 0 of sub-env"):
        env.step(np.ones(env.action_space.shape, dtype=np.float32))  # surge: z_u moves


# --- messages ---------------------------------------------------------------------------


def test_a_non_finite_packed_row_and_a_refused_nominal_name_the_part_and_field(module_dir):
    mod = __import__("safety_mod")
    with pytest.raises(ConfigError) as err:
        usvhunt.simulate(base(vessel=Choice("vessel", "safety_mod:hull", mod.Hull(d11=np.nan))))
    assert "vessel 'safety_mod:hull': pack(" in str(err.value)
    assert "gave nan at p[1] (from field 'd11' = nan)" in str(err.value)
    sc = base(vessel=Choice("vessel", "safety_mod:hull", mod.Hull(m11=-1.0)))
    with pytest.raises(ConfigError) as err:
        sc.nominal_vessel  # noqa: B018
    assert str(err.value).startswith("vessel 'safety_mod:hull': nominal(Hull(m11=-1.0")
    assert "gave an invalid VesselParams: m11 must be > 0, got -1.0" in str(err.value)
