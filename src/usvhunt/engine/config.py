"""What a kernel is built from: :class:`KernelConfig`, the parts it names, and :class:`Kernel`.

A configuration is a set of parts (:mod:`usvhunt.parts`): the hunting law, the vessel, the
invader's motion, and the options (autopilot, disturbance, current, limits, safety,
sensing), each defined in its own module. Everything that depends on the composition — the
kernel's cache key, whether a lane kernel exists, the features a scenario reports — is
derived here from the parts, and nowhere else.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from functools import cached_property
from typing import Any, Literal, NamedTuple, get_args

from .. import options
from ..control.autopilot import AutopilotOptions
from ..errors import ConfigError, check_choice, check_instance
from ..parts import HuntingLaw, InvaderMotion, Option, VesselModel, check_compiles, resolve

HunterModel = Literal["dynamic", "kinematic"]
Control = Literal["law", "forces", "references", "residual"]


#: The option parts, by kind and name: each module of :mod:`usvhunt.options` is the kind
#: it is named after, and its declared parts are the choices (in module-name order).
OPTIONS: dict[str, dict[str, Option]] = {
    name: dict(kind.parts) for name, kind in options.kinds().items()
}


def _with_option_fields(cls: type) -> type:
    """Add one ``str`` field per option (its part name, off by default) before ``dataclass``."""
    for name, kind in options.kinds().items():
        cls.__annotations__[name] = "str"
        setattr(cls, name, kind.off)
    return cls


@dataclass(frozen=True, kw_only=True)
@_with_option_fields
class KernelConfig:
    """Build-time composition of the closed loop.

    ``hunter_model``: ``"dynamic"`` (eqs. (1)–(3) with an autopilot) or ``"kinematic"``
    (ideal velocity tracking: ṗ_i = V_id, the setting of Theorem 1).
    ``control``: ``"law"`` (the hunting law drives the autopilot), or an external controller
    through the ``inputs`` array: ``"forces"`` (inputs are τ1 [N], τ3 [N·m]) or
    ``"references"`` (inputs are the surge [m/s] and heading [rad] references of the PID),
    or ``"residual"`` (the law drives the autopilot with the inputs added to its desired
    speed [m/s] and course [rad], :mod:`usvhunt.control.residual`).
    The hunting errors are computed and recorded in every case.
    ``law``, ``vessel``, ``invader``: parts (:mod:`usvhunt.parts`) or their names
    (built-in short names such as ``"paper"``, ``"harmonic"``, ``"evasive"``, or
    ``"module:attr"``). Every option of :mod:`usvhunt.options` is a field of its own name
    (added from the options' declarations), naming one of its parts in :data:`OPTIONS`,
    off by default: ``disturbance`` ``"none"``/``"multisine"``; ``current`` ``"none"``,
    ``"drift"`` (every vessel drifts; the law ignores it) or ``"compensated"`` (the law
    subtracts it); ``limits`` ``"none"``/``"saturate"``; ``safety`` ``"none"``/``"barrier"``;
    ``sensing`` ``"truth"``/``"kalman"``; and so on.
    """

    hunter_model: HunterModel = "dynamic"
    control: Control = "law"
    law: Any = "paper"
    vessel: Any = "paper"
    invader: Any = "harmonic"
    autopilot: AutopilotOptions = field(default_factory=AutopilotOptions)

    def __post_init__(self) -> None:
        check_choice("hunter_model", self.hunter_model, get_args(HunterModel))
        check_choice("control", self.control, get_args(Control))
        check_instance("autopilot", self.autopilot, AutopilotOptions)
        for kind, choices in OPTIONS.items():
            check_choice(kind, getattr(self, kind), tuple(choices))
        for kind in ("law", "vessel", "invader"):
            part = resolve(kind, getattr(self, kind))
            check_compiles(part)  # a user part: compiled once here, errors named
            object.__setattr__(self, kind, part)
        if self.hunter_model == "kinematic" and self.control != "law":
            raise ConfigError(f"control={self.control!r} needs hunter_model='dynamic'")

    def option(self, kind: str) -> Option:
        """The option part of ``kind`` this configuration names."""
        return OPTIONS[kind][getattr(self, kind)]

    def options(self) -> tuple[Option, ...]:
        """The option parts this configuration names, in :data:`OPTIONS` order."""
        return tuple(self.option(k) for k in OPTIONS)

    @cached_property  # asked on every call of a run; the fields never change
    def covering(self) -> KernelConfig:
        """The configuration whose kernel runs this one (itself where no option is covered).

        Each option that another covers (:attr:`~usvhunt.parts.Option.covered_by`) is
        replaced by it. Several configurations share one kernel this way (fewer to compile); what a
        configuration reports (:attr:`features`) stays its own.
        """
        general = {k: o.covered_by for k in OPTIONS if (o := self.option(k)).covered_by}
        return replace(self, **general) if general else self

    @cached_property
    def parts(self) -> tuple[HuntingLaw | VesselModel | InvaderMotion | Option, ...]:
        """Every part of the composition: law, vessel, invader, then the options."""
        return (self.law, self.vessel, self.invader, *self.options())

    @property
    def invader_model(self) -> str:
        """The invader part's name (its reference for a user part)."""
        return self.invader.key

    @cached_property
    def builtin(self) -> bool:
        """Whether every part is built in (none comes from a user's module)."""
        return all(getattr(p, "builtin", True) for p in self.parts)

    @property
    def features(self) -> tuple[str, ...]:
        """The named features the parts switch on (``evasive``, ``limits``, ...), in order."""
        return tuple(f for p in self.parts if (f := getattr(p, "feature", None)))

    @property
    def lanes(self) -> bool:
        """Whether the lane kernel pays off: every part vectorises across lanes.

        Where it does not, batches run on the per-scenario kernel by default (the lane
        kernel still runs them, to the same bits).

        Kinematic hunters and external controls are not vectorised.
        """
        return (
            self.hunter_model == "dynamic"
            and self.control == "law"
            and all(p.lanes for p in self.parts)
        )

    @property
    def key(self) -> str:
        """A string naming every part and option, used to key the on-disk cache."""
        a = self.autopilot
        return "-".join(
            (
                self.hunter_model, self.control, self.law.key, self.vessel.key,
                self.invader.key, a.key,
                *(o.key for o in self.options()),
            )
        )  # fmt: skip


class Kernel(NamedTuple):
    """The compiled functions of one :class:`KernelConfig`.

    ``run_serial(arrays, span, tol, records, stats, status)`` and ``run_parallel`` (the
    same with ``prange``) integrate a batch one scenario at a time, ``run_lanes_serial``
    and ``run_lanes_parallel`` in blocks of :data:`~usvhunt.engine.LANES` scenarios
    vectorised across lanes (the same bits): ``arrays`` a
    :class:`~usvhunt.layout.KernelArrays`, ``span`` a :class:`~usvhunt.layout.Span`,
    ``tol`` the (4,) :data:`~usvhunt.layout.TOL` row, ``records`` a
    :class:`~usvhunt.layout.Records`, ``stats`` (B, :data:`~usvhunt.layout.N_STATS`) and
    ``status`` (B, 6, int64) accumulators. ``deriv(t, arrays, b, rates)`` is the
    right-hand side of scenario b at its current state, into a
    :class:`~usvhunt.layout.Rates` (for solve_ivp and tests); it returns whether an input
    is saturated. Each is a :class:`~usvhunt.engine.validate.Checked` call: the shapes of
    its arguments are checked, then the compiled function runs (``.compiled``, for a
    caller that has checked its own buffers).
    """

    config: KernelConfig
    deriv: Any
    run_serial: Any
    run_parallel: Any
    run_lanes_serial: Any
    run_lanes_parallel: Any


def lanes_supported(config: KernelConfig) -> bool:
    """Whether ``config`` vectorises across lanes (:attr:`KernelConfig.lanes`)."""
    return config.lanes
