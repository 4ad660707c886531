"""``usvhunt benchmark``: hunting laws × vessel models × scenario families, one leaderboard.

Every *cell* — a hunting law, a vessel model and a scenario family — is a Monte Carlo sweep
(:mod:`usvhunt.sweep`) of ``runs`` runs with one seed. Run k of a cell is draw k, whose
start poses come from ``SeedSequence(seed, spawn_key=(k,))``, and the spec of every cell of
a family is the same (only the law, the hull and what follows from the hull differ), so
every law and every hull sees the same starts, invader paths and noise: common random
numbers, which make the differences between cells those of the controllers, not of the
draws (``tests/test_benchmark.py`` checks it). Each law is compared with a reference law
in the same (family, vessel) pair by pair on their common draws (:func:`compare_cells`).

A family is a built-in scenario adapted to each hull (:func:`family_scenario`): the hull's own
``tuned`` gain preset (:attr:`~usvhunt.parts.VesselModel.gains`), and the built-in's geometry,
speeds and limits in the hull's own terms (:func:`scale_scenario`): lengths (ring radius,
start distances, settling band) in hull lengths, speeds (invader, current) as fractions of
the hull's top speed, input limits as fractions of its own actuators' limits
(:class:`~usvhunt.hulls.nominal.HullScale`, :attr:`~usvhunt.parts.VesselModel.scale`), all
relative to the paper's hull, whose cells are the built-ins themselves.

A *controller* is a hunting law with an autopilot: ``LAW`` steers by heading (the paper's
autopilot), ``LAW@course`` with the course autopilot (``steer = "course"``,
:class:`~usvhunt.control.autopilot.AutopilotOptions`), which compensates the crab angle
and a current's drift (:func:`split_controller`).

Outputs in ``DIR``: ``cells/FAMILY/VESSEL/LAW/`` (each a sweep directory, resumable),
``leaderboard.parquet``, ``comparisons.parquet`` and ``leaderboard.md``
(:func:`leaderboard`), the figures ``success.png``, ``settling.png`` and
``effort_vs_settling.png`` (:func:`leaderboard_figures`), and ``benchmark.json`` (the
cells asked for). The leaderboard covers every cell in ``DIR``: a second call resumes it,
or extends it with more laws, hulls or families (only the new cells run); a call that
would recompute an existing cell with other runs or another seed is refused, naming the
cell; :func:`run_benchmark` with no spec rebuilds the leaderboard from the cells there.
docs/benchmark.md holds a measured leaderboard and what it says.

The default families (:data:`DEFAULT_FAMILIES`) are the leaderboard's; five more put the
hunt to sea (waves, wind, obstacles, a lost hunter, bearing-only sensing; the group
``"sea"`` of :data:`FAMILY_GROUPS`), each option scaled to the hull field by field
(:data:`OPTION_SCALES`).
"""

from __future__ import annotations

import math
import shutil
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ConfigError, check_integer, check_positive
from ..hulls.nominal import HullScale
from ..hulls.paper import PAPER_SCALE, VesselParams
from ..invaders.motion import scaled_velocity
from ..options.limits import Limits
from ..output import write_json, write_text
from ..parts import Choice, builtin_names, resolve
from ..scenario import BUILTINS, Hunter, Scenario, preset_gains, scenario_data

#: Name of the benchmark's manifest in its directory.
MANIFEST = "benchmark.json"
#: Version of the benchmark directory layout.
FORMAT = 2
#: Two hunters closer than this [m] count as a collision (centre to centre; about the
#: length of the 1:70 model ships of the paper's section 4 and of CyberShip II, 1.255 m).
COLLISION_M = 1.0


@dataclass(frozen=True)
class Family:
    """A scenario family: a built-in, possibly with another number of hunters.

    ``success`` names what counts as a success (:data:`SUCCESS`): ``"settled"`` (the
    settling criterion held to the end for its hold time), ``"captured"`` (an evasive
    invader held in the ring), ``"reformed"`` (after a hunter is lost, the hunters left
    settled on their new slots: the faults option's ``reformed``, timed from the loss) or
    ``"clear"`` (settled, and no hunter ever inside an obstacle).
    ``band``: ``"hull"`` (the built-in's settling band, its distance in hull lengths) or
    ``"sensing"``: a band matched to the noise σ of the position fixes the law is given,
    :data:`SENSING_BAND` σ in distance and :data:`SENSING_BAND` σ / l_d in bearing (a band
    below the noise the sensing passes on measures the sensor, not the controller): the
    invader's fixes' σ with ``kind = "kalman"``, the hunters' own GNSS-like σ_p with
    ``kind = "bearing"`` (:func:`sensing_sigma`).
    """

    name: str
    builtin: str
    description: str
    hunters: int | None = None
    success: str = "settled"
    band: str = "hull"


#: What counts as a success in a family (:class:`Family`): the boolean column of a run
#: and its time column [s] (``settled_clear`` is derived from a run's settling and its
#: obstacle contacts, :func:`with_success`).
SUCCESS = {
    "settled": ("settled", "settling_time_s"),
    "captured": ("captured", "capture_time_s"),
    "reformed": ("reformed", "reform_time_s"),
    "clear": ("settled_clear", "settling_time_s"),
}


#: The ``"sensing"`` band of a family, in units of the sensing noise σ (:class:`Family`).
SENSING_BAND = 1.5


def sensing_sigma(sensing: Any) -> float:
    """σ [m] of the position fixes a law is given: the invader's (``"kalman"``), or its own.

    ``"bearing"``: the own position's GNSS-like σ_p (the invader is seen by bearing only,
    so the only position fix is the hunter's own); ``"truth"``: 0.
    """
    return sensing.pose_noise if sensing.kind == "bearing" else sensing.noise


#: The families of the leaderboard, in its order: the default ones (:data:`DEFAULT_FAMILIES`)
#: and the sea's (:data:`FAMILY_GROUPS` ``"sea"``).
FAMILIES: dict[str, Family] = {
    f.name: f
    for f in (
        Family("constant", "paper-constant", "invader at constant velocity (paper §4)"),
        Family("sinusoidal", "paper-sinusoidal", "invader with sinusoidal velocity (paper §4)"),
        Family(
            "evasive",
            "evasive",
            "six hunters, evasive invader, Kalman sensing, limits",
            success="captured",
        ),
        Family("current", "current", "constant invader in a current the law ignores"),
        Family(
            "noisy",
            "noisy-sensing",
            "invader seen through a Kalman filter, σ = 0.2 m; band 1.5 σ",
            band="sensing",
        ),
        Family("limits", "saturated", "actuator limits with anti-windup"),
        Family("hunters-8", "paper-constant", "eight hunters, constant invader", hunters=8),
        Family("waves", "waves", "constant invader in a JONSWAP beam sea (H_s 0.03 m, T_p 1 s)"),
        Family("wind", "wind", "constant invader in a 3 m/s beam wind with Harris gusts"),
        Family(
            "obstacles",
            "obstacles",
            "constant invader past an island and a breakwater; settled and no contact",
            success="clear",
        ),
        Family(
            "faults",
            "lost-hunter",
            "four hunters, one lost at 80 s; the three left re-form",
            success="reformed",
        ),
        Family(
            "bearing-only",
            "bearing-only",
            "invader seen by bearing only (30 m, ±90°), own pose σ 0.5 m; band 1.5 σ",
            band="sensing",
        ),
    )
}

#: The families a benchmark runs when none is named.
DEFAULT_FAMILIES = ("constant", "sinusoidal", "evasive", "current", "noisy", "limits",
                    "hunters-8")  # fmt: skip
#: Names that stand for several families in a list of families (``--scenarios sea``).
FAMILY_GROUPS = {
    "default": DEFAULT_FAMILIES,
    "sea": ("waves", "wind", "obstacles", "faults", "bearing-only"),
}


def expand_families(names: Sequence[str]) -> tuple[str, ...]:
    """``names`` with each group of :data:`FAMILY_GROUPS` replaced by its families."""
    out: list[str] = []
    for name in names:
        out += FAMILY_GROUPS.get(name, (name,))
    return tuple(out)


@dataclass(frozen=True)
class BenchmarkSpec:
    """What a benchmark runs: every combination of ``laws`` × ``vessels`` × ``families``.

    Laws and vessels are part references (built-in names or ``"module:attr"``), families
    names of :data:`FAMILIES`; ``runs`` runs per cell, all cells from ``seed``.
    ``collision_m`` [m]: a run whose closest pair of hunters came nearer had a collision.
    """

    laws: tuple[str, ...]
    vessels: tuple[str, ...]
    families: tuple[str, ...]
    runs: int
    seed: int = 0
    collision_m: float = COLLISION_M

    def __post_init__(self) -> None:
        for name in ("laws", "vessels", "families"):
            values = tuple(getattr(self, name))
            if not values:
                raise ConfigError(f"{name}: name at least one")
            if len(set(values)) != len(values):
                raise ConfigError(f"{name}: {list(values)} names one twice")
            object.__setattr__(self, name, values)
        for ref in self.laws:
            resolve("law", split_controller(ref)[0])
        for ref in self.vessels:
            resolve("vessel", ref)
        for name in self.families:
            if name not in FAMILIES:
                raise ConfigError(
                    f"families: unknown family {name!r}; choose from {', '.join(FAMILIES)}"
                )
        check_integer("runs", self.runs, 1)
        check_integer("seed", self.seed, 0)
        object.__setattr__(self, "collision_m", check_positive("collision_m", self.collision_m))

    @property
    def cells(self) -> list[tuple[str, str, str]]:
        """Every (family, vessel, law), families slowest."""
        return [(f, v, law) for f in self.families for v in self.vessels for law in self.laws]


def default_spec(runs: int = 200, seed: int = 0) -> BenchmarkSpec:
    """Every built-in law (and :data:`DEFAULT_EXTRA`) and vessel, :data:`DEFAULT_FAMILIES`."""
    return BenchmarkSpec(
        laws=(*builtin_names("law"), *DEFAULT_EXTRA), vessels=tuple(builtin_names("vessel")),
        families=DEFAULT_FAMILIES, runs=runs, seed=seed,
    )  # fmt: skip


#: Controllers the default benchmark runs beside the built-in laws (with their heading
#: autopilot): the paper's law with the course autopilot.
DEFAULT_EXTRA = ("paper@course",)
#: The steering modes a controller name may add to a law (``LAW@course``).
STEERS = ("heading", "course")


def split_controller(ref: str) -> tuple[str, str]:
    """``"LAW@STEER"`` → (``LAW``, ``STEER``); a law reference alone steers by heading.

    ``STEER`` is one of :data:`STEERS` (the autopilot's ``steer``); ``"LAW@heading"`` is
    refused as a second name of ``"LAW"``.
    """
    if not isinstance(ref, str):
        raise ConfigError(f"laws: a controller name must be a string, got {ref!r}")
    if "@" not in ref:
        return ref, "heading"
    law, _, steer = ref.rpartition("@")
    if steer not in STEERS[1:] or not law:
        raise ConfigError(
            f"laws: {ref!r}: a controller is LAW or LAW@STEER with STEER one of "
            f"{', '.join(STEERS[1:])} (LAW alone steers by heading)"
        )
    return law, steer


def _nominal(vessel: Choice) -> VesselParams:
    return vessel.part.nominal_params(vessel.params)


def hull_scale(vessel: Choice) -> HullScale:
    """The :class:`HullScale` of ``vessel``: its part's ``scale(params)``.

    A hull without one (a user's) is taken at the paper hull's length and top speed, with
    the paper hull's limits scaled by its nominal linear damping: τ1_max × d11'/d11 and
    τ3_max × d33'/d33 (the paper hull's steady top speed and yaw rate under its nominal
    model).
    """
    scale = vessel.part.scale
    if scale is not None:
        own = scale(vessel.params)
        if not isinstance(own, HullScale):
            raise ConfigError(
                f"vessel {vessel.ref!r}: scale(params) must return a HullScale, got {own!r}"
            )
        return own
    paper, own_model = VesselParams(), _nominal(vessel)
    return replace(
        PAPER_SCALE,
        tau1_max=PAPER_SCALE.tau1_max * own_model.d11 / paper.d11,
        tau3_max=PAPER_SCALE.tau3_max * own_model.d33 / paper.d33,
        source="the paper hull's, limits scaled by the nominal linear damping",
    )


def scaled_limits(limits: Limits, vessel: Choice) -> Limits:
    """``limits`` (set for the paper's hull) in ``vessel``'s terms.

    τ1_max × τ1_own/τ1_paper and τ3_max × τ3_own/τ3_paper with the hulls' own actuator
    limits (:func:`hull_scale`): the same fraction of its own actuators.
    """
    own = hull_scale(vessel)
    tau1 = None if limits.tau1 is None else limits.tau1 * (own.tau1_max / PAPER_SCALE.tau1_max)
    tau3 = None if limits.tau3 is None else limits.tau3 * (own.tau3_max / PAPER_SCALE.tau3_max)
    return Limits(tau1=tau1, tau3=tau3)


def scale_factors(vessel: Choice) -> tuple[float, float]:
    """(λ_L, λ_U): the hull's length and top speed over the paper hull's (1.0 for it)."""
    own = hull_scale(vessel)
    return own.length / PAPER_SCALE.length, own.top_speed / PAPER_SCALE.top_speed


#: How :func:`scale_scenario` scales each field of the sea options, by option and field:
#: one class per field (every field of the option's parameters, numeric or not; the tests
#: check that the table names each one). The rule of each class is in :data:`SCALE_RULES`.
OPTION_SCALES: dict[str, dict[str, str]] = {
    "waves": {
        "hs": "length", "tp": "period", "direction": "angle", "gamma": "dimensionless",
        "components": "dimensionless", "seed": "dimensionless", "drift": "dimensionless",
        "length": "hull", "beam": "hull",
    },
    "wind": {
        "speed": "speed", "direction": "angle", "gusts": "dimensionless",
        "kappa": "dimensionless", "scale": "length", "components": "dimensionless",
        "f_min": "rate", "f_max": "rate", "seed": "dimensionless", "cx": "dimensionless",
        "cy": "dimensionless", "cn": "dimensionless", "frontal_area": "hull",
        "lateral_area": "hull", "length": "hull",
    },
    "obstacles": {"circles": "length", "polygons": "length", "margin": "length",
                  "gamma": "rate"},
    "faults": {
        "lost": "dimensionless", "lost_time": "time", "lost_window": "time",
        "degraded": "dimensionless", "thrust_scale": "dimensionless", "yaw_limit": "moment",
        "dropout": "time", "dropout_mode": "dimensionless", "seed": "dimensionless",
    },
    "sensing": {
        "kind": "dimensionless", "period": "time", "noise": "sensor", "process_noise": "sensor",
        "seed": "dimensionless", "range": "length", "fov": "angle", "bearing_noise": "angle",
        "pose_noise": "length", "heading_noise": "angle", "cue_noise": "length",
    },
}  # fmt: skip

#: The rule of each class of :data:`OPTION_SCALES`.
SCALE_RULES = {
    "length": "× λ_L",
    "speed": "× λ_U",
    "rate": "× λ_U/λ_L",
    "period": "× λ_L/λ_U (the period of a process: a length over a speed)",
    "moment": "× the hull's own τ3_max over the paper hull's (like the limits)",
    "time": "kept (a time of the run's schedule, like dt, t_final and the hold)",
    "angle": "kept",
    "dimensionless": "kept (factors, coefficients, counts, indices, seeds, flags, kinds)",
    "hull": "kept (the hull's own windage or wave box; None, as in every built-in: "
    "each hull's own table)",
    "sensor": "kept (the Kalman fixes' σ and q: the same sensor on every hull)",
}


def _times(value: Any, factor: float) -> Any:
    """``value`` × ``factor``: a number, or every number of nested tuples; None kept."""
    if value is None:
        return None
    if isinstance(value, tuple | list):
        return tuple(_times(v, factor) for v in value)
    return value * factor


def scale_factor(rule: str, ll: float, lu: float, moment: float = 1.0) -> float:
    """The factor of a class of :data:`OPTION_SCALES` (1.0 where it is kept)."""
    if rule not in SCALE_RULES:
        raise ConfigError(f"scale class {rule!r}: choose from {', '.join(SCALE_RULES)}")
    return {"length": ll, "speed": lu, "rate": lu / ll, "period": ll / lu,
            "moment": moment}.get(rule, 1.0)  # fmt: skip


def scale_option(name: str, params: Any, ll: float, lu: float, moment: float = 1.0) -> Any:
    """The option ``name``'s ``params`` with each field scaled by its :data:`OPTION_SCALES` class.

    A field whose factor is 1.0 is not touched (so λ_L = λ_U = 1 gives ``params`` itself).
    """
    table = OPTION_SCALES[name]
    changed = {}
    for field, rule in table.items():
        factor = scale_factor(rule, ll, lu, moment)
        if factor != 1.0 and getattr(params, field) is not None:
            changed[field] = _times(getattr(params, field), factor)
    return replace(params, **changed) if changed else params


def scale_scenario(sc: Scenario, ll: float, lu: float, moment: float = 1.0) -> Scenario:
    """``sc`` with its lengths × ``ll``, speeds × ``lu`` and rates × ``lu``/``ll``.

    Lengths: hunter and invader positions, slot radii l_d, the settling band's distance,
    the safety radius. Speeds: the invader's velocity (or top speed), the current, the
    hunters' initial velocities. Rates: the invader's and the current's frequencies, the
    ring rate. Times (dt, t_final, the hold) and angles are kept.

    The sea options, field by field as :data:`OPTION_SCALES` classes them
    (:func:`scale_option`; ``moment`` is the factor on yaw moments, the hull's own τ3_max
    over the paper hull's):

    - waves: H_s × λ_L; T_p × λ_L/λ_U, a time that is a length over a speed (so the peak
      frequency is a rate, × λ_U/λ_L, and the encounter with the hull's own dynamics is
      kept); the direction kept. The wavelength g T_p²/2π scales by (λ_L/λ_U)², the hull's
      length only under Froude similarity (λ_U = √λ_L), and the loads come from each hull's
      own box (its length, beam and mass), so H_s in hull lengths is kept, the load over
      the hull's thrust is not.
    - wind: the mean speed × λ_U (the wind in the hull's speeds: the apparent wind's angle
      at a given hull speed fraction is kept), the Harris length scale × λ_L and the gust
      band [f_min, f_max] × λ_U/λ_L (the gusts' frequencies in the hull's rates); the loads
      ½ ρ_a V² C A come from each hull's own projected areas and coefficients, so the wind
      force over the hull's own thrust is not kept.
    - obstacles: circle centres and radii, polygon vertices and the margin × λ_L; the
      barrier's decay rate γ × λ_U/λ_L.
    - faults: the loss time, window and dropout interval kept like every time; the
      degraded hunter's yaw-moment limit × ``moment``; thrust scale and indices kept.
    - sensing: the range, the own-position noise σ_p and the cue's σ_0 × λ_L; the field of
      view, bearing and heading noise (angles) and the fix period (a time) kept; the Kalman
      fixes' σ and q kept (the ``noisy`` and ``evasive`` families' sensor is the same on
      every hull, their bands set in metres).

    With ``ll`` = ``lu`` = ``moment`` = 1 (the paper's hull) every value is the built-in's to
    the bit.
    """
    rate = lu / ll
    hunters = tuple(
        replace(h, x=h.x * ll, y=h.y * ll, l_d=h.l_d * ll, u=h.u * lu, v=h.v * lu, r=h.r * rate)
        for h in sc.hunters
    )
    inv = sc.invader
    invader = replace(inv, x=inv.x * ll, y=inv.y * ll,
                      velocity=scaled_velocity(inv.velocity, lu, rate))  # fmt: skip
    cur = sc.current
    current = replace(cur, vx=cur.vx * lu, vy=cur.vy * lu, ax=cur.ax * lu, ay=cur.ay * lu,
                      omega=cur.omega * rate)  # fmt: skip
    safety = sc.safety
    if safety.radius is not None:
        safety = replace(safety, radius=safety.radius * ll)
    options = {name: scale_option(name, getattr(sc, name), ll, lu, moment)
               for name in OPTION_SCALES}  # fmt: skip
    return replace(
        sc, hunters=hunters, invader=invader, current=current, safety=safety,
        settling=replace(sc.settling, distance=sc.settling.distance * ll),
        ring_rate=sc.ring_rate * rate, **options,
    )  # fmt: skip


def _even_hunters(sc: Scenario, n: int) -> tuple[Hunter, ...]:
    """``n`` copies of the first hunter, spaced evenly on the ring.

    They start on a circle twice the slot radius wide (a sweep draws the starts anyway).
    """
    h = sc.hunters[0]
    ring = 2.0 * h.l_d
    return tuple(
        replace(
            h,
            x=sc.invader.x + ring * math.cos(a),
            y=sc.invader.y + ring * math.sin(a),
            alpha_d=None,
        )
        for a in 2.0 * math.pi * np.arange(n) / n
    )


def family_scenario(
    family: str | Family, law: Any, vessel: Any, steer: str | None = None
) -> Scenario:
    """The base scenario of one cell: ``family``'s built-in with ``law`` and ``vessel``.

    ``law`` is a controller name (``LAW`` or ``LAW@course``, :func:`split_controller`), a
    law part or a :class:`Choice`; ``vessel`` a part reference, part or Choice (default
    parameters unless a Choice says otherwise); ``steer`` (default: the controller name's)
    the autopilot's steering. The hull's ``tuned`` gains go with it, and the built-in at
    the hull's scale: :func:`scale_scenario` by :func:`scale_factors`, the limits by
    :func:`scaled_limits`; a ``"sensing"`` band for a family that has one (:class:`Family`).
    """
    fam = family if isinstance(family, Family) else FAMILIES[family]
    named = "heading"
    if isinstance(law, str):
        law, named = split_controller(law)
    steer = named if steer is None else steer
    law = law if isinstance(law, Choice) else Choice("law", law)
    vessel = vessel if isinstance(vessel, Choice) else Choice("vessel", vessel)
    sc = BUILTINS[fam.builtin]
    sc = replace(sc, name=fam.name, law=law, vessel=vessel, gains=preset_gains("tuned", vessel))
    if steer != "heading":
        sc = replace(sc, autopilot=replace(sc.autopilot, steer=steer))
    if fam.hunters is not None:
        sc = replace(sc, hunters=_even_hunters(sc, fam.hunters))
    ll, lu = scale_factors(vessel)
    sc = scale_scenario(sc, ll, lu, moment=hull_scale(vessel).tau3_max / PAPER_SCALE.tau3_max)
    if sc.limits.active:
        sc = replace(sc, limits=scaled_limits(sc.limits, vessel))
    if fam.band == "sensing":
        sigma = sensing_sigma(sc.sensing)  # already in the hull's lengths (× λ_L)
        ring = min(h.l_d for h in sc.hunters)
        sc = replace(sc, settling=replace(sc.settling, distance=SENSING_BAND * sigma,
                                          bearing=SENSING_BAND * sigma / ring))  # fmt: skip
    return sc


def _slug(ref: str) -> str:
    """A folder name for the part ``ref``, one to one over part names.

    A built-in's short name is kept as it is. A user's ``module:attr`` becomes
    ``module+attr``, every character but an ASCII letter, digit, ``_`` or ``.`` escaped as
    ``%XX`` (its UTF-8 bytes; ``+`` and ``%`` themselves too): a built-in's folder never
    holds a ``+``, so ``fixed:time`` and ``fixed-time`` never share one.
    """
    if ":" not in ref:  # "@": a built-in law with another autopilot (LAW@course)
        return "".join(ch if ch.isalnum() or ch in "-_.@" else "-" for ch in ref)
    module, _, attr = ref.partition(":")

    def escape(text: str) -> str:
        return "".join(
            ch if ch.isascii() and (ch.isalnum() or ch in "_.") else
            "".join(f"%{b:02x}" for b in ch.encode("utf-8"))
            for ch in text
        )  # fmt: skip

    return f"{escape(module)}+{escape(attr)}"


def cell_dir(out: str | Path, family: str, vessel: str, law: str) -> Path:
    """The sweep directory of one cell."""
    return Path(out) / "cells" / family / _slug(vessel) / _slug(law)


@dataclass(frozen=True)
class Cell:
    """One cell of a benchmark directory: its part names and the settings it runs with.

    ``family`` a name of :data:`FAMILIES`, ``vessel`` and ``law`` part references as given;
    ``runs`` runs from root seed ``seed`` (run k is draw k, whose stream depends only on
    the seed and k, so two cells of one seed share their first min(runs) draws).
    """

    family: str
    vessel: str
    law: str
    runs: int
    seed: int

    @property
    def label(self) -> str:
        """``family/vessel/law``."""
        return f"{self.family}/{self.vessel}/{self.law}"


def _unslug(name: str) -> str:
    """The part reference whose :func:`_slug` is ``name`` (its inverse on folder names)."""
    if "+" not in name:
        return name
    module, _, attr = name.partition("+")

    def unescape(text: str) -> str:
        raw, i = bytearray(), 0
        while i < len(text):
            if text[i] == "%":
                raw.append(int(text[i + 1 : i + 3], 16))
                i += 3
            else:
                raw += text[i].encode("ascii")
                i += 1
        return raw.decode("utf-8")

    return f"{unescape(module)}:{unescape(attr)}"


def _cell_settings(where: Path) -> tuple[int, int]:
    """The runs and seed the cell sweep in ``where`` was started with (its sweep.json)."""
    import json

    from ..sweep import MANIFEST as SWEEP_MANIFEST

    path = where / SWEEP_MANIFEST
    try:
        spec = json.loads(path.read_text(encoding="utf-8"))["spec"]
        return int(spec["runs"]), int(spec["seed"])
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise ConfigError(f"{path}: unreadable cell manifest: {exc}") from None


def _order(kind: str, name: str) -> tuple[int, int, str]:
    """Sort key of a part name: the built-ins in their order, then others by name.

    A controller ``LAW@STEER`` follows its law (:data:`STEERS` order).
    """
    steer = 0
    if kind == "law" and "@" in name:
        name, _, mode = name.rpartition("@")
        steer = STEERS.index(mode) if mode in STEERS else len(STEERS)
    names = builtin_names(kind)
    return (names.index(name), steer, "") if name in names else (len(names), steer, name)


def directory_cells(out: str | Path) -> list[Cell]:
    """Every cell that has been started in the benchmark directory ``out``, in order.

    Found by scanning ``cells/FAMILY/VESSEL/LAW/`` (folders mapped back to part names by
    inverting :func:`_slug`) for a sweep manifest, whose spec gives the runs and seed.
    Families in :data:`FAMILIES` order, then hulls and laws (built-ins first).
    """
    from ..sweep import MANIFEST as SWEEP_MANIFEST

    found = []
    for manifest in sorted(Path(out).glob(f"cells/*/*/*/{SWEEP_MANIFEST}")):
        where = manifest.parent
        family = where.parent.parent.name
        if family not in FAMILIES:
            raise ConfigError(f"{where}: {family!r} is not a benchmark family")
        runs, seed = _cell_settings(where)
        found.append(Cell(family, _unslug(where.parent.name), _unslug(where.name), runs, seed))
    return sorted(found, key=_cell_key)


def _cell_key(cell: Cell) -> tuple:
    return (list(FAMILIES).index(cell.family), _order("vessel", cell.vessel),
            _order("law", cell.law))  # fmt: skip


def spec_cells(spec: BenchmarkSpec) -> list[Cell]:
    """The cells ``spec`` asks for, with its runs and seed."""
    return [Cell(f, v, law, spec.runs, spec.seed) for f, v, law in spec.cells]


def _manifest(spec: BenchmarkSpec | None, asked: Sequence[Cell], collision_m: float) -> dict:
    from .. import __version__

    return {
        "format": FORMAT,
        "usvhunt_version": __version__,
        "spec": None if spec is None else asdict(spec),  # the latest call's, None: a rebuild
        "collision_m": collision_m,
        "cells": [[c.family, c.vessel, c.law, c.runs, c.seed] for c in asked],
    }


def _read_manifest(out: Path) -> dict[str, Any] | None:
    """The benchmark.json of ``out`` (None where there is none); refuses an unknown one."""
    import json

    path = out / MANIFEST
    if not path.is_file():
        return None
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise ConfigError(f"{path}: unreadable: {exc}") from None
    if not isinstance(data, dict) or data.get("format") not in (1, FORMAT):
        raise ConfigError(f"{path}: not a usvhunt benchmark manifest of format 1 or {FORMAT}")
    return data


def _asked_cells(data: dict[str, Any]) -> list[Cell]:
    """The cells the calls on a directory asked for (format 1: its one spec's)."""
    try:
        if "cells" in data:
            return [Cell(*map(str, c[:3]), int(c[3]), int(c[4])) for c in data["cells"]]
        spec = data["spec"]
        runs, seed = int(spec["runs"]), int(spec["seed"])
        names = [(f, v, law) for f in spec["families"] for v in spec["vessels"]
                 for law in spec["laws"]]  # fmt: skip
        return [Cell(f, v, law, runs, seed) for f, v, law in names]
    except (KeyError, TypeError, ValueError, IndexError) as exc:
        raise ConfigError(f"{MANIFEST}: no readable list of cells ({exc!r})") from None


def recorded_collision(out: str | Path) -> float | None:
    """The collision distance [m] the leaderboard of ``out`` was last read with, if any."""
    data = _read_manifest(Path(out))
    if data is None:
        return None
    value = data.get("collision_m", (data.get("spec") or {}).get("collision_m"))
    return None if value is None else float(value)


def _check_out(out: Path, cells: Sequence[Cell]) -> dict[str, Any] | None:
    """The manifest of the benchmark in ``out`` (None: a new one); refuses what clashes.

    ``out`` must be new, empty, or a benchmark directory. There, a cell of ``cells`` that
    already exists with other runs or another seed would be recomputed with other
    settings: refused, naming the cell and what differs. Every other cell is shared.
    """
    data = _read_manifest(out)
    if data is None:
        if out.exists() and (not out.is_dir() or any(out.iterdir())):
            raise ConfigError(f"--out {str(out)!r} exists and is not an empty directory")
        return None
    existing = {(c.family, c.vessel, c.law): c for c in directory_cells(out)}
    clashes = []
    for cell in cells:
        old = existing.get((cell.family, cell.vessel, cell.law))
        if old is not None and (old.runs, old.seed) != (cell.runs, cell.seed):
            clashes.append((cell, old))
    if clashes:
        cell, old = clashes[0]
        what = ", ".join(
            f"{k} {getattr(old, k)} (not {getattr(cell, k)})"
            for k in ("runs", "seed") if getattr(old, k) != getattr(cell, k)
        )  # fmt: skip
        more = f" (and {len(clashes) - 1} more cells)" if len(clashes) > 1 else ""
        raise ConfigError(
            f"--out {str(out)!r}: cell {cell.label} was run with {what}{more}; it would be "
            f"recomputed with other settings: give --runs {old.runs} --seed {old.seed} to "
            "reuse it, leave it out of the lists, or choose another --out"
        )
    return data


def _cell_sweep(cell: Cell) -> tuple[Any, dict]:
    """The sweep spec and base scenario (as data) of one cell."""
    from .. import sweep
    from ..sweep.spec import DEFAULT_R_MAX, DEFAULT_R_MIN

    base = family_scenario(cell.family, cell.law, cell.vessel)
    data: dict[str, Any] = {"base": cell.family, "runs": cell.runs, "seed": cell.seed}
    ll, _ = scale_factors(Choice("vessel", cell.vessel))
    if ll != 1.0:  # the start annulus in hull lengths (the paper hull's: the default)
        data["initial"] = {"kind": "disc", "r_min": DEFAULT_R_MIN * ll,
                           "r_max": DEFAULT_R_MAX * ll}  # fmt: skip
    cell_spec = sweep.spec_from_dict(data, source=cell.label)
    return cell_spec, scenario_data(base)


def _check_cells(
    cells: Sequence[Cell], workers: int | None, scheduler: str | None, threads: int | None
) -> None:
    """Check every cell's sweep as :func:`usvhunt.sweep.run_sweep` would, writing nothing.

    The options, and each cell's plan and size (memory and time, with the chunk size the
    sweep will take): a benchmark refused for its size leaves no ``benchmark.json`` and no
    cell folder behind, so the corrected command starts afresh.
    """
    from ..sweep.execute import _check_options, _check_size, _cpu_count, _default_chunk_size
    from ..sweep.plan import SweepPlan

    _check_options(workers, scheduler, threads)
    parallelism = _cpu_count() if workers is None else max(1, workers)
    for cell in cells:
        plan = SweepPlan(*_cell_sweep(cell))
        _check_size(plan, _default_chunk_size(plan.total_runs, parallelism))


@dataclass(frozen=True)
class Leaderboard:
    """What a benchmark directory holds, as written into it.

    ``cells``: one row per finished cell (:data:`COLUMNS`); ``comparisons``: one row per
    law against ``reference`` in the same (family, vessel) (:data:`COMPARISON_COLUMNS`);
    ``unfinished``: cells started but not finished (not in the tables); ``collision_m``
    [m] the collision distance the rows count with.
    """

    cells: Any
    comparisons: Any
    reference: str
    collision_m: float
    unfinished: tuple[Cell, ...] = ()


def run_benchmark(
    spec: BenchmarkSpec | None,
    out: str | Path,
    *,
    workers: int | None = 0,
    scheduler: str | None = None,
    threads: int | None = None,
    progress: Callable[[str, int], None] | None = None,
    figures: bool = True,
    reference: str = "paper",
    collision_m: float | None = None,
    runs: int | None = None,
    seed: int | None = None,
) -> Leaderboard:
    """Run the cells of ``spec`` into ``out``; write and return the leaderboard of ``out``.

    The leaderboard covers every cell in ``out``, those of earlier calls too: a call with
    more laws, hulls or families adds their cells. A cell already complete is kept; one
    interrupted is resumed (:func:`usvhunt.sweep.resume_sweep`), so calling this again after
    Ctrl-C finishes the benchmark. A cell that exists with other runs or another seed than
    ``spec``'s is refused (ConfigError naming it) before anything runs. A cell whose user
    law or hull's source changed since it ran (:func:`usvhunt.sweep.execute.
    changed_sources`) is computed anew, never kept or mixed with the new code's runs.

    ``spec`` None *rebuilds* the benchmark of ``out``: its cells are those started in
    ``out`` and those earlier calls asked for (``benchmark.json``); unfinished ones are
    finished, no other cell is started. ``runs`` and ``seed``, if given, must then be those
    of every such cell. ``collision_m`` [m] (default: the spec's; on a rebuild the one
    ``out`` was last read with, else :data:`COLLISION_M`) counts collisions in every row; it
    reads the stored minimum separations, so changing it recomputes nothing.

    ``reference``: the law every other law is compared with, pair by pair, in each
    (family, vessel) (:func:`compare_cells`). ``workers``, ``scheduler`` and ``threads``
    are those of :func:`usvhunt.sweep.run_sweep` (default: in this process, the numba
    threads spread over the runs of a chunk). ``progress(cell, runs)`` is called as runs
    finish.
    """
    from .. import sweep
    from ..sweep.execute import changed_sources

    out = Path(out)
    try:
        resolve("law", split_controller(reference)[0])
    except ConfigError as exc:
        raise ConfigError(f"reference: {exc}") from None
    if spec is None:
        data = _read_manifest(out)
        if data is None:
            raise ConfigError(
                f"--out {str(out)!r} holds no benchmark to rebuild; name the laws, vessels "
                "or families to run"
            )
        found = {(c.family, c.vessel, c.law): c for c in _asked_cells(data)}
        found |= {(c.family, c.vessel, c.law): c for c in directory_cells(out)}
        cells = sorted(found.values(), key=_cell_key)
        given = [c for c in cells if (runs is not None and c.runs != runs)
                 or (seed is not None and c.seed != seed)]  # fmt: skip
        if given:
            c = given[0]
            raise ConfigError(
                f"--out {str(out)!r}: cell {c.label} has runs {c.runs}, seed {c.seed}, not "
                f"runs {runs if runs is not None else c.runs}, seed "
                f"{seed if seed is not None else c.seed}; without lists the benchmark is "
                "rebuilt from its own cells: leave out --runs and --seed"
            )
        if collision_m is None:
            collision_m = recorded_collision(out) or COLLISION_M
    else:
        cells = spec_cells(spec)
        data = _check_out(out, cells)
        if collision_m is None:
            collision_m = spec.collision_m
    check_positive("collision_m", collision_m)
    _check_cells(cells, workers, scheduler, threads)
    if data is None:
        out.mkdir(parents=True, exist_ok=True)
    asked = {(c.family, c.vessel, c.law): c for c in ([] if data is None else _asked_cells(data))}
    asked |= {(c.family, c.vessel, c.law): c for c in cells}
    write_json(out / MANIFEST, _manifest(spec, sorted(asked.values(), key=_cell_key), collision_m))
    options = {"workers": workers, "scheduler": scheduler, "threads": threads, "figures": False}
    for cell in cells:
        where = cell_dir(out, cell.family, cell.vessel, cell.law)
        tick = None if progress is None else (lambda n, label=cell.label: progress(label, n))
        if (where / sweep.MANIFEST).is_file() and changed_sources(where):
            # The cell ran code of the law or hull that has since changed: its rows are
            # not those of the code named now, so the cell is computed anew.
            shutil.rmtree(where)
        if (where / "runs.parquet").is_file():
            continue
        if (where / sweep.MANIFEST).is_file():
            sweep.resume_sweep(where, progress=tick, **options)
            continue
        cell_spec, base = _cell_sweep(cell)
        where.parent.mkdir(parents=True, exist_ok=True)
        sweep.run_sweep(cell_spec, base, where, progress=tick, **options)
    board = leaderboard(out, collision_m=collision_m, reference=reference)
    write_leaderboard(board, out, figures=figures)
    return board


# --------------------------------------------------------------------------------------
# The leaderboard.

#: The leaderboard's columns of the options' own metrics (null in a cell without the option):
#: column → (heading in leaderboard.md, format, meaning). The Markdown table of a family
#: shows those its cells have.
OPTION_COLUMNS = {
    "obstacle_clearance_m": ("least clearance [m]", ".3f",
                             "least obstacle clearance of any hunter in any run"),
    "obstacle_contact_runs": ("runs with contact", ".0f",
                              "runs in which a hunter was ever inside an obstacle"),
    "estimate_error_rms_m": ("estimate error RMS [m]", ".3g",
                             "median over runs of the invader estimate's RMS error"),
    "estimate_error_final_m": ("final estimate error [m]", ".3g",
                               "median over runs of the invader estimate's final error"),
}  # fmt: skip

#: The leaderboard's columns, with their meaning (docs/benchmark.md repeats them).
COLUMNS = {
    "family": "scenario family (FAMILIES)",
    "vessel": "vessel part",
    "law": "hunting law part",
    "runs": "runs in the cell",
    "seed": "root seed of the cell's draws",
    "failed": "runs that diverged or were invalid",
    "successes": "runs that settled (captured, for the evasive family)",
    "success_rate": "successes / runs",
    "success_ci_low": "95 % Wilson interval of the success rate, low end",
    "success_ci_high": "95 % Wilson interval of the success rate, high end",
    "small_sample": "the Wilson interval reaches more than 15 points from the rate "
    "(too few runs to rank by)",
    "settling_median_s": "median time to success over all runs (a run without success "
    "counts as never: null where more than half never succeed)",
    "settling_p90_s": "90th percentile of the same (null where more than 10 % never do)",
    "final_distance_error_m": "median over runs of the largest final |e_l|",
    "final_bearing_error_rad": "median over runs of the largest final |e_α|",
    "control_effort": "median over runs of ∫(τ1² + τ3²)dt per hunter [N²·s]",
    "min_separation_m": "smallest distance between two hunters in any run",
    "collisions": "runs whose two closest hunters came nearer than collision_m",
    "saturated_fraction": "mean over runs of the fraction of step points with an input at "
    "a limit (null without limits)",
    "in_band_fraction": "mean over runs of the fraction of the last 30 s's step points with "
    "every hunter in the success band (a diverged run counts 0)",
    "rms_distance_m": "median over runs of the RMS of e_l over the hunters and the last 30 s",
    "rms_bearing_rad": "median over runs of the RMS of e_α over the hunters and the last 30 s",
} | {column: text for column, (_, _, text) in OPTION_COLUMNS.items()}

#: The per-run score columns of a cell's runs (metrics.score_metrics), by leaderboard column.
SCORES = {
    "in_band_fraction": "score_in_band_fraction",
    "rms_distance_m": "score_rms_distance_m",
    "rms_bearing_rad": "score_rms_bearing_rad",
}


def with_success(frame: Any) -> Any:
    """A cell's runs table with ``settled_clear`` (the ``"clear"`` success) where it can be had.

    ``settled_clear``: settled and no obstacle contact (``obstacle_contacts`` 0); only on a
    table that has ``obstacle_contacts``. Other tables are returned as they are.
    """
    if "obstacle_contacts" not in frame.columns or "settled_clear" in frame.columns:
        return frame
    contacts = frame["obstacle_contacts"].to_numpy(dtype=float, na_value=np.nan)
    settled = frame["settled"].fillna(False).astype(bool).to_numpy()
    return frame.assign(settled_clear=settled & (contacts == 0))


def _time_to_success(frame: Any, family: Family) -> np.ndarray:
    """Per run: the time to success [s] (:data:`SUCCESS`), ∞ where it did not happen."""
    success, time = SUCCESS[family.success]
    frame = with_success(frame)
    if success not in frame.columns:  # e.g. a faults cell whose runs diverged before the loss
        return np.full(len(frame), np.inf)
    ok = frame[success].astype("boolean").fillna(False).astype(bool).to_numpy()
    t = frame[time].to_numpy(dtype=float, na_value=np.nan)
    return np.where(ok & np.isfinite(t), t, np.inf)


def _quantile(t: np.ndarray, q: float) -> float | None:
    if len(t) == 0:
        return None
    value = float(np.quantile(t, q, method="inverted_cdf"))  # an observed time, or ∞
    return value if math.isfinite(value) else None


def _finite(frame: Any, column: str) -> np.ndarray:
    """The finite values of a column (None and NaN dropped)."""
    values = frame[column].to_numpy(dtype=float, na_value=np.nan)
    return values[np.isfinite(values)]


def _median(frame: Any, column: str) -> float | None:
    values = _finite(frame, column)
    return float(np.median(values)) if len(values) else None


def _in_band(frame: Any) -> float | None:
    """Mean in-band fraction over the runs, a run that did not finish counting 0."""
    column = SCORES["in_band_fraction"]
    if column not in frame.columns or len(frame) == 0:
        return None
    values = frame[column].to_numpy(dtype=float, na_value=np.nan)
    ok = (frame["status"] == "ok").to_numpy()
    return float(np.where(ok & np.isfinite(values), values, 0.0).mean())


def cell_row(
    frame: Any, family: str, vessel: str, law: str, collision_m: float, seed: int | None = None
) -> dict:
    """One leaderboard row (:data:`COLUMNS`) from a cell's ``runs.parquet`` frame.

    A frame without score columns (a cell computed before they existed) has null scores.
    """
    from ..analysis import is_small_sample, wilson_interval

    fam = FAMILIES[family]
    runs = len(frame)
    t = _time_to_success(frame, fam)
    successes = int(np.isfinite(t).sum())
    low, high = wilson_interval(successes, runs)
    sep = frame["min_separation_m"].to_numpy(dtype=float, na_value=np.nan)
    saturated = _finite(frame, "saturated_fraction")  # empty without limits
    clearance = _finite(frame, "obstacle_clearance_m") if "obstacle_clearance_m" in frame else ()
    contacts = _finite(frame, "obstacle_contacts") if "obstacle_contacts" in frame else ()
    return {
        "family": family,
        "vessel": vessel,
        "law": law,
        "runs": runs,
        "seed": seed,
        "failed": int((frame["status"] != "ok").sum()),
        "successes": successes,
        "success_rate": successes / runs,
        "success_ci_low": low,
        "success_ci_high": high,
        "small_sample": is_small_sample(successes, runs),
        "settling_median_s": _quantile(t, 0.5),
        "settling_p90_s": _quantile(t, 0.9),
        "final_distance_error_m": _median(frame, "max_final_distance_error_m"),
        "final_bearing_error_rad": _median(frame, "max_final_bearing_error_rad"),
        "control_effort": _median(frame, "control_effort"),
        "min_separation_m": float(np.nanmin(sep)) if np.isfinite(sep).any() else None,
        "collisions": int((sep < collision_m).sum()),
        "saturated_fraction": float(saturated.mean()) if len(saturated) else None,
        "in_band_fraction": _in_band(frame),
        "rms_distance_m": _median(frame, SCORES["rms_distance_m"])
        if SCORES["rms_distance_m"] in frame.columns else None,
        "rms_bearing_rad": _median(frame, SCORES["rms_bearing_rad"])
        if SCORES["rms_bearing_rad"] in frame.columns else None,
        "obstacle_clearance_m": float(np.min(clearance)) if len(clearance) else None,
        "obstacle_contact_runs": int((np.asarray(contacts) > 0).sum()) if len(contacts) else None,
        "estimate_error_rms_m": _median(frame, "estimate_error_rms_m")
        if "estimate_error_rms_m" in frame.columns else None,
        "estimate_error_final_m": _median(frame, "estimate_error_final_m")
        if "estimate_error_final_m" in frame.columns else None,
    }  # fmt: skip


def _runs_frame(out: str | Path, cell: Cell) -> Any:
    import pandas as pd

    frame = pd.read_parquet(cell_dir(out, cell.family, cell.vessel, cell.law) / "runs.parquet")
    return with_success(frame)


def _finished(out: str | Path, cell: Cell) -> bool:
    return (cell_dir(out, cell.family, cell.vessel, cell.law) / "runs.parquet").is_file()


def leaderboard(
    out: str | Path, *, collision_m: float = COLLISION_M, reference: str = "paper"
) -> Leaderboard:
    """The leaderboard of every finished cell in the benchmark directory ``out``.

    Rows in :func:`directory_cells` order, collisions counted at ``collision_m`` [m];
    comparisons against the law ``reference`` (:func:`compare_cells`).
    """
    import pandas as pd

    cells = directory_cells(out)
    done = [c for c in cells if _finished(out, c)]
    frames = {c: _runs_frame(out, c) for c in done}
    rows = [cell_row(frames[c], c.family, c.vessel, c.law, collision_m, c.seed) for c in done]
    return Leaderboard(
        cells=pd.DataFrame(rows, columns=list(COLUMNS)),
        comparisons=compare_cells(frames, reference),
        reference=reference,
        collision_m=collision_m,
        unfinished=tuple(c for c in cells if c not in frames),
    )


#: The outcomes of a comparison in ``comparisons.parquet``: prefix → (label, unit, the
#: column of :func:`usvhunt.analysis.compare.compare_runs`' result; None: the time column).
COMPARED = {
    "time": ("time to success", "s", None),
    "final_distance_error": ("final max |e_l|", "m", "max_final_distance_error_m"),
    "final_bearing_error": ("final max |e_α|", "rad", "max_final_bearing_error_rad"),
    "effort": ("effort", "N²·s", "control_effort"),
    "in_band": ("fraction of the last 30 s in the band", "", "score_in_band_fraction"),
    "rms_distance": ("RMS e_l over the last 30 s", "m", "score_rms_distance_m"),
}

#: The columns of ``comparisons.parquet``: one row per law against the reference law in
#: one (family, vessel), paired on their common draws. Differences are candidate −
#: reference.
COMPARISON_COLUMNS = {
    "family": "scenario family",
    "vessel": "vessel part",
    "law": "the compared (candidate) law",
    "reference": "the reference law",
    "pairs": "draws both cells ran (the first min(runs) draws of their common seed)",
    "success_reference_rate": "reference's success rate over the pairs",
    "success_candidate_rate": "candidate's success rate over the pairs",
    "success_only_reference": "pairs where only the reference succeeded",
    "success_only_candidate": "pairs where only the candidate succeeded",
    "success_difference": "candidate − reference success rate",
    "success_ci_low": "95 % Newcombe interval of the difference, low end",
    "success_ci_high": "95 % Newcombe interval of the difference, high end",
    "success_p": "exact McNemar p (two-sided)",
} | {
    f"{key}_{field}": text.format(label=label, unit=unit)
    for key, (label, unit, _) in COMPARED.items()
    for field, text in (
        ("n", "pairs where both runs have a {label} (the time: both succeeded)"),
        ("reference_median", "reference's median {label} over those pairs [{unit}]"),
        ("candidate_median", "candidate's median {label} over those pairs [{unit}]"),
        ("shift", "Hodges–Lehmann shift of the {label}, candidate − reference [{unit}]"),
        ("ci_low", "its 95 % interval (signed-rank), low end [{unit}]"),
        ("ci_high", "its 95 % interval, high end [{unit}]"),
        ("coverage", "the interval's exact coverage (below 0.95 with five pairs or fewer)"),
        ("p", "Wilcoxon signed-rank p (two-sided)"),
    )
}


def _success_columns(family: str) -> tuple[str, str]:
    """The success column and time-to-success column of a family's runs (:data:`SUCCESS`)."""
    return SUCCESS[FAMILIES[family].success]


def compare_cells(frames: dict[Cell, Any], reference: str = "paper") -> Any:
    """Every law against ``reference`` in each (family, vessel): :data:`COMPARISON_COLUMNS`.

    ``frames`` maps cells to their runs tables. Two cells are paired on the draws both ran
    (:func:`usvhunt.analysis.compare.compare_runs` with ``common=True``): the same seed
    gives draw k the same starts, invader and noise whatever the run count. A cell of
    another seed than its reference cell met other draws and is not compared.
    """
    import pandas as pd

    from ..analysis.compare import compare_runs

    refs = {(c.family, c.vessel): c for c in frames if c.law == reference}
    rows = []
    for cell, frame in frames.items():
        ref = refs.get((cell.family, cell.vessel))
        if cell.law == reference or ref is None or ref.seed != cell.seed:
            continue
        success, time = _success_columns(cell.family)
        # The scores, where both cells recorded them (cells of older runs have none).
        extra = tuple(c for c in (SCORES["in_band_fraction"], SCORES["rms_distance_m"])
                      if c in frame.columns and c in frames[ref].columns)  # fmt: skip
        result = compare_runs(frames[ref], frame, success=success, time=time, common=True,
                              extra=extra)  # fmt: skip
        s = result["success"]
        row = {
            "family": cell.family, "vessel": cell.vessel, "law": cell.law,
            "reference": reference, "pairs": result["pairs"],
            "success_reference_rate": s["reference_rate"],
            "success_candidate_rate": s["candidate_rate"],
            "success_only_reference": s["only_reference"],
            "success_only_candidate": s["only_candidate"],
            "success_difference": s["difference"], "success_ci_low": s["ci_low"],
            "success_ci_high": s["ci_high"], "success_p": s["p_value"],
        }  # fmt: skip
        for key, (_, _, column) in COMPARED.items():
            r = result.get(time if column is None else column)  # None: a score not recorded
            for field in ("n", "reference_median", "candidate_median", "shift", "ci_low",
                          "ci_high", "coverage"):  # fmt: skip
                row[f"{key}_{field}"] = None if r is None else r[field]
            row[f"{key}_p"] = None if r is None else r["p_value"]
        rows.append(row)
    frame = pd.DataFrame(rows, columns=list(COMPARISON_COLUMNS))
    for column in frame.columns[5:]:  # None (no pair) as NaN: one float or int dtype per column
        frame[column] = pd.to_numeric(frame[column])
    return frame


def _fmt(value: Any, fmt: str) -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "–"
    return format(value, fmt)


#: Significance level of the marks in the leaderboard and the printed lines.
ALPHA = 0.05


def _mark(p: Any) -> str:
    return " *" if p is not None and math.isfinite(p) and p < ALPHA else ""


def rate_text(successes: int, runs: int, low: float, high: float) -> str:
    """``"3/5 = 60 % [23 %, 88 %] (small sample)"``: a success rate with its Wilson interval.

    "(small sample)" where the interval reaches more than 15 points from the rate
    (:func:`usvhunt.analysis.is_small_sample`).
    """
    from ..analysis import is_small_sample

    small = " (small sample)" if is_small_sample(successes, runs) else ""
    rate = 100 * successes / runs
    return f"{successes}/{runs} = {rate:.0f} % [{100 * low:.0f} %, {100 * high:.0f} %]{small}"


def _shift_text(row: Any, key: str) -> str:
    shift = getattr(row, f"{key}_shift")
    if shift is None or not math.isfinite(shift):
        return "– (no pair)"
    fmt = ".3g"
    text = (
        f"{shift:+{fmt}} [{getattr(row, f'{key}_ci_low'):+{fmt}}, "
        f"{getattr(row, f'{key}_ci_high'):+{fmt}}]"
    )
    coverage = getattr(row, f"{key}_coverage")
    if coverage < 0.95 - 1e-9:
        text += f" ({coverage:.0%} CI)"
    p = getattr(row, f"{key}_p")
    return f"{text} p {p:.2g}{_mark(p)}"


def _settings_text(board: Leaderboard) -> str:
    frame = board.cells
    runs = sorted(set(frame["runs"]))
    runs_text = f"{runs[0]}" if len(runs) == 1 else f"{runs[0]}–{runs[-1]} (column runs)"
    seeds = sorted(set(frame["seed"]))
    seed_text = ", ".join(map(str, seeds))
    return (
        f"{runs_text} runs per cell, seed{'s' * (len(seeds) > 1)} {seed_text}; the cells "
        "of a family and seed meet the same draws (run k of every cell is draw k); "
        "collision: two hunters nearer than "
        f"{board.collision_m:g} m. A rate marked (small sample) has a 95 % Wilson interval "
        "reaching more than 15 points from it: too few runs to rank by."
    )


def leaderboard_markdown(board: Leaderboard, command: str | None = None) -> str:
    """The leaderboard as Markdown: per family, the cells (best success rate first).

    Then every law against the reference law on the same hull, paired draw by draw.
    """
    frame, comp = board.cells, board.comparisons
    lines = ["# Leaderboard", "", _settings_text(board)]
    if command:
        lines += ["", f"`{command}`"]
    if board.unfinished:
        names = ", ".join(c.label for c in board.unfinished)
        lines += ["", f"Unfinished cells (not in the tables; `usvhunt benchmark --out DIR` "
                  f"finishes them): {names}."]  # fmt: skip
    head = (
        "| law | vessel | success [95 % CI] | settling median / p90 [s] | final max \\|e_l\\| [m] "
        "| final max \\|e_α\\| [rad] | effort [N²s] | min sep. [m] | collisions | saturated "
        "| in band, last 30 s | RMS e_l [m] / e_α [rad], last 30 s |"
    )
    ref = board.reference
    comp_head = (
        "| law | vessel | pairs | Δ success [points] | Δ time to success [s] "
        "| Δ final max \\|e_l\\| [m] | Δ final max \\|e_α\\| [rad] | Δ effort [N²s] "
        "| Δ in band (fraction) | Δ RMS e_l [m] |"
    )
    for family in [f for f in FAMILIES if f in set(frame["family"])]:
        # Success first; where it ties (all fail, say) the score ranks the cells.
        part = frame[frame["family"] == family].sort_values(
            ["success_rate", "in_band_fraction", "rms_distance_m", "settling_median_s"],
            ascending=[False, False, True, True], na_position="last",
        )  # fmt: skip
        # The option metrics the family's cells have (obstacle clearance, estimate error).
        extra = [c for c in OPTION_COLUMNS if c in part.columns and part[c].notna().any()]
        lines += ["", f"## {family}: {FAMILIES[family].description}", "",
                  head + "".join(f" {OPTION_COLUMNS[c][0]} |" for c in extra),
                  "|" + "---|" * (12 + len(extra))]  # fmt: skip
        for r in part.itertuples():
            option_cells = "".join(f" {_fmt(getattr(r, c), OPTION_COLUMNS[c][1])} |" for c in extra)
            lines.append(
                f"| {r.law} | {r.vessel} "
                f"| {rate_text(r.successes, r.runs, r.success_ci_low, r.success_ci_high)} "
                f"| {_fmt(r.settling_median_s, '.1f')} / {_fmt(r.settling_p90_s, '.1f')} "
                f"| {_fmt(r.final_distance_error_m, '.3g')} "
                f"| {_fmt(r.final_bearing_error_rad, '.3g')} | {_fmt(r.control_effort, '.3g')} "
                f"| {_fmt(r.min_separation_m, '.2f')} | {r.collisions} "
                f"| {_fmt(r.saturated_fraction, '.1%')} | {_fmt(r.in_band_fraction, '.1%')} "
                f"| {_fmt(r.rms_distance_m, '.3g')} / {_fmt(r.rms_bearing_rad, '.3g')} |"
                + option_cells
            )
        against = comp[comp["family"] == family]
        if against.empty:
            continue
        success = "capture" if FAMILIES[family].success == "captured" else "success"
        lines += [
            "",
            f"Against `{ref}` on the same hull, pair by pair on the draws both cells ran "
            f"(candidate − {ref}; {success}: exact McNemar p, Newcombe 95 % interval; the "
            "others: Hodges–Lehmann shift, 95 % signed-rank interval, Wilcoxon p; "
            f"\\* p < {ALPHA}; time only where both runs succeeded):",
            "",
            comp_head,
            "|" + "---|" * 10,
        ]
        for r in against.itertuples():
            lines.append(
                f"| {r.law} | {r.vessel} | {r.pairs} "
                f"| {100 * r.success_difference:+.0f} [{100 * r.success_ci_low:+.0f}, "
                f"{100 * r.success_ci_high:+.0f}] p {r.success_p:.2g}{_mark(r.success_p)} "
                + "".join(f"| {_shift_text(r, key)} " for key in COMPARED)
                + "|"
            )
    return "\n".join(lines) + "\n"


def comparison_summary(board: Leaderboard) -> list[str]:
    """One line per law that differs significantly (p < :data:`ALPHA`) from the reference.

    Each line names the cell, the number of pairs and every significant difference with
    its interval; a single line says so when none does.
    """
    comp = board.comparisons
    lines = []
    for r in comp.itertuples():
        parts = []
        if r.success_p < ALPHA:
            parts.append(
                f"success {100 * r.success_difference:+.0f} points "
                f"[{100 * r.success_ci_low:+.0f}, {100 * r.success_ci_high:+.0f}] "
                f"p={r.success_p:.2g}"
            )
        for key, (label, unit, _) in COMPARED.items():
            p = getattr(r, f"{key}_p")
            if p is not None and math.isfinite(p) and p < ALPHA:
                parts.append(
                    f"{label} {getattr(r, f'{key}_shift'):+.3g}{' ' + unit if unit else ''} "
                    f"[{getattr(r, f'{key}_ci_low'):+.3g}, {getattr(r, f'{key}_ci_high'):+.3g}] "
                    f"p={p:.2g}"
                )
        if parts:
            lines.append(f"  {r.family}/{r.vessel} {r.law} vs {r.reference} ({r.pairs} pairs): "
                         + "; ".join(parts))  # fmt: skip
    if comp.empty:
        return [f"  no law to compare with {board.reference} (no cell of it beside another law's)"]
    if not lines:
        return [f"  no law differs significantly from {board.reference} (p < {ALPHA}) "
                f"in {len(comp)} paired comparisons"]  # fmt: skip
    return lines


def write_leaderboard(board: Leaderboard, out: str | Path, *, figures: bool) -> None:
    """Write the leaderboard's files into ``out``, each whole.

    ``leaderboard.parquet``, ``comparisons.parquet``, ``leaderboard.md`` and (``figures``)
    the figures of :func:`leaderboard_figures`.
    """
    from ..output import atomic_path

    out = Path(out)
    with atomic_path(out / "leaderboard.parquet") as tmp:
        board.cells.to_parquet(tmp, index=False)
    with atomic_path(out / "comparisons.parquet") as tmp:
        board.comparisons.to_parquet(tmp, index=False)
    write_text(out / "leaderboard.md", leaderboard_markdown(board))
    if figures:
        leaderboard_figures(board, out)


#: Fixed colours of the built-in hulls and laws (a user part's comes from its name).
HULL_COLORS = {"paper": "#1f77b4", "cybership2": "#ff7f0e", "otter": "#2ca02c"}
LAW_COLORS = {"paper": "#d62728", "standoff": "#9467bd", "fixed-time": "#17becf",
              "distributed": "#8c564b", "paper@course": "#ff9896"}  # fmt: skip
#: Colours a user part's name is hashed onto (none of the built-ins').
_USER_COLORS = ("#e377c2", "#7f7f7f", "#bcbd22", "#393b79", "#ad494a", "#637939",
                "#843c39", "#e7969c", "#6b6ecf", "#000000")  # fmt: skip
#: One marker per family, fixed by name.
FAMILY_MARKERS = {"constant": "o", "sinusoidal": "s", "evasive": "D", "current": "^",
                  "noisy": "v", "limits": "P", "hunters-8": "X", "waves": "<", "wind": ">",
                  "obstacles": "h", "faults": "*", "bearing-only": "d"}  # fmt: skip


def part_color(kind: str, name: str) -> str:
    """The colour of a hull (``kind`` "vessel") or law in every figure, fixed by its name.

    A built-in's from :data:`HULL_COLORS` / :data:`LAW_COLORS`; any other name's from a
    stable hash of the name (not Python's salted ``hash``), so it is the same in every run
    whatever else the benchmark holds.
    """
    import hashlib

    table = HULL_COLORS if kind == "vessel" else LAW_COLORS
    if name in table:
        return table[name]
    digest = hashlib.sha256(f"{kind}:{name}".encode()).digest()
    return _USER_COLORS[int.from_bytes(digest[:4], "big") % len(_USER_COLORS)]


def _sorted_names(kind: str, names: Any) -> list[str]:
    return sorted(set(names), key=lambda n: _order(kind, n))


def relative_effort(board: Leaderboard) -> Any:
    """Each cell's median effort over that of the reference law in its (family, vessel).

    A pandas Series aligned with ``board.cells`` (NaN where the reference has no cell there
    or no positive effort): efforts in N²·s are not comparable across hulls (the Otter's
    thrusters put ~1e5 N²·s where a 1:70 model ship puts ~1e2), their ratios are.
    """
    import pandas as pd

    frame = board.cells
    ref = frame[frame["law"] == board.reference].set_index(["family", "vessel"])
    ref_effort = ref["control_effort"].astype(float)
    keys = list(zip(frame["family"], frame["vessel"], strict=True))
    base = np.array([ref_effort.get(k, np.nan) for k in keys], dtype=float)
    effort = frame["control_effort"].to_numpy(dtype=float, na_value=np.nan)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(base > 0, effort / base, np.nan)
    return pd.Series(ratio, index=frame.index, name="relative_effort")


def _runs_text(frame: Any) -> str:
    runs = sorted(set(frame["runs"]))
    if not runs:
        return "no finished cell"
    return f"{runs[0]} runs per cell" if len(runs) == 1 else f"{runs[0]}–{runs[-1]} runs per cell"


def leaderboard_figures(board: Leaderboard, out: str | Path) -> list[Path]:
    """The figures of the cells in ``board``: success, settling time, effort against time.

    ``success.png`` and ``settling.png``: one panel per family, the laws along x, one bar
    per hull (coloured by :func:`part_color`), success with its Wilson interval; a cell
    nothing succeeds in is marked "never". ``effort_vs_settling.png``: one panel per hull,
    one point per cell where most runs succeed (marker per family, colour per law), the
    effort relative to the reference law's in the same (family, vessel). Legends are
    outside the axes. Any subset of cells draws, also one where nothing succeeded.
    """
    from matplotlib.figure import Figure
    from matplotlib.patches import Patch

    from ..viz.plots import save_figure

    frame = board.cells
    out = Path(out)
    paths = []
    families = [f for f in FAMILIES if f in set(frame["family"])]
    vessels = _sorted_names("vessel", frame["vessel"])
    n = max(len(families), 1)
    cols = min(n, 4)
    rows = math.ceil(n / cols)
    hull_handles = [Patch(color=part_color("vessel", v), label=v) for v in vessels]
    for name, what in (("success", "success rate"), ("settling", "median time to success [s]")):
        fig = Figure(figsize=(max(3.6 * cols, 6.4), 3.0 * rows + 1.0), layout="constrained")
        axes = fig.subplots(rows, cols, squeeze=False)
        for ax, family in zip(axes.flat, families, strict=False):
            part = frame[frame["family"] == family]
            laws = _sorted_names("law", part["law"])
            x = np.arange(len(laws))
            width = 0.8 / len(vessels)
            for k, vessel in enumerate(vessels):
                cells = part[part["vessel"] == vessel].set_index("law").reindex(laws)
                pos = x + (k - (len(vessels) - 1) / 2) * width
                color = part_color("vessel", vessel)
                if name == "success":
                    y = cells["success_rate"].to_numpy(dtype=float, na_value=np.nan)
                    err = np.vstack([
                        y - cells["success_ci_low"].to_numpy(dtype=float, na_value=np.nan),
                        cells["success_ci_high"].to_numpy(dtype=float, na_value=np.nan) - y,
                    ])  # fmt: skip
                    ax.bar(pos, np.nan_to_num(y), width, color=color)
                    ax.errorbar(pos, y, yerr=err, fmt="none", ecolor="black", capsize=2, lw=0.8)
                    # k/n above each whisker: a 0 % bar is otherwise invisible
                    for p, top, k, m in zip(pos, y + err[1], cells["successes"], cells["runs"],
                                            strict=True):  # fmt: skip
                        if np.isfinite(top):
                            ax.text(p, top + 0.02, f"{int(k)}/{int(m)}", ha="center",
                                    va="bottom", fontsize=6)  # fmt: skip
                    ax.set_ylim(0, 1.15)
                else:
                    y = cells["settling_median_s"].to_numpy(dtype=float, na_value=np.nan)
                    ax.bar(pos, np.nan_to_num(y, nan=0.0), width, color=color)
                    ran = cells["runs"].notna().to_numpy()
                    for p, v, r in zip(pos, y, ran, strict=True):
                        if r and not np.isfinite(v):
                            ax.text(p, 0, "never", rotation=90, ha="center", va="bottom",
                                    fontsize=7)  # fmt: skip
            if name == "settling":  # from 0 up, also where nothing settles (all bars 0)
                ax.set_ylim(0.0, max(ax.get_ylim()[1], 1.0))
            ax.set_xticks(x, laws, rotation=20, fontsize=8)
            ax.set_title(f"{family} ({FAMILIES[family].success})", fontsize=9)
            ax.set_ylabel(what, fontsize=8)
        for ax in list(axes.flat)[len(families) :]:
            ax.axis("off")
        if not families:
            axes.flat[0].text(0.5, 0.5, "no finished cell", ha="center", va="center")
        fig.legend(
            handles=hull_handles,
            title="vessel",
            loc="outside lower center",
            ncol=max(len(vessels), 1),
            fontsize=8,
            title_fontsize=8,
            frameon=False,
        )
        bars = "; whiskers: 95 % Wilson interval" if name == "success" else ""
        fig.suptitle(f"{what} per law and vessel\n({_runs_text(frame)}{bars})", fontsize=10)
        paths.append(save_figure(fig, out / f"{name}.png", dpi=110))
    paths.append(_effort_figure(board, out))
    return paths


def _effort_figure(board: Leaderboard, out: Path) -> Path:
    """``effort_vs_settling.png``: see :func:`leaderboard_figures`."""
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D

    from ..viz.plots import save_figure

    frame = board.cells
    vessels = _sorted_names("vessel", frame["vessel"]) or ["–"]
    ratio = relative_effort(board).to_numpy(dtype=float)
    t = frame["settling_median_s"].to_numpy(dtype=float, na_value=np.nan)
    shown = np.isfinite(t) & np.isfinite(ratio) & (ratio > 0)
    fig = Figure(figsize=(max(3.8 * len(vessels) + 1.8, 6.4), 4.6), layout="constrained")
    axes = fig.subplots(1, len(vessels), squeeze=False, sharey=True)[0]
    for ax, vessel in zip(axes, vessels, strict=True):
        here = shown & (frame["vessel"] == vessel).to_numpy()
        for i in np.flatnonzero(here):
            r = frame.iloc[i]
            ax.scatter(
                t[i],
                ratio[i],
                marker=FAMILY_MARKERS.get(r["family"], "o"),
                s=42,
                color=part_color("law", r["law"]),
                edgecolor="black",
                linewidth=0.5,
            )
        ax.axhline(1.0, color="0.6", lw=0.8, ls="--")
        if not here.any():
            ax.text(0.5, 0.5, "no cell here where most runs\nsucceed beside a reference cell",
                    transform=ax.transAxes, ha="center", va="center", fontsize=8)  # fmt: skip
        ax.set_title(f"vessel {vessel}", fontsize=9)
        ax.set_xlabel("median time to success [s]", fontsize=8)
    if shown.any():  # a ratio reads best on a log axis; with nothing to show keep it linear
        from matplotlib.ticker import FuncFormatter

        axes[0].set_yscale("log")
        plain = FuncFormatter(lambda v, _: f"{v:g}")  # 0.5, 1, 2 rather than 2×10⁰
        axes[0].yaxis.set_major_formatter(plain)
        axes[0].yaxis.set_minor_formatter(plain)
    axes[0].set_ylabel(f"median effort / {board.reference}'s (same family, vessel)", fontsize=8)
    laws = _sorted_names("law", frame["law"])
    families = [f for f in FAMILIES if f in set(frame["family"])]
    handles = [Line2D([], [], ls="", marker="o", color=part_color("law", law), label=law)
               for law in laws] + [
        Line2D([], [], ls="", marker=FAMILY_MARKERS.get(f, "o"), color="0.4", label=f)
        for f in families
    ]  # fmt: skip
    fig.legend(handles=handles, loc="outside right center", fontsize=8, frameon=False,
               title="law (colour)\nfamily (marker)", title_fontsize=8)  # fmt: skip
    fig.suptitle(
        f"effort relative to {board.reference}'s against time to success\none point per "
        f"cell where most runs succeed ({_runs_text(frame)})",
        fontsize=9,
    )
    return save_figure(fig, out / "effort_vs_settling.png", dpi=110)


def spec_from_args(
    laws: Sequence[str] | None,
    vessels: Sequence[str] | None,
    families: Sequence[str] | None,
    runs: int | None,
    seed: int | None,
    collision_m: float | None = COLLISION_M,
) -> BenchmarkSpec:
    """A :class:`BenchmarkSpec` from the command line.

    None: every built-in law and vessel, :data:`DEFAULT_FAMILIES`; 200 runs, seed 0,
    :data:`COLLISION_M`. A family name of :data:`FAMILY_GROUPS` stands for its families.
    """
    runs = 200 if runs is None else runs
    seed = 0 if seed is None else seed
    collision_m = COLLISION_M if collision_m is None else collision_m
    default = default_spec(runs, seed)
    return BenchmarkSpec(
        laws=tuple(laws) if laws else default.laws,
        vessels=tuple(vessels) if vessels else default.vessels,
        families=expand_families(families) if families else default.families,
        runs=runs, seed=seed, collision_m=collision_m,
    )  # fmt: skip


__all__ = [
    "COLUMNS", "COMPARISON_COLUMNS", "FAMILIES", "BenchmarkSpec", "Cell", "Family",
    "Leaderboard", "cell_dir", "compare_cells", "default_spec", "directory_cells",
    "family_scenario", "leaderboard", "part_color", "run_benchmark", "scaled_limits",
]  # fmt: skip
