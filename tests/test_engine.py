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
from usvhunt.disturbance import Disturbance, multisine_disturbance
from usvhunt.engine import KernelConfig, build_kernel

PROBE = textwrap.dedent(
    """
    import json, time, usvhunt
    from usvhunt._jit import source_digest
    from usvhunt.engine import build_kernel
    t0 = time.perf_counter()
    sc = usvhunt.get_scenario("paper-constant")
    usvhunt.simulate(sc)
    kern = build_kernel(sc.kernel_config())
    stats = kern.run_serial.stats
    print(json.dumps({"hits": sum(stats.cache_hits.values()),
                      "misses": sum(stats.cache_misses.values()),
                      "seconds": time.perf_counter() - t0, "digest": source_digest()}))
    """
)


@pytest.mark.slow
def test_compiled_kernel_is_served_from_the_disk_cache(tmp_path):
    """A second process loads the composed kernel from numba's cache instead of compiling.

    Closures over compiled parts would otherwise miss the cache in every new process
    (numba keys them on a random per-process id); see usvhunt/_jit.py.
    """
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path)}
    runs = []
    for _ in range(2):
        proc = subprocess.run(
            [sys.executable, "-c", PROBE], env=env, capture_output=True, text=True, check=True
        )
        runs.append(json.loads(proc.stdout))
    # An edit to the package between the two processes rightly invalidates the cache.
    assert runs[0]["digest"] == runs[1]["digest"], "package source changed during the test"
    assert runs[0]["misses"] == 1 and runs[0]["hits"] == 0
    assert runs[1]["hits"] == 1 and runs[1]["misses"] == 0
    assert any(tmp_path.rglob("*.nbi"))


def test_kernels_are_memoised_per_configuration():
    a = build_kernel(KernelConfig())
    assert build_kernel(KernelConfig()) is a
    assert build_kernel(KernelConfig(disturbance="multisine")) is not a
    assert KernelConfig().key != KernelConfig(control="forces").key


def test_kinematic_hunters_cannot_take_external_control():
    with pytest.raises(ValueError, match="control"):
        KernelConfig(hunter_model="kinematic", control="forces")


@given(st.floats(0, 1e4), st.integers(0, 2**32 - 1))
def test_disturbance_is_bounded(t, seed):
    d = Disturbance(u=0.3, v=0.2, r=0.1, psi=0.05, seed=seed)
    params = d.sample(2)
    bound = d.amplitudes()
    for i in range(2):
        values = np.array(multisine_disturbance(t, params[i]))
        assert np.all(np.abs(values) <= bound + 1e-15)


def test_disturbance_forms_and_seeds():
    d = Disturbance(u=0.3, psi=0.05, seed=4)
    assert np.array_equal(d.sample(3), d.sample(3))
    assert not np.array_equal(d.sample(3), Disturbance(u=0.3, psi=0.05, seed=5).sample(3))
    const = Disturbance(u=0.3, v=0.2, form="constant", seed=1).sample(2)
    for i in range(2):
        u, v, r, psi = multisine_disturbance(12.3, const[i])
        assert math.isclose(abs(u), 0.3) and math.isclose(abs(v), 0.2) and r == psi == 0.0
    with pytest.raises(usvhunt.ConfigError, match="omega_max"):
        Disturbance(omega_min=2.0, omega_max=1.0)
