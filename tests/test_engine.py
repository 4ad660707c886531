import json
import math
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import usvhunt
from usvhunt.engine import KernelConfig, build_kernel
from usvhunt.options.disturbance import Disturbance, multisine_disturbance

PROBE = textwrap.dedent(
    """
    import json, pathlib, sys, usvhunt
    from usvhunt._jit import source_digest
    from usvhunt.cli import main
    from usvhunt.engine import build_kernel
    from usvhunt.engine.observe import observe
    from usvhunt.options.disturbance import multisine_disturbance
    out = {"digest": source_digest()}
    where = pathlib.Path(sys.argv[1])
    for name in sys.argv[2:]:
        # the command a user runs, in this process: its notice goes to this stderr
        args = ["run", name, "--gains", "tuned", "--no-figures", "--out", str(where / name)]
        assert main(args) == 0
        m = json.loads((where / name / "metrics.json").read_text())
        sc = usvhunt.get_scenario(name).with_gains("tuned")
        stats = build_kernel(sc.kernel_config()).run_serial.compiled.stats
        out[name] = {"hits": sum(stats.cache_hits.values()),
                     "misses": sum(stats.cache_misses.values()),
                     "settling": m["settling_time_s"],
                     "errors": m["final_distance_error_m"]}
    # Parts (not kernels): one every configuration calls, one only paper-disturbed's.
    for part in (observe, multisine_disturbance):
        out[part.py_func.__name__] = [sum(part.stats.cache_hits.values()),
                                      sum(part.stats.cache_misses.values())]
    print(json.dumps(out))
    """
)


@pytest.mark.slow
def test_disk_cache_serves_each_configuration_its_own_kernel(tmp_path):
    """Kernels compiled by separate processes load from the cache, each the right one, and
    ``usvhunt run`` says "compiling" exactly when it compiles (one line, once).

    The one test that pays cold compilations in subprocesses (an empty NUMBA_CACHE_DIR):
    three processes check the disk cache, the parts' cache and the compile notice at once.
    Closures over compiled parts would miss the cache in every new process (numba keys
    them on a random per-process id), and two variants of one closure compiled in different
    processes would share symbol names, so a process loading both ran the first for the
    second (numba/numba#10486). See usvhunt/_jit.py.
    """
    cache = tmp_path / "cache"
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache)}

    def run(out, *names):
        proc = subprocess.run(
            [sys.executable, "-c", PROBE, str(tmp_path / out), *names],
            env=env, capture_output=True, text=True,
        )  # fmt: skip
        assert proc.returncode == 0, proc.stderr
        # the last line: what the probe found (before it: what `usvhunt run` prints)
        return json.loads(proc.stdout.splitlines()[-1]), proc.stderr.splitlines()

    first, first_err = run("a", "paper-sinusoidal")
    second, second_err = run("b", "paper-disturbed")
    both, both_err = run("c", "paper-sinusoidal", "paper-disturbed")
    # The notice: once in each cold process and nothing else on stderr; none when warm.
    for err in (first_err, second_err):
        assert len(err) == 1 and err[0].startswith("usvhunt: compiling kernels (first run"), err
    assert both_err == []
    # An edit to the package between the processes rightly invalidates the cache.
    assert first["digest"] == second["digest"] == both["digest"], "package changed mid-test"
    assert first["paper-sinusoidal"]["misses"] == 1
    assert second["paper-disturbed"]["misses"] == 1
    for name, alone in (("paper-sinusoidal", first), ("paper-disturbed", second)):
        assert both[name]["hits"] == 1 and both[name]["misses"] == 0
        assert both[name]["settling"] == alone[name]["settling"]
        assert both[name]["errors"] == alone[name]["errors"]
    assert first["paper-sinusoidal"]["settling"] != second["paper-disturbed"]["settling"]
    assert any(cache.rglob("*.nbi"))
    # The parts are cached too: the second process compiled paper-disturbed's kernel from
    # the observers the first one cached, and only the disturbance part anew.
    assert first["observe"] == [0, 1] and first["multisine_disturbance"] == [0, 0]
    assert second["observe"] == [1, 0] and second["multisine_disturbance"] == [0, 1]
    assert both["observe"] == [0, 0]  # both kernels loaded whole: no part was needed
    parts = {p.name for p in cache.rglob("usvhunt-parts-*")}
    assert parts == {f"usvhunt-parts-{first['digest'][:20]}"}


def test_only_the_packages_own_parts_are_cached_and_under_the_source_digest():
    from usvhunt import _jit
    from usvhunt.engine.lanes import lane_row
    from usvhunt.engine.observe import observe

    assert isinstance(observe.disk_cache(), _jit._PartCache)
    assert observe.disk_cache().cache_path.endswith(f"usvhunt-parts-{_jit.source_digest()[:20]}")

    def outside(x):
        return x + 1.0

    # A user's function (here a test's) and generated code are not cached on disk.
    assert not isinstance(_jit.part(outside).disk_cache(), _jit._PartCache)
    assert not isinstance(lane_row(3).disk_cache(), _jit._PartCache)


def test_kernels_are_memoised_per_configuration():
    a = build_kernel(KernelConfig())
    assert build_kernel(KernelConfig()) is a
    assert build_kernel(KernelConfig(disturbance="multisine")) is not a
    assert KernelConfig().key != KernelConfig(control="forces").key


def test_still_water_shares_the_drift_kernel_and_keeps_its_own_features():
    # Item 7 of issue 10: "none" runs in the drift kernel with a zero current
    # (benchmarks/option_cost.py measured no cost); what it reports stays its own.
    still, drift = KernelConfig(), KernelConfig(current="drift")
    assert still.covering == drift and still.covering.key == drift.key
    assert build_kernel(still) is build_kernel(drift)
    assert "current" not in still.features and "current" in drift.features
    # Options measured to cost something keep their own kernels.
    assert KernelConfig(limits="none").covering.limits == "none"
    assert build_kernel(KernelConfig(current="compensated")) is not build_kernel(still)


def test_kinematic_hunters_cannot_take_external_control():
    with pytest.raises(ValueError, match="control"):
        KernelConfig(hunter_model="kinematic", control="forces")


@given(st.floats(0, 1e4), st.integers(0, 2**32 - 1))
def test_disturbance_is_bounded(t, seed):
    d = Disturbance(u=0.3, v=0.2, r=0.1, psi=0.05, seed=seed)
    params = d.sample(2)
    bound = d.amplitudes()
    for i in range(2):
        values = np.array(multisine_disturbance(t, params, i))
        assert np.all(np.abs(values) <= bound + 1e-15)


def test_disturbance_forms_and_seeds():
    d = Disturbance(u=0.3, psi=0.05, seed=4)
    assert np.array_equal(d.sample(3), d.sample(3))
    assert not np.array_equal(d.sample(3), Disturbance(u=0.3, psi=0.05, seed=5).sample(3))
    const = Disturbance(u=0.3, v=0.2, form="constant", seed=1).sample(2)
    for i in range(2):
        u, v, r, psi = multisine_disturbance(12.3, const, i)
        assert math.isclose(abs(u), 0.3) and math.isclose(abs(v), 0.2) and r == psi == 0.0
    with pytest.raises(usvhunt.ConfigError, match="omega_max"):
        Disturbance(omega_min=2.0, omega_max=1.0)


def test_deriv_refuses_output_buffers_smaller_than_the_layout():
    from usvhunt.layout import INVADER_SIGNALS, SIGNALS, Rates
    from usvhunt.scenario import get_scenario
    from usvhunt.simulation import scenario_arrays

    a = scenario_arrays(get_scenario("paper-constant"))
    n = a.hunters.shape[1]
    deriv = build_kernel(KernelConfig()).deriv
    good = Rates(np.empty((n, 8)), np.empty(8), np.empty((n, len(SIGNALS))),
                 np.empty(len(INVADER_SIGNALS)), np.empty((n, 4)))  # fmt: skip
    deriv(0.0, a, 0, good)
    assert np.isfinite(good.hunters).all()
    short_iout = good._replace(invader_signals=np.empty(len(INVADER_SIGNALS) - 2))
    with pytest.raises(ValueError, match="output buffer"):
        deriv(0.0, a, 0, short_iout)


def test_modules_left_out_of_the_kernel_digest_hold_no_compiled_code():
    """An edit to a HOST_ONLY module keeps the cached kernels; that is only safe if the
    module compiles nothing (a new compiled part there would run stale from the cache)."""
    from usvhunt import _jit

    package = _jit._PACKAGE_DIR
    modules = {p.relative_to(package).as_posix() for p in package.rglob("*.py")}
    assert set(_jit.HOST_ONLY) <= modules
    for name in _jit.HOST_ONLY:
        text = (package / name).read_text(encoding="utf-8")
        for marker in ("njit", "_jit", "@part", "numba.jit", "vectorize("):
            assert marker not in text, f"{name} uses {marker!r} but is left out of the digest"
    hashed = {p.relative_to(package).as_posix() for p in _jit.kernel_sources()}
    # The engine is a package: every one of its modules composes compiled code, but for
    # the argument checks, plain Python since they left the kernels.
    engine = {p.relative_to(package).as_posix() for p in (package / "engine").glob("*.py")}
    assert "engine/compose.py" in engine and "engine/__init__.py" in engine
    engine -= {"engine/validate.py"}
    assert (
        engine | {"parts.py", "hulls/paper.py", "laws/paper.py", "_jit.py", "layout.py"} <= hashed
    )
    assert not hashed & _jit.HOST_ONLY
    assert hashed | _jit.HOST_ONLY == modules
