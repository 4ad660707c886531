"""Collision avoidance between hunters: a control-barrier-function filter on V_id.

For every pair (i, j) the barrier h_ij = |p_i − p_j|² − D² must stay ≥ 0 (D the safety
radius). Hunter i keeps its share of ḣ_ij ≥ −γ h_ij (Ames et al., *Control Barrier
Functions: Theory and Applications*, ECC 2019), taking the other hunter's current ground
velocity v_j as given:

    2 (p_i − p_j) · (v_i − v_j) ≥ −γ h_ij.

The desired velocity V_id is projected onto each violated half-plane in turn (the exact
minimum-change solution when one constraint is active, a conservative approximation when
several are). The filter acts on the *desired* velocity; the underactuated vessel follows
it with a lag, so the filter uses an inflated radius D·(1 + margin) to keep the actual
separation above D.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydantic import ConfigDict

from .._jit import part
from ..errors import MAX_COORDINATE, ConfigError, check_nonnegative, check_positive, set_checked
from ..parts import Option
from . import OptionKind


@dataclass(frozen=True, kw_only=True)
class Safety:
    """Parameters of the hunter–hunter safety filter.

    ``radius`` [m] is the separation to keep (None: no filter), ``gamma`` [1/s] the decay
    rate of the barrier condition, ``margin`` the relative inflation of the radius used
    inside the filter.
    """

    __pydantic_config__ = ConfigDict(extra="forbid")

    radius: float | None = None
    gamma: float = 0.5
    margin: float = 0.3

    def __post_init__(self) -> None:
        if self.radius is not None:
            set_checked(self, "radius", check_positive("radius", self.radius, MAX_COORDINATE, "m"))
        set_checked(self, "gamma", check_positive("gamma", self.gamma))
        set_checked(self, "margin", check_nonnegative("margin", self.margin))
        if self.radius is not None and self.radius * (1.0 + self.margin) > MAX_COORDINATE:
            raise ConfigError(
                f"margin ({self.margin!r}) makes the filter's radius radius·(1 + margin) = "
                f"{self.radius * (1.0 + self.margin):g} m, more than {MAX_COORDINATE:g} m",
                field="margin",
            )

    @property
    def active(self) -> bool:
        """True when a safety radius is set."""
        return self.radius is not None

    def as_row(self) -> list[float]:
        """``[effective radius D(1 + margin), γ]`` (0 radius when inactive)."""
        radius = 0.0 if self.radius is None else self.radius * (1.0 + self.margin)
        return [radius, self.gamma]


@part(inline=True)
def no_safety(i, others, ground, vdx, vdy, env):
    """No filter: the desired velocity passes unchanged."""
    return vdx, vdy


@part
def barrier_filter(i, others, ground, vdx, vdy, env):
    """Project hunter i's desired ground velocity (vdx, vdy) onto the CBF half-planes.

    ``others`` (8, N) all hunters' states; ``ground`` (4, N) their ground velocities (rows
    0, 1);
    ``env`` the environment row (fields ``safety_radius``, ``safety_gamma``).
    """
    radius, gamma = env[AT], env[AT + 1]
    xi, yi = others[0, i], others[1, i]
    for j in range(others.shape[1]):
        if j == i:
            continue
        ax = 2.0 * (xi - others[0, j])
        ay = 2.0 * (yi - others[1, j])
        h = 0.25 * (ax * ax + ay * ay) - radius * radius
        bound = ax * ground[0, j] + ay * ground[1, j] - gamma * h
        lhs = ax * vdx + ay * vdy
        if lhs < bound:
            norm2 = ax * ax + ay * ay
            if norm2 > 0.0:
                step = (bound - lhs) / norm2
                vdx += step * ax
                vdy += step * ay
    return vdx, vdy


#: The safety options: off, or the barrier filter (it reads every other hunter, which the
#: lane kernel does not vectorise: batches run on the per-scenario kernel by default).
PARTS = {
    "none": Option("safety", "none", {"filter": no_safety}),
    "barrier": Option(
        "safety", "barrier", {"filter": barrier_filter}, lanes=False, feature="safety"
    ),
}

#: Up to this many hunters the start separation check forms every pair (numpy); beyond it
#: a KD-tree finds the close pairs.
PAIRWISE_MAX = 2000


def check_separation(safety: Safety, scenario) -> None:
    """No two hunters start closer than the safety radius (the barrier starts violated)."""
    if not safety.active:
        return
    radius = safety.radius
    xy = np.array([[h.x, h.y] for h in scenario.hunters])
    if len(xy) < 2:
        return
    if len(xy) <= PAIRWISE_MAX:
        # All pairs with numpy: scipy.spatial costs ~1 s to import, and the built-in
        # `crossing` is checked when the package is imported.
        i_all, j_all = np.triu_indices(len(xy), 1)
        pairs = np.stack([i_all, j_all], axis=-1)
    else:  # a KD-tree finds the close pairs without forming all N²/2
        from scipy.spatial import cKDTree

        pairs = cKDTree(xy).query_pairs(radius, output_type="ndarray")
    if pairs.size == 0:
        return
    dist = np.hypot(*(xy[pairs[:, 0]] - xy[pairs[:, 1]]).T)
    close = dist < radius
    if not close.any():
        return
    k = int(np.argmin(np.where(close, dist, np.inf)))
    i, j = sorted(int(v) for v in pairs[k])
    more = int(close.sum()) - 1
    also = f" ({more} more pair(s) too close)" if more else ""
    raise ConfigError(
        f"hunters[{i}] and hunters[{j}] start {dist[k]:.3g} m apart, closer than the "
        f"safety radius {radius!r} m{also}: the barrier filter cannot start violated; "
        f"move them apart or reduce safety.radius"
    )


def _metrics(safety: Safety, scenario, stats) -> dict:
    # The filter bends paths: how far the hunters sailed shows what it cost.
    return {"path_length_m": stats["path_length"], "safety_radius_m": safety.radius}


OPTION = OptionKind(
    name="safety",
    params=Safety,
    parts=PARTS,
    select=lambda safety: "barrier" if safety.active else "none",
    env=("safety_radius", "safety_gamma"),
    env_row=lambda safety, scenario: safety.as_row(),
    units={"radius": "m", "gamma": "1/s"},
    metrics=_metrics,
    metric_keys={"safety_radius_m": ("m", "float")},  # path_length_m is a general metric
    check=check_separation,
)
#: Offset of ``safety_radius`` in the environment row (``safety_gamma`` follows).
AT = OPTION.at
