"""The lane kernel (hunters vectorised across scenarios) equals the per-scenario kernel.

Both compose the same parts, and the lane kernel performs the same floating-point
operations in the same order, so every output must be equal to the bit: final states,
records, online metrics and failure status, also for batches that are not a multiple of
the block size, for runs advanced in pieces and for runs that diverge.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from usvhunt.engine import LANES, OPTIONS, KernelConfig, build_kernel, lanes_supported
from usvhunt.errors import ConfigError
from usvhunt.options.faults import Faults
from usvhunt.scenario import BUILTINS, get_scenario
from usvhunt.simulation import (
    BatchArrays,
    BatchStepper,
    run_batch,
    scenario_arrays,
    use_lanes,
)


def random_batch(
    name: str, batch: int, seed: int, **changes
) -> tuple[KernelConfig, BatchArrays, float]:
    sc = get_scenario(name)
    if changes:
        sc = dataclasses.replace(sc, **changes)
    one = scenario_arrays(sc)
    tiled = {k: np.repeat(getattr(one, k), batch, axis=0) for k in BatchArrays._fields}
    rng = np.random.default_rng(seed)
    h = tiled["hunters"]
    n = h.shape[1]
    rho = np.sqrt(rng.uniform(1.0, 100.0, (batch, n)))
    theta = rng.uniform(0.0, 2.0 * math.pi, (batch, n))
    h[:, :, 0] = sc.invader.x + rho * np.cos(theta)
    h[:, :, 1] = sc.invader.y + rho * np.sin(theta)
    h[:, :, 2] = rng.uniform(-math.pi, math.pi, (batch, n))
    return sc.kernel_config(), BatchArrays(**tiled), sc.dt


def assert_same(a, b):
    for field in ("hunters", "invader", "signals", "stats", "status"):
        x, y = getattr(a, field), getattr(b, field)
        assert np.array_equal(x, y, equal_nan=True), field
    assert np.array_equal(a.final.hunters, b.final.hunters, equal_nan=True)
    assert np.array_equal(a.final.invader, b.final.invader, equal_nan=True)


LANE_BUILTINS = sorted(n for n, s in BUILTINS.items() if lanes_supported(s.kernel_config()))


def test_the_lane_builtins_cover_every_lane_option():
    configs = {get_scenario(n).kernel_config() for n in LANE_BUILTINS}
    assert {c.current for c in configs} == {"none", "drift", "compensated"}
    assert {c.limits for c in configs} == {"none", "saturate"}
    assert {c.waves for c in configs} == {"none", "jonswap"}
    for kind, parts in OPTIONS.items():  # every option part that vectorises, by a built-in
        assert {getattr(c, kind) for c in configs} == {n for n, p in parts.items() if p.lanes}


@pytest.mark.parametrize("name", LANE_BUILTINS)
def test_lanes_equal_the_per_scenario_kernel_to_the_bit(name):
    config, arrays, dt = random_batch(name, LANES + 5, seed=len(name))
    kw = {"dt": dt, "n_steps": 300, "record_every": 7, "tol": (0.1, 0.05, 1.0)}
    row = run_batch(config, arrays, lanes=False, **kw)
    lanes = run_batch(config, arrays, lanes=True, **kw)
    assert_same(row, lanes)
    assert np.isfinite(lanes.final.hunters).all()
    assert (lanes.stats[:, 3] > 0).all()  # every hunter moved


def test_model_autopilot_lanes_equal_the_per_scenario_kernel():
    sc = get_scenario("paper-sinusoidal").with_autopilot("model")
    config, arrays, dt = random_batch("paper-sinusoidal", 2 * LANES + 3, seed=5,
                                      autopilot=sc.autopilot)  # fmt: skip
    assert config.autopilot.kind == "model"
    kw = {"dt": dt, "n_steps": 200, "record_every": None}
    row = run_batch(config, arrays, lanes=False, **kw)
    assert_same(row, run_batch(config, arrays, lanes=True, **kw))


def test_parallel_lanes_in_pieces_equal_the_per_scenario_kernel():
    """The parallel lane kernel, whole and in recorded pieces of 7 steps, on the smallest
    lane configuration (paper-constant's, the default one): a parallel lane kernel is the
    costliest compilation of the suite, and this is the one the sweeps and bench share."""
    config, arrays, dt = random_batch("paper-constant", 2 * LANES + 3, seed=5)
    assert config.covering == KernelConfig().covering
    kw = {"dt": dt, "n_steps": 200, "record_every": None}
    row = run_batch(config, arrays, lanes=False, **kw)
    assert_same(row, run_batch(config, arrays, lanes=True, parallel=True, threads=2, **kw))
    kw["record_every"] = 9
    row = run_batch(config, arrays, lanes=False, piece_steps=200, **kw)
    par = run_batch(config, arrays, lanes=True, parallel=True, threads=2, piece_steps=7, **kw)
    assert_same(row, par)
    assert np.array_equal(row.time, par.time) and row.hunters.shape[0] == 200 // 9 + 2


def test_lanes_advanced_in_pieces_equal_one_call():
    config, arrays, dt = random_batch("paper-constant", 11, seed=2)
    one = BatchStepper(config, arrays, dt=dt, score_from=100)
    whole = one.advance(250, lanes=True)
    pieces = BatchStepper(config, arrays, dt=dt, score_from=100)
    for _ in range(5):
        last = pieces.advance(50, lanes=True)
    row = BatchStepper(config, arrays, dt=dt, score_from=100)
    for _ in range(5):
        row_last = row.advance(50, lanes=False)
    assert np.array_equal(whole.final.hunters, last.final.hunters)
    assert_same(last, row_last)
    # Each step point is observed once, however the run is split: every metric agrees.
    assert np.array_equal(whole.stats, last.stats)
    assert np.array_equal(whole.status, last.status)


def test_diverging_lanes_stop_like_the_per_scenario_kernel():
    # The paper's gains at dt = 0.025 s make RK4 unstable (docs/claims.md); half the
    # batch runs at a huge heading gain that diverges sooner, at different steps.
    config, arrays, _ = random_batch("paper-constant", 20, seed=9)
    arrays.gains[::2, 5] = 400.0
    kw = {"dt": 0.025, "n_steps": 800, "record_every": 50}
    row = run_batch(config, arrays, lanes=False, **kw)
    lanes = run_batch(config, arrays, lanes=True, **kw)
    assert_same(row, lanes)
    failed = lanes.status[:, 0] != 0
    assert failed.any()
    assert len(set(lanes.status[failed, 1])) > 1  # at different steps


#: Built-ins whose parts do not vectorise (their lane kernel runs the same scalar parts).
SCALAR_BUILTINS = sorted(set(BUILTINS) - set(LANE_BUILTINS))
#: Every part that does not vectorise, composed once (one compilation, not one per part):
#: the evasive built-in (evasive invader, Kalman sensing) with paper-disturbed's multisine
#: disturbance, crossing's barrier filter and every fault added.
ALL_SCALAR_PARTS = {
    "disturbance": get_scenario("paper-disturbed").disturbance,
    "safety": get_scenario("crossing").safety,
    "faults": Faults(
        lost=2, lost_time=1.0, degraded=0, thrust_scale=0.5, yaw_limit=0.1, dropout=(0.5, 2.0)
    ),
}


def test_the_scalar_composition_holds_every_part_that_does_not_vectorise():
    scalar = {p.key for n in SCALAR_BUILTINS for p in get_scenario(n).kernel_config().parts
              if not p.lanes}  # fmt: skip
    assert scalar == {"multisine", "barrier", "kalman", "bearing", "evasive", "cover", "faulty"}
    config, _, _ = random_batch("evasive", 1, seed=0, **ALL_SCALAR_PARTS)
    # One sensing part and one invader motion at a time: limited sensing ("bearing") has
    # its own case below, the cover-seeking invader its own in tests/test_cover.py.
    assert {p.key for p in config.parts if not p.lanes} == scalar - {"bearing", "cover"}


#: Limited sensing with a sensing dropout (the track coasts, no bearings, in [0.5, 2) s).
BEARING_PARTS = {"faults": Faults(dropout=(0.5, 2.0))}


@pytest.mark.parametrize(
    ("name", "changes"),
    [("paper-disturbed", {}), ("evasive", ALL_SCALAR_PARTS), ("bearing-only", BEARING_PARTS)],
    ids=["multisine", "every-scalar-part", "limited-sensing"],
)  # fmt: skip
def test_configurations_that_do_not_vectorise_run_on_the_lane_kernel_to_the_bit(name, changes):
    """Once refused by name; now every configuration has a lane kernel giving the same
    bits, and ``config.lanes`` only decides whether it is picked by default."""
    config, arrays, dt = random_batch(name, LANES + 5, seed=len(name), **changes)
    assert not config.lanes and not lanes_supported(config)
    kernel = build_kernel(config)
    assert kernel.run_lanes_serial is not None and kernel.run_lanes_parallel is not None
    # Left to itself, even a large batch runs on the per-scenario kernel.
    assert not use_lanes(kernel, LANES + 5, None)
    assert use_lanes(kernel, LANES + 5, True)
    kw = {"dt": dt, "n_steps": 300, "record_every": 7, "tol": (0.1, 0.05, 1.0)}
    row = run_batch(config, arrays, lanes=False, **kw)
    lanes = run_batch(config, arrays, lanes=True, **kw)
    assert_same(row, lanes)
    assert np.isfinite(lanes.final.hunters).all()
    assert (lanes.stats[:, 3] > 0).all()  # every hunter moved


def test_lanes_is_checked_as_a_bool():
    kernel = build_kernel(get_scenario("paper-constant").kernel_config())
    assert use_lanes(kernel, LANES, None) and not use_lanes(kernel, 1, None)
    with pytest.raises(ConfigError, match="lanes"):
        use_lanes(kernel, LANES, "yes")
