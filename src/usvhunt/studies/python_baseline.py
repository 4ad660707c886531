"""The baseline of ``usvhunt speed``: the paper-constant closed loop in plain Python.

One hunter at a time, scalar ``math`` calls, fixed-step RK4 with dt = 0.01 s: the same
equations as the compiled kernel for ``KernelConfig()`` (dynamic hunters, PID autopilot with
surge reference u_id and derivative on the measurement, constant invader velocity, no
disturbance). The hunters do not interact through the law, so stepping them one by one
with the invader's (exact, linear) motion is the same loop. ``tests/test_bench.py`` checks
that the compiled kernel gives these numbers to 1e-9.

Run it alone for its own figure: ``python -m usvhunt.studies.python_baseline``.
"""

from __future__ import annotations

import math
import time

from ..geometry.planar import TWO_PI


def wrap(a: float) -> float:
    """Wrap to (−π, π], the formula of usvhunt.geometry.planar.wrap_angle."""
    return a - TWO_PI * math.ceil((a - math.pi) / TWO_PI)


def hunter_rates(t, h, xp, yp, vpx, vpy, l_d, alpha_d, k, gains, vessel):
    """dh/dt of one hunter ``h = [x, y, ψ, u, v, r, z_u, z_ψ]`` (lists of floats)."""
    x, y, psi, u, v, r, z_u, z_psi = h
    m11, m22, m33, d11, d22, d33 = vessel
    kpu, kiu, _, kpp, kip, kdp = gains[:6]
    c = math.cos(psi)
    s = math.sin(psi)
    dx = xp - x
    dy = yp - y
    dist = math.hypot(dx, dy)
    alpha = math.atan2(dy, dx)
    ca, sa = dx / dist, dy / dist
    e_l = dist - l_d
    e_a = wrap(alpha - alpha_d)
    g = dist * k * e_a
    vdx = vpx + k * e_l * ca - g * sa
    vdy = vpy + k * e_l * sa + g * ca
    u_d = vdx * c + vdy * s
    psi_d = math.atan2(vdy, vdx)
    e_u = u_d - u
    e_psi = wrap(psi_d - psi)
    tau1 = kpu * e_u + kiu * z_u
    tau3 = kpp * e_psi + kip * z_psi - kdp * r
    return [
        u * c - v * s,
        u * s + v * c,
        r,
        (tau1 + m22 * v * r - d11 * u) / m11,
        (-m11 * u * r - d22 * v) / m22,
        (tau3 - (m22 - m11) * u * v - d33 * r) / m33,
        e_u,
        e_psi,
    ]


def run_hunter(h0, invader0, vp, slot, k, gains, vessel, dt, n_steps):
    """Integrate one hunter ``n_steps`` RK4 steps; returns its final state (list)."""
    h = list(h0)
    xp0, yp0 = invader0
    vpx, vpy = vp
    l_d, alpha_d = slot
    half = 0.5 * dt
    for step in range(n_steps):
        t = step * dt
        xp, yp = xp0 + vpx * t, yp0 + vpy * t
        k1 = hunter_rates(t, h, xp, yp, vpx, vpy, l_d, alpha_d, k, gains, vessel)
        xm, ym = xp + vpx * half, yp + vpy * half
        h2 = [a + half * b for a, b in zip(h, k1, strict=True)]
        k2 = hunter_rates(t + half, h2, xm, ym, vpx, vpy, l_d, alpha_d, k, gains, vessel)
        h3 = [a + half * b for a, b in zip(h, k2, strict=True)]
        k3 = hunter_rates(t + half, h3, xm, ym, vpx, vpy, l_d, alpha_d, k, gains, vessel)
        xe, ye = xp + vpx * dt, yp + vpy * dt
        h4 = [a + dt * b for a, b in zip(h, k3, strict=True)]
        k4 = hunter_rates(t + dt, h4, xe, ye, vpx, vpy, l_d, alpha_d, k, gains, vessel)
        h = [
            a + (dt / 6.0) * (b1 + 2.0 * b2 + 2.0 * b3 + b4)
            for a, b1, b2, b3, b4 in zip(h, k1, k2, k3, k4, strict=True)
        ]
    return h


def run_scenario(hunters, invader0, vp, slots, k, gains, vessel, dt, n_steps):
    """Every hunter of one scenario, one after another; returns the final states."""
    return [
        run_hunter(h, invader0, vp, slot, k, gains, vessel, dt, n_steps)
        for h, slot in zip(hunters, slots, strict=True)
    ]


def paper_constant_inputs():
    """The paper-constant set-up as plain lists (hunters (3, 8), invader, slots, …)."""
    from ..scenario import get_scenario

    sc = get_scenario("paper-constant")
    hunters = [list(h.initial_state()) for h in sc.hunters]
    slots = [(h.l_d, a) for h, a in zip(sc.hunters, sc.slot_angles(), strict=True)]
    vel = sc.invader.velocity
    return {
        "hunters": hunters,
        "invader0": (sc.invader.x, sc.invader.y),
        "vp": (vel.vx, vel.vy),
        "slots": slots,
        "k": sc.gains.k,
        "gains": list(sc.gains.as_array()),
        "vessel": list(sc.vessel.as_array()),
        "dt": sc.dt,
    }


def vehicle_steps_per_s(n_steps: int = 300, hunters=None) -> float:
    """Measured vehicle-steps per second of this loop over ``n_steps`` steps."""
    inputs = paper_constant_inputs()
    if hunters is not None:
        inputs["hunters"] = hunters
    n = len(inputs["hunters"])
    t0 = time.perf_counter()
    run_scenario(n_steps=n_steps, **inputs)
    return n * n_steps / (time.perf_counter() - t0)


if __name__ == "__main__":
    print(f"plain Python: {vehicle_steps_per_s(1000):.3g} vehicle-steps/s")
