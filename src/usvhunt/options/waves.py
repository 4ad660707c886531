"""Waves: a seeded irregular sea (JONSWAP) and its loads on each hunter's hull.

**Sea state.** A long-crested sea of significant height H_s [m] and peak period T_p [s],
travelling towards the earth-frame direction β [rad], with the JONSWAP spectrum (Hasselmann
et al. 1973, in the form of DNV-RP-C205 (2021) §3.5.5; Fossen, *Handbook of Marine Craft
Hydrodynamics and Motion Control*, 2nd ed. 2021, §10.2.1):

    S(ω) = A_γ (5/16) H_s² ω_p⁴ ω⁻⁵ exp(−(5/4)(ω/ω_p)⁻⁴) γ^exp(−(ω−ω_p)²/(2σ²ω_p²)),

ω_p = 2π/T_p, σ = 0.07 (ω ≤ ω_p) or 0.09, A_γ = 1 − 0.287 ln γ; γ = 1 is the
Pierson–Moskowitz spectrum. It is realised as a sum of N harmonic components,

    ζ(x, y, t) = Σ_i a_i cos(ω_i t − k_i (x cos β + y sin β) + φ_i),   a_i = √(2 S(ω_i) Δω),

with deep-water wave numbers k_i = ω_i²/g, one frequency drawn uniformly inside each of N
equal bins of [0.6 ω_p, 3 ω_p] (random frequencies: the record never repeats), each
carrying its bin's energy a_i²/2 = ∫_bin S dω, and random phases φ_i, all from the option's
``seed``: the same sea for every controller and hunter. The band holds all but the tail
above 3 ω_p of m0 = H_s²/16 (0.8 % at γ = 3.3, measured in docs/beyond.md).

**Loads** on a hunter (3-DOF, body frame), its hull taken as a wall-sided box of length L,
beam B and draft T, χ = β − ψ the wave direction relative to the bow, k_x = k cos χ,
k_y = k sin χ:

- first order, Froude–Krylov: the undisturbed wave pressure p = ρ g a e^{kz} cos θ
  integrated over the box (Faltinsen, *Sea Loads on Ships and Offshore Structures*, 1990,
  §3.1; docs/beyond.md derives it). With θ the component's phase at the hull's centre,
  F(k, ℓ) = 2 sin(kℓ/2)/k and F' = dF/dk,

      X = −ρ g a D k_x F(k_x, L) F(k_y, B) sin θ,
      Y = −ρ g a D k_y F(k_x, L) F(k_y, B) sin θ,
      N = −ρ g a D (k_y F'(k_x, L) F(k_y, B) − k_x F(k_x, L) F'(k_y, B)) cos θ,

  D = (1 − e^{−kT})/k, summed over the components. Diffraction and radiation are left out
  (in long waves they raise the force by about the added-mass ratio, docs/beyond.md);
- second order, the mean drift force in the short-wave (total reflection) limit of a
  wall-sided body (Faltinsen 1990, eq. (5.47)): each face of the box that the waves
  strike, of length ℓ and outward normal n, is pushed with ½ ρ g a² ℓ (n·k̂)² along −n;
  in the irregular sea Σ_i ½ ρ g a_i² = ρ g m0, so X̄, Ȳ = −ρ g m0 Σ_faces ℓ (n·k̂)² n and
  N̄ = 0 (a box's face forces pass through its centre). This limit is an upper bound for
  waves longer than the hull.

The loads act on the hull through its diagonal model (:mod:`usvhunt.engine.compose`,
role ``loads``). Heave, roll and pitch are not modelled.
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

#: Gravity [m/s²] and sea water density [kg/m³] (DNV-RP-C205 §2).
G, RHO = 9.81, 1025.0
#: Most harmonic components: each takes four entries of the environment row.
MAX_COMPONENTS = 32
#: The band the components cover, in units of ω_p (holds all but the tail of m0).
BAND = (0.6, 3.0)
#: Header entries of the environment row before the components.
_HEADER = ("n", "cos_dir", "sin_dir", "length", "beam", "drift")
#: The box (length, beam) [m] that stands for each built-in hull. CyberShip II: L = 1.255 m,
#: B = 0.29 m (Skjetne, Smogeli & Fossen 2004); Otter: L = 2.0 m, B = 1.08 m (Maritime
#: Robotics; Fossen's PythonVehicleSimulator). The paper gives no dimensions for its hull
#: (m11 = 1.956 kg): CyberShip II scaled geometrically to that mass, by (1.956/25.8)^(1/3).
HULL_BOX = {
    "cybership2": (1.255, 0.29),
    "otter": (2.0, 1.08),
    "paper": (1.255 * (1.956 / 25.8) ** (1 / 3), 0.29 * (1.956 / 25.8) ** (1 / 3)),
}


@dataclass(frozen=True, kw_only=True)
class Waves:
    """A sea state and the box that stands for each hull in it.

    ``hs`` H_s [m] (0: calm, the option off), ``tp`` T_p [s], ``direction`` β [rad]
    (towards which the waves travel, from the earth x axis), ``gamma`` the JONSWAP peak
    factor γ (1 … 7; 1 is Pierson–Moskowitz), ``components`` N (1 … :data:`MAX_COMPONENTS`),
    ``seed`` of frequencies and phases, ``drift`` whether the mean drift force acts.
    ``length``, ``beam`` [m]: the box that stands for the hull (None: the built-in hull's,
    :data:`HULL_BOX`; a user's hull needs them); its draft T = m11/(ρ L B) gives the box
    the mass of the hull's model (m11, added mass included).
    """

    __pydantic_config__ = ConfigDict(extra="forbid")

    hs: float = 0.0
    tp: float = 2.0
    direction: float = 0.0
    gamma: float = 3.3
    components: int = MAX_COMPONENTS
    seed: int = 0
    drift: bool = True
    length: float | None = None
    beam: float | None = None

    def __post_init__(self) -> None:
        set_checked(self, "hs", check_nonnegative("hs", self.hs))
        if self.hs > 20.0:
            raise ConfigError(f"hs must be <= 20 m, got {self.hs!r}", field="hs")
        set_checked(self, "tp", check_positive("tp", self.tp))
        set_checked(self, "direction", check_finite("direction", self.direction, MAX_ANGLE))
        set_checked(self, "gamma", check_positive("gamma", self.gamma))
        if not 1.0 <= self.gamma <= 7.0:
            raise ConfigError(f"gamma must be in [1, 7], got {self.gamma!r}", field="gamma")
        set_checked(
            self, "components", check_integer("components", self.components, 1, MAX_COMPONENTS)
        )
        set_checked(self, "seed", check_integer("seed", self.seed, 0))
        set_checked(self, "drift", check_bool("drift", self.drift))
        for name in ("length", "beam"):
            if getattr(self, name) is not None:
                set_checked(self, name, check_positive(name, getattr(self, name), 1e3, "m"))

    @property
    def active(self) -> bool:
        """True when there are waves (H_s > 0)."""
        return self.hs > 0.0

    @property
    def omega_p(self) -> float:
        """Peak frequency ω_p = 2π/T_p [rad/s]."""
        return 2.0 * math.pi / self.tp

    def spectrum(self, omega: np.ndarray) -> np.ndarray:
        """JONSWAP S(ω) [m² s/rad] at ``omega`` [rad/s] (any shape, > 0)."""
        w = np.asarray(omega, dtype=float)
        wp = self.omega_p
        pm = 5.0 / 16.0 * self.hs**2 * wp**4 * w**-5.0 * np.exp(-1.25 * (w / wp) ** -4.0)
        sigma = np.where(w <= wp, 0.07, 0.09)
        peak = self.gamma ** np.exp(-((w - wp) ** 2) / (2.0 * sigma**2 * wp**2))
        return (1.0 - 0.287 * math.log(self.gamma)) * pm * peak

    def realise(self) -> np.ndarray:
        """The harmonic components, array (N, 3) of [a_i [m], ω_i [rad/s], φ_i [rad]].

        The band is cut into N equal bins; component i carries its bin's energy exactly,
        a_i²/2 = ∫_bin S dω (Simpson's rule on 65 points), at a frequency drawn uniformly
        inside the bin, with a uniform phase; both from ``numpy.random.default_rng(seed)``.
        So the realised m0 = Σ a_i²/2 is the band's, for every seed.
        """
        lo, hi = (f * self.omega_p for f in BAND)
        amplitude, omega, phase = harmonic_bins(self.seed, lo, hi, self.components, self.spectrum)
        return np.stack([amplitude, omega, phase], axis=-1)

    def elevation(self, x: float, y: float, t: np.ndarray) -> np.ndarray:
        """ζ(x, y, t) [m] of the realised sea at the point (x, y) [m] and times ``t`` [s]."""
        comp = self.realise()
        a, w, phi = comp[:, 0:1], comp[:, 1:2], comp[:, 2:3]
        k = w * w / G
        along = x * math.cos(self.direction) + y * math.sin(self.direction)
        return np.sum(a * np.cos(w * np.asarray(t)[None] - k * along + phi), axis=0)

    def box(self, hull: str, m11: float) -> tuple[float, float, float]:
        """(L, B, T) [m] of the box for the hull named ``hull`` of surge mass m11 [kg]."""
        length, beam = self.length, self.beam
        if length is None or beam is None:
            if hull not in HULL_BOX:
                raise ConfigError(
                    f"waves.length and waves.beam: the hull {hull!r} has no built-in box; give "
                    f"both (m)",
                    field="length",
                )
            length = HULL_BOX[hull][0] if length is None else length
            beam = HULL_BOX[hull][1] if beam is None else beam
        return length, beam, m11 / (RHO * length * beam)

    def as_row(self, hull: str = "paper", m11: float = 1.956) -> list[float]:
        """The environment row: header (:data:`_HEADER`), then k_i, ω_i, φ_i, q_i per component.

        ``hull`` and ``m11`` [kg] give the box (:meth:`box`). q_i = ρ g a_i (1 − e^{−k_i T})/k_i
        is the component's pressure integrated over the draft [N/m]; the drift entry is
        ρ g m0 [N/m] with m0 = Σ a_i²/2 (0: no drift).
        """
        row = [0.0] * (len(_HEADER) + 4 * MAX_COMPONENTS)
        if not self.active:
            return row
        length, beam, draft = self.box(hull, m11)
        comp = self.realise()
        m0 = 0.5 * float(np.sum(comp[:, 0] ** 2))
        row[: len(_HEADER)] = [
            len(comp), math.cos(self.direction), math.sin(self.direction), length, beam,
            RHO * G * m0 if self.drift else 0.0,
        ]  # fmt: skip
        for i, (a, w, phi) in enumerate(comp):
            k = w * w / G
            q = RHO * G * a * -math.expm1(-k * draft) / k
            row[len(_HEADER) + 4 * i : len(_HEADER) + 4 * i + 4] = [k, w, phi, q]
        return row


@part(inline=True)
def _span(k, length):
    """F(k, ℓ) = ∫_{−ℓ/2}^{ℓ/2} e^{−ikx} dx = 2 sin(kℓ/2)/k and its derivative dF/dk."""
    u = 0.5 * k * length
    if abs(u) < 1e-4:  # series: the closed forms cancel
        return length * (1.0 - u * u / 6.0), -length * length * length * k / 12.0
    s, c = math.sin(u), math.cos(u)
    return 2.0 * s / k, length * (c - s / u) / k


@part
def drift_force(cos_chi, sin_chi, length, beam, rho_g_m0):
    """Mean drift force (X̄, Ȳ) [N] on a wall-sided box, short-wave limit (Faltinsen 1990).

    (cos χ, sin χ) the wave direction relative to the bow; each face the waves strike (n·k̂
    < 0) is pushed along −n with ρ g m0 ℓ (n·k̂)².
    """
    # The bow face (n = +x, ℓ = B) is struck when cos χ < 0 and pushed aft, the stern face
    # when cos χ > 0 and pushed forward: both along the waves, ρ g m0 B cos²χ. Likewise the
    # sides (ℓ = L) with sin χ.
    return (
        rho_g_m0 * beam * cos_chi * abs(cos_chi),
        rho_g_m0 * length * sin_chi * abs(sin_chi),
    )


@part
def wave_loads(t, i, x, y, psi, c, s, u, v, r, vgx, vgy, env):
    """Body-frame wave loads (X [N], Y [N], N [N·m]) on the hunter at (x, y, ψ) at time t.

    First-order Froude–Krylov loads of every component on the box hull plus the mean drift
    force (module docstring); ``env`` the environment row (``waves_*`` entries).
    """
    o = AT
    n = int(env[o])
    cb, sb = env[o + 1], env[o + 2]
    length, beam = env[o + 3], env[o + 4]
    # χ = β − ψ: the wave direction in the body frame
    cos_chi = cb * c + sb * s
    sin_chi = sb * c - cb * s
    along = x * cb + y * sb
    fx, fy, fn = 0.0, 0.0, 0.0
    for m in range(n):
        j = o + 6 + 4 * m
        k, w, phi, q = env[j], env[j + 1], env[j + 2], env[j + 3]
        theta = w * t - k * along + phi
        kx, ky = k * cos_chi, k * sin_chi
        f_l, df_l = _span(kx, length)
        f_b, df_b = _span(ky, beam)
        sin_t, cos_t = math.sin(theta), math.cos(theta)
        area = f_l * f_b
        fx -= q * kx * area * sin_t
        fy -= q * ky * area * sin_t
        fn -= q * (ky * df_l * f_b - kx * f_l * df_b) * cos_t
    dx, dy = drift_force(cos_chi, sin_chi, length, beam, env[o + 5])
    return fx + dx, fy + dy, fn


PARTS = {
    "none": Option("waves", "none", {}),
    "jonswap": Option("waves", "jonswap", {"loads": wave_loads}, feature="waves"),
}


def _hull(scenario) -> tuple[str, float]:
    """The scenario's hull name and surge mass m11 [kg] (its box, :meth:`Waves.box`)."""
    return scenario.vessel_choice.part.key, scenario.nominal_vessel.m11


def _check(waves: Waves, scenario) -> None:
    if waves.active:
        waves.box(*_hull(scenario))  # a user's hull needs its box


def _metrics(waves: Waves, scenario, stats) -> dict:
    m0 = 0.5 * float(np.sum(waves.realise()[:, 0] ** 2))
    return {"waves_hs_m": waves.hs, "waves_tp_s": waves.tp, "waves_realised_hs_m": 4 * m0**0.5}


OPTION = OptionKind(
    name="waves",
    params=Waves,
    parts=PARTS,
    select=lambda waves: "jonswap" if waves.active else "none",
    env=(
        *(f"waves_{h}" for h in _HEADER),
        *(f"waves_{q}{m}" for m in range(MAX_COMPONENTS) for q in ("k", "omega", "phase", "q")),
    ),
    env_row=lambda waves, scenario: waves.as_row(*_hull(scenario)),
    units={
        "hs": "m",
        "tp": "s",
        "direction": "rad",
        "length": "m",
        "beam": "m",
    },
    metrics=_metrics,
    metric_keys={
        "waves_hs_m": ("m", "float"),
        "waves_tp_s": ("s", "float"),
        "waves_realised_hs_m": ("m", "float"),
    },
    check=_check,
    dynamic_only=True,
)
#: Offset of ``waves_n`` in the environment row.
AT = OPTION.at
