"""The compiled closed loop: parts composed into one RK4 kernel over (batch, vehicle) arrays.

:func:`build_kernel` takes a :class:`KernelConfig` — which parts (hunting law, vessel,
invader motion) and options (hunter model, control, autopilot, disturbance, current,
limits, safety, sensing) — and composes them into a :class:`Kernel`:

- ``run_serial`` / ``run_parallel``: fixed-step RK4 over a batch, one scenario at a time,
  the second with ``prange`` over scenarios (two functions because numba keys its disk
  cache on the function, not on ``parallel=``);
- ``run_lanes_serial`` / ``run_lanes_parallel``: the same in blocks of :data:`LANES`
  scenarios whose hunters are vectorised across lanes (2–3× faster for large batches);
- ``deriv``: the right-hand side of one scenario (callable from Python, e.g. by solve_ivp).

Both layouts compose the same parts through :mod:`.compose` (one hunter's and the
invader's right-hand side, written once) and give the same results to the bit; numba
compiles each entry point on its first call. The modules:

==================  ====================================================================
``config.py``       :class:`KernelConfig` and the option parts; what follows from them
``compose.py``      one hunter's and the invader's right-hand side, from the parts
``rk4.py``          the per-scenario RK4 kernel (hunters as rows)
``lanes.py``        the lane kernel (blocks of scenarios, hunters across lanes)
``observe.py``      recording and online metrics (separation, peaks, settling, path)
``integrate.py``    RK4 arithmetic
``screen.py``       the divergence screen and the status codes
``validate.py``     argument checks before the compiled code (plain Python)
==================  ====================================================================

Array layouts (the :class:`~usvhunt.layout.KernelArrays` bundle, :class:`~usvhunt.layout.Span`,
:class:`~usvhunt.layout.Records`) are in :mod:`usvhunt.layout`. Kernels are memoised per
configuration and cached on disk by numba (``_jit.py``), but for compositions with a
user's part.
"""

from __future__ import annotations

from functools import cache

from .._jit import cache_writable
from ..layout import (
    GAINS,
    INVADER_RECORD,
    INVADER_SIGNALS,
    N_INPUTS,
    SIGNALS,
    STATE,
    STATS,
    STATUS,
    TOL,
)
from ..options import ENV
from . import lanes, rk4
from .compose import KINEMATIC_TURN_RATE
from .config import OPTIONS, Kernel, KernelConfig, lanes_supported
from .lanes import LANES
from .screen import DIVERGED, DIVERGENCE_BOUND, MIN_RANGE, OK, ON_INVADER, POSITION_BOUND
from .validate import MAX_STEP, Checked, make_validators

__all__ = [
    "DIVERGED", "DIVERGENCE_BOUND", "ENV", "GAINS", "INVADER_RECORD", "INVADER_SIGNALS",
    "KINEMATIC_TURN_RATE", "LANES", "MAX_STEP", "MIN_RANGE", "N_INPUTS", "OK",
    "ON_INVADER", "OPTIONS", "POSITION_BOUND", "SIGNALS", "STATE", "STATS", "STATUS", "TOL",
    "Kernel", "KernelConfig", "build_kernel", "cache_writable", "lanes_supported",
]  # fmt: skip


def build_kernel(config: KernelConfig | None = None) -> Kernel:
    """Compose and compile the closed loop for ``config`` (memoised per configuration).

    None builds the default :class:`KernelConfig`. The kernel is that of
    ``config.covering`` (:attr:`KernelConfig.covering`), which several configurations share.
    """
    return _build((KernelConfig() if config is None else config).covering)


@cache
def _build(config: KernelConfig) -> Kernel:
    run_serial, run_parallel, deriv = rk4.make_entry_points(config)
    lanes_serial, lanes_parallel = lanes.make_entry_points(config, LANES)
    check_run, check_deriv = make_validators(config)
    return Kernel(
        config=config, deriv=Checked(deriv, check_deriv),
        run_serial=Checked(run_serial, check_run), run_parallel=Checked(run_parallel, check_run),
        run_lanes_serial=Checked(lanes_serial, check_run),
        run_lanes_parallel=Checked(lanes_parallel, check_run),
    )  # fmt: skip
