"""``usvhunt speed`` (alias ``bench``): its figures, and the engine against the plain-Python loop.

No timing is asserted here; speed is measured by ``benchmarks/`` and docs/performance.md.
"""

from __future__ import annotations

import json
import sys

import numpy as np
import pytest

from usvhunt.cli import main
from usvhunt.cli.speed import bench, bench_arrays, load_baseline
from usvhunt.engine import KernelConfig
from usvhunt.errors import ConfigError
from usvhunt.simulation import run_batch

from ._user_law import BOOSTED_LAW

KEYS = {"vehicle_steps_per_s", "batch", "steps", "threads", "compile_s",
        "baseline_vehicle_steps_per_s"}  # fmt: skip


@pytest.mark.parametrize(("parallel", "lanes"), [(False, False), (True, False), (False, True)])
def test_engine_equals_the_plain_python_loop(parallel, lanes):
    baseline = load_baseline()
    assert baseline is not None
    arrays = bench_arrays(9 if lanes else 3, np.random.default_rng(1))
    steps = 400
    out = run_batch(KernelConfig(), arrays, dt=0.01, n_steps=steps, record_every=None,
                    parallel=parallel, threads=2 if parallel else None, lanes=lanes)  # fmt: skip
    inputs = baseline.paper_constant_inputs()
    # With lanes, the first, a middle and the last scenario of the block (test_lanes.py
    # checks every lane against the per-scenario kernel to the bit; the Python loop is slow).
    for b in range(0, arrays.batch, 4 if lanes else 1):
        inputs["hunters"] = arrays.hunters[b].tolist()
        ref = np.array(baseline.run_scenario(n_steps=steps, **inputs))
        np.testing.assert_allclose(out.final.hunters[b], ref, rtol=0, atol=1e-9)
        assert np.abs(ref[:, :2] - arrays.hunters[b, :, :2]).max() > 0.1  # it moved


def test_bench_reports_the_documented_figures():
    result = bench(batch=2, steps=20, threads=1, baseline_steps=5, min_time=0.0)
    assert KEYS <= set(result)
    assert (result["batch"], result["steps"], result["threads"]) == (2, 20, 1)
    assert result["vehicle_steps_per_s"] == pytest.approx(2 * 3 * 20 / result["wall_s"])
    assert result["vehicle_steps_per_s"] > 0 and result["baseline_vehicle_steps_per_s"] > 0
    assert result["compile_s"] >= 0 and result["peak_rss_mb"] > 0


def test_bench_arrays_are_seeded_copies_of_paper_constant():
    a = bench_arrays(4, np.random.default_rng(3))
    b = bench_arrays(4, np.random.default_rng(3))
    assert a.hunters.shape == (4, 3, 8)
    assert np.array_equal(a.hunters, b.hunters)
    assert not np.array_equal(a.hunters[0], a.hunters[1])
    assert np.array_equal(a.gains[0], a.gains[3])


@pytest.mark.parametrize(("kw", "field"), [({"batch": 0}, "batch"), ({"steps": 0}, "steps"),
                                           ({"threads": 0}, "threads")])  # fmt: skip
def test_bench_refuses_bad_sizes(kw, field):
    with pytest.raises(ConfigError, match=field):
        bench(**{"batch": 1, "steps": 1, **kw})


def test_cli_bench_json(capsys):
    assert main(["speed", "--batch", "2", "--steps", "10", "--threads", "1", "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert KEYS <= set(result)
    assert main(["speed", "--batch", "1", "--steps", "10", "--threads", "1"]) == 0
    assert "vehicle-steps/s" in capsys.readouterr().out


def test_cli_bench_is_the_former_name_of_speed(capsys):
    argv = ["--batch", "2", "--steps", "10", "--threads", "1", "--json"]
    assert main(["speed", *argv]) == 0
    speed = capsys.readouterr()
    assert main(["bench", *argv]) == 0
    bench = capsys.readouterr()
    assert speed.err == "" and bench.err.splitlines() == [
        "usvhunt: 'bench' is now 'usvhunt speed' (the old name still works)"
    ]
    assert set(json.loads(bench.out)) == set(json.loads(speed.out))


def test_cli_bench_env_measures_the_batched_env_beside_the_kernel(capsys):
    argv = ["speed", "--env", "--batch", "4", "--steps", "3", "--substeps", "5", "--threads", "1"]
    assert main([*argv, "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert (result["batch"], result["substeps"], result["threads"]) == (4, 5, 1)
    for key in ("env_steps_per_s", "agent_steps_per_s", "kernel_vehicle_steps_per_s"):
        assert result[key] > 0
    assert result["agent_steps_per_s"] == result["env_steps_per_s"] * result["hunters"]


def test_cli_bench_says_when_it_compiles_and_not_when_cached(capsys, monkeypatch):
    import numba

    import usvhunt.cli
    import usvhunt.cli.speed

    args = ["speed", "--batch", "2", "--steps", "10", "--threads", "1"]
    assert main(args) == 0  # the kernel is compiled or loaded from the cache now
    capsys.readouterr()
    monkeypatch.setattr(usvhunt.cli._CompileNotice, "shown", False)
    assert main(args) == 0  # loaded: nothing compiled, nothing said
    assert capsys.readouterr().err == ""
    real = usvhunt.cli.speed.bench

    def compiling_bench(**kw):
        numba.njit(lambda x: x + 1)(1)  # a new function: compiled, never from the cache
        return real(**kw)

    monkeypatch.setattr(usvhunt.cli.speed, "bench", compiling_bench)
    assert main(args) == 0
    err = capsys.readouterr().err
    assert err.splitlines() == [
        f"usvhunt: compiling kernels (first run, {usvhunt.cli.COMPILE_ESTIMATE['speed']}; "
        "cached afterwards)..."
    ]
    assert main(args) == 0  # once per process
    assert capsys.readouterr().err == ""


def test_bench_refuses_a_size_beyond_memory_or_time():
    with pytest.raises(ConfigError, match="GiB"):
        bench(batch=10**9, steps=1)
    with pytest.raises(ConfigError, match="too long"):
        bench(batch=1000, steps=10**11)


def test_bench_env_refuses_a_batch_beyond_memory_or_time_up_front(capsys):
    assert main(["speed", "--env", "--batch", "100000000"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("usvhunt: error: batch: 100000000 sub-env")
    assert "GiB" in err[0] and "of memory available" in err[0]
    argv = ["speed", "--env", "--batch", "1000", "--steps", "10000000", "--threads", "1"]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--steps 10000000" in err[0] and "too long" in err[0]


def test_bench_measures_the_kernel_of_a_named_scenario():
    from usvhunt.scenario import get_scenario
    from usvhunt.simulation import scenario_arrays

    saturated = get_scenario("saturated")
    result = bench(batch=2, steps=20, threads=1, baseline_steps=5, min_time=0.0,
                   scenario="saturated")  # fmt: skip
    assert result["scenario"] == "saturated"
    assert result["kernel_key"] == saturated.kernel_config().key
    assert "saturate" in result["kernel_key"] and result["kernel_key"] != KernelConfig().key
    assert (result["hunters"], result["dt"]) == (saturated.n_hunters, saturated.dt)
    assert result["vehicle_steps_per_s"] == pytest.approx(2 * 3 * 20 / result["wall_s"])
    # the batch is the scenario's inputs, tiled, with the bench's random starts
    arrays = bench_arrays(2, np.random.default_rng(3), "saturated")
    one = scenario_arrays(saturated)
    assert np.array_equal(arrays.env, np.repeat(one.env, 2, axis=0))
    assert not np.array_equal(one.env, scenario_arrays(get_scenario("paper-constant")).env)
    assert np.array_equal(arrays.hunters, bench_arrays(2, np.random.default_rng(3)).hunters)
    # the default is the paper-constant closed loop
    default = bench(batch=1, steps=5, threads=1, baseline_steps=5, min_time=0.0)
    assert (default["scenario"], default["kernel_key"]) == ("paper-constant", KernelConfig().key)


def test_bench_runs_more_steps_than_the_scenario_has():
    """The inputs that follow time (here the sensing noise) are built long enough."""
    from dataclasses import replace

    from usvhunt.scenario import get_scenario

    short = replace(get_scenario("noisy-sensing"), t_final=0.2)  # 20 steps
    result = bench(batch=1, steps=100, threads=1, baseline_steps=5, min_time=0.0,
                   scenario=short)  # fmt: skip
    assert result["steps"] == 100 and result["vehicle_steps_per_s"] > 0
    assert "kalman" in result["kernel_key"]


def test_cli_bench_names_the_scenario(capsys, tmp_path):
    args = ["speed", "--batch", "2", "--steps", "10", "--threads", "1", "--json"]
    assert main([*args, "--scenario", "saturated"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["scenario"] == "saturated" and "saturate" in result["kernel_key"]
    assert main([*args[:-1], "--scenario", "saturated"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("saturated closed loop") and result["kernel_key"] in out
    assert main([*args, "--scenario", "no-such-scenario"]) == 2
    assert "unknown scenario 'no-such-scenario'" in capsys.readouterr().err


USER_LAW = BOOSTED_LAW


@pytest.mark.slow
def test_cli_bench_measures_a_user_law_from_a_scenario_file(capsys, tmp_path, monkeypatch):
    (tmp_path / "bench_law_mod.py").write_text(USER_LAW, encoding="utf-8")
    text = (
        'name = "boosted"\ngains = "tuned"\n[[hunters]]\nx = 1.0\ny = 7.0\n'
        '[[hunters]]\nx = 5.0\ny = 1.0\n[law]\nkind = "bench_law_mod:law"\nboost = 2.0\n'
    )
    (tmp_path / "boosted.toml").write_text(text, encoding="utf-8")
    monkeypatch.chdir(tmp_path)  # the module is found in the working directory
    monkeypatch.syspath_prepend(str(tmp_path))  # (and sys.path is restored afterwards)
    args = ["speed", "--scenario", "boosted.toml", "--batch", "2", "--steps", "10"]
    try:
        assert main([*args, "--threads", "1", "--json"]) == 0
    finally:
        sys.modules.pop("bench_law_mod", None)
    result = json.loads(capsys.readouterr().out)
    assert result["scenario"] == "boosted" and result["hunters"] == 2
    assert "user-bench_law_mod:law" in result["kernel_key"]
    assert result["vehicle_steps_per_s"] > 0
