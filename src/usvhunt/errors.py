"""Error types and the small validators every parameter dataclass uses.

Every message names the field and the offending value, so a user can fix a scenario
file without reading a traceback.

The validators are strict about types, in the Python API as in files: a number is an
``int`` or ``float`` (or a numpy integer/floating scalar), never a ``bool`` or a string; a
boolean is a ``bool``; an integer field takes no float, not even ``3.0``. Each returns the
value normalised to the plain Python type (``float``, ``int``, ``bool``, ``str``), so a
dataclass stores ``1.0`` whether it was given ``1`` or ``numpy.float64(1.0)``.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import Any

import numpy as np

#: Largest |coordinate| accepted for a start position, slot radius or safety radius [m].
#: Beyond it a plane model of the sea is meaningless, and squared ranges approach the
#: range of a double (the spacing of doubles near 1e9 m is still 1.2e-7 m, far below the
#: 0.1 m settling band).
MAX_COORDINATE = 1e9
#: Largest |speed| accepted for a velocity input [m/s] (hunter start, invader, current).
MAX_SPEED = 1e3
#: Largest |angle| accepted [rad]. Angles are wrapped to (−π, π] by subtracting multiples
#: of 2π; near 1e6 rad that still leaves errors of ~1e-10 rad, but near 1e20 the wrap
#: itself is off by more than π.
MAX_ANGLE = 1e6


class UsvhuntError(Exception):
    """Base class for errors usvhunt reports to its users."""


class ConfigError(UsvhuntError, ValueError):
    """A parameter, scenario or file is invalid; the message names the field and value.

    ``field`` is set when the message starts with the name of the offending field (so a
    caller that knows where the object sits can prefix its path, ``hunters[1].l_d ...``).
    """

    def __init__(self, message: str, *, field: str | None = None):
        super().__init__(message)
        self.field = field


class SimulationDiverged(UsvhuntError, RuntimeError):
    """A run became non-finite or singular; the message names the time and the vehicle.

    Attributes ``time_s`` and ``vehicle`` (hunter index, or ``"invader"``) say where.
    """

    def __init__(self, message: str, *, time_s: float, vehicle: int | str, reason: str):
        super().__init__(message)
        self.time_s = time_s
        self.vehicle = vehicle
        self.reason = reason


def _fail(name: str, message: str) -> ConfigError:
    return ConfigError(f"{name} {message}", field=name)


def _is_bool(value: Any) -> bool:
    return isinstance(value, bool | np.bool_)


def check_number(name: str, value: Any) -> float:
    """``value`` as a ``float``; raise :class:`ConfigError` unless it is a real number.

    Accepts ``int``, ``float`` and numpy integer/floating scalars; rejects ``bool`` (a
    ``True`` where a number belongs is a mistake, not 1.0), strings and everything else.
    NaN and ±inf pass here; :func:`check_finite` refuses them.
    """
    if _is_bool(value) or not isinstance(value, int | float | np.integer | np.floating):
        raise _fail(name, f"must be a number, got {value!r}")
    try:
        return float(value)
    except OverflowError:  # an int beyond the range of a double
        raise _fail(name, f"must be finite, got {value!r}") from None


def check_finite(name: str, value: Any, limit: float | None = None, unit: str = "") -> float:
    """``value`` as a finite ``float``, else :class:`ConfigError`.

    With ``limit``, also |value| ≤ limit (``unit`` names its unit in the message).
    """
    x = check_number(name, value)
    if not math.isfinite(x):
        raise _fail(name, f"must be finite, got {value!r}")
    if limit is not None and abs(x) > limit:
        raise _fail(name, f"must be within ±{limit:g}{' ' + unit if unit else ''}, got {value!r}")
    return x


def check_positive(name: str, value: Any, limit: float | None = None, unit: str = "") -> float:
    """``value`` as a finite ``float`` > 0 (and ≤ ``limit`` if given), else :class:`ConfigError`."""
    x = check_finite(name, value, limit, unit)
    if x <= 0:
        raise _fail(name, f"must be > 0, got {value!r}")
    return x


def check_nonnegative(name: str, value: Any, limit: float | None = None, unit: str = "") -> float:
    """``value`` as a finite ``float`` ≥ 0 (and ≤ ``limit`` if given), else :class:`ConfigError`."""
    x = check_finite(name, value, limit, unit)
    if x < 0:
        raise _fail(name, f"must be >= 0, got {value!r}")
    return x


def check_integer(name: str, value: Any, minimum: int, maximum: int | None = None) -> int:
    """``value`` as an ``int`` with ``minimum`` ≤ value (≤ ``maximum``), else :class:`ConfigError`.

    A bool or a float (even ``3.0``) is not an integer.
    """
    ok = not _is_bool(value) and isinstance(value, int | np.integer)
    if not ok or value < minimum or (maximum is not None and value > maximum):
        bounds = f">= {minimum}" if maximum is None else f"in [{minimum}, {maximum}]"
        raise _fail(name, f"must be an integer {bounds}, got {value!r}")
    return int(value)


def check_bool(name: str, value: Any) -> bool:
    """``value`` as a ``bool``; raise :class:`ConfigError` for anything else (``"yes"``, 1)."""
    if not _is_bool(value):
        raise _fail(name, f"must be true or false, got {value!r}")
    return bool(value)


def check_choice(name: str, value: Any, choices: Iterable[str]) -> str:
    """``value`` if it is one of the strings ``choices``, else :class:`ConfigError`."""
    choices = tuple(choices)
    if not isinstance(value, str) or value not in choices:
        listed = ", ".join(repr(c) for c in choices)
        raise _fail(name, f"must be one of {listed}, got {value!r}")
    return value


def check_str(name: str, value: Any) -> str:
    """``value`` if it is a ``str``, else :class:`ConfigError`."""
    if not isinstance(value, str):
        raise _fail(name, f"must be a string, got {value!r}")
    return value


def check_instance(name: str, value: Any, kind: type | tuple[type, ...]) -> Any:
    """``value`` if it is an instance of ``kind``, else :class:`ConfigError` naming the type."""
    if not isinstance(value, kind):
        kinds = kind if isinstance(kind, tuple) else (kind,)
        names = " or ".join(k.__name__ for k in kinds)
        raise _fail(name, f"must be a {names}, got {type(value).__name__} {value!r}")
    return value


def set_checked(obj: Any, name: str, value: Any) -> None:
    """Store a normalised ``value`` on a frozen dataclass (in ``__post_init__``)."""
    object.__setattr__(obj, name, value)


def format_duration(seconds: float) -> str:
    """``seconds`` in the largest unit that fits: years, days, h, min or s (3 digits)."""
    for unit, size in (("years", 365.25 * 86400), ("days", 86400), ("h", 3600), ("min", 60)):
        if seconds >= size:
            return f"{seconds / size:.3g} {unit}"
    return f"{seconds:.3g} s"


def short_repr(value: Any, limit: int = 80) -> str:
    """``repr(value)``, cut to ``limit`` characters (``...`` at the end)."""
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def pydantic_problem(err: dict, where: str, *, hint: str = "") -> str:
    """One pydantic error (an entry of ``ValidationError.errors()``) as one line.

    ``where: what is wrong (got value)``, ``where`` the path as the user wrote it (each file
    format spells its own). An unknown key gets ``hint`` (e.g. "; did you mean 'l_d'?"); a
    validator's message that already shows the value, or judges a whole table, gets no
    "(got …)".
    """
    kind, got = err["type"], err.get("input")
    if kind in ("unexpected_keyword_argument", "extra_forbidden"):
        return f"{where}: unknown key (value {short_repr(got)}){hint}"
    if kind in ("missing_argument", "missing"):
        return f"{where}: required key is missing"
    msg = err["msg"].removeprefix("Value error, ")
    if kind == "value_error":
        exc = err.get("ctx", {}).get("error")
        if not where:
            return msg
        if isinstance(exc, ConfigError) and exc.field and msg.startswith(exc.field):
            return f"{where}.{msg}"  # "hunters[1].l_d must be > 0, got 0.0"
        if isinstance(got, dict | list) or repr(got) in msg:
            return f"{where}: {msg}"
    return f"{where}: {msg} (got {short_repr(got)})"
