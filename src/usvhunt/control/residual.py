"""A residual on a hunting law's command: offsets of the desired speed and course.

A residual controller (a learned policy, or any correction) does not replace the hunting
law: it adds two numbers to what the law asks for. With V = V_id the law's desired
earth-frame velocity (eq. (17)), |V| its speed and θ = atan2(V_y, V_x) its course, the
residual (δu [m/s], δψ [rad]) gives

    V' = (|V| + δu) (cos(θ + δψ), sin(θ + δψ)) = R(δψ) V (1 + δu/|V|),

so the heading reference of the autopilot, ψ_id = atan2(V'_y, V'_x), moves by exactly δψ
and its surge reference |V'| (or the projection u_id, equal once the heading has aligned)
by δu. The time derivative passed to the autopilot is that of V' for offsets held
constant, V̇' = R(δψ) ((1 + δu/|V|) V̇ − δu (V·V̇) V/|V|³).

A zero residual returns the law's command itself, to the bit (a branch, not arithmetic
that would round): the residual environments with a zero action *are* the law.
"""

from __future__ import annotations

import math

from .._jit import part

#: Below this desired speed [m/s] the course is undefined: the speed offset is taken along
#: the x axis of the earth frame rotated by δψ (a law asking for no motion at all).
MIN_SPEED = 1e-9


@part(inline=True)
def apply_residual(vdx, vdy, adx, ady, du, dpsi):
    """``(V'_x, V'_y, V̇'_x, V̇'_y)``: the law's ``(V, V̇)`` with speed ``du`` and course ``dpsi``.

    ``vdx, vdy`` [m/s] and ``adx, ady`` [m/s²] are the law's desired velocity and its
    rate; ``du`` [m/s] is added to the desired speed, ``dpsi`` [rad] to its course (module
    docstring). ``du = dpsi = 0`` returns the inputs unchanged.
    """
    if du == 0.0 and dpsi == 0.0:
        return vdx, vdy, adx, ady
    c, s = math.cos(dpsi), math.sin(dpsi)
    speed = math.hypot(vdx, vdy)
    if speed < MIN_SPEED:
        wx, wy = vdx + du, vdy
        return c * wx - s * wy, s * wx + c * wy, c * adx - s * ady, s * adx + c * ady
    g = 1.0 + du / speed
    wx, wy = g * vdx, g * vdy
    dot = (vdx * adx + vdy * ady) / (speed * speed * speed)
    bx = g * adx - du * dot * vdx
    by = g * ady - du * dot * vdy
    return c * wx - s * wy, s * wx + c * wy, c * bx - s * by, s * bx + c * by
