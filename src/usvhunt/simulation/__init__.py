"""Running scenarios: arrays in, compiled RK4, a frozen result out.

:func:`simulate` runs one :class:`~usvhunt.scenario.Scenario` and returns a
:class:`SimulationResult`. :func:`run_batch` runs many scenarios that share one kernel
configuration, hunter count and time grid, serially or with threads, and is what the
sweeps build on; :class:`BatchStepper` advances such a batch call by call (the RL
environments). All raise :class:`~usvhunt.errors.SimulationDiverged` (or report it per
run) naming the time and the vehicle when a run blows up.

Safety: every argument is checked here before it reaches a compiled kernel
(:func:`check_arrays`; ConfigError naming the argument and the value), and the kernels
check their buffer sizes again, so no input can make them write out of bounds. A run
too large for memory or time is refused up front (:func:`check_run_size`). The compiled
loop runs in pieces of about :data:`PIECE_SECONDS`, so Ctrl-C (KeyboardInterrupt) stops
a run within a fraction of a second; how a run is split changes no bit of its results.

Why dt = 0.01 s by default: with the paper's heading gains the yaw loop has a fast pole
near −117 1/s (docs/errata.md, 10); fixed-step RK4 is stable for λ·dt > −2.79, so dt
must stay below about 0.024 s. dt = 0.01 s leaves a margin and puts the integration
error far below the plotted scales (tests compare with scipy's solve_ivp at tight
tolerance).
"""

from __future__ import annotations

import json
import operator
import os
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from functools import cache
from time import perf_counter
from typing import Any

import numba
import numpy as np

from .. import engine
from ..engine import Kernel, KernelConfig, build_kernel
from ..engine.validate import Checked
from ..errors import (
    ConfigError,
    SimulationDiverged,
    check_bool,
    check_finite,
    check_integer,
    check_positive,
    format_duration,
)
from ..layout import (
    ARRAY_SHAPES,
    INVADER_RECORD,
    INVADER_SIGNALS,
    SIGNALS,
    STATE,
    STATS,
    STATS_START,
    STATUS,
    STATUS_START,
    TOL,
    KernelArrays,
    Rates,
    Records,
    Span,
)
from ..options import ENV
from ..options import kinds as option_kinds
from ..options.sensing import AT as SENSE
from ..options.sensing import ESTIMATE, POSE0, initial_estimate
from ..output import atomic_path
from ..parts import Choice, pack_row
from ..scenario import Scenario, scenario_to_toml

#: The score window's sums of :data:`~usvhunt.layout.STATS`, as ``score_sums`` holds them.
_SCORE_SUMS = ("score_points", "score_in_band", "score_sq_distance", "score_sq_bearing")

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


#: The kernel inputs of B scenarios: the typed bundle the kernels take
#: (:class:`usvhunt.layout.KernelArrays`; shapes there).
BatchArrays = KernelArrays


def law_row(law: Choice, gains: Any, n_hunters: int) -> np.ndarray:
    """The law's kernel row: its packed parameters, then its memory slots (zeros)."""
    row = pack_row(law.part, law.params, gains)
    return np.concatenate([row, np.zeros(law.part.memory_slots(law.params, n_hunters))])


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
    hull, law = scenario.vessel_choice, scenario.law
    return BatchArrays(
        hunters=np.stack([h.initial_state() for h in scenario.hunters])[None],
        invader=scenario.invader.initial_state()[None],
        vessel=pack_row(hull.part, hull.params)[None],
        nominal=scenario.nominal_vessel.as_array()[None],
        slots=scenario.slot_rows()[None],
        law=law_row(law, scenario.gains, n)[None],
        gains=scenario.gains.as_array()[None],
        invader_par=scenario.invader.params(scenario.dt, scenario.n_steps)[None],
        disturbance=dist[None],
        inputs=np.zeros((1, n, engine.N_INPUTS)),
        env=scenario.env_row()[None],
        estimate=initial_estimate(scenario.sensing, n)[None],
        noise=(
            scenario.sensing.draw_noise(scenario.n_steps, scenario.dt, sensing_rng, n)
            if scenario.sensing.kind != "truth"
            else np.zeros((1, 2))
        )[None],
    )


def stack_arrays(parts: Sequence[BatchArrays]) -> BatchArrays:
    """Concatenate batches along the batch axis, zero-padding ragged parameter rows."""
    if not parts:
        raise ConfigError("batch: no scenarios to run")
    out = {}
    for name in BatchArrays._fields:
        arrays = [getattr(p, name) for p in parts]
        shapes = {a.shape[1:] for a in arrays}
        if len(shapes) == 1:  # nothing to pad: one concatenation (np.pad per part took
            out[name] = np.ascontiguousarray(np.concatenate(arrays))  # 90 s for 1e5 envs)
            continue
        shape = tuple(int(s) for s in np.max(list(shapes), axis=0))
        dtype = np.result_type(*{a.dtype for a in arrays})
        full = np.zeros((sum(a.shape[0] for a in arrays), *shape), dtype=dtype)
        row = 0
        for a in arrays:
            full[(slice(row, row + a.shape[0]), *(slice(0, d) for d in a.shape[1:]))] = a
            row += a.shape[0]
        out[name] = full
    return BatchArrays(**out)


@dataclass(frozen=True)
class BatchOutput:
    """What :func:`run_batch` returns: final arrays, records and per-run bookkeeping.

    ``time`` (R,) [s], ``hunters`` (R, B, N, 8), ``invader`` (R, B, 5), ``signals``
    (R, B, N, 7); ``final`` the integrated :class:`BatchArrays`; ``stats`` (B, N_STATS) and
    ``status`` (B, 6) in the :data:`~usvhunt.layout.STATS` and
    :data:`~usvhunt.layout.STATUS` layouts; ``dt`` [s]; ``n_steps`` the absolute step
    count reached.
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


def _n_records(n_steps: int, record_every: int) -> int:
    """``record_steps(n_steps, record_every).size`` without building the array."""
    return n_steps // record_every + 1 + (1 if n_steps % record_every else 0)


# --- the size of a run, refused up front when it cannot be done ---------------------

#: Bytes of one recorded sample per scenario and hunter (8 states + 7 signals, float64),
#: plus the invader's 5 recorded values per scenario (:data:`RECORD_BYTES_PER_RUN`).
RECORD_BYTES_PER_HUNTER = 8 * (len(STATE) + len(SIGNALS))
RECORD_BYTES_PER_RUN = 8 * len(INVADER_RECORD)
#: The largest share of the available memory the records of one call may take.
RECORD_MEMORY_FRACTION = 0.5
#: Records up to this size [bytes] are allowed without asking for the available memory.
SMALL_RECORD_BYTES = 64 * 2**20
#: The throughput :func:`check_run_size` assumes for its time estimate: hunter-steps per
#: second per worker thread, a deliberately low figure, below the slowest built-in's on
#: the per-scenario kernel (docs/performance.md, "Engine throughput"; ``usvhunt speed``
#: measures a machine).
THROUGHPUT_HUNTER_STEPS = 1.0e6
#: The longest run (estimated at :data:`THROUGHPUT_HUNTER_STEPS`) that is attempted [s]:
#: one day. Longer runs are refused with their estimate; split them, or raise this
#: constant deliberately.
MAX_RUN_SECONDS = 86_400.0


@dataclass(frozen=True)
class RunSize:
    """What :func:`check_run_size` estimated: record memory [bytes] and run time [s].

    ``available_bytes`` is −1 when the records were small enough not to ask.
    """

    records: int
    record_bytes: int
    available_bytes: int
    seconds: float


def available_memory() -> int:
    """Memory available to a new allocation [bytes] (psutil, else ``os.sysconf``)."""
    try:
        import psutil

        return int(psutil.virtual_memory().available)
    except (ImportError, OSError):  # pragma: no cover - psutil comes with dask.distributed
        try:
            return int(os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))
        except (ValueError, OSError, AttributeError):
            return 2**63 - 1  # unknown: do not refuse for memory


def check_run_size(
    *,
    batch: int,
    hunters: int,
    n_steps: int,
    record_every: int | None,
    workers: int = 1,
    input_bytes: int = 0,
    chunk: int | None = None,
) -> RunSize:
    """Refuse, before anything is allocated, a run that cannot fit in memory or time.

    ``batch`` scenarios of ``hunters`` hunters for ``n_steps`` steps, recorded every
    ``record_every``-th step (None: the first and the last sample only), on ``workers``
    threads or processes. Raises :class:`~usvhunt.errors.ConfigError` when the records
    ((R, B, N, 15) + (R, B, 5) float64) would take more than
    :data:`RECORD_MEMORY_FRACTION` of :func:`available_memory`, or when the run would
    take longer than :data:`MAX_RUN_SECONDS` at :data:`THROUGHPUT_HUNTER_STEPS` per
    worker; the message gives the GiB or the time needed. ``input_bytes`` adds the
    per-step input tables built before the run (a sampled invader's velocities, the
    sensing noise) to the memory needed. ``chunk`` is the number of scenarios held in
    memory at once (a sweep runs ``batch`` scenarios in chunks; default: all ``batch``):
    the memory is that of ``chunk`` scenarios, the time that of all ``batch``. Returns
    the estimate.
    """
    check_integer("batch", batch, 1)
    check_integer("hunters", hunters, 1)
    check_integer("n_steps", n_steps, 0)
    check_integer("workers", workers, 1)
    check_integer("input_bytes", input_bytes, 0)
    if record_every is not None:
        check_integer("record_every", record_every, 1)
    if chunk is not None:
        check_integer("chunk", chunk, 1)
    return _run_size(batch, hunters, n_steps, record_every, workers, input_bytes, chunk)


def _run_size(
    batch: int, hunters: int, n_steps: int, record_every: int | None, workers: int,
    input_bytes: int, chunk: int | None = None,
) -> RunSize:  # fmt: skip
    """:func:`check_run_size` for arguments already checked."""
    every = max(int(n_steps), 1) if record_every is None else int(record_every)
    records = _n_records(int(n_steps), every)
    held = int(batch) if chunk is None else min(int(chunk), int(batch))
    per_sample = held * (int(hunters) * RECORD_BYTES_PER_HUNTER + RECORD_BYTES_PER_RUN)
    need = records * per_sample + int(input_bytes)
    # Asking the system costs ~0.1 ms, much more than a short advance() of an RL step.
    available = available_memory() if need > SMALL_RECORD_BYTES else -1
    seconds = float(batch) * float(hunters) * float(n_steps)
    seconds /= THROUGHPUT_HUNTER_STEPS * int(workers)
    problems, kinds = [], []
    if available >= 0 and need > RECORD_MEMORY_FRACTION * available:
        how = "first and last only" if record_every is None else f"every {record_every} steps"
        tables = f" and {input_bytes / 2**30:.3g} GiB of input tables" if input_bytes else ""
        kinds.append("large")
        problems.append(
            f"it needs {need / 2**30:.3g} GiB for its records ({records} samples, {how}, of "
            f"{held} run(s) x {hunters} hunter(s){tables}), more than "
            f"{RECORD_MEMORY_FRACTION:g} of the {available / 2**30:.3g} GiB of memory available"
        )
    if seconds > MAX_RUN_SECONDS:
        kinds.append("long")
        problems.append(
            f"{n_steps} step(s) x {batch} run(s) x {hunters} hunter(s) would take about "
            f"{format_duration(seconds)} at {THROUGHPUT_HUNTER_STEPS:.0e} hunter-steps/s per "
            f"worker ({workers} worker(s)), more than the {MAX_RUN_SECONDS / 3600:g} h a run "
            f"may take"
        )
    if problems:
        raise ConfigError(
            f"run too {' and too '.join(kinds)}: " + "; ".join(problems) + "; run fewer "
            "steps (a larger dt or a shorter t_final), fewer runs, or record less often "
            "(record_every)"
        )
    return RunSize(records, need, available, seconds)


# --- argument checks before anything reaches a compiled kernel -----------------------


_SHAPE, _DTYPE = operator.attrgetter("shape"), operator.attrgetter("dtype")


#: The shape of every :class:`BatchArrays` field (:data:`usvhunt.layout.ARRAY_SHAPES`):
#: ints are fixed sizes, names sizes shared across fields (B scenarios, N hunters) or free
#: (the parts' row widths, the estimate's width E, checked by :func:`check_arrays`, M, K).
_SHAPES = {
    name: tuple({"N_ENV": len(ENV)}.get(d, d) for d in dims) for name, dims in ARRAY_SHAPES.items()
}
#: Fields that must hold finite numbers (``env`` but for the entries its options declare
#: may be +inf, e.g. an actuator limit that is off; ``invader_par`` too, but for its
#: heading column, which is NaN when the heading follows the course; ``estimate`` is NaN
#: before the first fix).
_FINITE = ("hunters", "invader", "vessel", "nominal", "slots", "law", "gains", "disturbance",
           "inputs", "env", "noise")  # fmt: skip


@cache
def _env_infinite() -> np.ndarray:
    """Columns of the environment row that may be +inf (the options' ``env_infinite``).

    Built once (the options are fixed at import) and read-only.
    """
    mask = np.array(
        [e in k.env_infinite for k in option_kinds().values() for e in k.env], dtype=bool
    )
    mask.setflags(write=False)
    return mask


def _first_bad(name: str, a: np.ndarray, bad: np.ndarray) -> ConfigError:
    idx = tuple(int(i) for i in np.argwhere(bad)[0])
    return ConfigError(f"{name}[{', '.join(map(str, idx))}] must be finite, got {float(a[idx])!r}")


def check_arrays(config: KernelConfig, arrays: Any, *, values: bool = True) -> tuple[int, int]:
    """Check ``arrays`` against the kernel layout of ``config``; returns (B, N).

    Every field must be a C-contiguous, writeable float64 ``numpy.ndarray`` of the shape
    in :mod:`usvhunt.engine` (B ≥ 1 scenarios, N ≥ 1 hunters shared by all fields), and
    ``invader_par`` at least as long as the invader model's row. With ``values``, the
    entries are checked too: finite (see ``_FINITE``), a sampled invader's step h > 0, a
    Kalman filter's ``sense_every`` a whole number ≥ 1. Raises ConfigError naming the
    field and the value.
    """
    if not isinstance(arrays, BatchArrays):
        raise ConfigError(f"arrays must be a BatchArrays, got {type(arrays).__name__}")
    sizes: dict[str, int] = {}
    for name, shape in _SHAPES.items():
        a = getattr(arrays, name)
        if not isinstance(a, np.ndarray):
            raise ConfigError(f"{name} must be a numpy array, got {type(a).__name__}")
        if a.dtype != np.float64:
            raise ConfigError(f"{name} must have dtype float64, got {a.dtype}")
        want = "(" + ", ".join(map(str, shape)) + ")" if a.ndim != len(shape) else ""
        if want:
            raise ConfigError(f"{name} must have shape {want}, got {a.shape}")
        for axis, (size, got) in enumerate(zip(shape, a.shape, strict=True)):
            if isinstance(size, int):
                ok = got == size
            else:
                ok = sizes.setdefault(size, got) == got
            if not ok:
                want = "(" + ", ".join(map(str, shape)) + ")"
                raise ConfigError(
                    f"{name} must have shape {want}, got {a.shape} (axis {axis}; B = "
                    f"{sizes.get('B')} scenarios and N = {sizes.get('N')} hunters from hunters)"
                )
        if not a.flags.c_contiguous or not a.flags.writeable:
            raise ConfigError(f"{name} must be a C-contiguous, writeable array")
    b, n = sizes["B"], sizes["N"]
    if b < 1 or n < 1:
        raise ConfigError(f"arrays must hold at least one scenario and one hunter, got {b}, {n}")
    width = arrays.estimate.shape[1]
    need = POSE0 + 3 * n if config.sensing == "bearing" else len(ESTIMATE)
    if width != need:
        raise ConfigError(
            f"estimate must have shape (B, {need}) for sensing {config.sensing!r}, got "
            f"{arrays.estimate.shape}"
        )
    model = config.invader_model
    p = arrays.invader_par
    for name, part in (("invader_par", config.invader), ("law", config.law),
                       ("vessel", config.vessel)):  # fmt: skip
        width = getattr(arrays, name).shape[1]
        if width < part.min_params:
            raise ConfigError(
                f"{name} must have at least {part.min_params} columns for the "
                f"{part.KIND} {part.key!r}, got {width}"
            )
    if config.disturbance == "multisine" and arrays.disturbance.shape[3] < 1:
        raise ConfigError("disturbance must have at least one component (M >= 1)")
    if not values:
        return b, n
    for name in _FINITE:
        a = getattr(arrays, name)
        bad = ~np.isfinite(a)
        if name == "env":  # e.g. no actuator limit is +inf
            bad &= ~(_env_infinite() & (a == np.inf))
        if bad.any():
            raise _first_bad(name, a, bad)
    bad = ~np.isfinite(p)
    bad[:, 0] &= ~np.isnan(p[:, 0])
    if bad.any():
        raise _first_bad("invader_par", p, bad)
    if model == "sampled" and not (p[:, 1] > 0).all():
        k = int(np.argmin(p[:, 1] > 0))
        raise ConfigError(f"invader_par[{k}, 1] (the sampling step) must be > 0, got {p[k, 1]!r}")
    if config.sensing == "kalman":
        every = arrays.env[:, SENSE]
        bad = (every < 1) | (every != np.round(every)) | (every > engine.MAX_STEP)
        if bad.any():
            k = int(np.argmax(bad))
            raise ConfigError(
                f"env[{k}, {SENSE}] (sense_every) must be a whole number >= 1, got {every[k]!r}"
            )
    return b, n


def _check_reach(config: KernelConfig, arrays: BatchArrays, dt: float, last: int) -> None:
    """The per-step tables must reach step ``last``: sampled velocities, sensing noise."""
    if config.invader_model == "sampled":
        samples = (arrays.invader_par.shape[1] - 2) // 2
        if samples < 2 * last + 1:
            raise ConfigError(
                f"invader_par: the sampled invader velocity covers {samples} half-steps, "
                f"the run needs {2 * last + 1} (t = {last * dt:g} s)"
            )
    if config.sensing in ("kalman", "bearing"):
        fixes = last // np.maximum(arrays.env[:, SENSE], 1).astype(np.int64) + 1
        if config.sensing == "bearing":  # the cue, then 2 rows per hunter and fix
            fixes = 1 + 2 * arrays.hunters.shape[1] * fixes
        if arrays.noise.shape[1] < fixes.max():
            raise ConfigError(
                f"noise: {arrays.noise.shape[1]} position fixes drawn, the run needs "
                f"{int(fixes.max())} (t = {last * dt:g} s)"
            )


def _check_tol(tol: Any) -> np.ndarray:
    """``tol`` as (distance [m], bearing [rad], hold [s]), checked (the kernel row's first 3)."""
    if isinstance(tol, str | bytes) or not hasattr(tol, "__len__") or len(tol) not in (2, 3):
        raise ConfigError(f"tol must be (distance, bearing[, hold]), got {tol!r}")
    names = ("tol distance", "tol bearing", "tol hold")
    values = [check_finite(nm, v) for nm, v in zip(names, tol, strict=False)]
    if values[0] <= 0 or values[1] <= 0 or (len(values) > 2 and values[2] < 0):
        raise ConfigError(f"tol must be (distance > 0, bearing > 0[, hold >= 0]), got {tol!r}")
    return np.array([values[0], values[1], values[2] if len(values) > 2 else 0.0])


#: Pieces: :meth:`BatchStepper.advance` runs the compiled loop in calls of about this
#: many seconds, so that Python sees a Ctrl-C (KeyboardInterrupt) between two of them,
#: within a fraction of a second; the results do not depend on the split.
PIECE_SECONDS = 0.05
#: Hunter-steps (B·N·steps) of the first piece of a call, before any timing is known.
PIECE_START_WORK = 100_000


#: The smallest batch for which :meth:`BatchStepper.advance` picks the lane kernel by
#: itself: one full block. A partial block is shorter than the trip count LLVM's vectorised
#: loop needs and runs scalar, no faster than the per-scenario kernel (docs/performance.md,
#: "Where the lane kernel pays").
LANES_MIN = engine.LANES


def use_lanes(kernel: Kernel, batch: int, lanes: bool | None) -> bool:
    """Whether a batch of ``batch`` scenarios runs on the lane kernels of ``kernel``.

    The lane kernels integrate blocks of :data:`~usvhunt.engine.LANES` scenarios
    vectorised across lanes.

    ``lanes`` True or False asks for blocks of LANES or of one scenario (any configuration;
    the results are the same to the bit); None picks blocks where the configuration's
    parts vectorise (:attr:`~usvhunt.engine.KernelConfig.lanes`) and ``batch`` ≥
    :data:`LANES_MIN`.
    """
    if lanes is not None:
        check_bool("lanes", lanes)
        return bool(lanes)
    return kernel.config.lanes and batch >= LANES_MIN


def default_threads(batch: int) -> int:
    """Threads (numba) for ``batch`` scenarios stepped in short calls (envs, steppers).

    All of them from :data:`LANES_MIN` scenarios on, else 1: on a small batch a parallel
    region costs more than it saves.
    """
    return numba.config.NUMBA_NUM_THREADS if batch >= LANES_MIN else 1


class BatchStepper:
    """Advance B scenarios in pieces with the one compiled kernel (RL envs, interactive use).

    Holds the integrated arrays (``work``), the absolute step count and the kernel's
    accumulating ``stats`` and ``status`` (layouts in :mod:`usvhunt.layout`). Change
    ``work.inputs`` between calls to drive the ``"forces"``/``"references"`` controls.
    However a run is split into :meth:`advance` calls (and each call into compiled
    pieces), its states, records, metrics and status are the same to the bit as in one
    call: each step point is observed once, when it is first evaluated (so the point
    where a call starts counts with the ``inputs`` of the call that ended on it), and a
    scenario that failed stays stopped where it failed.

    Every argument is checked before it reaches the kernel (:func:`check_arrays`,
    ConfigError naming it). A call interrupted by an exception such as
    KeyboardInterrupt leaves the stepper at an undefined step: it then refuses to go on.
    """

    def __init__(
        self,
        config: KernelConfig,
        arrays: BatchArrays,
        *,
        dt: float,
        tol: tuple[float, ...] = (0.1, 0.05, 0.0),
        score_from: int | None = None,
    ) -> None:
        if not isinstance(config, KernelConfig):
            raise ConfigError(f"config must be a KernelConfig, got {type(config).__name__}")
        self.dt = check_positive("dt", dt)
        check_arrays(config, arrays)
        tol_row = _check_tol(tol)
        self.kernel = build_kernel(config)
        self.work = arrays.copy()
        # With a user part, the start is kept: a run that fails is diagnosed there by the
        # parts' contracts (check_user_parts), which name the entry or value to blame. A
        # healthy run compiles no checker (a warm run with a user law compiles nothing).
        self._start = None if config.builtin else arrays.copy()
        self.step = 0
        b = self.work.batch
        self.stats = np.tile(STATS_START, (b, 1))
        self.status = np.tile(STATUS_START, (b, 1))
        hold_steps = round(tol_row[2] / self.dt)
        if hold_steps > engine.MAX_STEP:
            raise ConfigError(f"tol hold ({tol_row[2]!r} s) is beyond any run at dt = {dt!r}")
        # The score window's sums (STATS) run from step score_from on; None: no window.
        if score_from is None:
            score_from = engine.MAX_STEP + 1
        check_integer("score_from", score_from, 0, engine.MAX_STEP + 1)
        self.tol = np.array([tol_row[0], tol_row[1], hold_steps, score_from], dtype=float)
        self._observed = False  # whether the point at self.step has been observed
        self._broken = False
        # The layout last checked (_check_state): the copies made here are C-contiguous,
        # writeable and laid out like the arrays just checked.
        self._checked: tuple = self._layout()

    def _layout(self) -> tuple | None:
        """What the layout checks of :meth:`_check_state` depend on, cheaply compared.

        (The compiled entry points check every size again, so this only decides when to
        repeat the checks that give the friendlier messages.)
        """
        w = self.work
        arrays = (*w, self.stats, self.status, self.tol)
        try:
            return (id(w), *map(id, arrays), *map(_SHAPE, arrays), *map(_DTYPE, arrays))
        except AttributeError:
            return None  # not an array: the full check names it

    def _check_state(self) -> None:
        """The stepper's own buffers: a user may have replaced or reshaped them.

        The layout is checked again only when it changed since the last check (an RL
        step's advance() is a few tens of µs of compiled work).
        """
        layout = self._layout()
        if layout is None or layout != self._checked:
            check_arrays(self.kernel.config, self.work, values=False)
            b = self.work.hunters.shape[0]
            for name, a, shape, dtype in (
                ("stats", self.stats, (b, len(STATS)), np.float64),
                ("status", self.status, (b, len(STATUS)), np.int64),
                ("tol", self.tol, (len(TOL),), np.float64),
            ):
                if not isinstance(a, np.ndarray) or a.shape != shape or a.dtype != dtype:
                    raise ConfigError(
                        f"BatchStepper.{name} must be a {dtype.__name__} {shape} array"
                    )
                if not a.flags.c_contiguous or not a.flags.writeable:
                    raise ConfigError(f"BatchStepper.{name} must be C-contiguous and writeable")
            self._checked = layout
        if not np.isfinite(self.work.inputs).all():
            raise _first_bad("inputs", self.work.inputs, ~np.isfinite(self.work.inputs))
        check_integer("BatchStepper.step", self.step, 0, engine.MAX_STEP)

    def entry(self, *, parallel: bool, lanes: bool | None = None) -> tuple[Any, bool]:
        """The kernel entry point a call runs: ``(entry, lane)``, the one choice of layout.

        ``lanes`` as for :func:`use_lanes` (None: the lane kernel where the configuration
        vectorises and the batch has at least :data:`LANES_MIN` scenarios); ``parallel``
        the entry that spreads scenarios over numba threads. The RL environments' core
        (:class:`usvhunt.envs.BatchCore`) calls the entry it returns step by step.
        """
        k = self.kernel
        lane = use_lanes(k, self.work.batch, lanes)
        if lane:
            return (k.run_lanes_parallel if parallel else k.run_lanes_serial), True
        return (k.run_parallel if parallel else k.run_serial), False

    def advance(
        self,
        n_steps: int,
        *,
        record_every: int | None = None,
        parallel: bool = False,
        threads: int | None = None,
        lanes: bool | None = None,
        piece_steps: int | None = None,
    ) -> BatchOutput:
        """Integrate ``n_steps`` more steps; record every ``record_every``-th (None: ends).

        ``lanes`` picks the lane kernel (hunters vectorised across scenarios, the same
        results to the bit); None uses it where the configuration has one and the batch
        has at least :data:`LANES_MIN` scenarios. ``parallel`` spreads the scenarios over
        ``threads`` numba threads (None: all). The compiled loop runs in pieces of about
        :data:`PIECE_SECONDS` each, so that a KeyboardInterrupt stops the call within a
        fraction of a second; ``piece_steps`` fixes the steps per piece instead (the last
        one shorter; ``n_steps`` makes it one compiled call, which Ctrl-C cannot stop).
        The split changes no result.
        """
        if self._broken:
            raise ConfigError(
                "BatchStepper: an earlier advance() was interrupted, its state is undefined; "
                "start a new BatchStepper"
            )
        check_integer("n_steps", n_steps, 0, engine.MAX_STEP - self.step)
        if record_every is not None:
            check_integer("record_every", record_every, 1)
        check_bool("parallel", parallel)
        if threads is not None:
            check_integer("threads", threads, 1, numba.config.NUMBA_NUM_THREADS)
        if piece_steps is not None:
            check_integer("piece_steps", piece_steps, 1)
        self._check_state()
        w = self.work
        b, n = w.hunters.shape[:2]
        n_steps = int(n_steps)
        every = max(n_steps, 1) if record_every is None else int(record_every)
        _check_reach(self.kernel.config, w, self.dt, self.step + n_steps)
        _run_size(b, n, n_steps, every, 1, 0)
        k = self.kernel
        run, _ = self.entry(parallel=parallel, lanes=lanes)
        start = self.step
        time = (start + record_steps(n_steps, every)) * self.dt
        r = time.size
        rec_h = np.full((r, b, n, len(STATE)), np.nan)
        rec_p = np.full((r, b, len(INVADER_RECORD)), np.nan)
        rec_s = np.full((r, b, n, len(SIGNALS)), np.nan)
        records = Records(rec_h, rec_p, rec_s)
        fixed = piece_steps is not None
        piece = int(piece_steps) if fixed else max(1, PIECE_START_WORK // (b * n))
        previous = numba.get_num_threads() if parallel else 0
        try:
            if parallel:
                numba.set_num_threads(threads or numba.config.NUMBA_NUM_THREADS)
            done = 0
            while True:
                m = min(piece, n_steps - done)
                observe_first = 0 if self._observed else 1
                t0 = perf_counter()
                span = Span(self.step, m, self.dt, start, every, start + n_steps, observe_first)
                run_kernel(k, run, w, span, self.tol, records, self.stats, self.status)
                elapsed = perf_counter() - t0
                self.step += m
                self._observed = True
                done += m
                if done >= n_steps:
                    break
                if not fixed:  # aim the next piece at PIECE_SECONDS, at most 4x longer
                    piece = int(max(1, min(4 * m, m * PIECE_SECONDS / max(elapsed, 1e-6))))
        except _PartFailed:
            self._broken = True  # a user part raised in the kernel (run_kernel)
            raise
        except ConfigError:
            raise  # refused by the kernel's own checks before it integrated anything
        except BaseException:
            self._broken = True
            raise
        finally:
            if parallel:
                numba.set_num_threads(previous)
        failed = np.flatnonzero(self.status[:, 0])
        if self._start is not None and failed.size:
            check_user_parts(k.config, self._start, int(failed[0]))
        if not k.config.law.builtin:
            _check_user_errors(k.config, time, rec_s, self.status)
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
    piece_steps: int | None = None,
    score_window: float = 30.0,
) -> BatchOutput:
    """Integrate B scenarios with the kernel for ``config`` from t = 0 (``arrays`` untouched).

    ``score_window`` [s]: the score sums of :data:`~usvhunt.layout.STATS` cover the step
    points of the last ``score_window`` seconds (:func:`score_from_step`; the metrics'
    :data:`~usvhunt.simulation.metrics.SCORE_WINDOW_S`).

    ``record_every=None`` records only the first and the last sample (metrics only, no
    trajectories kept). ``parallel`` spreads scenarios over ``threads`` numba threads.
    ``tol`` is (max|e_l| [m], max|e_α| [rad]) and optionally the capture hold [s] (0).
    ``lanes`` and ``piece_steps``: see :meth:`BatchStepper.advance`. Every argument is
    checked first (ConfigError naming it), and a run too large for memory or time is
    refused (:func:`check_run_size`) before anything is allocated.
    """
    if not isinstance(arrays, BatchArrays):
        raise ConfigError(f"arrays must be a BatchArrays, got {type(arrays).__name__}")
    check_integer("n_steps", n_steps, 0, engine.MAX_STEP)
    if record_every is not None:
        check_integer("record_every", record_every, 1)
    if isinstance(arrays.hunters, np.ndarray) and arrays.hunters.ndim == 3:
        b, n = arrays.hunters.shape[:2]
        check_run_size(batch=max(b, 1), hunters=max(n, 1), n_steps=n_steps,
                       record_every=record_every)  # fmt: skip
    check_positive("dt", dt)  # before the window is counted in steps of it
    check_positive("score_window", score_window)
    stepper = BatchStepper(
        config, arrays, dt=dt, tol=tol, score_from=score_from_step(n_steps, dt, score_window)
    )
    return stepper.advance(
        n_steps, record_every=record_every, parallel=parallel, threads=threads, lanes=lanes,
        piece_steps=piece_steps,
    )  # fmt: skip


def score_from_step(n_steps: int, dt: float, window: float) -> int:
    """The first step of the score window: step points k ≥ n_steps − round(window/dt).

    The window holds the points t_k = k·dt with t_k ≥ T − ``window`` (T = n_steps·dt), the
    whole run when it is shorter.
    """
    return max(0, n_steps - round(window / dt))


class _PartFailed(ConfigError):
    """A user part raised inside a kernel (:func:`run_kernel`): the state is undefined."""


def run_kernel(
    kernel: Kernel, run: Any, arrays: BatchArrays, span: Span, tol: np.ndarray,
    records: Records, stats: np.ndarray, status: np.ndarray,
) -> None:  # fmt: skip
    """Call the entry point ``run`` of ``kernel`` (checked, or its compiled function).

    A kernel of built-in parts is called as it is. With a user part, whatever the part
    raises ends in one ConfigError naming the user parts and the exception, in every
    layout: an index beyond an array (user parts are compiled with bounds checks), a
    division by zero, an exception of its own. numba's parallel kernels turn an exception
    raised in a thread into ``SystemError``: the call is then repeated from the state it
    started from on the serial kernel of the same layout, which raises the part's own
    exception. (That costs a copy of the arrays per call, for user parts on many threads
    only.)
    """
    config = kernel.config
    if config.builtin:
        run(arrays, span, tol, records, stats, status)
        return
    if isinstance(run, Checked):
        run.check(arrays, span, tol, records, stats, status)  # ConfigError: nothing ran
        run = run.compiled
    lanes = run is kernel.run_lanes_parallel.compiled
    threaded = lanes or run is kernel.run_parallel.compiled
    saved = (arrays.copy(), stats.copy(), status.copy()) if threaded else None
    try:
        try:
            run(arrays, span, tol, records, stats, status)
        except SystemError:
            if saved is None:
                raise
            for now, before in zip((*arrays, stats, status), (*saved[0], *saved[1:]), strict=True):
                np.copyto(now, before)
            serial = (kernel.run_lanes_serial if lanes else kernel.run_serial).compiled
            serial(arrays, span, tol, records, stats, status)
            raise  # the serial kernel did not raise: the parallel kernel's own error
    except IndexError as exc:  # only a user's part is compiled with bounds checks
        raise _PartFailed(
            f"a user part indexed beyond an array ({_user_parts(config)}): "
            f"{exc}; check its parameter row (pack) against what it reads"
        ) from None
    except Exception as exc:  # raised by the user's compiled code: name the parts
        raise _PartFailed(
            f"a user part raised {type(exc).__name__} in the kernel ({_user_parts(config)}): {exc}"
        ) from None


def _check_user_errors(
    config: KernelConfig, time: np.ndarray, signals: np.ndarray, status: np.ndarray
) -> None:
    """A user law's recorded errors (e_l, e_α) must be finite (ConfigError naming them).

    They settle a run and are its metrics; NaN there would give a run that never settles
    and metrics without values. Checked on the recorded samples of the scenarios that did
    not fail (a failed one's records end in NaN), so the time named is the first recorded
    sample with a non-finite error.
    """
    ok = status[:, 0] == engine.OK
    errs = signals[:, ok, :, :2]
    bad = ~np.isfinite(errs)
    if not bad.any():
        return
    r, b, i, c = (int(v[0]) for v in np.nonzero(bad))
    scenario = int(np.flatnonzero(ok)[b])
    from ..parts import reference

    raise ConfigError(
        f"law {reference(config.law)!r}: errors gave {('e_l', 'e_alpha')[c]} = "
        f"{float(errs[r, b, i, c])!r} for hunter {i} of scenario {scenario} at t = "
        f"{float(time[r]):.2f} s (the first recorded sample); a law's errors must be finite"
    )


def check_user_parts(config: KernelConfig, arrays: BatchArrays, b: int = 0) -> None:
    """The contract of each user part of ``config`` at scenario ``b``'s state (ConfigError).

    :func:`usvhunt.parts.check_contract` with the scenario's own rows and states at t = 0,
    run by :class:`BatchStepper` when a scenario with a user part failed: a part that
    raises, returns a non-finite value or leaves an entry of its outputs unwritten is
    named with the entry, whatever the batch and its chunking. (In the kernels a user
    invader's unwritten entry is NaN, which the divergence screen stops, at any time.)
    """
    from ..parts import Probe, check_contract

    probe = Probe(
        0.0, 0, arrays.hunters[b], arrays.invader[b], arrays.slots[b],
        (0.0,) * 6, arrays.nominal[b], arrays.env[b],
    )  # fmt: skip
    invader = config.invader
    target = check_contract(invader, probe=probe, row=arrays.invader_par[b])
    probe = replace(probe, target=target)
    if not config.vessel.builtin and config.hunter_model != "kinematic":
        check_contract(config.vessel, probe=probe, row=arrays.vessel[b])
    if not config.law.builtin:
        check_contract(config.law, probe=probe, row=arrays.law[b])


def _user_parts(config: KernelConfig) -> str:
    """``"law my_laws:spacing, vessel my_hulls:barge"``: the user parts of ``config``."""
    from ..parts import reference

    users = [p for p in (config.law, config.vessel, config.invader) if not p.builtin]
    return ", ".join(f"{p.KIND} {reference(p)}" for p in users)


def failure_reason(
    status_row: np.ndarray, dt: float, config: KernelConfig | None = None
) -> str | None:
    """A sentence saying when and which vehicle failed, or None for a clean run.

    With ``config``, a composition with user parts names them (the likeliest cause of a
    non-finite state is a part that returned NaN).
    """
    code, step, vehicle = int(status_row[0]), int(status_row[1]), int(status_row[2])
    if code == engine.OK:
        return None
    who = "the invader" if vehicle < 0 else f"hunter {vehicle}"
    t = step * dt
    if code == engine.ON_INVADER:
        return f"{who} reached the invader's position at t = {t:.2f} s (bearing undefined)"
    users = _user_parts(config) if config is not None else ""
    blame = f"; the run uses user parts ({users}): check what they return" if users else ""
    if users and vehicle < 0 and config is not None and not config.invader.builtin:
        blame += " (an entry of dp or out that the invader's rates leaves unwritten is NaN)"
    return f"{who} diverged (non-finite or runaway state) at t = {t:.2f} s{blame}"


@dataclass(frozen=True)
class SimulationResult:
    """One run, recorded: time-major arrays with the vehicle axis second.

    ``time`` (T,) s; ``hunters`` (T, N, 8) in :data:`~usvhunt.engine.STATE` order;
    ``invader`` (T, 5) in :data:`~usvhunt.engine.INVADER_RECORD` order
    ``[x, y, ψ, vx, vy]``; ``signals`` (T, N, 7) in :data:`~usvhunt.engine.SIGNALS` order.
    ``min_separation`` [m], ``peak_tau1`` [N], ``peak_tau3`` [N·m], ``path_length`` [m]
    (all hunters) and ``saturated_steps`` are taken over every RK4 step; ``effort_sum`` is
    the kernels' Σ over the step points of Σ_i (τ1² + τ3²), the first with weight ½
    (:func:`usvhunt.simulation.metrics.control_effort` makes it the trapezoid rule);
    ``last_unsettled_step`` is the last step at which the settling criterion failed (−1:
    never) and ``capture_step`` the step at which it had held for the capture hold time
    (−1: not captured). ``score_sums`` are the score window's sums of the kernels
    (``score_points``, ``score_in_band``, ``score_sq_distance``, ``score_sq_bearing`` of
    :data:`~usvhunt.layout.STATS`; :func:`usvhunt.simulation.metrics.score_metrics`).
    ``estimate`` is the invader estimator's final row (:mod:`usvhunt.options.sensing`;
    limited sensing keeps its track's bookkeeping there), None if not kept.
    ``obstacle_clearance`` [m] and ``obstacle_contacts`` are the obstacles' watch
    (:mod:`usvhunt.options.obstacles`; +inf and 0 without obstacles).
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
    effort_sum: float = 0.0
    score_sums: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
    estimate: np.ndarray | None = field(default=None, repr=False, compare=False)
    obstacle_clearance: float = float("inf")
    obstacle_contacts: int = 0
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
        """Settling time [s], as in metrics.json: the scenario's hold honoured.

        See :func:`usvhunt.simulation.metrics.settling_time`; None when the run has not settled.
        """
        return self.metrics()["settling_time_s"]

    def metrics(self) -> dict[str, Any]:
        """The metrics.json quantities (see :func:`usvhunt.simulation.metrics.run_metrics`)."""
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
        """Write a long table (one row per time and vehicle), whole or not at all.

        Column headers carry the units, e.g. ``time [s]``, ``x [m]``, ``tau3 [N m]``,
        ``invader_vx [m/s]`` (``vehicle`` is the hunter index).
        """
        ds = self.to_xarray()
        frame = ds.to_dataframe().reset_index()
        units = {name: ds[name].attrs.get("units", "") for name in frame.columns}
        frame.columns = [f"{c} [{units[c]}]" if units[c] else c for c in frame.columns]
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
    y0 = np.concatenate([a.hunters[0].ravel(), a.invader[0]])
    out = Rates(
        np.empty((n, len(STATE))), np.empty(len(STATE)), np.empty((n, len(SIGNALS))),
        np.empty(len(INVADER_SIGNALS)), np.empty((n, 4)),
    )  # fmt: skip

    def rhs(t: float, y: np.ndarray) -> np.ndarray:
        a.hunters[0] = y[: 8 * n].reshape(n, 8)
        a.invader[0] = y[8 * n :]
        kern.deriv(float(t), a, 0, out)
        return np.concatenate([out.hunters.ravel(), out.invader])

    return rhs, y0


def _scenario_text(scenario: Scenario) -> str:
    try:
        return scenario_to_toml(scenario)
    except ConfigError as exc:
        return f"# not representable as TOML: {exc}"


def simulate(
    scenario: Scenario, *, record_every: int | None = None, piece_steps: int | None = None
) -> SimulationResult:
    """Run one scenario with fixed-step RK4 and record every ``record_every``-th step.

    ``record_every`` (an integer ≥ 1) defaults to the scenario's; ``piece_steps`` fixes
    the steps per compiled call (:meth:`BatchStepper.advance`; no effect on the result).
    A run too large for memory or time is refused first (:func:`check_run_size`,
    ConfigError). Ctrl-C stops the run within a fraction of a second (KeyboardInterrupt).
    Raises :class:`SimulationDiverged` naming the time and the vehicle (``"invader"`` for
    the invader) if the run becomes non-finite or runaway (:mod:`usvhunt.engine`'s
    divergence screen) or a hunter lands on the invader.
    """
    if not isinstance(scenario, Scenario):
        raise ConfigError(f"scenario must be a Scenario, got {type(scenario).__name__}")
    every = scenario.record_every if record_every is None else record_every
    check_integer("record_every", every, 1)
    n = scenario.n_steps
    tables = (2 * n + 1) * 16 if scenario.invader.model == "sampled" else 0
    if scenario.sensing.kind != "truth":
        rows = n // scenario.sensing.every(scenario.dt) + 1
        if scenario.sensing.kind == "bearing":
            rows = 1 + 2 * scenario.n_hunters * rows
        tables += rows * 16
    check_run_size(
        batch=1, hunters=scenario.n_hunters, n_steps=n, record_every=every, input_bytes=tables
    )
    config = scenario.kernel_config()  # once: resolving the parts is not free
    out = run_batch(
        config,
        scenario_arrays(scenario),
        dt=scenario.dt,
        n_steps=scenario.n_steps,
        record_every=every,
        tol=(scenario.settling.distance, scenario.settling.bearing, scenario.settling.hold),
        piece_steps=piece_steps,
    )
    reason = failure_reason(out.status[0], scenario.dt, config)
    if reason is not None:
        code, step, vehicle = (int(v) for v in out.status[0, :3])
        raise SimulationDiverged(
            f"scenario {scenario.name!r}: {reason}",
            time_s=step * scenario.dt,
            vehicle="invader" if vehicle < 0 else vehicle,
            reason="on_invader" if code == engine.ON_INVADER else "diverged",
        )
    stats, status = out.stats[0], out.status[0]  # host side: entries by name
    return SimulationResult(
        scenario=scenario,
        time=out.time,
        hunters=out.hunters[:, 0],
        invader=out.invader[:, 0],
        signals=out.signals[:, 0],
        min_separation=float(stats[STATS.index("min_separation")]),
        peak_tau1=float(stats[STATS.index("peak_tau1")]),
        peak_tau3=float(stats[STATS.index("peak_tau3")]),
        last_unsettled_step=int(status[STATUS.index("last_unsettled_step")]),
        path_length=float(stats[STATS.index("path_length")]),
        saturated_steps=int(stats[STATS.index("saturated_steps")]),
        capture_step=int(status[STATUS.index("capture_step")]),
        effort_sum=float(stats[STATS.index("effort_sum")]),
        score_sums=tuple(float(stats[STATS.index(c)]) for c in _SCORE_SUMS),
        estimate=out.final.estimate[0].copy(),
        obstacle_clearance=float(stats[STATS.index("obstacle_clearance")]),
        obstacle_contacts=int(stats[STATS.index("obstacle_contacts")]),
    )
