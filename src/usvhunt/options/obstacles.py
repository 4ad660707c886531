"""Obstacles and shores: static circles and convex polygons the hunters keep clear of.

**Geometry.** Each obstacle has a signed distance d(p) [m] from a point p to its boundary,
negative inside: a circle of centre c and radius r has d(p) = |p − c| − r; a convex
polygon has d(p) = ±min_k dist(p, [v_k, v_k+1]), the least distance to its edges, with the
minus sign inside (p on the inner side of every edge of the counter-clockwise vertex list).
Its gradient n(p) is the unit normal pointing away from the obstacle: (p − c)/|p − c| for a
circle; for a polygon the unit vector from the nearest boundary point q to p outside, from
p to q inside (|∇d| = 1 wherever d is differentiable).

**Filter.** The barrier of hunter i and obstacle k is h_ik = d_k(p_i) − δ (δ the
``margin`` [m]). With the obstacle static, ḣ_ik = n_k(p_i) · ṗ_i, and the control-barrier
condition ḣ ≥ −γ h (Ames et al., *Control Barrier Functions: Theory and Applications*,
ECC 2019; the same condition :mod:`.safety` imposes between hunters) is the half-plane

    n_k(p_i) · V ≥ −γ (d_k(p_i) − δ)

for the hunter's velocity V. As in :mod:`.safety` the filter acts on the hunting law's
*desired* ground velocity V_id (after the hunter–hunter filter, when that is on): V_id is
projected onto each violated half-plane in turn, V ← V + (−γ h − n · V) n (the exact
minimum-change solution when one constraint is active, a conservative approximation when
several are). For an ideal (kinematic) hunter ṗ = V_id and the condition holds as stated:
d(p(t)) − δ ≥ (d(p(0)) − δ) e^(−γt), up to the RK4 step. An underactuated hull cannot
follow V_id at once (no sway force, a turn takes time): its ground velocity lags V_id by
the autopilot's time constants, so the margin δ is what keeps the actual clearance
positive; the filter neither knows the hull nor predicts the lag (no high-order barrier).
The desired acceleration V̇_id fed forward to the autopilot is the law's, unfiltered, as
with the hunter–hunter filter.

**Metrics** (when on): ``obstacle_clearance_m``, the least d_k(p_i) over every hunter,
obstacle and step point of the run (negative: a hunter was inside), and
``obstacle_contacts``, the number of contacts: at each step point the hunter–obstacle pairs
with d < 0 are counted, and every increase of that count from one step point to the next is
added (an entry; a run that starts in contact counts its pairs at t = 0; one pair leaving
while another enters within the same step counts no entry).

Limits: at most :data:`MAX_CIRCLES` circles and :data:`MAX_POLYGONS` polygons of at most
:data:`MAX_VERTICES` vertices each (the environment row has a fixed width). The invader sees
the obstacles only if its motion reads the environment row: the ``"cover"`` invader
(:mod:`usvhunt.invaders.cover`) seeks their lee and keeps out of them with :func:`avoid`;
the other built-in motions pass through them (the metrics above are the hunters').
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from pydantic import ConfigDict

from .._jit import part
from ..errors import (
    MAX_COORDINATE,
    ConfigError,
    check_finite,
    check_nonnegative,
    check_positive,
    set_checked,
)
from ..layout import STATS
from ..parts import Option
from . import OptionKind

#: Most circles, polygons and vertices of one polygon (the row's fixed width).
MAX_CIRCLES = 8
MAX_POLYGONS = 4
MAX_VERTICES = 8
#: Header of the environment row: counts, margin δ [m], decay rate γ [1/s].
_HEADER = ("n_circles", "n_polygons", "margin", "gamma")
_CIRCLE = 3  # x, y, r per circle
_POLYGON = 1 + 2 * MAX_VERTICES  # vertex count, then x0, y0, x1, y1, ...
#: Offsets inside the option's slice.
_CIRCLES_AT = len(_HEADER)
_POLYGONS_AT = _CIRCLES_AT + _CIRCLE * MAX_CIRCLES
#: Where the watch keeps its metrics in the :data:`~usvhunt.layout.STATS` row.
CLEARANCE, CONTACTS, INSIDE = (
    STATS.index(f"obstacle_{q}") for q in ("clearance", "contacts", "inside")
)


def _point(name: str, value: Any, size: int) -> tuple[float, ...]:
    if not isinstance(value, list | tuple | np.ndarray) or len(value) != size:
        raise ConfigError(f"{name} must be a list of {size} numbers, got {value!r}", field=name)
    return tuple(check_finite(f"{name}[{k}]", v, MAX_COORDINATE, "m") for k, v in enumerate(value))


def _convex_ccw(name: str, vertices: tuple[tuple[float, float], ...]):
    """The vertices in counter-clockwise order; refuses a polygon that is not strictly convex."""
    v = np.array(vertices)
    edge = np.roll(v, -1, axis=0) - v  # edge k from vertex k to k + 1
    after = np.roll(edge, -1, axis=0)
    cross = edge[:, 0] * after[:, 1] - edge[:, 1] * after[:, 0]  # the turn at vertex k + 1
    turn = np.arctan2(cross, np.sum(edge * after, axis=1))
    # strictly convex and simple: every turn the same way, one turn in all (2π)
    one_way = np.all(cross > 0.0) or np.all(cross < 0.0)
    if not one_way or abs(abs(turn.sum()) - 2.0 * math.pi) > 1e-6:
        raise ConfigError(
            f"{name} must be a strictly convex polygon (vertices in order round it, no three "
            f"in a line), got {[list(p) for p in vertices]!r}",
            field=name,
        )
    return vertices if cross[0] > 0.0 else tuple(reversed(vertices))


@dataclass(frozen=True, kw_only=True)
class Obstacles:
    """Static obstacles: circles and convex polygons the hunters avoid.

    ``circles``: ``[x, y, r]`` [m] each (centre, radius > 0), at most :data:`MAX_CIRCLES`;
    ``polygons``: each a list of 3 … :data:`MAX_VERTICES` vertices ``[x, y]`` [m] of a
    strictly convex polygon, in either order round it (stored counter-clockwise), at most
    :data:`MAX_POLYGONS`; ``margin`` δ [m] the clearance the filter aims for; ``gamma``
    γ [1/s] the barrier's decay rate. No obstacle: the option off.
    """

    __pydantic_config__ = ConfigDict(extra="forbid")

    circles: tuple[tuple[float, float, float], ...] = ()
    polygons: tuple[tuple[tuple[float, float], ...], ...] = ()
    margin: float = 0.5
    gamma: float = 0.5

    def __post_init__(self) -> None:
        for name, most in (("circles", MAX_CIRCLES), ("polygons", MAX_POLYGONS)):
            value = getattr(self, name)
            if not isinstance(value, list | tuple):
                raise ConfigError(f"{name} must be a list, got {value!r}", field=name)
            if len(value) > most:
                raise ConfigError(
                    f"{name}: at most {most} {name} (the environment row's fixed width), got "
                    f"{len(value)}",
                    field=name,
                )
        circles = tuple(_point(f"circles[{k}]", c, 3) for k, c in enumerate(self.circles))
        for k, (_, _, r) in enumerate(circles):
            check_positive(f"circles[{k}] radius", r, MAX_COORDINATE, "m")
        set_checked(self, "circles", circles)
        polygons = []
        for k, poly in enumerate(self.polygons):
            name = f"polygons[{k}]"
            if not isinstance(poly, list | tuple) or not 3 <= len(poly) <= MAX_VERTICES:
                raise ConfigError(
                    f"{name} must be a list of 3 to {MAX_VERTICES} vertices [x, y], got {poly!r}",
                    field=name,
                )
            vertices = tuple(_point(f"{name}[{j}]", v, 2) for j, v in enumerate(poly))
            polygons.append(_convex_ccw(name, vertices))
        set_checked(self, "polygons", tuple(polygons))
        set_checked(self, "margin", check_nonnegative("margin", self.margin, MAX_COORDINATE, "m"))
        set_checked(self, "gamma", check_positive("gamma", self.gamma))

    @property
    def active(self) -> bool:
        """True when there is at least one obstacle."""
        return bool(self.circles or self.polygons)

    def as_row(self) -> list[float]:
        """The environment row: header (:data:`_HEADER`), the circles, then the polygons."""
        row = [0.0] * (_POLYGONS_AT + _POLYGON * MAX_POLYGONS)
        row[:4] = [len(self.circles), len(self.polygons), self.margin, self.gamma]
        for k, circle in enumerate(self.circles):
            row[_CIRCLES_AT + _CIRCLE * k : _CIRCLES_AT + _CIRCLE * (k + 1)] = circle
        for k, poly in enumerate(self.polygons):
            o = _POLYGONS_AT + _POLYGON * k
            row[o] = len(poly)
            for j, (x, y) in enumerate(poly):
                row[o + 1 + 2 * j : o + 3 + 2 * j] = [x, y]
        return row

    def signed_distance(self, x: Any, y: Any) -> np.ndarray:
        """Least signed distance d [m] from the points (x, y) to any obstacle (numpy broadcast).

        Computed by the kernel's own :func:`nearest` on this option's row.
        """
        env = np.array([0.0] * AT + self.as_row())
        xb, yb = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
        out = np.empty(xb.shape)
        for idx in np.ndindex(xb.shape):
            out[idx] = nearest(float(xb[idx]), float(yb[idx]), env)[0]
        return out


@part(inline=True)
def circle_distance(px, py, cx, cy, r):
    """(d [m], n_x, n_y): signed distance from (px, py) to the circle (cx, cy, r), its gradient.

    At the centre (no direction) the gradient is taken along +x.
    """
    dx, dy = px - cx, py - cy
    rho = math.sqrt(dx * dx + dy * dy)
    if rho > 0.0:
        return rho - r, dx / rho, dy / rho
    return -r, 1.0, 0.0


@part(inline=True)
def polygon_distance(px, py, env, o):
    """(d [m], n_x, n_y) from (px, py) to the convex polygon stored at ``env[o]``.

    ``env[o]`` the vertex count K, then x0, y0, … counter-clockwise. d is the least
    point–segment distance, negative inside; n the unit vector from the nearest boundary
    point to p (outside) or from p to it (inside); on the boundary the edge's outward normal.
    """
    k = int(env[o])
    best = math.inf
    qx, qy, ex, ey = 0.0, 0.0, 1.0, 0.0
    inside = True
    for j in range(k):
        ax, ay = env[o + 1 + 2 * j], env[o + 2 + 2 * j]
        jn = j + 1 if j + 1 < k else 0
        bx, by = env[o + 1 + 2 * jn], env[o + 2 + 2 * jn]
        sx, sy = bx - ax, by - ay
        wx, wy = px - ax, py - ay
        if sx * wy - sy * wx <= 0.0:  # on or beyond the edge's line: not strictly inside
            inside = False
        t = (wx * sx + wy * sy) / (sx * sx + sy * sy)
        t = min(max(t, 0.0), 1.0)
        cx, cy = ax + t * sx, ay + t * sy
        d2 = (px - cx) * (px - cx) + (py - cy) * (py - cy)
        if d2 < best:
            best, qx, qy, ex, ey = d2, cx, cy, sx, sy
    dist = math.sqrt(best)
    if dist > 0.0:
        nx, ny = (px - qx) / dist, (py - qy) / dist
        if inside:
            return -dist, -nx, -ny
        return dist, nx, ny
    norm = math.sqrt(ex * ex + ey * ey)  # on the boundary: the outward normal of the edge
    return 0.0, ey / norm, -ex / norm


@part(inline=True)
def nearest(px, py, env):
    """(d [m], n_x, n_y): the least signed distance from (px, py) to any obstacle of ``env``."""
    best, bx, by = math.inf, 1.0, 0.0
    for k in range(int(env[AT])):
        o = AT + _CIRCLES_AT + _CIRCLE * k
        d, nx, ny = circle_distance(px, py, env[o], env[o + 1], env[o + 2])
        if d < best:
            best, bx, by = d, nx, ny
    for k in range(int(env[AT + 1])):
        d, nx, ny = polygon_distance(px, py, env, AT + _POLYGONS_AT + _POLYGON * k)
        if d < best:
            best, bx, by = d, nx, ny
    return best, bx, by


@part(inline=True)
def _project(vdx, vdy, d, nx, ny, margin, gamma):
    """V onto the half-plane n · V ≥ −γ (d − δ) (unchanged where it holds); n a unit vector."""
    bound = -gamma * (d - margin)
    lhs = nx * vdx + ny * vdy
    if lhs < bound:
        vdx += (bound - lhs) * nx
        vdy += (bound - lhs) * ny
    return vdx, vdy


@part
def avoid(i, x, y, vdx, vdy, env):
    """Hunter i's desired ground velocity (vdx, vdy) [m/s] at (x, y) [m], filtered.

    Projected onto the half-plane of every obstacle in turn, circles then polygons
    (module docstring); ``env`` the environment row.
    """
    margin, gamma = env[AT + 2], env[AT + 3]
    for k in range(int(env[AT])):
        o = AT + _CIRCLES_AT + _CIRCLE * k
        d, nx, ny = circle_distance(x, y, env[o], env[o + 1], env[o + 2])
        vdx, vdy = _project(vdx, vdy, d, nx, ny, margin, gamma)
    for k in range(int(env[AT + 1])):
        d, nx, ny = polygon_distance(x, y, env, AT + _POLYGONS_AT + _POLYGON * k)
        vdx, vdy = _project(vdx, vdy, d, nx, ny, margin, gamma)
    return vdx, vdy


@part
def watch(step, others, env, stats):
    """The clearance metrics at a step point: ``others`` (8, N) the hunters' states.

    ``stats`` the scenario's :data:`~usvhunt.layout.STATS` row: the least clearance, the
    contacts (entries) and 1 + the pairs in contact now (module docstring). The first point
    is told by ``stats[INSIDE]`` = 0, so a row of zeros is a fresh start (as every restart
    of the kernels' bookkeeping leaves it) and no other code sets an initial value.
    """
    first = stats[INSIDE] == 0.0
    clearance = math.inf if first else stats[CLEARANCE]
    inside = 0
    for i in range(others.shape[1]):
        px, py = others[0, i], others[1, i]
        for k in range(int(env[AT])):
            o = AT + _CIRCLES_AT + _CIRCLE * k
            d = circle_distance(px, py, env[o], env[o + 1], env[o + 2])[0]
            clearance = min(clearance, d)
            if d < 0.0:
                inside += 1
        for k in range(int(env[AT + 1])):
            d = polygon_distance(px, py, env, AT + _POLYGONS_AT + _POLYGON * k)[0]
            clearance = min(clearance, d)
            if d < 0.0:
                inside += 1
    stats[CLEARANCE] = clearance
    before = 0.0 if first else stats[INSIDE] - 1.0
    if inside > before:
        stats[CONTACTS] += inside - before
    stats[INSIDE] = inside + 1.0


#: The options: off, or the barrier filter with its clearance watch. The lane kernel runs
#: it to the same bits but does not pay off: on the built-in's batch of 256 random starts
#: it was 1.01x the per-scenario kernel's speed (its loops over the obstacles do not
#: vectorise across lanes), so batches run on the per-scenario kernel by default.
PARTS = {
    "none": Option("obstacles", "none", {}),
    "barrier": Option(
        "obstacles",
        "barrier",
        {"avoid": avoid, "watch": watch},
        lanes=False,
        feature="obstacles",
    ),
}


def _boxes(obstacles: Obstacles) -> list[tuple[float, float, float, float]]:
    """Each obstacle's bounding box (x_min, y_min, x_max, y_max) [m]."""
    boxes = [(cx - r, cy - r, cx + r, cy + r) for cx, cy, r in obstacles.circles]
    for poly in obstacles.polygons:
        xs, ys = [v[0] for v in poly], [v[1] for v in poly]
        boxes.append((min(xs), min(ys), max(xs), max(ys)))
    return boxes


def _check(obstacles: Obstacles, scenario) -> None:
    """No hunter starts inside an obstacle, nor an invader that keeps out of them."""
    if not obstacles.active:
        return
    boxes = _boxes(obstacles)

    def boxed(x: float, y: float) -> bool:
        # Only a start inside some bounding box asks the compiled distance: a scenario
        # built at import (the built-ins) then calls no compiled code, which would cost
        # every `import usvhunt` numba's first dispatch (about a second).
        return any(x0 <= x <= x1 and y0 <= y <= y1 for x0, y0, x1, y1 in boxes)

    for i, h in enumerate(scenario.hunters):
        if not boxed(h.x, h.y):
            continue
        d = float(obstacles.signed_distance(h.x, h.y))
        if d < 0.0:
            raise ConfigError(
                f"hunters[{i}] starts inside an obstacle (x={h.x!r}, y={h.y!r}, signed "
                f"distance {d:.3g} m): move it out or move the obstacle",
                field="obstacles",
            )
    p = scenario.invader
    if (
        p.motion.environment > AT
        and boxed(p.x, p.y)
        and (d := float(obstacles.signed_distance(p.x, p.y))) < 0.0
    ):
        raise ConfigError(
            f"the invader ({p.model!r}, which keeps out of the obstacles) starts inside one "
            f"(x={p.x!r}, y={p.y!r}, signed distance {d:.3g} m): move it out or move the "
            f"obstacle",
            field="obstacles",
        )


def _metrics(obstacles: Obstacles, scenario, stats) -> dict:
    return {
        "obstacle_clearance_m": stats["obstacle_clearance"],
        "obstacle_contacts": int(stats["obstacle_contacts"]),
    }


OPTION = OptionKind(
    name="obstacles",
    params=Obstacles,
    parts=PARTS,
    select=lambda obstacles: "barrier" if obstacles.active else "none",
    env=(
        *(f"obstacles_{h}" for h in _HEADER),
        *(f"obstacles_c{k}_{q}" for k in range(MAX_CIRCLES) for q in ("x", "y", "r")),
        *(
            f"obstacles_p{k}_{q}"
            for k in range(MAX_POLYGONS)
            for q in ("n", *(f"{a}{j}" for j in range(MAX_VERTICES) for a in ("x", "y")))
        ),
    ),
    env_row=lambda obstacles, scenario: obstacles.as_row(),
    units={"circles": "m", "polygons": "m", "margin": "m", "gamma": "1/s"},
    metrics=_metrics,
    metric_keys={"obstacle_clearance_m": ("m", "float"), "obstacle_contacts": ("", "int")},
    check=_check,
)
#: Offset of ``obstacles_n_circles`` in the environment row.
AT = OPTION.at
