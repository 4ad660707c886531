"""Error types and the small validators every parameter dataclass uses.

Every message names the field and the offending value, so a user can fix a scenario
file without reading a traceback.
"""

from __future__ import annotations

import math


class UsvhuntError(Exception):
    """Base class for errors usvhunt reports to its users."""


class ConfigError(UsvhuntError, ValueError):
    """A parameter, scenario or file is invalid; the message names the field and value."""


class SimulationDiverged(UsvhuntError, RuntimeError):
    """A run became non-finite or singular; the message names the time and the vehicle.

    Attributes ``time_s`` and ``vehicle`` (hunter index, or ``"invader"``) say where.
    """

    def __init__(self, message: str, *, time_s: float, vehicle: int | str, reason: str):
        super().__init__(message)
        self.time_s = time_s
        self.vehicle = vehicle
        self.reason = reason


def check_finite(name: str, value: float) -> None:
    """Raise :class:`ConfigError` unless ``value`` is a finite real number."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ConfigError(f"{name} must be a number, got {value!r}")
    if not math.isfinite(value):
        raise ConfigError(f"{name} must be finite, got {value!r}")


def check_integer(name: str, value: int, minimum: int) -> None:
    """Raise :class:`ConfigError` unless ``value`` is an integer (not a bool) ≥ ``minimum``."""
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        raise ConfigError(f"{name} must be an integer >= {minimum}, got {value!r}")


def check_positive(name: str, value: float) -> None:
    """Raise :class:`ConfigError` unless ``value`` is finite and > 0."""
    check_finite(name, value)
    if value <= 0:
        raise ConfigError(f"{name} must be > 0, got {value!r}")


def check_nonnegative(name: str, value: float) -> None:
    """Raise :class:`ConfigError` unless ``value`` is finite and ≥ 0."""
    check_finite(name, value)
    if value < 0:
        raise ConfigError(f"{name} must be >= 0, got {value!r}")
