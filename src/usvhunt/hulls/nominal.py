"""The diagonal vessel model of paper eq. (2): the parameters every autopilot is built on.

:class:`VesselParams` is the paper's hull (its §4 values by default) and, for every other
hull, the *nominal* diagonal model that its part's ``nominal(params)`` returns: the
autopilots' model terms and an evasive invader use it (:data:`usvhunt.layout.NOMINAL`).
It imports nothing of the package's parts, so that :mod:`usvhunt.parts` can check a hull's
``nominal`` against it without an import cycle.
"""

from __future__ import annotations

from dataclasses import astuple, dataclass, fields

import numpy as np
from pydantic import ConfigDict

from ..errors import check_positive, set_checked


@dataclass(frozen=True, kw_only=True)
class VesselParams:
    """Inertia (kg, kg·m²) and linear damping (kg/s, kg·m²/s) of one vessel.

    Defaults are the paper's §4 values (a 1:70 model ship, CyberShip-like).
    """

    __pydantic_config__ = ConfigDict(extra="forbid")

    m11: float = 1.956
    m22: float = 2.405
    m33: float = 0.043
    d11: float = 2.436
    d22: float = 12.992
    d33: float = 0.0564

    def __post_init__(self) -> None:
        for f in fields(self):
            set_checked(self, f.name, check_positive(f.name, getattr(self, f.name)))

    def as_array(self) -> np.ndarray:
        """``[m11, m22, m33, d11, d22, d33]`` as the kernels take it."""
        return np.array(astuple(self), dtype=np.float64)


@dataclass(frozen=True, kw_only=True)
class HullScale:
    """A hull's size, speed and actuator limits: what a benchmark family scales by.

    ``length`` [m] overall length, ``top_speed`` [m/s] the speed its full surge force
    reaches in calm water, ``tau1_max`` [N] and ``tau3_max`` [N·m] the largest surge force
    and yaw moment its actuators give; ``source`` where the numbers come from.
    """

    length: float
    top_speed: float
    tau1_max: float
    tau3_max: float
    source: str = ""

    def __post_init__(self) -> None:
        for name in ("length", "top_speed", "tau1_max", "tau3_max"):
            set_checked(self, name, check_positive(name, getattr(self, name)))
