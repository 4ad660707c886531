"""Hunting-quality metrics, computed from final states and the kernel's online statistics.

All functions take numpy arrays whose last axis is the hunter axis and work for any
leading (batch) axes, so a sweep computes the same numbers for every run at once.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .geometry import wrap

#: Keys of metrics.json, in order.
METRIC_KEYS = (
    "scenario",
    "hunters",
    "gains",
    "t_final",
    "final_distance_error_m",
    "final_bearing_error_rad",
    "settling_time_s",
    "final_spacing_rad",
    "heading_spread_rad",
    "course_error_rad",
    "min_separation_m",
    "peak_surge_force",
    "peak_yaw_moment",
)


def settling_time(last_unsettled_step: int, dt: float, n_steps: int) -> float | None:
    """First time after which the criterion holds at every step to the end, else None.

    ``last_unsettled_step`` is the last step at which it failed (−1: it never failed).
    """
    if last_unsettled_step >= n_steps:
        return None
    return (last_unsettled_step + 1) * dt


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
    """The metrics.json dictionary of one :class:`~usvhunt.simulation.SimulationResult`."""
    sc = result.scenario
    final = final_metrics(result.hunters[-1], result.signals[-1], result.invader[-1])
    out: dict[str, Any] = {
        "scenario": sc.name,
        "hunters": sc.n_hunters,
        "gains": sc.gains_label,
        "t_final": sc.t_final,
        **final,
        "settling_time_s": settling_time(result.last_unsettled_step, sc.dt, sc.n_steps),
        "min_separation_m": result.min_separation,
        "peak_surge_force": result.peak_tau1,
        "peak_yaw_moment": result.peak_tau3,
    }
    metrics = {key: _plain(out[key]) for key in METRIC_KEYS}
    metrics.update(feature_metrics(result))
    return metrics


def feature_metrics(result) -> dict[str, Any]:
    """What the beyond-the-paper options add to metrics.json (only those switched on)."""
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
    if "ring" in features or "safety" in features:
        extra["path_length_m"] = result.path_length
    if "safety" in features:
        extra["safety_radius_m"] = sc.safety.radius
    if "sensing" in features:
        extra["sensing_noise_m"] = sc.sensing.noise
    if "current" in features:
        extra["current_compensated"] = sc.current.compensate
    return {k: _plain(v) for k, v in extra.items()}


def summary_text(metrics: dict[str, Any]) -> str:
    """A few human-readable lines about one run."""
    settle = metrics["settling_time_s"]
    settle_s = f"{settle:.2f} s" if settle is not None else "not settled"
    gaps = ", ".join(f"{np.degrees(g):.1f}" for g in metrics["final_spacing_rad"])
    sep = metrics["min_separation_m"]
    return "\n".join(
        [
            f"scenario {metrics['scenario']} ({metrics['hunters']} hunters, gains "
            f"{metrics['gains']}, {metrics['t_final']:g} s)",
            f"  settling time        {settle_s}",
            f"  final |e_l| max      {max(metrics['final_distance_error_m']):.3g} m",
            f"  final |e_alpha| max  {max(metrics['final_bearing_error_rad']):.3g} rad",
            f"  ring gaps            {gaps} deg",
            f"  heading spread       {np.degrees(metrics['heading_spread_rad']):.2f} deg, "
            f"course error {np.degrees(metrics['course_error_rad']):.2f} deg",
            f"  min separation       {sep:.3g} m" if sep is not None else "",
            f"  peak tau1 / tau3     {metrics['peak_surge_force']:.3g} N / "
            f"{metrics['peak_yaw_moment']:.3g} N m",
        ]
    ).rstrip()
