"""Hunting-quality metrics, computed from final states and the kernel's online statistics.

All functions take numpy arrays whose last axis is the hunter axis and work for any
leading (batch) axes, so a sweep computes the same numbers for every run at once.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .errors import check_integer, check_nonnegative, check_positive
from .geometry import wrap

#: Keys of metrics.json every run has, in order (:func:`feature_metrics` adds the keys of
#: the options a scenario switches on). Units are in :data:`METRIC_UNITS`.
METRIC_KEYS = (
    "scenario",
    "hunters",
    "gains",
    "autopilot",
    "surge_reference",
    "derivative",
    "dt",
    "t_final",
    "settling_distance_m",
    "settling_bearing_rad",
    "settling_hold_s",
    "final_distance_error_m",
    "final_bearing_error_rad",
    "settling_time_s",
    "final_hold_s",
    "final_spacing_rad",
    "heading_spread_rad",
    "course_error_rad",
    "min_separation_m",
    "peak_surge_force",
    "peak_yaw_moment",
)

#: The unit of every key metrics.json can hold ("" for labels, counts and fractions).
METRIC_UNITS = {
    "scenario": "",
    "hunters": "",
    "gains": "",
    "autopilot": "",
    "surge_reference": "",
    "derivative": "",
    "dt": "s",
    "t_final": "s",
    "settling_distance_m": "m",
    "settling_bearing_rad": "rad",
    "settling_hold_s": "s",
    "final_distance_error_m": "m",
    "final_bearing_error_rad": "rad",
    "settling_time_s": "s",
    "final_hold_s": "s",
    "final_spacing_rad": "rad",
    "heading_spread_rad": "rad",
    "course_error_rad": "rad",
    "min_separation_m": "m",
    "peak_surge_force": "N",
    "peak_yaw_moment": "N m",
    "captured": "",
    "capture_time_s": "s",
    "capture_hold_s": "s",
    "saturated_fraction": "",
    "tau1_limit_N": "N",
    "tau3_limit_Nm": "N m",
    "path_length_m": "m",
    "ring_rate_rad_per_s": "rad/s",
    "safety_radius_m": "m",
    "sensing_noise_m": "m",
    "sensing_period_s": "s",
    "current_compensated": "",
}


def final_hold(last_unsettled_step: int, dt: float, n_steps: int) -> float:
    """How long [s] the settling criterion has held at the end of the run.

    The criterion is evaluated at every step point k = 0 … ``n_steps`` (t = k·dt);
    ``last_unsettled_step`` is the last k at which it failed (−1: never). The final
    interval in which it holds runs from step ``last_unsettled_step + 1`` to ``n_steps``
    and lasts (n_steps − last_unsettled_step − 1)·dt; it is 0 when the criterion fails at
    the last step or holds at the last step only.
    """
    n_steps = check_integer("n_steps", n_steps, 0)
    last = check_integer("last_unsettled_step", last_unsettled_step, -1, n_steps)
    check_positive("dt", dt)
    return max(n_steps - last - 1, 0) * dt


def settling_time(
    last_unsettled_step: int, dt: float, n_steps: int, *, hold: float
) -> float | None:
    """Settling time [s]: when the criterion last began to hold, if it then held ``hold`` s.

    The criterion (max|e_l| < distance and max|e_α| < bearing over the hunters,
    :class:`~usvhunt.scenario.Settling`) is evaluated at every step point k = 0 …
    ``n_steps`` (t = k·``dt``); ``last_unsettled_step`` is the last k at which it failed
    (−1: never). The final interval in which it holds at every step to the end starts at
    s = ``last_unsettled_step`` + 1. The settling time is s·dt, reported only if that
    interval lasts at least ``hold`` [s], i.e. n_steps − s ≥ round(hold / dt) (the same
    whole number of steps the capture counts); otherwise, and when the criterion fails at
    the last step, the run has not settled and the result is None.

    An early entry into the band that is left again does not count: only the final
    interval does. Callers pass the scenario's ``settling.hold`` (no default, so none can
    forget it); ``hold = 0`` accepts an interval of any length, even the last step alone.
    """
    n_steps = check_integer("n_steps", n_steps, 0)
    last = check_integer("last_unsettled_step", last_unsettled_step, -1, n_steps)
    check_positive("dt", dt)
    check_nonnegative("hold", hold)
    start = last + 1
    if start > n_steps or n_steps - start < round(hold / dt):
        return None
    return start * dt


def ring_spacing(x: np.ndarray, y: np.ndarray, xp: np.ndarray, yp: np.ndarray) -> np.ndarray:
    """Angular gaps [rad] between neighbouring hunters around the invader.

    ``x, y`` (..., N) hunter positions, ``xp, yp`` (...) invader position. The gaps are
    taken counter-clockwise from the hunter with the smallest polar angle and sum to 2π;
    an even ring of N hunters gives 2π/N each.
    """
    theta = np.sort(np.arctan2(y - yp[..., None], x - xp[..., None]), axis=-1)
    closing = theta[..., :1] + 2.0 * np.pi - theta[..., -1:]
    return np.concatenate([np.diff(theta, axis=-1), closing], axis=-1)


def heading_spread(psi: np.ndarray) -> np.ndarray:
    """Largest wrapped heading difference between any two hunters [rad], over axis −1."""
    diff = np.abs(wrap(psi[..., :, None] - psi[..., None, :]))
    return diff.max(axis=(-2, -1))


def course_error(psi: np.ndarray, course: np.ndarray) -> np.ndarray:
    """Largest |wrap(ψ_i − course)| over the hunters [rad]; ``course`` has shape (...)."""
    return np.abs(wrap(psi - course[..., None])).max(axis=-1)


def final_metrics(
    hunters: np.ndarray, signals: np.ndarray, invader: np.ndarray
) -> dict[str, np.ndarray]:
    """Metrics of the final sample, over any leading batch axes.

    ``hunters`` (..., N, 8), ``signals`` (..., N, 7), ``invader`` (..., 5) as recorded
    (``[x, y, ψ, vx, vy]``).
    """
    course = np.arctan2(invader[..., 4], invader[..., 3])
    return {
        "final_distance_error_m": np.abs(signals[..., 0]),
        "final_bearing_error_rad": np.abs(signals[..., 1]),
        "final_spacing_rad": ring_spacing(
            hunters[..., 0], hunters[..., 1], invader[..., 0], invader[..., 1]
        ),
        "heading_spread_rad": heading_spread(hunters[..., 2]),
        "course_error_rad": course_error(hunters[..., 2], course),
    }


def _plain(value: Any) -> Any:
    """Convert numpy scalars/arrays to JSON-ready Python values (inf becomes None)."""
    if isinstance(value, np.ndarray):
        return [_plain(v) for v in value.tolist()]
    if isinstance(value, float | np.floating):
        return float(value) if np.isfinite(value) else None
    return value


def run_metrics(result) -> dict[str, Any]:
    """The metrics.json dictionary of one :class:`~usvhunt.simulation.SimulationResult`.

    Names what ran (scenario, gains preset, autopilot kind and options, the settling
    criterion) beside the metrics; units in :data:`METRIC_UNITS`.
    """
    sc = result.scenario
    final = final_metrics(result.hunters[-1], result.signals[-1], result.invader[-1])
    st = sc.settling
    last = result.last_unsettled_step
    out: dict[str, Any] = {
        "scenario": sc.name,
        "hunters": sc.n_hunters,
        "gains": sc.gains_label,
        "autopilot": sc.autopilot.kind,
        "surge_reference": sc.autopilot.surge_reference,
        "derivative": sc.autopilot.derivative,
        "dt": sc.dt,
        "t_final": sc.t_final,
        "settling_distance_m": st.distance,
        "settling_bearing_rad": st.bearing,
        "settling_hold_s": st.hold,
        **final,
        "settling_time_s": settling_time(last, sc.dt, sc.n_steps, hold=st.hold),
        "final_hold_s": final_hold(last, sc.dt, sc.n_steps),
        "min_separation_m": result.min_separation,
        "peak_surge_force": result.peak_tau1,
        "peak_yaw_moment": result.peak_tau3,
    }
    metrics = {key: _plain(out[key]) for key in METRIC_KEYS}
    metrics.update(feature_metrics(result))
    return metrics


def feature_metrics(result) -> dict[str, Any]:
    """What the beyond-the-paper options add to metrics.json (only those switched on).

    ``captured`` / ``capture_time_s``: whether and when the criterion had first held for
    ``capture_hold_s`` (the end of that hold, capture_step·dt). ``saturated_fraction``:
    step points k = 0 … n_steps at which any hunter's input was at a limit, divided by
    n_steps + 1. ``path_length_m``: distance sailed by all hunters together.
    """
    sc = result.scenario
    features = sc.features
    extra: dict[str, Any] = {}
    if "evasive" in features:
        captured = result.capture_step >= 0
        extra["captured"] = captured
        extra["capture_time_s"] = result.capture_step * sc.dt if captured else None
        extra["capture_hold_s"] = sc.settling.hold
    if "limits" in features:
        extra["saturated_fraction"] = result.saturated_steps / (sc.n_steps + 1)
        extra["tau1_limit_N"] = sc.limits.tau1
        extra["tau3_limit_Nm"] = sc.limits.tau3
    if sc.ring_rate != 0.0:
        extra["ring_rate_rad_per_s"] = sc.ring_rate
    if "ring" in features or "safety" in features or sc.ring_rate != 0.0:
        extra["path_length_m"] = result.path_length
    if "safety" in features:
        extra["safety_radius_m"] = sc.safety.radius
    if "sensing" in features:
        extra["sensing_noise_m"] = sc.sensing.noise
        extra["sensing_period_s"] = sc.sensing.period
    if "current" in features:
        extra["current_compensated"] = sc.current.compensate
    return {k: _plain(v) for k, v in extra.items()}


def _s(value: float | None, unit: str, digits: str = ".2f", none: str = "none") -> str:
    return none if value is None else f"{value:{digits}} {unit}"


def summary_text(metrics: dict[str, Any]) -> str:
    """Human-readable lines about one run: what ran, then every metric with its unit."""
    m = metrics
    settle = m["settling_time_s"]
    hold = m["settling_hold_s"]
    if settle is not None:
        settle_s = (
            f"{settle:.2f} s (criterion held from then to the end, {m['final_hold_s']:.2f} s)"
        )
    elif m["final_hold_s"] > 0:
        settle_s = (
            f"not settled (criterion held only for the last {m['final_hold_s']:.2f} s, "
            f"less than the {hold:g} s hold)"
        )
    else:
        settle_s = "not settled (criterion fails at the end of the run)"
    gaps = ", ".join(f"{np.degrees(g):.1f}" for g in m["final_spacing_rad"])
    sep = m["min_separation_m"]
    lines = [
        f"scenario {m['scenario']} ({m['hunters']} hunters, {m['t_final']:g} s, dt {m['dt']:g} s)",
        f"  gains {m['gains']}, autopilot {m['autopilot']} (surge reference "
        f"{m['surge_reference']}, derivative on {m['derivative']})",
        f"  settling criterion   max|e_l| < {m['settling_distance_m']:g} m and "
        f"max|e_alpha| < {m['settling_bearing_rad']:g} rad, held >= {hold:g} s",
        f"  settling time        {settle_s}",
        f"  final |e_l| max      {max(m['final_distance_error_m']):.3g} m",
        f"  final |e_alpha| max  {max(m['final_bearing_error_rad']):.3g} rad",
        f"  ring gaps            {gaps} deg",
        f"  heading spread       {np.degrees(m['heading_spread_rad']):.2f} deg, "
        f"course error {np.degrees(m['course_error_rad']):.2f} deg",
    ]
    if sep is not None:
        lines.append(f"  min separation       {sep:.3g} m")
    lines.append(
        f"  peak tau1 / tau3     {m['peak_surge_force']:.3g} N / {m['peak_yaw_moment']:.3g} N m"
    )
    if "captured" in m:
        when = _s(m["capture_time_s"], "s", none="never")
        lines.append(f"  captured             {when} (criterion held {m['capture_hold_s']:g} s)")
    if "saturated_fraction" in m:
        lim = (_s(m["tau1_limit_N"], "N", "g", "free"), _s(m["tau3_limit_Nm"], "N m", "g", "free"))
        lines.append(
            f"  saturated            {100 * m['saturated_fraction']:.1f} % of steps "
            f"(limits tau1 {lim[0]}, tau3 {lim[1]})"
        )
    if "ring_rate_rad_per_s" in m:
        lines.append(f"  ring rate            {m['ring_rate_rad_per_s']:g} rad/s")
    if "path_length_m" in m:
        lines.append(f"  path length          {m['path_length_m']:.1f} m (all hunters)")
    if "safety_radius_m" in m:
        lines.append(f"  safety radius        {m['safety_radius_m']:g} m")
    if "sensing_noise_m" in m:
        lines.append(
            f"  sensing              Kalman filter, fixes every {m['sensing_period_s']:g} s "
            f"with noise {m['sensing_noise_m']:g} m"
        )
    if "current_compensated" in m:
        state = "compensated" if m["current_compensated"] else "not compensated"
        lines.append(f"  current              {state}")
    return "\n".join(lines)
