"""A cover-seeking invader: the evasive invader that hides behind the obstacles.

The invader is the underactuated vessel of :class:`~usvhunt.invaders.motion.EvasiveMotion`
(eqs. (2)–(3), the hunters' hull model, its own PID autopilot), with a desired ground
velocity made of three terms, in this order:

1. **Flight.** f̂ = (cos θ_f, sin θ_f), the evasive invader's flight course θ_f
   (``strategy`` ``"gap"`` or ``"nearest"``, :func:`~usvhunt.invaders.flight._flee_direction`).
2. **Cover.** The *lee point* of the obstacle nearest the invader (least signed distance,
   :mod:`usvhunt.options.obstacles`): with c its centre and R its radius (a circle's own;
   for a polygon the mean of its vertices and the farthest vertex's distance from it, the
   circumscribed circle about that centre) and g the hunters' centroid,

       L = c + (R + s) (c − g)/|c − g|,

   the point s = ``standoff`` [m] beyond the obstacle's edge, right behind it as the
   hunters' centroid sees it. The invader heads for a waypoint W on the way there: L itself
   where p sees L past the *lee circle* (centre c, radius ρ_c = R + s), that is where the
   angle Δ from p to L round c is at most β = max(arccos(ρ_c/|p − c|), min(ρ/ρ_c, π/2))
   (the arccos term taken as 0 where p is inside the lee circle); otherwise the point of
   the lee circle at β from p round c towards L (the tangent point from p where p is well
   outside, as a tangent-bug planner leaves an obstacle: Kamon, Rivlin and Rimon,
   *TangentBug*, IJRR 17(9), 1998).
   Without it the invader on the far side of the obstacle from L would be held where the
   filter below cancels a pull straight through the obstacle. The pull towards W is the
   negative gradient of the conic-quadratic attractive potential of a potential field
   (Khatib, *Real-time obstacle avoidance for manipulators and mobile robots*, IJRR 5(1),
   1986; the conic–quadratic form as in Choset et al., *Principles of Robot Motion*, MIT
   Press 2005, §4.1), scaled to at most 1:

       a = (W − p)/max(|W − p|, ρ),

   a unit vector towards W beyond ρ = ``reach`` [m], falling linearly to zero at W within
   it. The desired velocity is the convex blend

       V_d = V_max ((1 − w) f̂ + w a),      |V_d| ≤ V_max,

   with w = ``weight`` and V_max = ``max_speed``. Where the flight and the pull balance
   ((1 − w) f̂ = −w a) the invader stops: w > 1/2 lets it settle within ρ (1 − w)/w of W.
   Once the hunters are round the invader their centroid is near the invader itself, and
   "behind the obstacle" is then the far side of it from the invader: the invader works
   round the obstacle and stays by it (docs/beyond.md, section 14, measures what that does
   to the ring).
3. **Obstacles.** V_d is passed through the hunters' own barrier filter
   (:func:`usvhunt.options.obstacles.avoid`, the control-barrier condition
   n · V ≥ −γ (d − δ) of Ames et al., *Control Barrier Functions: Theory and Applications*,
   ECC 2019), with the scenario's margin δ and rate γ: V is V_d projected onto the
   half-plane of every obstacle in turn. Outside the margin |V| ≤ |V_d| (each half-plane
   holds V = 0); within it the filter asks for an outward speed of at least γ (δ − d).

The autopilot steers the course ψ_d = atan2(V_y, V_x) (ψ_d = ψ where V = 0) at the surge
reference u_ref = |V| max(0, cos(ψ_d − ψ)): the filter's V is a velocity for a vessel that
points where it goes, and an underactuated hull that sailed on at full speed while it turns
would leave the filter's half-plane (it has no sway force); slowing as it turns keeps its
ground velocity near V. Like the hunters' filter it knows neither the hull nor its lag, so
the margin δ is what keeps the clearance positive (the tests check it does, on random
layouts).

**No obstacle.** With no obstacle in the scenario (the obstacles option off, its row zero)
the motion *is* the evasive invader: the same course, the same surge reference, the same
autopilot call, to the bit (tested). Parameters are validated as the evasive invader's
are, and ``weight``, ``standoff``, ``reach`` by name.

The part reads the environment row (:attr:`~usvhunt.parts.InvaderMotion.environment`):
the obstacles option's slice of it (:data:`usvhunt.options.obstacles.AT`), the same in
both kernel layouts.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from pydantic import ConfigDict

from .._jit import part
from ..errors import (
    MAX_COORDINATE,
    ConfigError,
    check_choice,
    check_finite,
    check_positive,
    set_checked,
)
from ..geometry.planar import wrap_angle
from ..geometry.trig import sincos
from ..options.obstacles import (
    _CIRCLE,
    _CIRCLES_AT,
    _POLYGON,
    _POLYGONS_AT,
    AT,
    OPTION,
    avoid,
    circle_distance,
    polygon_distance,
)
from ..parts import InvaderMotion, register
from .flight import PIDPair, Strategy, _flee_direction, check_flight, steered_rates


@dataclass(frozen=True, kw_only=True)
class CoverMotion:
    """An evasive invader that seeks the lee of the nearest obstacle (module docstring).

    ``strategy``, ``max_speed`` [m/s] and ``gains`` as :class:`EvasiveMotion`'s;
    ``weight`` w ∈ [0, 1] the share of the pull towards the lee point in the desired
    velocity; ``standoff`` s [m] the lee point's distance beyond the obstacle's edge;
    ``reach`` ρ [m] the distance from the lee point within which the pull falls linearly
    to zero.
    """

    __pydantic_config__ = ConfigDict(extra="forbid")

    kind: Literal["cover"] = "cover"
    strategy: Strategy = "gap"
    max_speed: float = 0.3
    weight: float = 0.6
    standoff: float = 1.0
    reach: float = 2.0
    gains: PIDPair = field(default_factory=lambda: PIDPair())

    def __post_init__(self) -> None:
        check_choice("kind", self.kind, ("cover",))
        check_flight(self)
        weight = check_finite("weight", self.weight)
        if not 0.0 <= weight <= 1.0:
            raise ConfigError(f"weight must be within [0, 1], got {weight!r}", field="weight")
        set_checked(self, "weight", weight)
        set_checked(
            self, "standoff", check_positive("standoff", self.standoff, MAX_COORDINATE, "m")
        )
        set_checked(self, "reach", check_positive("reach", self.reach, MAX_COORDINATE, "m"))


@part
def nearest_cover(px, py, env):
    """(c_x, c_y, R) [m]: centre and radius of the obstacle nearest (px, py).

    Nearest by signed distance (:mod:`usvhunt.options.obstacles`); a circle's own centre
    and radius, a polygon's vertex mean and the distance from it to its farthest vertex.
    ``env`` the environment row, with at least one obstacle.
    """
    best, cx, cy, radius = math.inf, 0.0, 0.0, 0.0
    for k in range(int(env[AT])):
        o = AT + _CIRCLES_AT + _CIRCLE * k
        d = circle_distance(px, py, env[o], env[o + 1], env[o + 2])[0]
        if d < best:
            best, cx, cy, radius = d, env[o], env[o + 1], env[o + 2]
    for k in range(int(env[AT + 1])):
        o = AT + _POLYGONS_AT + _POLYGON * k
        d = polygon_distance(px, py, env, o)[0]
        if d < best:
            best = d
            m = int(env[o])
            cx, cy = 0.0, 0.0
            for j in range(m):
                cx += env[o + 1 + 2 * j]
                cy += env[o + 2 + 2 * j]
            cx /= m
            cy /= m
            radius = 0.0
            for j in range(m):
                radius = max(radius, math.hypot(env[o + 1 + 2 * j] - cx, env[o + 2 + 2 * j] - cy))
    return cx, cy, radius


@part
def lee_point(px, py, hunters, env, standoff):
    """(L_x, L_y) [m]: the lee point of the obstacle nearest (px, py) (module docstring).

    ``hunters`` (8, N) the hunters' states, ``env`` the environment row (at least one
    obstacle in it). Where the hunters' centroid is the obstacle's centre the lee lies on
    the invader's side (away from the centre through p; +x if p is the centre too).
    """
    n = hunters.shape[1]
    gx, gy = 0.0, 0.0
    for j in range(n):
        gx += hunters[0, j]
        gy += hunters[1, j]
    gx /= n
    gy /= n
    cx, cy, radius = nearest_cover(px, py, env)
    ux, uy = cx - gx, cy - gy
    norm = math.hypot(ux, uy)
    if norm == 0.0:
        ux, uy = px - cx, py - cy
        norm = math.hypot(ux, uy)
        if norm == 0.0:
            ux, uy, norm = 1.0, 0.0, 1.0
    scale = (radius + standoff) / norm
    return cx + scale * ux, cy + scale * uy


@part(inline=True)
def waypoint(px, py, cx, cy, rho, lx, ly, reach):
    """(W_x, W_y) [m]: where the invader at p heads for the lee point L (module docstring).

    (c, ρ) the lee circle (L on it): L itself where p sees it past the circle, else the
    tangent point on p's way round to L, at least ``reach``/ρ rad along the circle.
    """
    qx, qy = px - cx, py - cy
    dist = math.hypot(qx, qy)
    phi = math.atan2(qy, qx)
    delta = wrap_angle(math.atan2(ly - cy, lx - cx) - phi)
    seen = math.acos(rho / dist) if dist > rho else 0.0  # the arc p sees, either side
    step = max(seen, min(reach / rho, 0.5 * math.pi))
    if abs(delta) <= step:
        return lx, ly
    phi += step if delta > 0.0 else -step
    s, c = sincos(phi)
    return cx + rho * c, cy + rho * s


@part
def cover_velocity(p, hunters, row, env):
    """(V_x, V_y) [m/s]: the filtered desired ground velocity V (module docstring, 1–3).

    ``row`` the parameter row of :func:`cover_rates`; ``env`` holds at least one obstacle.
    """
    speed, weight, standoff, reach = row[2], row[9], row[10], row[11]
    s, c = sincos(_flee_direction(p, hunters, row[1]))
    cx, cy, radius = nearest_cover(p[0], p[1], env)
    lx, ly = lee_point(p[0], p[1], hunters, env, standoff)
    wx, wy = waypoint(p[0], p[1], cx, cy, radius + standoff, lx, ly, reach)
    ex, ey = wx - p[0], wy - p[1]
    pull = weight / max(math.hypot(ex, ey), reach)
    vdx = speed * ((1.0 - weight) * c + pull * ex)
    vdy = speed * ((1.0 - weight) * s + pull * ey)
    return avoid(0, p[0], p[1], vdx, vdy, env)


@part
def cover_rates(t, p, hunters, row, vessel, dp, out, env):
    """The cover-seeking invader (module docstring); ``env`` the environment row.

    ``row = [unused, strategy (0 nearest, 1 gap), max_speed, k_pu, k_iu, k_du, k_pψ,
    k_iψ, k_dψ, weight, standoff, reach]``; its first nine entries are the evasive
    invader's row. Its autopilot is the hunters' PID (:func:`pid_track`).
    """
    psi = p[2]
    if env[AT] + env[AT + 1] == 0.0:  # no obstacle: the evasive invader's own course
        course, u_ref = _flee_direction(p, hunters, row[1]), row[2]
    else:
        vx, vy = cover_velocity(p, hunters, row, env)
        speed = math.hypot(vx, vy)
        course = math.atan2(vy, vx) if speed > 0.0 else psi
        u_ref = speed * max(0.0, math.cos(course - psi))
    steered_rates(p, course, u_ref, row, vessel, dp, out)


#: The entries of the environment row the motion reads: through the obstacles' slice.
ENV_READ = OPTION.at + len(OPTION.env)


def _pack_cover(vel: CoverMotion, heading: float, dt: float, n_steps: int) -> np.ndarray:
    strategy = 0.0 if vel.strategy == "nearest" else 1.0
    return np.array(
        [heading, strategy, vel.max_speed, *vel.gains.as_row(), vel.weight, vel.standoff,
         vel.reach]
    )  # fmt: skip


#: The cover-seeking motion (row of 12 entries); the evasive invader's feature (capture
#: metrics), and like it run on the per-scenario kernel by default.
COVER = register(
    InvaderMotion(
        "cover", params=CoverMotion, rates=cover_rates, pack=_pack_cover, min_params=12,
        lanes=False, feature="evasive", environment=ENV_READ, builtin=True,
        description="an evasive vessel that hides in the lee of the nearest obstacle",
    )
)  # fmt: skip
