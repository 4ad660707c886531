"""The "small uncertain disturbance" of the paper's Figs. 11–12, made explicit (ERRATA 11).

The paper gives neither form nor size. usvhunt adds a bounded, seeded signal to the rates of
u, v, r and ψ of every hunter:

    u̇ += d_u(t),  v̇ += d_v(t),  ṙ += d_r(t),  ψ̇ += d_ψ(t),
    d_c(t) = Σ_{m=1..M} (A_c / M) sin(ω_{c,m} t + φ_{c,m})

with ω drawn uniformly from [omega_min, omega_max] and φ uniformly from [0, 2π), so
|d_c(t)| ≤ A_c always. ``form = "constant"`` instead draws a constant bias ±A_c per channel
(the worst steady disturbance of that size). Units: A_u, A_v in m/s², A_r in rad/s², A_ψ in
rad/s. Same seed, same signal.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal, get_args

import numpy as np
from pydantic import ConfigDict

from .._jit import part
from ..errors import (
    ConfigError,
    check_choice,
    check_integer,
    check_nonnegative,
    check_positive,
    set_checked,
)
from ..parts import Option
from . import OptionKind

CHANNELS = ("u", "v", "r", "psi")
#: Most sine components per channel: the kernels sum all of them for every hunter at
#: every RK4 stage, and :meth:`Disturbance.sample` stores N × 4 × M × 3 numbers.
MAX_COMPONENTS = 1000
Form = Literal["multisine", "constant"]


@dataclass(frozen=True, kw_only=True)
class Disturbance:
    """Amplitudes (bounds) per channel, the signal form, and its seed.

    ``u``, ``v`` [m/s²], ``r`` [rad/s²], ``psi`` [rad/s] are the bounds A_c; ``components``
    is M (1 … :data:`MAX_COMPONENTS`), ``omega_min``/``omega_max`` [rad/s] the frequency
    band of the multisine, ``seed`` an integer ≥ 0.
    """

    __pydantic_config__ = ConfigDict(extra="forbid")

    u: float = 0.0
    v: float = 0.0
    r: float = 0.0
    psi: float = 0.0
    form: Form = "multisine"
    components: int = 3
    omega_min: float = 0.05
    omega_max: float = 1.0
    seed: int = 0

    def __post_init__(self) -> None:
        for name in CHANNELS:
            set_checked(self, name, check_nonnegative(name, getattr(self, name)))
        set_checked(self, "form", check_choice("form", self.form, get_args(Form)))
        components = check_integer("components", self.components, 1, MAX_COMPONENTS)
        set_checked(self, "components", components)
        set_checked(self, "omega_min", check_positive("omega_min", self.omega_min))
        set_checked(self, "omega_max", check_positive("omega_max", self.omega_max))
        if self.omega_max < self.omega_min:
            raise ConfigError(
                f"omega_max ({self.omega_max!r}) must be >= omega_min ({self.omega_min!r})",
                field="omega_max",
            )
        set_checked(self, "seed", check_integer("seed", self.seed, 0))

    @property
    def active(self) -> bool:
        """True when any channel has a non-zero bound."""
        return any(getattr(self, c) > 0 for c in CHANNELS)

    def amplitudes(self) -> np.ndarray:
        """``[A_u, A_v, A_r, A_ψ]``."""
        return np.array([getattr(self, c) for c in CHANNELS], dtype=float)

    def sample(self, n_hunters: int, rng: np.random.Generator | None = None) -> np.ndarray:
        """Draw the signal parameters: array (n_hunters, 4, M, 3) of [amplitude, ω, φ].

        ``rng`` defaults to ``numpy.random.default_rng(self.seed)``.
        """
        n_hunters = check_integer("n_hunters", n_hunters, 1)
        rng = np.random.default_rng(self.seed) if rng is None else rng
        m = 1 if self.form == "constant" else self.components
        out = np.zeros((n_hunters, len(CHANNELS), m, 3))
        amp = self.amplitudes()[None, :, None]
        if self.form == "constant":
            sign = rng.choice([-1.0, 1.0], size=(n_hunters, len(CHANNELS), 1))
            out[..., 0] = amp * sign
            out[..., 2] = 0.5 * math.pi  # sin(0·t + π/2) = 1
        else:
            out[..., 0] = amp / m
            out[..., 1] = rng.uniform(self.omega_min, self.omega_max, (n_hunters, 4, m))
            out[..., 2] = rng.uniform(0.0, 2.0 * math.pi, (n_hunters, 4, m))
        return out


@part(inline=True)
def no_disturbance(t, d, i):
    """The calm-water part: all four disturbance rates are zero."""
    return 0.0, 0.0, 0.0, 0.0


@part
def _channel(t, d, i, c):
    total = 0.0
    for m in range(d.shape[2]):
        total += d[i, c, m, 0] * math.sin(d[i, c, m, 1] * t + d[i, c, m, 2])
    return total


@part
def multisine_disturbance(t, d, i):
    """(d_u, d_v, d_r, d_ψ) of hunter i at time t; ``d`` (N, 4, M, 3) from :meth:`sample`."""
    return _channel(t, d, i, 0), _channel(t, d, i, 1), _channel(t, d, i, 2), _channel(t, d, i, 3)


#: The disturbance options. ``multisine`` runs in the per-scenario kernel only (its
#: per-hunter tables are not laid out for the lane kernel).
PARTS = {
    "none": Option("disturbance", "none", {"rates": no_disturbance}),
    "multisine": Option("disturbance", "multisine", {"rates": multisine_disturbance}, lanes=False),
}

OPTION = OptionKind(
    name="disturbance",
    params=Disturbance,
    parts=PARTS,
    select=lambda disturbance: "multisine" if disturbance.active else "none",
    units={
        **dict.fromkeys(("u", "v"), "m/s^2"),
        "r": "rad/s^2",
        "psi": "rad/s",
        **dict.fromkeys(("omega_min", "omega_max"), "rad/s"),
    },
)
