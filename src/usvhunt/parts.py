"""Parts: the kinds of thing a closed loop is composed of, and how a user brings their own.

A *part* is one piece of the closed loop with one documented compiled signature per kind.
The engine (:mod:`usvhunt.engine`) composes the kernels from the parts a scenario names and
knows nothing about any particular law, hull or target: the paper's are parts like any
other, registered under short names, and a user's part, written in their own module, is
used the same way.

Three kinds can come from a user (each a frozen dataclass below, holding plain Python
functions that numba compiles, and a parameter dataclass):

- :class:`HuntingLaw` — the guidance law: from the hunter's state and what it believes of
  the invader, the desired earth-frame velocity V_id and its rate (the paper's eq. (17):
  :data:`usvhunt.laws.paper.PAPER_LAW`);
- :class:`VesselModel` — the hull: body accelerations from body velocities and inputs
  (eq. (2): :data:`usvhunt.hulls.paper.PAPER_VESSEL`);
- :class:`InvaderMotion` — the invader's motion (eq. (3) and §4, and an evasive vessel:
  :mod:`usvhunt.invaders.motion`).

The options a scenario switches on (disturbance, current, actuator limits, safety filter,
sensing, autopilot) are :class:`Option` parts of the same form, defined in their modules.
What a scenario's composition implies — its kernel key, whether it has a lane kernel, its
named features and the metrics those add — is derived from its parts
(:func:`usvhunt.engine.KernelConfig.parts`), in no other place.

Naming a part: built-ins by their short names (``"paper"``, ``"evasive"``); any other part
as ``"module:attribute"``, imported with :func:`resolve` (the module must be importable: on
``PYTHONPATH``, in the current directory, or beside the scenario or spec file naming it,
:func:`look_in`). A user part's identity is its source (:func:`source_digest_of`): the
digest keys its compiled code and its disk cache, and sweeps record it.
"""

from __future__ import annotations

import contextlib
import dataclasses
import difflib
import hashlib
import importlib
import importlib.util
import io
import pkgutil
import sys
import types
import weakref
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np

from . import _jit
from .errors import ConfigError, check_integer

#: Where the user functions of a part come from in error messages.
_USER = "user part"


def _describe(fn: Callable) -> str:
    return f"{getattr(fn, '__module__', '?')}.{getattr(fn, '__qualname__', repr(fn))}"


def _python_function(fn: Any, what: str) -> Callable:
    """The plain Python function behind ``fn`` (a numba dispatcher's ``py_func`` too)."""
    fn = getattr(fn, "py_func", fn)
    if not callable(fn) or not hasattr(fn, "__code__"):
        raise ConfigError(f"{what} must be a Python function, got {fn!r}")
    return fn


def default_pack(params: Any) -> np.ndarray:
    """A parameter dataclass as a float row: its fields in order (numbers only)."""
    if not dataclasses.is_dataclass(params):
        raise ConfigError(f"parameters must be a dataclass instance, got {params!r}")
    row = []
    for f in dataclasses.fields(params):
        value = getattr(params, f.name)
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ConfigError(
                f"{type(params).__name__}.{f.name}: the default packing takes numbers only, "
                f"got {value!r}; give the part a pack function"
            )
        row.append(float(value))
    return np.array(row, dtype=np.float64)


@dataclass(frozen=True, eq=False)
class _Part:
    """What every part has: a name, its parameter dataclass, and whether it is built in."""

    name: str
    params: type | tuple[type, ...]
    builtin: bool = field(default=False, kw_only=True)
    #: True where the lane kernel (hunters vectorised across scenarios) vectorises it.
    lanes: bool = field(default=True, kw_only=True)
    #: The shortest parameter row its compiled functions read (the kernels check it).
    min_params: int = field(default=0, kw_only=True)
    description: str = field(default="", kw_only=True)

    KIND = "part"

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise ConfigError(
                f"{self.KIND} part: name must be a non-empty string, got {self.name!r}"
            )
        classes = self.params if isinstance(self.params, tuple) else (self.params,)
        dataclass_types = [isinstance(c, type) and dataclasses.is_dataclass(c) for c in classes]
        if not classes or not all(dataclass_types):
            raise ConfigError(
                f"{self.KIND} part {self.name!r}: params must be a dataclass type, got "
                f"{self.params!r}"
            )

    @property
    def key(self) -> str:
        """Names the part in kernel keys: a built-in's short name, a user part's reference.

        A user part's key ends with the start of its :func:`source_digest_of`: an edited
        module gives new kernel keys, so no kernel of the old code is ever reused.
        """
        if self.builtin:
            return self.name
        return f"user-{reference(self)}-{source_digest_of(self)[:12]}"

    def compiled(self, fn: Callable, what: str) -> Any:
        """``fn`` compiled as an inlined kernel part (built-ins come compiled already)."""
        if self.builtin:
            return fn
        py = _python_function(fn, f"{self.KIND}.{what}")
        # Code with no source file (typed into an interpreter) has no digest to key a disk
        # cache on: it is compiled in each process, and so is every kernel composed with it.
        digest = source_digest_of(self) if source_record(self)["files"] else ""
        return _user_part(py, self.key + "." + what, digest)

    def default_params(self) -> Any:
        """The parameter dataclass with its defaults."""
        cls = self.params[0] if isinstance(self.params, tuple) else self.params
        try:
            return cls()
        except TypeError as exc:
            raise ConfigError(
                f"{self.KIND} {self.name!r}: its parameters need values ({exc})"
            ) from None

    def check_params(self, params: Any) -> Any:
        """``params`` if it is an instance of the part's parameter dataclass."""
        if not isinstance(params, self.params):
            classes = self.params if isinstance(self.params, tuple) else (self.params,)
            names = " or ".join(c.__name__ for c in classes)
            raise ConfigError(
                f"{self.KIND} {self.name!r}: parameters must be a {names}, got "
                f"{type(params).__name__} {params!r}"
            )
        return params


@cache
def _user_part(fn: Callable, key: str, digest: str) -> Any:
    # One compiled dispatcher per user function (memoised: the kernels' memo keys on it),
    # cached on disk under the digest of the user's sources. Python's error model: a
    # division by zero in a user's part raises ZeroDivisionError (named by the run)
    # instead of numpy's silent inf or 0. The built-in parts keep numpy's model.
    return _jit.part(fn, inline=True, boundscheck=True, digest=digest, error_model="python")


def _signatures() -> dict[str, tuple]:
    """Argument types of each user function as the per-scenario kernel calls it."""
    from numba import types as nt

    f8, row = nt.float64, nt.Array(nt.float64, 1, "C")
    others = nt.Array(nt.float64, 2, "F")  # the (N, 8) state rows, transposed
    return {
        "velocity": (f8, nt.int64, f8, f8, f8, f8, nt.UniTuple(f8, 6), f8, f8, f8, others, row),
        "kinetics": (f8, f8, f8, f8, f8, row),
        "sample": (nt.int64, f8, others, row),
        "errors": (nt.int64, f8, f8, f8, f8, f8, f8, others, row),
        "rates": (f8, row, others, row, row, row, row),
    }


#: What each user function must return: a tuple of this many real numbers (None: nothing).
_RETURNS = {"velocity": 4, "kinetics": 3, "rates": None, "sample": None, "errors": 2}


def _real(t: Any) -> bool:
    """Whether the numba type ``t`` is a real number (int, float or bool; not complex)."""
    from numba import types as nt

    return isinstance(t, nt.Integer | nt.Float | nt.Boolean)


@cache
def check_compiles(part: _Part) -> None:
    """Compile a user part's functions once, for the kernels' argument types.

    A function numba cannot compile, or one that returns the wrong thing (a tuple of the
    wrong length, or of anything but real numbers: a complex number or a string is
    refused), is reported naming the function and numba's reason (ConfigError) before any
    kernel is built.
    """
    if part.builtin:
        return
    from numba import types as nt
    from numba.core.errors import NumbaError

    for what, sig in _signatures().items():
        fn = getattr(part, what, None)
        if fn is None:
            continue
        if what == "rates" and getattr(part, "environment", 0):
            sig = (*sig, sig[1])  # and the environment row, a row like the others
        py = _python_function(fn, f"{part.KIND}.{what}")
        name = f"{part.KIND} {part.name!r}: {py.__module__}.{py.__qualname__}"
        dispatcher = part.compiled(fn, what)
        try:
            dispatcher.compile(sig)
        except NumbaError as exc:
            reason = "\n    ".join(str(exc).strip().splitlines()[:12])
            raise ConfigError(
                f"{name} does not compile with numba (nopython mode):\n    {reason}"
            ) from None
        except Exception as exc:
            raise ConfigError(f"{name} does not compile: {type(exc).__name__}: {exc}") from None
        ret = dispatcher.overloads[sig].signature.return_type
        want = _RETURNS[what]
        if want is None:
            continue
        ok = isinstance(ret, nt.BaseTuple) and len(ret) == want
        ok = ok and all(_real(t) for t in ret)
        if not ok:
            raise ConfigError(f"{name} must return a tuple of {want} real numbers, returns {ret}")


@dataclass(frozen=True)
class Probe:
    """One evaluation's arguments, as the kernels give them to a part (:func:`check_contract`).

    ``hunters`` (N, 8) the hunters' states (:data:`usvhunt.layout.STATE`; the parts see
    them transposed, (8, N)), ``invader`` (n_p,) the invader's state, ``slots`` (N, 3)
    each hunter's (l_d [m], α_d(0) [rad], α̇_d [rad/s]), ``target`` the believed invader
    (x, y, vx, vy, ax, ay) and ``nominal`` (6,) the diagonal model
    (:data:`usvhunt.layout.NOMINAL`); at time ``t`` [s], step ``step``. ``env`` the
    environment row (None: every option off, zeros as wide as the part reads).
    """

    t: float
    step: int
    hunters: np.ndarray
    invader: np.ndarray
    slots: np.ndarray
    target: tuple[float, ...]
    nominal: np.ndarray
    env: np.ndarray | None = None

    @classmethod
    def sample(cls) -> Probe:
        """Three hunters around an invader moving slowly, at t = 0.5 s (step 10)."""
        from .hulls.nominal import VesselParams

        n = 3
        hunters = np.zeros((n, 8))
        for i in range(n):
            a = 2.0 * np.pi * i / n
            hunters[i, :6] = (4.0 * np.cos(a), 4.0 * np.sin(a), a + 0.3, 0.2, 0.01, 0.02)
        slots = np.array([[2.0, 2.0 * np.pi * i / n, 0.05] for i in range(n)])
        invader = np.array([0.5, 0.2, 0.0, 0.1, 0.0, 0.0, 0.0, 0.0])
        target = (0.5, 0.2, 0.1, 0.05, 0.0, 0.0)
        return cls(0.5, 10, hunters, invader, slots, target, VesselParams().as_array())


@cache
def _caller(fn: Any, n_args: int) -> Any:
    # A compiled function that calls the part ``fn`` from Python: parts have no Python
    # wrapper of their own (they run inside kernels), so the contract check goes through
    # this one, which numba compiles with the kernels' argument types.
    import numba

    args = ", ".join(f"a{k}" for k in range(n_args))
    scope: dict[str, Any] = {"fn": fn}
    exec(f"def call({args}):\n    return fn({args})\n", scope)
    return numba.njit(scope["call"])


def _label(part: _Part) -> str:
    """The part as a message names it: its reference, else its name."""
    try:
        return reference(part)
    except ConfigError:
        return part.name


def _finite_returns(part: _Part, what: str, values: Any, names: tuple, where: str) -> None:
    for name, value in zip(names, values, strict=True):
        if not np.isfinite(value):
            raise ConfigError(
                f"{part.KIND} {_label(part)!r}: {what} returned {name} = {value!r} {where}; "
                f"every value it returns must be finite"
            )


def _call(part: _Part, what: str, fn: Any, args: tuple, where: str) -> Any:
    """``fn(*args)`` compiled as the kernels call it; an exception is named (ConfigError)."""
    try:
        return _caller(fn, len(args))(*args)
    except IndexError as exc:  # as the kernels report it (usvhunt.simulation.run_kernel)
        raise ConfigError(
            f"a user part indexed beyond an array ({part.KIND} {_label(part)}): {exc} in "
            f"{what} {where}; check its parameter row (pack) against what it reads"
        ) from None
    except Exception as exc:  # the user's code raised: name it, with the reason
        raise ConfigError(
            f"{part.KIND} {_label(part)!r}: {what} raised {type(exc).__name__}: {exc} {where}"
        ) from None


#: Fill values that tell an entry a part left unwritten from one it wrote (an entry
#: equal to both after two calls was not written).
_FILLS = (np.nan, -7.25e77)


def _check_rates(part: InvaderMotion, q: np.ndarray, probe: Probe) -> tuple[float, ...]:
    from .layout import INVADER_SIGNALS, STATE

    where = f"at t = {probe.t:.2f} s"
    p = np.ascontiguousarray(probe.invader, dtype=np.float64)
    others = np.ascontiguousarray(probe.hunters, dtype=np.float64).T
    nominal = np.ascontiguousarray(probe.nominal, dtype=np.float64)
    fn = part.compiled_rates
    # A motion that reads the environment row gets the probe's, or one with every option off.
    row = probe.env if probe.env is not None else np.zeros(part.environment)
    env = (np.ascontiguousarray(row, dtype=np.float64),) if part.environment else ()
    outputs = []
    for fill in _FILLS:
        dp, out = np.full(p.shape[0], fill), np.full(len(INVADER_SIGNALS), fill)
        args = (float(probe.t), p.copy(), others, q, nominal, dp, out, *env)
        _call(part, "rates", fn, args, where)
        outputs.append((dp, out))
    (dp0, out0), (dp1, out1) = outputs
    names = {"dp": STATE, "out": INVADER_SIGNALS}
    for array, a0, a1 in (("dp", dp0, dp1), ("out", out0, out1)):
        for k in range(a0.shape[0]):
            label = names[array][k] if k < len(names[array]) else str(k)
            if np.isnan(a0[k]) and a1[k] == _FILLS[1]:
                raise ConfigError(
                    f"invader {_label(part)!r}: rates left {array}[{k}] ({label}) unwritten "
                    f"(NaN) {where}; it must write every entry of dp (8,) and out (7,)"
                )
            # The heading out[4] may be NaN: "along its course" (the class docstring).
            if not np.isfinite(a0[k]) and not (array == "out" and k == 4 and np.isnan(a0[k])):
                raise ConfigError(
                    f"invader {_label(part)!r}: rates wrote {array}[{k}] ({label}) = "
                    f"{float(a0[k])!r} {where}; every entry must be finite (out[4], the heading, "
                    f"may be NaN)"
                )
    return (float(p[0]), float(p[1]), *(float(v) for v in out0[:4]))


def check_contract(
    part: _Part,
    params: Any = None,
    *,
    probe: Probe | None = None,
    row: np.ndarray | None = None,
) -> tuple[float, ...] | None:
    """Check ``part`` against its kind's contract, as the kernels call it (ConfigError).

    Each compiled function of the part is called once (an invader's ``rates`` twice) with
    the kernels' argument types at ``probe`` (default :meth:`Probe.sample`), with
    ``params`` (default: the part's defaults) packed as the scenario packs them, or with
    the packed parameter ``row`` itself (a law's with its memory slots; not modified):

    - it compiles and returns what its kind returns (:func:`check_compiles`);
    - it raises nothing (a division by zero in a user's part raises);
    - every value it returns is finite (a hunting law's V_id and V̇_id for each hunter,
      its ``errors``, a vessel's accelerations);
    - an invader's ``rates`` writes every entry of ``dp`` and ``out``, all finite (the
      heading ``out[4]`` may be NaN: along its course);
    - a law's ``sample`` leaves its parameter row finite.

    Every run with a user part checks it so at its first step, before the kernel runs;
    the package's tests check every built-in part. Returns, for an invader, what the
    hunters would believe of it under perfect sensing (x, y, vx, vy, ax, ay); else None.
    """
    from .control.gains import Gains

    if not isinstance(part, HuntingLaw | VesselModel | InvaderMotion):
        raise ConfigError(f"check_contract takes a law, vessel or invader part, got {part!r}")
    check_compiles(part)
    probe = Probe.sample() if probe is None else probe
    if row is None:
        params = part.default_params() if params is None else part.check_params(params)
    else:
        row = np.array(row, dtype=np.float64)  # a copy: sample writes into it
    where = f"at t = {probe.t:.2f} s"
    hunters = np.ascontiguousarray(probe.hunters, dtype=np.float64)
    others = hunters.T
    t = float(probe.t)
    if isinstance(part, InvaderMotion):
        q = pack_row(part, params, np.nan, 0.05, 200) if row is None else row
        return _check_rates(part, q, probe)
    if isinstance(part, VesselModel):
        row = pack_row(part, params) if row is None else row
        for i in range(hunters.shape[0]):
            u, v, r = (float(x) for x in hunters[i, 3:6])
            at = f"for hunter {i}'s (u, v, r, tau1, tau3) = ({u}, {v}, {r}, 1.0, 0.1) {where}"
            out = _call(part, "kinetics", part.compiled_kinetics, (u, v, r, 1.0, 0.1, row), at)
            _finite_returns(part, "kinetics", out, ("du", "dv", "dr"), at)
    else:
        n = hunters.shape[0]
        if row is None:
            slots = np.zeros(part.memory_slots(params, n))
            row = np.concatenate([pack_row(part, params, Gains()), slots])
        if part.sample is not None:
            at = f"at step {probe.step}"
            _call(part, "sample", part.compiled_sample, (int(probe.step), t, others, row), at)
            bad = np.flatnonzero(~np.isfinite(row))
            if bad.size:
                raise ConfigError(
                    f"law {_label(part)!r}: sample left p[{int(bad[0])}] = {float(row[bad[0]])!r} "
                    f"{at}; the law's row must stay finite"
                )
        target = tuple(float(v) for v in probe.target)
        for i in range(n):
            x, y, psi, u, v = (float(c) for c in hunters[i, :5])
            vx, vy = u * np.cos(psi) - v * np.sin(psi), u * np.sin(psi) + v * np.cos(psi)
            l_d, a0, rate = (float(c) for c in probe.slots[i])
            a_d = a0 + rate * t
            at = f"for hunter {i} {where}"
            args = (t, i, x, y, float(vx), float(vy), target, l_d, a_d, rate, others, row)
            out = _call(part, "velocity", part.compiled_velocity, args, at)
            _finite_returns(part, "velocity", out, ("vdx", "vdy", "adx", "ady"), at)
            args = (i, x, y, target[0], target[1], l_d, a_d, others, row)
            out = _call(part, "errors", part.compiled_errors, args, at)
            _finite_returns(part, "errors", out, ("e_l", "e_alpha"), at)
    return None


@_jit.part(inline=True)
def no_sample(step, t, others, row):
    """The memory update of a law without memory: nothing."""
    return None


@dataclass(frozen=True, eq=False)
class HuntingLaw(_Part):
    """A hunting (guidance) law part.

    ``velocity`` has the signature (every argument a float but where noted)::

        velocity(t, i, x, y, vx, vy, target, l_d, alpha_d, alpha_rate, others, row)
            -> (vdx, vdy, adx, ady)

    - ``t`` [s]; ``i`` (int) the hunter's index; (x, y) [m] its position and (vx, vy)
      [m/s] its velocity over ground;
    - ``target``: a tuple (x, y, vx, vy, ax, ay) of what the hunter believes of the invader
      (m, m/s, m/s²; over ground);
    - its ring slot: radius ``l_d`` [m], bearing ``alpha_d`` = α_d(t) [rad] (from the hunter
      to the invader) and its rate ``alpha_rate`` [rad/s];
    - ``others``: a (8, N) array, ``others[c, j]`` the state component c
      (:data:`usvhunt.layout.STATE`) of hunter j (read it for neighbour terms);
    - ``row``: the law's parameter row (``pack(params)``, 1-D float array).

    In every part kind ``row`` is the part's parameter row and ``p`` the invader's state.

    Returns the desired earth-frame velocity V_id [m/s] (the velocity over ground the
    hunter should have) and its time derivative [m/s²] (the autopilot's feed-forward; 0.0 is
    allowed, at some cost in tracking): four real numbers, finite. Must be
    numba-compilable (nopython mode); a user's part is compiled with Python's error model
    (a division by zero raises ZeroDivisionError, which the run reports naming the part).
    ``pack(params, gains) -> row`` maps the parameter dataclass to ``row`` (default: its
    fields in order, :func:`default_pack`; ``gains`` is the scenario's
    :class:`~usvhunt.control.autopilot.Gains`, whose ``k`` the paper's law takes by default).

    A law with a state of its own (messages received, a sample-and-hold, a trigger) declares
    ``memory(params, n_hunters) -> int``, the number of float slots the engine appends (as
    zeros) after ``pack``'s row in ``row``, and ``sample(step, t, others, row)``, which both
    kernels call once at every step point t = step·dt before the RK4 stages of the step
    from it, with ``others`` (8, N) the true states there; it writes the memory slots of
    ``row`` and ``velocity`` reads them. ``sample`` must give the same memory if called twice
    at one step (a run continued in pieces samples its boundary point twice) and draw any
    randomness as a function of the step and a seed, so results do not depend on how a
    run is cut into calls.

    The errors that are recorded (``e_l``, ``e_alpha``) and settle a run are, by default,
    those of the ring slots, eq. (9) (:func:`usvhunt.laws.slots.slot_errors`). A law that
    assigns no slots declares its own, ``errors(i, x, y, px, py, l_d, alpha_d, others, row)
    -> (e_l, e_α)`` [m, rad], against the true invader at (px, py): e.g. the distance to
    the ring and the offset from the middle of the two neighbours
    (:func:`usvhunt.laws.standoff.spacing_errors`), so that every law is judged by one
    settling criterion. They must be finite: a NaN or infinite error stops the run naming
    the law, the hunter and the time.
    """

    velocity: Callable = None  # type: ignore[assignment]
    pack: Callable[[Any, Any], Sequence[float]] = None  # type: ignore[assignment]
    #: Optional once-per-step update of the law's memory (see the class docstring).
    sample: Callable | None = None
    #: Optional ``memory(params, n_hunters) -> int``: float slots after the packed row.
    memory: Callable[[Any, int], int] | None = None
    #: Optional hunting errors that settle a run (None: the slot errors of eq. (9)).
    errors: Callable | None = None

    KIND = "law"

    def __post_init__(self) -> None:
        super().__post_init__()
        _python_function(self.velocity, "law.velocity")
        if self.pack is None:
            object.__setattr__(self, "pack", lambda params, gains: default_pack(params))

    @property
    def compiled_velocity(self) -> Any:
        """``velocity`` as a compiled part."""
        return self.compiled(self.velocity, "velocity")

    @property
    def compiled_errors(self) -> Any:
        """``errors`` as a compiled part (the slot errors of eq. (9) by default)."""
        if self.errors is None:
            from .laws.slots import slot_errors

            return slot_errors
        return self.compiled(self.errors, "errors")

    @property
    def compiled_sample(self) -> Any:
        """``sample`` as a compiled part (a no-op for a law without memory)."""
        return no_sample if self.sample is None else self.compiled(self.sample, "sample")

    def memory_slots(self, params: Any, n_hunters: int) -> int:
        """How many memory slots the law's row has after its parameters (0 without)."""
        if self.memory is None:
            return 0
        slots = self.memory(params, n_hunters)
        if isinstance(slots, bool) or not isinstance(slots, int | np.integer) or slots < 0:
            raise ConfigError(
                f"law {self.name!r}: memory(params, {n_hunters}) must be an int >= 0, got {slots!r}"
            )
        return int(slots)


@dataclass(frozen=True, eq=False)
class VesselModel(_Part):
    """A vessel (hull) part: 3-DOF, surge force and yaw moment as inputs, no sway actuator.

    ``kinetics(u, v, r, tau1, tau3, row) -> (du, dv, dr)``: body accelerations [m/s², m/s²,
    rad/s²] from body velocities (u, v [m/s], r [rad/s]) and inputs τ1 [N], τ3 [N·m],
    three real numbers, finite; ``row`` the vessel's parameter row (``pack(params)``,
    finite). The kinematics (eq. (1)) are the
    engine's. ``nominal(params) -> VesselParams``: the diagonal model (eq. (2)) that the
    autopilots' model terms and an evasive invader use for this hull.
    """

    kinetics: Callable = None  # type: ignore[assignment]
    nominal: Callable[[Any], Any] = None  # type: ignore[assignment]
    pack: Callable[[Any], Sequence[float]] = default_pack
    #: Gain presets designed for this hull, by name (``{"tuned": Gains(...)}``); a
    #: scenario's preset name looks here first, then in the paper's presets.
    gains: dict[str, Any] = field(default_factory=dict, kw_only=True)
    #: ``scale(params) -> HullScale`` (:class:`usvhunt.hulls.nominal.HullScale`): the hull's
    #: length, top speed and actuator limits, by which a benchmark family is scaled to it
    #: (None: the benchmark scales it as the paper's hull, with limits by its damping).
    scale: Callable[[Any], Any] | None = field(default=None, kw_only=True)

    KIND = "vessel"

    def __post_init__(self) -> None:
        super().__post_init__()
        _python_function(self.kinetics, "vessel.kinetics")
        if not callable(self.nominal):
            raise ConfigError(f"vessel {self.name!r}: nominal must be callable")
        # Checked here, not where a scenario first looks a preset up (after a whole run).
        if not isinstance(self.gains, dict):
            raise ConfigError(
                f"vessel {self.name!r}: gains must be a dict of preset name -> Gains, got "
                f"{type(self.gains).__name__} {self.gains!r}",
                field="gains",
            )
        if self.gains:
            from .control.gains import Gains  # here: autopilot imports the vessel module

            for name, preset in self.gains.items():
                if not isinstance(name, str) or not isinstance(preset, Gains):
                    raise ConfigError(
                        f"vessel {self.name!r}: gains[{name!r}] must be a Gains under a "
                        f"string name, got {type(preset).__name__} {preset!r}",
                        field="gains",
                    )

    @property
    def compiled_kinetics(self) -> Any:
        """``kinetics`` as a compiled part."""
        return self.compiled(self.kinetics, "kinetics")

    def nominal_params(self, params: Any) -> Any:
        """``nominal(params)``, checked: a :class:`~usvhunt.hulls.paper.VesselParams`.

        Raises :class:`ConfigError` naming the vessel and why when ``nominal`` raises or
        returns anything else. (A ``VesselParams`` refusing a value, "m11 must be > 0", is
        the user's ``nominal`` building it from their parameters: the message says whose.)
        """
        from .hulls.nominal import VesselParams  # here: the vessel module imports this one

        who = f"vessel {_label(self)!r}: nominal({params!r})"
        try:
            nominal = self.nominal(params)
        except ConfigError as exc:
            raise ConfigError(
                f"{who} gave an invalid VesselParams: {exc}", field="nominal"
            ) from None
        except Exception as exc:
            raise ConfigError(
                f"{who} raised {type(exc).__name__}: {exc}", field="nominal"
            ) from None
        if not isinstance(nominal, VesselParams):
            raise ConfigError(f"{who} must return a VesselParams, got {nominal!r}", field="nominal")
        return nominal


@dataclass(frozen=True, eq=False)
class InvaderMotion(_Part):
    """An invader motion part.

    ``rates(t, p, others, row, nominal, dp, out)`` writes the invader's state rates into
    ``dp`` (8,) (state layout :data:`usvhunt.layout.STATE`; a prescribed motion writes 0.0
    for the rates of ψ, u, v, r, z_u, z_ψ) and into ``out`` (7,) its velocity (vx, vy)
    [m/s] and acceleration (ax, ay) [m/s²] through the water, its heading [rad] (NaN:
    along its course) and again its velocity (:data:`usvhunt.layout.INVADER_SIGNALS`).
    It must write every entry of both, finite (but the heading): a user's invader gets
    them filled with NaN before each call, so an entry left unwritten stops the run
    (:func:`check_contract` names it at the first step). ``p`` (8,) is its state, ``others``
    the hunters' states (8, N) as in :class:`HuntingLaw`, ``row`` its parameter row and
    ``nominal`` the hunters' diagonal vessel model (:data:`usvhunt.layout.NOMINAL`).
    ``pack(params, heading, dt, n_steps) -> row`` builds ``row`` (``heading`` NaN or the
    fixed heading [rad]); ``min_params`` is the shortest row ``rates`` reads.
    """

    rates: Callable = None  # type: ignore[assignment]
    pack: Callable[..., Sequence[float]] = None  # type: ignore[assignment]
    #: The feature this motion switches on ("evasive": capture metrics), or None.
    feature: str | None = None
    #: How many leading entries of the environment row (:data:`usvhunt.options.ENV`)
    #: ``rates`` reads, 0: none. A motion that reads some gets the whole row as a last
    #: argument, ``rates(t, p, others, row, nominal, dp, out, env)``, in both kernel layouts
    #: (the obstacles, say: :mod:`usvhunt.invaders.cover`).
    environment: int = 0

    KIND = "invader"

    def __post_init__(self) -> None:
        super().__post_init__()
        _python_function(self.rates, "invader.rates")
        object.__setattr__(self, "environment", check_integer("environment", self.environment, 0))
        if self.pack is None:
            object.__setattr__(self, "pack", _pack_motion)

    @property
    def compiled_rates(self) -> Any:
        """``rates`` as a compiled part."""
        return self.compiled(self.rates, "rates")


def _pack_motion(params: Any, heading: float, dt: float, n_steps: int) -> np.ndarray:
    """Default invader packing: ``[heading, *fields]``."""
    return np.concatenate([[heading], default_pack(params)])


@dataclass(frozen=True)
class Choice:
    """A part of ``kind`` and its parameters, as a scenario holds it.

    ``part`` is a part object or its name (built-in short name or ``"module:attr"``);
    ``params`` an instance of the part's parameter dataclass (None: its defaults).
    """

    kind: str
    part: Any
    params: Any = None

    def __post_init__(self) -> None:
        part = resolve(self.kind, self.part)
        object.__setattr__(self, "part", part)
        params = part.default_params() if self.params is None else part.check_params(self.params)
        object.__setattr__(self, "params", params)

    @property
    def ref(self) -> str:
        """How a scenario file names the part (:func:`reference`)."""
        return reference(self.part)

    def as_dict(self) -> dict[str, Any]:
        """``{"kind": ref, **params}`` as a scenario file writes it."""
        return {"kind": self.ref, **dataclasses.asdict(self.params)}


@dataclass(frozen=True, eq=False)
class Option:
    """A built-in option part (disturbance, current, limits, safety, sensing, ...).

    ``parts`` are its compiled functions by role (``{"limit": saturate}``; each role's
    signature is documented where the composer calls it, :mod:`usvhunt.engine.compose`);
    ``lanes`` whether the lane kernel vectorises it; ``feature`` the name it adds to
    :attr:`usvhunt.scenario.Scenario.features` when on (None: off or plain paper);
    ``covered_by`` the option whose kernel runs it (:attr:`KernelConfig.covering`).
    The option's declaration as a whole (scenario field, environment row, units, metrics)
    is its module's :class:`usvhunt.options.OptionKind`.
    """

    kind: str
    name: str
    parts: dict[str, Callable]
    lanes: bool = True
    feature: str | None = None
    #: The option of the same kind whose compiled code runs this one, given this one's
    #: data (None: its own code). Only where measured to cost nothing: one kernel fewer
    #: to compile (docs/performance.md, "Compile latency").
    covered_by: str | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.parts, dict):
            raise ConfigError(
                f"option {self.kind}/{self.name}: parts must be a dict of role -> function, "
                f"got {type(self.parts).__name__}"
            )

    @property
    def key(self) -> str:
        """Names the option in kernel keys."""
        return self.name

    def part(self, role: str) -> Callable | None:
        """The compiled function of ``role``, or None where this option has none."""
        return self.parts.get(role)


#: The part kinds a user can bring, by the name they have in scenario files.
USER_KINDS: dict[str, type[_Part]] = {
    "law": HuntingLaw,
    "vessel": VesselModel,
    "invader": InvaderMotion,
}
_BUILTINS: dict[str, dict[str, _Part]] = {kind: {} for kind in USER_KINDS}


def register(part: _Part) -> _Part:
    """Register a built-in part under its short name (the package's own modules do this)."""
    kind = part.KIND
    if part.name in _BUILTINS[kind]:
        raise ConfigError(f"{kind} part {part.name!r} is registered twice")
    _BUILTINS[kind][part.name] = part
    return part


def builtin_names(kind: str) -> list[str]:
    """Short names of the built-in parts of ``kind``."""
    _load_builtins()
    return sorted(_BUILTINS[kind])


#: The packages whose modules define the built-in parts: every module in them is imported
#: and registers its own parts (the folder is the registry).
BUILTIN_PACKAGES = ("hulls", "laws", "invaders")


@cache
def _load_builtins() -> None:
    for name in BUILTIN_PACKAGES:
        package = importlib.import_module(f"{__package__}.{name}")
        for info in pkgutil.iter_modules(package.__path__, f"{package.__name__}."):
            importlib.import_module(info.name)


def resolve(kind: str, ref: Any, *, folders: Sequence[str | Path] = ()) -> _Part:
    """The part of ``kind`` named ``ref``: a built-in name, ``"module:attr"``, or a part.

    A module is imported from the Python path (the current directory included); where it
    is not there, from ``folders`` (the folders of the scenario or spec file that names
    it), and such a folder then stays on the path, so the module's own sibling imports
    work too. Raises ConfigError naming the reference: unknown name (with close matches),
    a module that cannot be imported (with the reason, or the folders looked in), one that
    ends the process at import (``sys.exit``), a missing attribute, or an object that is
    not a part of this kind.
    """
    cls = USER_KINDS.get(kind)
    if cls is None:
        raise ConfigError(f"unknown part kind {kind!r}; choose one of {sorted(USER_KINDS)}")
    if isinstance(ref, cls):
        return ref
    if not isinstance(ref, str):
        raise ConfigError(
            f"{kind}.kind must be a name or 'module:attr', got {type(ref).__name__} {ref!r}"
        )
    given = [str(Path(f).resolve()) for f in folders]
    return _resolve_name(kind, ref, tuple(dict.fromkeys([*given, *_FOLDERS])))


#: Folders where a user's module is looked for after the Python path: those of the
#: scenario and spec files read in this process, and of a resumed sweep's modules.
_FOLDERS: list[str] = []


def look_in(folder: str | Path) -> None:
    """Look for users' modules in ``folder`` too, for the rest of the process.

    The folder of a scenario or sweep spec file (:func:`usvhunt.load_scenario`,
    :func:`usvhunt.sweep.load_spec`): a module it names is found beside it, whatever the
    current directory.
    """
    path = str(Path(folder).resolve())
    if path not in _FOLDERS:
        _FOLDERS.append(path)


#: The reference each user part was resolved by (what :func:`reference` names it by).
_RESOLVED: weakref.WeakKeyDictionary[_Part, str] = weakref.WeakKeyDictionary()


def _resolve_name(kind: str, ref: str, folders: tuple[str, ...] = ()) -> _Part:
    # Not memoised: importlib returns the module already imported (so the same part
    # object, which the kernel memo keys on), and a module imported anew is honoured.
    _load_builtins()
    cls = USER_KINDS[kind]
    if ":" not in ref:
        try:
            return _BUILTINS[kind][ref]
        except KeyError:
            names = sorted(_BUILTINS[kind])
            close = difflib.get_close_matches(ref, names, n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise ConfigError(
                f"{kind}.kind: unknown {kind} {ref!r}{hint}; choose one of {names} or give "
                f"your own as 'module:attr'",
                field=f"{kind}.kind",
            ) from None
    module_name, _, attr = ref.partition(":")
    if not module_name or not attr:
        raise ConfigError(f"{kind}.kind: {ref!r} must be 'module:attr'", field=f"{kind}.kind")
    module = _import(kind, ref, module_name, folders)
    obj: Any = module
    for name in attr.split("."):
        try:
            obj = getattr(obj, name)
        except AttributeError:
            raise ConfigError(
                f"{kind}.kind: module {module_name!r} ({_origin(module)}) has no attribute "
                f"{attr!r}{_shadowing(module, folders)}",
                field=f"{kind}.kind",
            ) from None
    if not isinstance(obj, cls):
        raise ConfigError(
            f"{kind}.kind: {ref!r} is a {type(obj).__name__}, not a usvhunt.parts.{cls.__name__}",
            field=f"{kind}.kind",
        )
    _RESOLVED.setdefault(obj, ref)
    return obj


def _origin(module: Any) -> str:
    """Where ``module`` was imported from, for messages (its file, if it has one)."""
    path = getattr(module, "__file__", None)
    return f"imported from {path}" if path else "a module without a file"


def _shadowing(module: Any, folders: Sequence[str]) -> str:
    """A hint when a file of the module's name beside the user is hidden by ``module``."""
    top = module.__name__.partition(".")[0]
    own = Path(getattr(module, "__file__", None) or "").resolve()
    for folder in _search_folders(folders):
        for candidate in (Path(folder) / f"{top}.py", Path(folder) / top / "__init__.py"):
            if candidate.is_file() and candidate.resolve() != own:
                return (
                    f"; {candidate} is not the module imported under that name (another "
                    f"module {top!r} comes first on the Python path, or was imported "
                    "already): rename your file"
                )
    return ""


def _search_folders(folders: Sequence[str]) -> list[str]:
    """The current directory, then ``folders``: where a user's module is looked for."""
    out = [str(Path.cwd())]
    out += [f for f in folders if f not in out]
    return out


def _import(kind: str, ref: str, module_name: str, folders: Sequence[str] = ()) -> Any:
    """Import ``module_name`` from the Python path, the current directory, or ``folders``."""
    cwd = str(Path.cwd())
    if cwd not in sys.path and "" not in sys.path:
        # A console script's sys.path starts at its own directory, not the user's:
        # a module beside the scenario file in the working directory is what users expect.
        sys.path.append(cwd)
    top = module_name.partition(".")[0]
    if top not in sys.modules:
        for folder in folders:
            beside = Path(folder) / f"{top}.py", Path(folder) / top / "__init__.py"
            if folder not in sys.path and any(p.is_file() for p in beside):
                # After the path, not before: a user's file never shadows an installed module.
                sys.path.append(folder)
                importlib.invalidate_caches()
                break
    where = f"{kind}.kind"
    printed = io.StringIO()
    try:
        # What the module writes to stderr is held back until it has imported: a script's
        # argparse usage line would otherwise read as usvhunt's own.
        with contextlib.redirect_stderr(printed):
            module = importlib.import_module(module_name)
        sys.stderr.write(printed.getvalue())
        return module
    except ModuleNotFoundError as exc:
        if exc.name not in (top, module_name):  # the user's module imports what is missing
            raise ConfigError(
                f"{where}: cannot import {module_name!r} for {ref!r}: {type(exc).__name__}: {exc}",
                field=where,
            ) from None
        looked = ", ".join(_search_folders(folders))
        path = [p for p in sys.path if p and p not in _search_folders(folders)]
        raise ConfigError(
            f"{where}: cannot import {module_name!r} for {ref!r}: no module {top!r} in "
            f"{looked} nor on the Python path ({', '.join(path)})",
            field=where,
        ) from None
    except SystemExit as exc:  # a script run at import: argparse, sys.exit(...)
        origin = _module_file(module_name)
        said = printed.getvalue().strip().splitlines()
        raise ConfigError(
            f"{where}: importing {module_name!r} for {ref!r} called sys.exit({exc.code!r})"
            f"{f' ({origin})' if origin else ''}"
            f"{f', having printed {said[-1][:120]!r}' if said else ''}: a module that defines "
            "parts must not run a script when imported; put the script under "
            "if __name__ == '__main__':",
            field=where,
        ) from None
    except Exception as exc:  # any error in the user's module: name it, with the reason
        raise ConfigError(
            f"{where}: cannot import {module_name!r} for {ref!r}: {type(exc).__name__}: {exc}",
            field=where,
        ) from None


def _module_file(module_name: str) -> str | None:
    """The file ``module_name`` would be imported from, or None."""
    try:
        spec = importlib.util.find_spec(module_name)
    except (ImportError, ValueError):
        return None
    return getattr(spec, "origin", None) if spec is not None else None


def reference(part: _Part) -> str:
    """How a scenario file names ``part``: its short name, or ``module:attr``.

    A user part is named as it was resolved, else found by identity among the attributes
    of the module that defines its function, else of any imported module (a part built
    in one module from a function imported from another); a part bound to no module
    attribute has no reference (ConfigError).
    """
    if part.builtin:
        return part.name
    known = _RESOLVED.get(part)
    if known is not None:
        return known
    fn = _python_function(
        getattr(part, "velocity", None) or getattr(part, "kinetics", None) or part.rates,
        part.KIND,
    )
    first = sys.modules.get(fn.__module__)
    for module in (first, *list(sys.modules.values())):
        try:
            names = vars(module).items() if module is not None else ()
        except TypeError:  # an object in sys.modules that is not a module
            continue
        for name, value in list(names):
            if value is part:
                ref = f"{module.__name__}:{name}"
                _RESOLVED.setdefault(part, ref)
                return ref
    raise ConfigError(
        f"{part.KIND} part {part.name!r} is bound to no module attribute, so files and "
        f"workers cannot name it: assign it to a name at the top level of a module (e.g. "
        f"`{part.name} = {type(part).__name__}(...)` in {fn.__module__!r}) and name it as "
        f"'module:name'"
    )


#: Function fields of the part kinds (their modules are the part's sources).
_CODE_FIELDS = ("velocity", "pack", "sample", "memory", "errors", "kinetics", "nominal", "rates")


def _user_module(obj: Any) -> Any:
    """The module defining ``obj`` if it is a user's ``.py`` file (not this package's)."""
    module = obj if isinstance(obj, types.ModuleType) else None
    if module is None:
        try:  # any object a module holds: some answer attribute lookups strangely
            name = getattr(getattr(obj, "py_func", obj), "__module__", None)
        except Exception:
            return None
        module = sys.modules.get(name) if isinstance(name, str) else None
    name = getattr(module, "__name__", "") or ""
    if module is None or name == __package__ or name.startswith(__package__ + "."):
        return None
    path = getattr(module, "__file__", None)
    return module if path and path.endswith(".py") else None


def source_files(part: _Part) -> dict[str, Path]:
    """The user's source files of ``part``: ``{module name: file}`` (empty for a built-in).

    The modules that define its functions and parameter dataclasses and the one it is
    bound in, and, transitively, the modules they import from their own folder (the
    user's sibling modules: ``from helpers import f``). Installed packages and this
    package are not sources (the package has its own :func:`usvhunt._jit.source_digest`).
    """
    if part.builtin:
        return {}
    roots = [getattr(part, f, None) for f in _CODE_FIELDS]
    roots += list(part.params) if isinstance(part.params, tuple) else [part.params]
    ref = _RESOLVED.get(part)
    if ref is not None:
        roots.append(sys.modules.get(ref.partition(":")[0]))
    todo = [m for m in (_user_module(r) for r in roots) if m is not None]
    found: dict[str, Path] = {}
    while todo:
        module = todo.pop()
        path = Path(module.__file__).resolve()
        if module.__name__ in found:
            continue
        found[module.__name__] = path
        for value in list(vars(module).values()):
            sibling = _user_module(value)
            if sibling is not None and sibling.__name__ not in found:
                if Path(sibling.__file__).resolve().parent == path.parent:
                    todo.append(sibling)
    return dict(sorted(found.items()))


def _file_digest(path: Path) -> str:
    try:
        return hashlib.sha256(path.read_bytes()).hexdigest()
    except OSError:
        return "unreadable"


@cache
def source_record(part: _Part) -> dict[str, Any]:
    """``{"digest": hex, "files": {module: {"path": str, "sha256": hex}}}`` of ``part``.

    ``digest`` is SHA-256 over the module names and contents of :func:`source_files`:
    the identity of a user part's code, which sweeps and benchmarks record and compare,
    and which keys its kernels and their disk cache. A built-in's digest is the package's
    (:func:`usvhunt._jit.source_digest`), with no files. Read once per part object, when
    first asked (the code that runs is the code imported then).
    """
    if part.builtin:
        return {"digest": _jit.source_digest(), "files": {}}
    files = {
        name: {"path": str(path), "sha256": _file_digest(path)}
        for name, path in source_files(part).items()
    }
    h = hashlib.sha256()
    for name, entry in files.items():
        h.update(f"{name}\0{entry['sha256']}\0".encode())
    return {"digest": h.hexdigest(), "files": files}


def source_digest_of(part: _Part) -> str:
    """The SHA-256 (hex) of a part's source: :func:`source_record`'s ``digest``."""
    return source_record(part)["digest"]


def source_changes(kind: str, ref: str, recorded: dict[str, Any]) -> str | None:
    """What changed in the sources of the part ``ref`` since ``recorded``, or None.

    ``recorded`` is a :func:`source_record` kept by an earlier run; the answer names each
    module file whose contents differ (old → new digest prefix), or those added or gone.
    """
    now = source_record(resolve(kind, ref))
    if now["digest"] == recorded.get("digest"):
        return None
    old_files = recorded.get("files") or {}
    changes = []
    for name in sorted(set(old_files) | set(now["files"])):
        old, new = old_files.get(name), now["files"].get(name)
        if old is None:
            changes.append(f"{new['path']} is new")
        elif new is None:
            changes.append(f"{old.get('path')} is no longer imported")
        elif old.get("sha256") != new["sha256"]:
            was, now_sha = str(old.get("sha256", ""))[:12], new["sha256"][:12]
            changes.append(f"{new['path']} changed (digest {was} → {now_sha})")
    what = "; ".join(changes) or (
        f"digest {str(recorded.get('digest'))[:12]} → {now['digest'][:12]}"
    )
    return f"{kind}.kind {ref!r}: its source changed: {what}"


def is_finite_row(row: np.ndarray) -> bool:
    """Whether every entry of a packed row is finite."""
    return bool(np.all(np.isfinite(row)))


def pack_row(part: _Part, params: Any, *args: Any) -> np.ndarray:
    """``part.pack(params, *args)`` as a finite float64 row, or ConfigError naming the part."""
    try:
        row = np.asarray(part.pack(params, *args), dtype=np.float64)
    except ConfigError:
        raise
    except Exception as exc:
        raise ConfigError(
            f"{part.KIND} {part.name!r}: pack({params!r}) raised {type(exc).__name__}: {exc}"
        ) from None
    if row.ndim != 1:
        raise ConfigError(f"{part.KIND} {part.name!r}: pack must return a 1-D row, got {row.shape}")
    if part.KIND != "invader" and not is_finite_row(row):
        k = int(np.flatnonzero(~np.isfinite(row))[0])
        raise ConfigError(
            f"{part.KIND} {_label(part)!r}: pack({params!r}) gave {float(row[k])!r} at p[{k}]"
            f"{_row_field(params)}; every entry of the row must be finite"
        )
    return row


def _row_field(params: Any) -> str:
    """``" (from field 'd11' = nan)"``: a non-finite number among the parameters, if any.

    A parameter dataclass checks its own fields; one that does not (a user's) lets a NaN
    through to the packed row, and the field is what the user wrote in the file.
    """
    if not dataclasses.is_dataclass(params):
        return ""
    for f in dataclasses.fields(params):
        value = getattr(params, f.name)
        if isinstance(value, int | float) and not isinstance(value, bool):
            if not np.isfinite(value):
                return f" (from field {f.name!r} = {value!r})"
    return ""


__all__ = [
    "Choice",
    "HuntingLaw",
    "InvaderMotion",
    "Option",
    "Probe",
    "VesselModel",
    "builtin_names",
    "check_contract",
    "default_pack",
    "look_in",
    "reference",
    "register",
    "resolve",
    "source_digest_of",
    "source_record",
]
