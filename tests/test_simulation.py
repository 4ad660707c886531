import dataclasses
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import usvhunt
from usvhunt.simulation import scenario_arrays, scenario_rhs

from .conftest import reference_rhs


@pytest.mark.parametrize(
    "name,gains",
    [("paper-constant", "paper"), ("paper-sinusoidal", "tuned"), ("paper-disturbed", "tuned")],
)
def test_rk4_agrees_with_solve_ivp(name, gains):
    sc = dataclasses.replace(usvhunt.get_scenario(name).with_gains(gains), t_final=1.0)
    res = usvhunt.simulate(sc)
    rhs, y0 = scenario_rhs(sc)
    ref = solve_ivp(rhs, (0.0, 1.0), y0, method="DOP853", rtol=1e-11, atol=1e-12)
    assert ref.success
    n = sc.n_hunters
    final_ref = ref.y[: 8 * n, -1].reshape(n, 8)
    assert np.allclose(res.hunters[-1], final_ref, rtol=1e-7, atol=1e-8)
    assert np.allclose(res.invader[-1, :2], ref.y[8 * n : 8 * n + 2, -1], atol=1e-10)


def test_compiled_rhs_matches_reference_from_the_paper(paper_constant):
    """The compiled right-hand side against a plain transcription of eqs. (1)-(23)."""
    rng = np.random.default_rng(3)
    sc = paper_constant
    rhs, _ = scenario_rhs(sc)
    a = scenario_arrays(sc)
    for _ in range(20):
        hs = a.hunters[0].copy()
        hs[:, :2] += rng.uniform(-3, 3, (3, 2))
        hs[:, 2] = rng.uniform(-4, 4, 3)
        hs[:, 3:6] = rng.uniform(-1, 1, (3, 3))
        hs[:, 6:] = rng.uniform(-1, 1, (3, 2))
        y = np.concatenate([hs.ravel(), a.invader[0]])
        got = rhs(0.0, y)[:24].reshape(3, 8)
        want = reference_rhs(
            0.0, hs, a.invader[0, :2], (0.2, 0.1), (0, 0), a.slots[0], 0.1, a.gains[0], a.vessel[0]
        )
        assert np.allclose(got, want, rtol=1e-10, atol=1e-12)


def test_recording_grid_and_result_arrays(paper_constant):
    sc = dataclasses.replace(paper_constant, t_final=1.05, dt=0.01, record_every=10)
    res = usvhunt.simulate(sc)
    assert res.time[0] == 0 and math.isclose(res.time[-1], 1.05)
    assert np.allclose(np.diff(res.time[:-1]), 0.1)
    assert res.hunters.shape == (res.time.size, 3, 8)
    assert res.signals.shape == (res.time.size, 3, 7)
    assert res.invader.shape == (res.time.size, 5)
    assert np.isfinite(res.hunters).all() and np.isfinite(res.signals).all()
    # same run recorded every step agrees at the common samples
    fine = usvhunt.simulate(sc, record_every=1)
    assert np.array_equal(fine.hunters[::10], res.hunters[:-1])
    assert np.array_equal(fine.hunters[-1], res.hunters[-1])


def test_invader_moves_with_prescribed_velocity(paper_constant):
    res = usvhunt.simulate(dataclasses.replace(paper_constant, t_final=10.0))
    assert np.allclose(res.invader[-1, :2], [8 + 2.0, 6 + 1.0], atol=1e-12)
    assert np.allclose(res.invader[:, 2], math.atan2(0.1, 0.2))


def test_sinusoidal_invader_position_is_the_integral():
    sc = dataclasses.replace(usvhunt.get_scenario("paper-sinusoidal"), t_final=50.0)
    res = usvhunt.simulate(sc)
    t = res.time
    # ∫ 0.5 sin(0.01 s) ds = 50 (1 − cos(0.01 t))
    assert np.allclose(res.invader[:, 1], 6 + 50 * (1 - np.cos(0.01 * t)), atol=1e-9)
    assert np.allclose(res.invader[:, 0], 8 + 0.5 * t, atol=1e-9)


def test_function_invader_matches_the_built_in_model():
    base = dataclasses.replace(
        usvhunt.get_scenario("paper-sinusoidal").with_gains("tuned"), t_final=20.0
    )
    fn = usvhunt.FunctionVelocity(function=lambda t: (0.5, 0.5 * math.sin(0.01 * t)))
    custom = dataclasses.replace(base, invader=dataclasses.replace(base.invader, velocity=fn))
    a, b = usvhunt.simulate(base), usvhunt.simulate(custom)
    # linear interpolation of V_p between dt/2 samples: O(dt² ω²) differences only
    assert np.allclose(a.hunters, b.hunters, atol=1e-6)


def test_disturbance_is_seeded_and_changes_the_run():
    sc = dataclasses.replace(usvhunt.get_scenario("paper-disturbed"), t_final=10.0)
    one, two = usvhunt.simulate(sc), usvhunt.simulate(sc)
    assert np.array_equal(one.hunters, two.hunters)
    other = dataclasses.replace(sc, disturbance=dataclasses.replace(sc.disturbance, seed=1))
    calm = dataclasses.replace(sc, disturbance=usvhunt.Disturbance())
    assert not np.allclose(usvhunt.simulate(other).hunters, one.hunters)
    assert not np.allclose(usvhunt.simulate(calm).hunters, one.hunters)


def test_to_xarray_netcdf_and_csv(tmp_path, paper_constant):
    import pandas as pd
    import xarray as xr

    res = usvhunt.simulate(dataclasses.replace(paper_constant, t_final=2.0, record_every=10))
    ds = res.to_xarray()
    assert ds["x"].dims == ("time", "vehicle")
    assert ds["tau3"].attrs["units"] == "N m"
    assert ds["invader_x"].dims == ("time",)
    assert "[[hunters]]" in ds.attrs["scenario_toml"]
    res.to_netcdf(tmp_path / "run.nc")
    back = xr.open_dataset(tmp_path / "run.nc")
    assert np.array_equal(back["e_l"].values, res.signal("e_l"))
    back.close()
    res.to_csv(tmp_path / "run.csv")
    frame = pd.read_csv(tmp_path / "run.csv")
    assert len(frame) == res.time.size * 3
    # Every header names its unit; the values are those of the result.
    want = {"time [s]", "vehicle", "x [m]", "psi [rad]", "u [m/s]", "r [rad/s]", "tau1 [N]",
            "tau3 [N m]", "z_psi [rad s]", "invader_x [m]", "invader_vx [m/s]"}  # fmt: skip
    assert want <= set(frame.columns)
    assert all(c == "vehicle" or c.endswith("]") for c in frame.columns), list(frame.columns)
    assert np.array_equal(frame["x [m]"].to_numpy().reshape(-1, 3), res.state("x"))
    assert np.array_equal(frame["time [s]"].to_numpy()[::3], res.time)
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []


def test_serial_and_parallel_batches_agree(paper_constant):
    from usvhunt.simulation import run_batch, stack_arrays

    rng = np.random.default_rng(0)
    parts = []
    for _ in range(4):
        a = scenario_arrays(paper_constant)
        a.hunters[0, :, :2] += rng.uniform(-1, 1, (3, 2))
        parts.append(a)
    batch = stack_arrays(parts)
    kw = dict(dt=0.01, n_steps=500, record_every=None)
    ser = run_batch(paper_constant.kernel_config(), batch, **kw)
    par = run_batch(paper_constant.kernel_config(), batch, parallel=True, threads=2, **kw)
    assert np.array_equal(ser.final.hunters, par.final.hunters)
    assert np.array_equal(ser.stats, par.stats)
    assert ser.hunters.shape[0] == 2  # metrics only: first and last sample
    single = run_batch(paper_constant.kernel_config(), parts[2], **kw)
    assert np.array_equal(single.final.hunters[0], ser.final.hunters[2])


def test_stack_arrays_pads_ragged_rows_with_zeros_and_keeps_every_value():
    from usvhunt.simulation import stack_arrays

    scenarios = [usvhunt.get_scenario("paper-constant"), usvhunt.get_scenario("ring-12")]
    parts = [scenario_arrays(sc) for sc in scenarios] * 2
    stacked = stack_arrays(parts)
    for name in stacked._fields:
        got = getattr(stacked, name)
        arrays = [getattr(p, name) for p in parts]
        shape = np.max([a.shape[1:] for a in arrays], axis=0)
        assert got.shape == (4, *shape) and got.flags.c_contiguous, name
        for b, a in enumerate(arrays):  # each part in its corner, zeros beyond it
            want = np.zeros(shape, dtype=got.dtype)
            want[tuple(slice(0, d) for d in a.shape[1:])] = a[0]
            assert np.array_equal(got[b], want, equal_nan=True), name
    assert stacked.hunters.shape[1] == 12  # ring-12's hunters; paper-constant's padded
    same = stack_arrays([parts[0]] * 3)  # one shape: a plain concatenation, copied
    assert np.array_equal(same.hunters, np.repeat(parts[0].hunters, 3, axis=0))
    assert not np.shares_memory(same.hunters, parts[0].hunters)


def test_stepping_in_pieces_equals_one_run():
    """BatchStepper (used by the RL environments) continues exactly where it stopped."""
    from usvhunt.simulation import BatchStepper, run_batch

    for name in ("paper-disturbed", "noisy-sensing"):
        sc = dataclasses.replace(usvhunt.get_scenario(name).with_gains("tuned"), t_final=6.0)
        arrays = scenario_arrays(sc)
        whole = run_batch(sc.kernel_config(), arrays, dt=sc.dt, n_steps=600, record_every=None)
        # the score window run_batch counts (the last 30 s: the whole 6 s run, from step 0)
        stepper = BatchStepper(sc.kernel_config(), arrays, dt=sc.dt, score_from=0)
        for n in (1, 99, 250, 250):
            out = stepper.advance(n)
        assert stepper.step == 600 and math.isclose(out.time[-1], 6.0)
        assert np.array_equal(out.final.hunters, whole.final.hunters), name
        assert np.array_equal(out.final.estimate, whole.final.estimate, equal_nan=True), name
        assert np.array_equal(stepper.status, whole.status)
        assert np.array_equal(stepper.stats, whole.stats)  # the saturated count included
