"""Shared fixtures: the built-ins and a reference right-hand side written from the paper."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import settings

import usvhunt

settings.register_profile("usvhunt", deadline=None, print_blob=True)
settings.load_profile("usvhunt")


@pytest.fixture(scope="session")
def paper_constant() -> usvhunt.Scenario:
    return usvhunt.get_scenario("paper-constant")


def wrap_ref(a: float) -> float:
    """Wrap to (−π, π] with a while loop: slow, obviously right, independent of geometry.py."""
    while a > math.pi:
        a -= 2 * math.pi
    while a <= -math.pi:
        a += 2 * math.pi
    return a


def reference_rhs(t, hunters, invader_xy, vp, ap, slots, k, gains, vessel):
    """dx/dt of the closed loop, written straight from eqs. (1)-(4), (9), (17), (22)-(23).

    Independent of the package's compiled code: body-frame law (17) as corrected in
    ERRATA 4 rotated to the earth frame, PID with negative feedback, derivative on the
    measurement, surge reference u_id. ``hunters`` (N, 8); returns (N, 8).
    """
    m11, m22, m33, d11, d22, d33 = vessel
    kpu, kiu, _, kpp, kip, kdp = gains[:6]
    xp, yp = invader_xy
    out = np.zeros_like(hunters)
    psi_p = 0.7  # any invader heading: (17) must not depend on it once V_p is fixed
    up = vp[0] * math.cos(psi_p) + vp[1] * math.sin(psi_p)
    vpb = -vp[0] * math.sin(psi_p) + vp[1] * math.cos(psi_p)
    for i, (x, y, psi, u, v, r, zu, zpsi) in enumerate(hunters):
        l_i = math.sqrt((xp - x) ** 2 + (yp - y) ** 2)
        alpha = math.atan2(yp - y, xp - x)
        e_l = l_i - slots[i][0]
        e_a = wrap_ref(alpha - slots[i][1])
        u_d = (
            up * math.cos(psi_p - psi)
            - vpb * math.sin(psi_p - psi)
            + k * e_l * math.cos(psi - alpha)
            + k * e_a * l_i * math.sin(psi - alpha)
        )
        v_d = (
            up * math.sin(psi_p - psi)
            + vpb * math.cos(psi_p - psi)
            - k * e_l * math.sin(psi - alpha)
            + k * e_a * l_i * math.cos(psi - alpha)
        )
        vdx = u_d * math.cos(psi) - v_d * math.sin(psi)
        vdy = u_d * math.sin(psi) + v_d * math.cos(psi)
        psi_d = math.atan2(vdy, vdx)
        e_u = u_d - u
        e_psi = wrap_ref(psi_d - psi)
        tau1 = kpu * e_u + kiu * zu
        tau3 = kpp * e_psi + kip * zpsi - kdp * r
        out[i] = [
            u * math.cos(psi) - v * math.sin(psi),
            u * math.sin(psi) + v * math.cos(psi),
            r,
            (tau1 + m22 * v * r - d11 * u) / m11,
            (-m11 * u * r - d22 * v) / m22,
            (tau3 - (m22 - m11) * u * v - d33 * r) / m33,
            e_u,
            e_psi,
        ]
    return out
