"""Paired comparison of two sets of runs that met the same draws (a sweep's or benchmark's).

The runs of a controller are rows of a runs table (``runs.parquet`` of a sweep or of a
benchmark cell); two controllers' rows are paired by their ``draw`` column, so draw k of one
is compared with draw k of the other. :func:`compare_runs` applies the paired tests of
:mod:`usvhunt.analysis.paired` to every outcome of :data:`OUTCOMES`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import ConfigError
from .paired import CONFIDENCE, mcnemar, signed_rank

if TYPE_CHECKING:
    import pandas as pd

#: The continuous outcomes compared with the signed-rank test: column → (label, unit). A run
#: that did not finish (status other than "ok") has none; ``settling_time_s`` is compared
#: only where both runs of a pair settled (success itself is compared by McNemar's test).
OUTCOMES: dict[str, tuple[str, str]] = {
    "settling_time_s": ("time to success", "s"),
    "max_final_distance_error_m": ("final distance error", "m"),
    "max_final_bearing_error_rad": ("final bearing error", "rad"),
    "control_effort": ("effort", "N^2 s"),
}

#: Significance level at which a difference is called significant in printed lines.
ALPHA = 0.05


def compare_runs(
    reference: pd.DataFrame,
    candidate: pd.DataFrame,
    *,
    confidence: float = CONFIDENCE,
    success: str = "settled",
    time: str = "settling_time_s",
    common: bool = False,
    extra: tuple[str, ...] = (),
) -> dict[str, Any]:
    """The paired tests of ``candidate`` against ``reference``, matched on ``draw``.

    Returns ``{"pairs": n, "success": McNemar, OUTCOME: SignedRank, ...}`` (as dicts):
    success is McNemar's exact test on the boolean column ``success`` (a failed or invalid
    run, or a null, counts as no success), the time to success (column ``time`` [s], under
    its own name as key, compared only where both runs of a pair succeeded) and every other
    :data:`OUTCOMES` column the signed-rank test on the pairs where both values are finite.
    The evasive benchmark family, for one, has ``success="captured"``,
    ``time="capture_time_s"``.

    Raises ConfigError when the two tables hold different draws (runs that did not meet
    the same draws cannot be paired), unless ``common``: then the pairs are the draws both
    tables hold (two runs of one seed with other run counts share their first draws) and
    ``pairs`` says how many; none in common is still refused.

    ``extra`` names further continuous columns compared like the :data:`OUTCOMES` (the
    benchmark's scores), each under its own name.
    """
    for name, table in (("reference", reference), ("candidate", candidate)):
        if "draw" not in table.columns:
            raise ConfigError(f"compare_runs: the {name} table has no 'draw' column")
        if table["draw"].duplicated().any():
            raise ConfigError(f"compare_runs: the {name} table holds a draw twice (not paired)")
    a = reference.set_index("draw").sort_index()
    b = candidate.set_index("draw").sort_index()
    shared = a.index.intersection(b.index)
    if not a.index.equals(b.index) and not (common and len(shared)):
        raise ConfigError(
            "compare_runs: the two tables hold different draws "
            f"({len(a)} and {len(b)} runs, {len(shared)} in common); "
            "only runs that met the same draws can be compared pair by pair"
        )
    a, b = a.loc[shared], b.loc[shared]
    out: dict[str, Any] = {"pairs": len(a)}
    won_a, won_b = _succeeded(a, success), _succeeded(b, success)
    out["success"] = mcnemar(won_a, won_b, confidence=confidence).as_dict()
    for column in (*_outcomes(time), *extra):
        va = _finite_where_ok(a, column)
        vb = _finite_where_ok(b, column)
        if column == time:  # a time "to success" only where the run succeeded
            va, vb = np.where(won_a, va, np.nan), np.where(won_b, vb, np.nan)
        out[column] = signed_rank(va, vb, confidence=confidence).as_dict()
    return out


def _outcomes(time: str) -> dict[str, tuple[str, str]]:
    """:data:`OUTCOMES` with the time to success read from column ``time``."""
    return {(time if k == "settling_time_s" else k): v for k, v in OUTCOMES.items()}


def _succeeded(table: pd.DataFrame, column: str) -> np.ndarray:
    ok = table["status"].to_numpy() == "ok"
    won = table[column].astype("boolean").fillna(False).to_numpy(dtype=bool)
    return ok & won


def _finite_where_ok(table: pd.DataFrame, column: str) -> np.ndarray:
    values = table[column].to_numpy(dtype=float, na_value=np.nan)
    return np.where(table["status"].to_numpy() == "ok", values, np.nan)


def _significant(p: float | None) -> str:
    return "" if p is None else (" *" if p < ALPHA else "")


def comparison_lines(
    comparison: dict[str, Any], label: str, *, time: str = "settling_time_s"
) -> list[str]:
    """Human-readable lines of one :func:`compare_runs` result (``label``: candidate vs ref).

    ``time``: the time column the comparison was made with (as given to :func:`compare_runs`).

    A ``*`` marks a difference significant at :data:`ALPHA`.
    """
    s = comparison["success"]
    pct = 100.0 * s["confidence"]
    lines = [
        f"{label} ({comparison['pairs']} pairs; * p < {ALPHA}):",
        f"  success {100 * s['candidate_rate']:.1f} % vs {100 * s['reference_rate']:.1f} %: "
        f"{100 * s['difference']:+.1f} points [{100 * s['ci_low']:+.1f}, "
        f"{100 * s['ci_high']:+.1f}] ({pct:.0f} %), McNemar p = {s['p_value']:.3g}"
        f"{_significant(s['p_value'])}",
    ]
    for column, (name, unit) in _outcomes(time).items():
        r = comparison[column]
        if r["shift"] is None:
            lines.append(f"  {name}: no pair to compare")
            continue
        few = f", {100 * r['coverage']:.0f} % only" if r["coverage"] < r["confidence"] else ""
        lines.append(
            f"  {name}: shift {r['shift']:+.4g} {unit} [{r['ci_low']:+.4g}, {r['ci_high']:+.4g}]"
            f"{few} over {r['n']} pairs, Wilcoxon p = {r['p_value']:.3g}"
            f"{_significant(r['p_value'])}"
        )
    return lines
