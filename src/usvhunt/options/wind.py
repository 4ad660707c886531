"""Wind: a mean wind with seeded gusts (Harris spectrum) and its loads on each hunter's hull.

**Wind.** A uniform wind of mean speed V̄ [m/s] blowing towards the earth-frame direction
β_w [rad], with gusts along it from the Harris spectrum (Harris, *The nature of the wind*,
1971; DNV-RP-C205 (2021) §2.3; Fossen, *Handbook of Marine Craft Hydrodynamics and Motion
Control*, 2nd ed. 2021, §10.1.2):

    S(f) = 4 κ L V̄ / (2 + χ²)^(5/6),   χ = f L / V̄   [m²/s² per Hz],

κ the surface drag coefficient (0.0026), L the length scale (1800 m). Its variance is
σ² = ∫₀^∞ S df = c_H κ V̄² with c_H = 4 · 2^(−1/3) · √π Γ(1/3) / (2 Γ(5/6)) ≈ 6.678. The
gust is realised as V_g(t) = Σ_i b_i cos(2π f_i t + φ_i): the band [f_lo, f_hi] cut into N
bins of equal width in log f, each component carrying its bin's variance b_i²/2 = ∫_bin S df
at a frequency drawn inside the bin (uniformly in log f), with a uniform phase, all from
the option's ``seed``. The wind is the same at every hunter (gust length scales of the
order of L are far larger than a hunting ring).

**Loads** (Fossen 2021 §10.1.1, the coefficient forms for ships symmetric about their
centre planes; the approach of Isherwood 1972 and Blendermann 1994 with the simplest
coefficients): with the wind velocity in the body frame (u_w, v_w) and the hull's
velocity over ground (u_g, v_g), the relative velocity u_rw = u_g − u_w, v_rw = v_g − v_w,
V_rw² = u_rw² + v_rw² and the angle of attack γ_rw = −atan2(v_rw, u_rw),

    X = −½ ρ_a V_rw² c_x cos(γ_rw) A_F,
    Y =  ½ ρ_a V_rw² c_y sin(γ_rw) A_L,
    N =  ½ ρ_a V_rw² c_n sin(2γ_rw) A_L L,

ρ_a = 1.224 kg/m³, A_F and A_L the frontal and lateral projected areas above water, L the
length overall. A head wind (relative air from ahead, γ_rw = 0) gives X = −½ ρ_a V_rw² c_x
A_F and no side force or moment; a beam wind (γ_rw = ±π/2) Y = ±½ ρ_a V_rw² c_y A_L and no
moment. They act on the hull through its diagonal model (:mod:`usvhunt.engine.compose`,
role ``loads``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pydantic import ConfigDict

from .._jit import part
from ..errors import (
    MAX_ANGLE,
    ConfigError,
    check_bool,
    check_finite,
    check_integer,
    check_nonnegative,
    check_positive,
    set_checked,
)
from ..parts import Option
from . import OptionKind, harmonic_bins

#: Air density [kg/m³] (Fossen 2021 §10.1.1, at 20 °C).
RHO_AIR = 1.224
#: Most gust components: each takes three entries of the environment row.
MAX_COMPONENTS = 16
#: Header entries of the environment row before the gust components.
_HEADER = ("n", "speed", "cos_dir", "sin_dir", "fx", "fy", "fn")
#: The windage of each built-in hull: (frontal area A_F [m²], lateral area A_L [m²],
#: length overall L [m]). CyberShip II (L = 1.255 m, B = 0.29 m) and the Otter (L = 2.0 m,
#: B = 1.08 m) are given an assumed 0.1 m (CyberShip II) and 0.3 m (Otter, hull and
#: electronics box) of height above water, A_F = B h and A_L = L h; the paper's hull is
#: CyberShip II scaled to its mass, lengths by (1.956/25.8)^(1/3), areas by its square.
_S = (1.956 / 25.8) ** (1 / 3)
HULL_WINDAGE = {
    "cybership2": (0.29 * 0.1, 1.255 * 0.1, 1.255),
    "otter": (1.08 * 0.3, 2.0 * 0.3, 2.0),
    "paper": (0.29 * 0.1 * _S * _S, 1.255 * 0.1 * _S * _S, 1.255 * _S),
}
#: c_H of σ² = c_H κ V̄² for the Harris spectrum over 0 … ∞ (module docstring).
HARRIS_VARIANCE = (
    4.0 * 2.0 ** (-1.0 / 3.0) * math.sqrt(math.pi) * math.gamma(1 / 3) / (2 * math.gamma(5 / 6))
)


@dataclass(frozen=True, kw_only=True)
class Wind:
    """Mean wind, its gusts and the windage of each hull.

    ``speed`` V̄ [m/s] (0: no wind, the option off), ``direction`` β_w [rad] towards which
    it blows (from the earth x axis); ``gusts`` whether the Harris gusts are added, with
    ``kappa`` κ, ``scale`` L [m], ``components`` N (1 … :data:`MAX_COMPONENTS`) over the band
    [``f_min``, ``f_max``] [Hz], ``seed``; the wind coefficients ``cx``, ``cy``, ``cn``; and
    ``frontal_area``, ``lateral_area`` [m²], ``length`` [m] of the hull (None: the built-in
    hull's, :data:`HULL_WINDAGE`; a user's hull needs all three).
    """

    __pydantic_config__ = ConfigDict(extra="forbid")

    speed: float = 0.0
    direction: float = 0.0
    gusts: bool = True
    kappa: float = 0.0026
    scale: float = 1800.0
    components: int = MAX_COMPONENTS
    f_min: float = 0.001
    f_max: float = 1.0
    seed: int = 0
    cx: float = 0.7
    cy: float = 0.8
    cn: float = 0.1
    frontal_area: float | None = None
    lateral_area: float | None = None
    length: float | None = None

    def __post_init__(self) -> None:
        set_checked(self, "speed", check_nonnegative("speed", self.speed))
        if self.speed > 100.0:
            raise ConfigError(f"speed must be <= 100 m/s, got {self.speed!r}", field="speed")
        set_checked(self, "direction", check_finite("direction", self.direction, MAX_ANGLE))
        set_checked(self, "gusts", check_bool("gusts", self.gusts))
        for name in ("kappa", "scale", "f_min", "f_max"):
            set_checked(self, name, check_positive(name, getattr(self, name)))
        if self.f_max <= self.f_min:
            raise ConfigError(
                f"f_max ({self.f_max!r}) must be > f_min ({self.f_min!r})", field="f_max"
            )
        set_checked(
            self, "components", check_integer("components", self.components, 1, MAX_COMPONENTS)
        )
        set_checked(self, "seed", check_integer("seed", self.seed, 0))
        for name in ("cx", "cy", "cn"):
            set_checked(self, name, check_finite(name, getattr(self, name), 10.0))
        for name in ("frontal_area", "lateral_area", "length"):
            if getattr(self, name) is not None:
                set_checked(self, name, check_positive(name, getattr(self, name), 1e4))

    @property
    def active(self) -> bool:
        """True when there is wind (V̄ > 0)."""
        return self.speed > 0.0

    def spectrum(self, f: np.ndarray) -> np.ndarray:
        """Harris S(f) [m²/s² per Hz] at frequencies ``f`` [Hz] (V̄ > 0)."""
        chi = np.asarray(f, dtype=float) * self.scale / self.speed
        return 4.0 * self.kappa * self.scale * self.speed / (2.0 + chi * chi) ** (5.0 / 6.0)

    @property
    def variance(self) -> float:
        """σ² of the gust over all frequencies, c_H κ V̄² [m²/s²] (closed form)."""
        return HARRIS_VARIANCE * self.kappa * self.speed**2

    def realise(self) -> np.ndarray:
        """The gust components, array (N, 3) of [b_i [m/s], f_i [Hz], φ_i [rad]].

        N bins of equal width in log f over [f_min, f_max]; each component carries its
        bin's variance b_i²/2 = ∫_bin S df (Simpson's rule in log f on 65 points), at a
        frequency drawn uniformly in log f inside the bin, with a uniform phase.
        """
        lo, hi = math.log(self.f_min), math.log(self.f_max)

        def density(s):  # ∫ S df = ∫ S(e^s) e^s ds
            return self.spectrum(np.exp(s)) * np.exp(s)

        amplitude, log_f, phase = harmonic_bins(self.seed, lo, hi, self.components, density)
        return np.stack([amplitude, np.exp(log_f), phase], axis=-1)

    def gust(self, t: np.ndarray) -> np.ndarray:
        """V_g(t) [m/s], the realised gust at times ``t`` [s] (zero without gusts)."""
        t = np.asarray(t, dtype=float)
        if not (self.active and self.gusts):
            return np.zeros_like(t)
        b, f, phi = (c[:, None] for c in self.realise().T)
        return np.sum(b * np.cos(2.0 * math.pi * f * t[None] + phi), axis=0)

    def windage(self, hull: str) -> tuple[float, float, float]:
        """(A_F [m²], A_L [m²], L [m]) of the hull named ``hull``."""
        given = (self.frontal_area, self.lateral_area, self.length)
        if None in given and hull not in HULL_WINDAGE:
            raise ConfigError(
                f"wind.frontal_area, wind.lateral_area and wind.length: the hull {hull!r} "
                f"has no built-in windage; give all three",
                field="frontal_area",
            )
        base = HULL_WINDAGE.get(hull, given)
        return tuple(b if g is None else g for g, b in zip(given, base, strict=True))

    def as_row(self, hull: str = "paper") -> list[float]:
        """The environment row: header (:data:`_HEADER`), then 2π f_i, φ_i, b_i per component.

        ``fx`` = ½ ρ_a c_x A_F, ``fy`` = ½ ρ_a c_y A_L, ``fn`` = ½ ρ_a c_n A_L L [kg/m].
        """
        row = [0.0] * (len(_HEADER) + 3 * MAX_COMPONENTS)
        if not self.active:
            return row
        frontal, lateral, length = self.windage(hull)
        comp = self.realise() if self.gusts else np.zeros((0, 3))
        row[: len(_HEADER)] = [
            len(comp), self.speed, math.cos(self.direction), math.sin(self.direction),
            0.5 * RHO_AIR * self.cx * frontal, 0.5 * RHO_AIR * self.cy * lateral,
            0.5 * RHO_AIR * self.cn * lateral * length,
        ]  # fmt: skip
        for i, (b, f, phi) in enumerate(comp):
            row[len(_HEADER) + 3 * i : len(_HEADER) + 3 * i + 3] = [2.0 * math.pi * f, phi, b]
        return row


@part
def wind_coefficients(u_rw, v_rw, fx, fy, fn):
    """(X [N], Y [N], N [N·m]) from the relative wind (u_rw, v_rw) [m/s] in the body frame.

    ``fx``, ``fy``, ``fn`` = ½ ρ_a c_x A_F, ½ ρ_a c_y A_L, ½ ρ_a c_n A_L L. With
    γ = −atan2(v_rw, u_rw): cos γ = u_rw/V, sin γ = −v_rw/V, sin 2γ = 2 sin γ cos γ, so
    V² cos γ = V u_rw and so on (no angle needed, and no division by a zero V).
    """
    speed = math.hypot(u_rw, v_rw)
    return (
        -fx * speed * u_rw,
        -fy * speed * v_rw,
        -2.0 * fn * u_rw * v_rw,
    )


@part
def wind_loads(t, i, x, y, psi, c, s, u, v, r, vgx, vgy, env):
    """Body-frame wind loads (X [N], Y [N], N [N·m]) on the hunter with heading ψ at time t.

    The air moves over ground, so the relative wind is taken against the hull's velocity
    over ground (vgx, vgy): in a current (:mod:`usvhunt.options.current`) that is the
    velocity through the water plus the current.
    """
    o = AT
    n = int(env[o])
    speed = env[o + 1]
    for m in range(n):
        j = o + 7 + 3 * m
        speed += env[j + 2] * math.cos(env[j] * t + env[j + 1])
    wx, wy = speed * env[o + 2], speed * env[o + 3]
    # the air's velocity relative to the hull, over ground, in the body frame
    ax, ay = vgx - wx, vgy - wy
    u_rw = ax * c + ay * s
    v_rw = -ax * s + ay * c
    return wind_coefficients(u_rw, v_rw, env[o + 4], env[o + 5], env[o + 6])


PARTS = {
    "none": Option("wind", "none", {}),
    "harris": Option("wind", "harris", {"loads": wind_loads}, feature="wind"),
}


def _metrics(wind: Wind, scenario, stats) -> dict:
    sigma = float(np.sqrt(0.5 * np.sum(wind.realise()[:, 0] ** 2))) if wind.gusts else 0.0
    return {"wind_speed_m_per_s": wind.speed, "wind_gust_std_m_per_s": sigma}


def _check(wind: Wind, scenario) -> None:
    if wind.active:
        wind.windage(scenario.vessel_choice.part.key)  # a user's hull needs its windage


OPTION = OptionKind(
    name="wind",
    params=Wind,
    parts=PARTS,
    select=lambda wind: "harris" if wind.active else "none",
    env=(
        *(f"wind_{h}" for h in _HEADER),
        *(f"wind_{q}{m}" for m in range(MAX_COMPONENTS) for q in ("omega", "phase", "b")),
    ),
    env_row=lambda wind, scenario: wind.as_row(scenario.vessel_choice.part.key),
    units={
        "speed": "m/s",
        "direction": "rad",
        "scale": "m",
        "f_min": "Hz",
        "f_max": "Hz",
        "frontal_area": "m^2",
        "lateral_area": "m^2",
        "length": "m",
    },
    metrics=_metrics,
    metric_keys={
        "wind_speed_m_per_s": ("m/s", "float"),
        "wind_gust_std_m_per_s": ("m/s", "float"),
    },
    check=_check,
    dynamic_only=True,
)
#: Offset of ``wind_n`` in the environment row.
AT = OPTION.at
