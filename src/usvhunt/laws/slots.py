"""The hunting errors of eq. (9): a hunter's range and bearing errors to its ring slot.

E_i = (e_l, e_α) = (l_i − l_id, wrap(α_i − α_id)), with l_i and α_i the range and bearing
from hunter i to the invader (eq. (4), :func:`usvhunt.geometry.planar.range_bearing`).
They settle a run of every law that declares no errors of its own
(:attr:`usvhunt.parts.HuntingLaw.errors`), so this module imports no part registry.
"""

from __future__ import annotations

from .._jit import part
from ..geometry.planar import range_bearing, wrap_angle


@part(inline=True)
def hunting_errors(dist: float, alpha: float, l_d: float, alpha_d: float) -> tuple[float, float]:
    """Eq. (9): ``(e_l, e_α) = (l − l_d, wrap(α − α_d))``, in m and rad."""
    return dist - l_d, wrap_angle(alpha - alpha_d)


@part(inline=True)
def slot_errors(i, x, y, px, py, l_d, alpha_d, others, row):
    """Eq. (9) for hunter ``i`` at (x, y) [m] and the invader at (px, py): its slot errors.

    The default errors of every law (:class:`~usvhunt.parts.HuntingLaw`); ``others`` and
    the law row ``row`` are not read.
    """
    dist, alpha, _, _ = range_bearing(x, y, px, py)
    return hunting_errors(dist, alpha, l_d, alpha_d)
