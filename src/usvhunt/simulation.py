"""Running scenarios: arrays in, compiled RK4, a frozen result out.

:func:`simulate` runs one :class:`~usvhunt.scenario.Scenario` and returns a
:class:`SimulationResult`. :func:`run_batch` runs many scenarios that share one kernel
configuration, hunter count and time grid, serially or with threads, and is what the
sweeps build on. Both raise :class:`~usvhunt.errors.SimulationDiverged` (or report it per
run) naming the time and the vehicle when a run blows up.

Why dt = 0.01 s by default: with the paper's heading gains the yaw loop has a fast pole
near −117 1/s (ERRATA 10); fixed-step RK4 is stable for λ·dt > −2.79, so dt must stay
below about 0.024 s. dt = 0.01 s leaves a margin and puts the integration error far below
the plotted scales (tests compare with scipy's solve_ivp at tight tolerance).
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numba
import numpy as np

from . import engine
from .engine import Kernel, KernelConfig, build_kernel
from .errors import ConfigError, SimulationDiverged
from .estimation import initial_estimate
from .layout import INVADER_RECORD, INVADER_SIGNALS, SIGNALS, STATE, STATS, STATUS
from .output import atomic_path
from .scenario import Scenario, scenario_to_toml

_UNITS = {
    "x": "m", "y": "m", "psi": "rad", "u": "m/s", "v": "m/s", "r": "rad/s",
    "z_u": "m", "z_psi": "rad s", "e_l": "m", "e_alpha": "rad", "u_d": "m/s",
    "v_d": "m/s", "psi_d": "rad", "tau1": "N", "tau3": "N m",
    "vx": "m/s", "vy": "m/s", "ax": "m/s^2", "ay": "m/s^2",
}  # fmt: skip
_LONG_NAMES = {
    "x": "east position", "y": "north position", "psi": "heading", "u": "surge velocity",
    "v": "sway velocity", "r": "yaw rate", "z_u": "surge-error integral",
    "z_psi": "heading-error integral", "e_l": "distance error l - l_d",
    "e_alpha": "bearing error wrap(alpha - alpha_d)", "u_d": "desired surge velocity",
    "v_d": "desired sway velocity", "psi_d": "desired heading", "tau1": "surge force",
    "tau3": "yaw moment",
}  # fmt: skip


@dataclass(frozen=True)
class BatchArrays:
    """Inputs of the compiled kernel for B scenarios (shapes in :mod:`usvhunt.engine`)."""

    hunters: np.ndarray
    invader: np.ndarray
    vessel: np.ndarray
    slots: np.ndarray
    law: np.ndarray
    gains: np.ndarray
    invader_par: np.ndarray
    disturbance: np.ndarray
    inputs: np.ndarray
    env: np.ndarray
    estimate: np.ndarray
    noise: np.ndarray

    @property
    def batch(self) -> int:
        """Number of scenarios B."""
        return self.hunters.shape[0]

    def copy(self) -> BatchArrays:
        """A deep copy (the kernel integrates ``hunters`` and ``invader`` in place)."""
        return BatchArrays(**{k: v.copy() for k, v in self.__dict__.items()})


def scenario_arrays(
    scenario: Scenario,
    *,
    disturbance_rng: np.random.Generator | None = None,
    sensing_rng: np.random.Generator | None = None,
) -> BatchArrays:
    """The kernel inputs of one scenario, with a leading batch axis of 1.

    The disturbance is drawn from ``disturbance_rng``, by default from the scenario's seed,
    and the sensing noise from ``sensing_rng``, by default from the sensing seed.
    """
    n = scenario.n_hunters
    dist = (
        scenario.disturbance.sample(n, disturbance_rng)
        if scenario.disturbance.active
        else np.zeros((n, 4, 0, 3))
    )
    slots = np.stack([[h.l_d for h in scenario.hunters], scenario.assigned_slots()], axis=-1)
    return BatchArrays(
        hunters=np.stack([h.initial_state() for h in scenario.hunters])[None],
        invader=scenario.invader.initial_state()[None],
        vessel=scenario.vessel.as_array()[None],
        slots=slots[None],
        law=np.array([[scenario.gains.k, scenario.ring_rate]]),
        gains=scenario.gains.as_array()[None],
        invader_par=scenario.invader.params(scenario.dt, scenario.n_steps)[None],
        disturbance=dist[None],
        inputs=np.zeros((1, n, engine.N_INPUTS)),
        env=scenario.env_row()[None],
        estimate=initial_estimate()[None],
        noise=(
            scenario.sensing.draw_noise(scenario.n_steps, scenario.dt, sensing_rng)
            if scenario.sensing.kind == "kalman"
            else np.zeros((1, 2))
        )[None],
    )


def stack_arrays(parts: Sequence[BatchArrays]) -> BatchArrays:
    """Concatenate batches along the batch axis, zero-padding ragged parameter rows."""
    if not parts:
        raise ConfigError("batch: no scenarios to run")
    out = {}
    for name in BatchArrays.__dataclass_fields__:
        arrays = [getattr(p, name) for p in parts]
        shape = np.max([a.shape[1:] for a in arrays], axis=0)
        padded = []
        for a in arrays:
            pad = [(0, 0)] + [(0, int(s - d)) for s, d in zip(shape, a.shape[1:], strict=True)]
            padded.append(np.pad(a, pad))
        out[name] = np.ascontiguousarray(np.concatenate(padded))
    return BatchArrays(**out)


@dataclass(frozen=True)
class BatchOutput:
    """What :func:`run_batch` returns: final arrays, records and per-run bookkeeping.

    ``time`` (R,), ``hunters`` (R, B, N, 8), ``invader`` (R, B, 5), ``signals``
    (R, B, N, 7); ``final`` the integrated :class:`BatchArrays`; ``stats`` (B, 3) and
    ``status`` (B, 4) as described in :mod:`usvhunt.engine`.
    """

    time: np.ndarray
    hunters: np.ndarray
    invader: np.ndarray
    signals: np.ndarray
    final: BatchArrays
    stats: np.ndarray
    status: np.ndarray
    dt: float
    n_steps: int


def record_steps(n_steps: int, record_every: int) -> np.ndarray:
    """Steps of the recorded samples: every ``record_every``-th and the last one."""
    steps = np.arange(0, n_steps + 1, record_every)
    if steps[-1] != n_steps:
        steps = np.append(steps, n_steps)
    return steps


#: The smallest batch for which :meth:`BatchStepper.advance` picks the lane kernel by
#: itself: below it, the per-scenario kernel is faster (``docs/performance.md``).
LANES_MIN = 16


def use_lanes(kernel: Kernel, batch: int, lanes: bool | None) -> bool:
    """Whether a batch of ``batch`` scenarios runs on the lane kernel of ``kernel``.

    ``lanes`` True or False asks for one kernel; None picks the lane kernel where the
    configuration has one and ``batch`` ≥ :data:`LANES_MIN`.
    """
    has_lanes = kernel.run_lanes_serial is not None
    if lanes and not has_lanes:
        raise ConfigError(f"lanes: configuration {kernel.config.key!r} has no lane kernel")
    return has_lanes and batch >= LANES_MIN if lanes is None else bool(lanes)


class BatchStepper:
    """Advance B scenarios in pieces with the one compiled kernel (RL envs, interactive use).

    Holds the integrated arrays (``work``), the absolute step count and the kernel's
    accumulating ``stats`` and ``status`` (layouts in :mod:`usvhunt.layout`). Change
    ``work.inputs`` between calls to drive the ``"forces"``/``"references"`` controls.
    Each call evaluates its first step point again (the last of the previous call), so
    the saturated-step count includes each boundary twice; nothing else is affected.
    """

    def __init__(
        self,
        config: KernelConfig,
        arrays: BatchArrays,
        *,
        dt: float,
        tol: tuple[float, ...] = (0.1, 0.05, 0.0),
    ) -> None:
        self.kernel = build_kernel(config)
        self.work = arrays.copy()
        self.dt = float(dt)
        self.step = 0
        b = self.work.batch
        self.stats = np.zeros((b, len(STATS)))
        self.stats[:, 0] = np.inf
        self.status = np.zeros((b, len(STATUS)), dtype=np.int64)
        self.status[:, 3:] = -1
        hold = tol[2] if len(tol) > 2 else 0.0
        self.tol = np.array([tol[0], tol[1], round(hold / dt)], dtype=float)

    def advance(
        self,
        n_steps: int,
        *,
        record_every: int | None = None,
        parallel: bool = False,
        threads: int | None = None,
        lanes: bool | None = None,
    ) -> BatchOutput:
        """Integrate ``n_steps`` more steps; record every ``record_every``-th (None: ends).

        ``lanes`` picks the lane kernel (hunters vectorised across scenarios, the same
        results to the bit); None uses it where the configuration has one and the batch
        has at least :data:`LANES_MIN` scenarios.
        """
        w = self.work
        b, n = w.hunters.shape[:2]
        every = max(n_steps if record_every is None else record_every, 1)
        time = (self.step + record_steps(n_steps, every)) * self.dt
        r = time.size
        rec_h = np.full((r, b, n, len(STATE)), np.nan)
        rec_p = np.full((r, b, len(INVADER_RECORD)), np.nan)
        rec_s = np.full((r, b, n, len(SIGNALS)), np.nan)
        args = (
            w.hunters, w.invader, w.vessel, w.slots, w.law, w.gains, w.invader_par,
            w.disturbance, w.inputs, w.env, w.estimate, w.noise,
            self.step, int(n_steps), self.dt, int(every), self.tol,
            rec_h, rec_p, rec_s, self.stats, self.status,
        )  # fmt: skip
        k = self.kernel
        lanes = use_lanes(k, b, lanes)
        if parallel:
            previous = numba.get_num_threads()
            numba.set_num_threads(threads or numba.config.NUMBA_NUM_THREADS)
            try:
                (k.run_lanes_parallel if lanes else k.run_parallel)(*args)
            finally:
                numba.set_num_threads(previous)
        else:
            (k.run_lanes_serial if lanes else k.run_serial)(*args)
        self.step += int(n_steps)
        return BatchOutput(
            time, rec_h, rec_p, rec_s, w, self.stats, self.status, self.dt, self.step
        )


def run_batch(
    config: KernelConfig,
    arrays: BatchArrays,
    *,
    dt: float,
    n_steps: int,
    record_every: int | None = 1,
    tol: tuple[float, ...] = (0.1, 0.05, 0.0),
    parallel: bool = False,
    threads: int | None = None,
    lanes: bool | None = None,
) -> BatchOutput:
    """Integrate B scenarios with the kernel for ``config`` from t = 0 (``arrays`` untouched).

    ``record_every=None`` records only the first and the last sample (metrics only, no
    trajectories kept). ``parallel`` spreads scenarios over ``threads`` numba threads.
    ``tol`` is (max|e_l| [m], max|e_α| [rad]) and optionally the capture hold [s] (0).
    ``lanes``: see :meth:`BatchStepper.advance`.
    """
    stepper = BatchStepper(config, arrays, dt=dt, tol=tol)
    return stepper.advance(
        n_steps, record_every=record_every, parallel=parallel, threads=threads, lanes=lanes
    )


def failure_reason(status_row: np.ndarray, dt: float) -> str | None:
    """A sentence saying when and which vehicle failed, or None for a clean run."""
    code, step, vehicle = int(status_row[0]), int(status_row[1]), int(status_row[2])
    if code == engine.OK:
        return None
    who = "the invader" if vehicle < 0 else f"hunter {vehicle}"
    t = step * dt
    if code == engine.ON_INVADER:
        return f"{who} reached the invader's position at t = {t:.2f} s (bearing undefined)"
    return f"{who} diverged (non-finite or runaway state) at t = {t:.2f} s"


@dataclass(frozen=True)
class SimulationResult:
    """One run, recorded: time-major arrays with the vehicle axis second.

    ``time`` (T,) s; ``hunters`` (T, N, 8) in :data:`~usvhunt.engine.STATE` order;
    ``invader`` (T, 5) in :data:`~usvhunt.engine.INVADER_RECORD` order
    ``[x, y, ψ, vx, vy]``; ``signals`` (T, N, 7) in :data:`~usvhunt.engine.SIGNALS` order.
    ``min_separation`` [m], ``peak_tau1`` [N], ``peak_tau3`` [N·m], ``path_length`` [m]
    (all hunters) and ``saturated_steps`` are taken over every RK4 step;
    ``last_unsettled_step`` is the last step at which the settling criterion failed (−1:
    never) and ``capture_step`` the step at which it had held for the capture hold time
    (−1: not captured).
    """

    scenario: Scenario
    time: np.ndarray
    hunters: np.ndarray
    invader: np.ndarray
    signals: np.ndarray
    min_separation: float
    peak_tau1: float
    peak_tau3: float
    last_unsettled_step: int
    path_length: float = 0.0
    saturated_steps: int = 0
    capture_step: int = -1
    _cache: dict = field(default_factory=dict, repr=False, compare=False)

    def state(self, name: str) -> np.ndarray:
        """Hunter state component ``name`` (one of STATE), shape (T, N)."""
        return self.hunters[..., STATE.index(name)]

    def signal(self, name: str) -> np.ndarray:
        """Hunter signal ``name`` (one of SIGNALS), shape (T, N)."""
        return self.signals[..., SIGNALS.index(name)]

    @property
    def invader_course(self) -> np.ndarray:
        """Direction of the invader's motion atan2(vy, vx) [rad], shape (T,)."""
        return np.arctan2(self.invader[:, 4], self.invader[:, 3])

    @property
    def settling_time(self) -> float | None:
        """Time after which the settling criterion holds at every step, or None."""
        from .metrics import settling_time

        return settling_time(self.last_unsettled_step, self.scenario.dt, self.scenario.n_steps)

    def metrics(self) -> dict[str, Any]:
        """The metrics.json quantities (see :func:`usvhunt.metrics.run_metrics`)."""
        if "metrics" not in self._cache:
            from .metrics import run_metrics

            self._cache["metrics"] = run_metrics(self)
        return self._cache["metrics"]

    def to_xarray(self):
        """An ``xarray.Dataset`` with dims (time, vehicle); units and the scenario in attrs."""
        import xarray as xr

        data = {}
        for i, name in enumerate(STATE):
            data[name] = (("time", "vehicle"), self.hunters[..., i])
        for i, name in enumerate(SIGNALS):
            data[name] = (("time", "vehicle"), self.signals[..., i])
        for i, name in enumerate(INVADER_RECORD):
            data[f"invader_{name}"] = (("time",), self.invader[:, i])
        ds = xr.Dataset(
            data,
            coords={"time": self.time, "vehicle": np.arange(self.scenario.n_hunters)},
        )
        for name in ds.data_vars:
            base = name.removeprefix("invader_")
            ds[name].attrs["units"] = _UNITS.get(base, "")
            if base in _LONG_NAMES:
                prefix = "invader " if name.startswith("invader_") else ""
                ds[name].attrs["long_name"] = prefix + _LONG_NAMES[base]
        ds["time"].attrs["units"] = "s"
        ds.attrs.update(
            scenario=self.scenario.name,
            scenario_toml=_scenario_text(self.scenario),
            gains=self.scenario.gains_label,
            metrics_json=json.dumps(self.metrics()),
            conventions="usvhunt docs/conventions.md",
        )
        return ds

    def to_netcdf(self, path) -> None:
        """Write :meth:`to_xarray` as NetCDF, whole or not at all."""
        ds = self.to_xarray()
        with atomic_path(path) as tmp:
            ds.to_netcdf(tmp)

    def to_csv(self, path) -> None:
        """Write a long table (one row per time and vehicle), whole or not at all."""
        frame = self.to_xarray().to_dataframe().reset_index()
        with atomic_path(path) as tmp:
            frame.to_csv(tmp, index=False)


def scenario_rhs(scenario: Scenario):
    """The closed loop of one scenario as ``f(t, y)`` for ODE solvers, and its ``y0``.

    ``y`` is the flat state ``[hunters (N, 8) row-major, invader (8)]``. The compiled
    right-hand side is used as is, so an independent integrator (scipy's ``solve_ivp``)
    checks the RK4 kernel. Sensing by Kalman filter is discrete-time and not supported here.
    """
    if scenario.sensing.kind != "truth":
        raise ConfigError("sensing: a Kalman-filtered scenario has no continuous right-hand side")
    kern = build_kernel(scenario.kernel_config())
    a = scenario_arrays(scenario)
    n = scenario.n_hunters
    args = (
        a.vessel[0], a.slots[0], a.law[0], a.gains[0], a.invader_par[0], a.disturbance[0],
        a.inputs[0], a.env[0], a.estimate[0],
    )  # fmt: skip
    scratch = (np.empty((n, len(SIGNALS))), np.empty(len(INVADER_SIGNALS)), np.empty((n, 4)))

    def rhs(t: float, y: np.ndarray) -> np.ndarray:
        hs = np.ascontiguousarray(y[: 8 * n].reshape(n, 8))
        p = np.ascontiguousarray(y[8 * n :])
        dh, dp = np.empty_like(hs), np.empty_like(p)
        kern.deriv(float(t), hs, p, *args, dh, dp, *scratch)
        return np.concatenate([dh.ravel(), dp])

    return rhs, np.concatenate([a.hunters[0].ravel(), a.invader[0]])


def _scenario_text(scenario: Scenario) -> str:
    try:
        return scenario_to_toml(scenario)
    except ConfigError as exc:
        return f"# not representable as TOML: {exc}"


def simulate(scenario: Scenario, *, record_every: int | None = None) -> SimulationResult:
    """Run one scenario with fixed-step RK4 and record every ``record_every``-th step.

    ``record_every`` defaults to the scenario's. Raises :class:`SimulationDiverged` naming
    the time and the vehicle if the run becomes non-finite or a hunter lands on the invader.
    """
    every = scenario.record_every if record_every is None else record_every
    out = run_batch(
        scenario.kernel_config(),
        scenario_arrays(scenario),
        dt=scenario.dt,
        n_steps=scenario.n_steps,
        record_every=every,
        tol=(scenario.settling.distance, scenario.settling.bearing, scenario.settling.hold),
    )
    reason = failure_reason(out.status[0], scenario.dt)
    if reason is not None:
        code, step, vehicle = (int(v) for v in out.status[0, :3])
        raise SimulationDiverged(
            f"scenario {scenario.name!r}: {reason}",
            time_s=step * scenario.dt,
            vehicle="invader" if vehicle < 0 else vehicle,
            reason="on_invader" if code == engine.ON_INVADER else "diverged",
        )
    return SimulationResult(
        scenario=scenario,
        time=out.time,
        hunters=out.hunters[:, 0],
        invader=out.invader[:, 0],
        signals=out.signals[:, 0],
        min_separation=float(out.stats[0, 0]),
        peak_tau1=float(out.stats[0, 1]),
        peak_tau3=float(out.stats[0, 2]),
        last_unsettled_step=int(out.status[0, 3]),
        path_length=float(out.stats[0, 3]),
        saturated_steps=int(out.stats[0, 4]),
        capture_step=int(out.status[0, 5]),
    )
