"""Shared fixtures: the built-ins and reference right-hand sides written from the equations.

Two references, both plain Python written from the paper and the docstrings, independent
of the package's compiled code (they use none of its functions, only the scenario's
fields):

- :func:`reference_rhs`: the paper's closed loop, eqs. (1)–(4), (9), (17), (22)–(23), in
  the body-frame form of eq. (17).
- :class:`ReferenceLoop`: every option of a :class:`~usvhunt.Scenario` and of the kernel
  configuration (hunter model, control, invader model, autopilot kind, surge reference,
  derivative, disturbance, current, limits, safety, sensing). Where the kernels use exact
  analytic derivatives of a reference signal, this one differentiates numerically along the
  motion, so a wrong or missing term in the package's formulas shows up as a mismatch.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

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
    docs/errata.md (4) rotated to the earth frame, PID with negative feedback (7),
    derivative on the measurement, surge reference u_id. ``hunters`` (N, 8); returns (N, 8).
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


# ----------------------------------------------------------------------------------------
# The reference for every option.

#: First step of the numerical time derivatives of the reference signals [s]. With the
#: five-point stencil the truncation error is h⁴/30 · f⁽⁵⁾ and the rounding error
#: ≈ 1e-16 |f| / h: both about 1e-12 relative for most signals here (:func:`rate`
#: refines the step where a signal changes faster).
FD_STEP = 1e-3
#: Alignment rate of a kinematic hunter's heading [1/s] (KernelConfig docstring, 0.1 s).
KINEMATIC_TURN_RATE = 10.0


def five_point(f, h: float = FD_STEP):
    """df/dτ at τ = 0 by the five-point central stencil; ``f`` returns a numpy array."""
    return (f(-2 * h) - 8 * f(-h) + 8 * f(h) - f(2 * h)) / (12 * h)


def rate(f, h: float = FD_STEP, rtol: float = 1e-10):
    """df/dτ at τ = 0: :func:`five_point`, with the step halved until two estimates agree.

    A signal that changes fast (the heading of a desired velocity near zero) needs a
    smaller step than FD_STEP; halving stops at 1e-6 s, where rounding takes over.
    """
    prev = five_point(f, h)
    while h > 1e-6:
        h /= 2
        cur = five_point(f, h)
        if np.all(np.abs(cur - prev) <= rtol * (1 + np.abs(cur))):
            return cur
        prev = cur
    return prev


def rot(psi: float) -> np.ndarray:
    """R(ψ), body to earth, eq. (1)."""
    c, s = math.cos(psi), math.sin(psi)
    return np.array([[c, -s], [s, c]])


def brute_force_assignment(starts: np.ndarray, slots: np.ndarray) -> tuple[int, ...]:
    """The permutation of slots with the least total straight-line travel (N! candidates)."""
    n = len(starts)
    return min(
        itertools.permutations(range(n)),
        key=lambda p: sum(np.hypot(*(starts[i] - slots[p[i]])) for i in range(n)),
    )


@dataclass
class Estimate:
    """What a Kalman-filtered hunter believes: fix time [s], position [m], velocity [m/s]."""

    t_fix: float
    x: float
    y: float
    vx: float
    vy: float


class ReferenceLoop:
    """The closed loop of a scenario, every option, as plain Python (slow, readable).

    ``control``: ``"law"``, ``"forces"`` or ``"references"`` (the kernel configuration's
    ``control``; a scenario always runs ``"law"``). :meth:`rates` takes the hunters (N, 8)
    and the invader (8) state at time t and returns (dh/dt, dp/dt, signals (N, 7),
    saturated), with the layouts of docs/conventions.md.

    Conventions the reference follows because the package documents them:

    - The invader's prescribed velocity is through the water; current drifts every vessel.
    - The surge loop's algebraic loop (k_du ≠ 0) uses the model u̇ without the disturbance.
    - The safety filter corrects V_id; what rate of a filtered V_id should be fed forward
      (derivative on the error, model autopilot, k_du ≠ 0) is not defined, so
      :meth:`rates` refuses those combinations while the filter is acting.
    - ``exact_current_rate``: the hunters' knowledge of the invader's acceleration includes
      the rate of change of the current (the exact time derivative of its ground velocity).
    """

    def __init__(self, sc, *, control: str = "law", exact_current_rate: bool = True):
        self.sc = sc
        self.control = control
        self.exact_current_rate = exact_current_rate
        n = sc.n_hunters
        self.n = n
        hunters = sc.hunters
        self.l_d = np.array([h.l_d for h in hunters])
        if hunters[0].alpha_d is not None:
            angles = np.array([h.alpha_d for h in hunters])
        else:
            angles = np.array([sc.ring_phase + 2 * math.pi * i / n for i in range(n)])
        if sc.slot_assignment == "optimal":
            inv = np.array([sc.invader.x, sc.invader.y])
            slots = inv - self.l_d[:, None] * np.stack([np.cos(angles), np.sin(angles)], -1)
            starts = np.array([[h.x, h.y] for h in hunters])
            angles = angles[list(brute_force_assignment(starts, slots))]
        self.alpha_d0 = angles
        self.dist = sc.disturbance.sample(n) if sc.disturbance.active else None
        vel = sc.invader.velocity
        if isinstance(vel, usvhunt.FunctionVelocity):
            h = 0.5 * sc.dt
            self.table_h = h
            self.table = np.array([vel.function(j * h) for j in range(2 * sc.n_steps + 1)])

    # --- environment ------------------------------------------------------------------
    def current(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """V_c(t) and dV_c/dt [m/s, m/s²] (zero without a current)."""
        c = self.sc.current
        if not c.active:
            return np.zeros(2), np.zeros(2)
        s, co = math.sin(c.omega * t + c.phase), math.cos(c.omega * t + c.phase)
        vel = np.array([c.vx + c.ax * s, c.vy + c.ay * s])
        return vel, np.array([c.ax, c.ay]) * c.omega * co

    def disturbance(self, t: float, i: int) -> np.ndarray:
        """(d_u, d_v, d_r, d_ψ) of hunter i: Σ_m A sin(ω t + φ) per channel."""
        if self.dist is None:
            return np.zeros(4)
        d = self.dist[i]
        return np.array(
            [np.sum(d[c, :, 0] * np.sin(d[c, :, 1] * t + d[c, :, 2])) for c in range(4)]
        )

    # --- vessel -----------------------------------------------------------------------
    def kinetics(self, u, v, r, tau1, tau3) -> np.ndarray:
        """Eq. (2) solved for (u̇, v̇, ṙ): M ν̇ = τ − C(ν) ν − D ν."""
        p = self.sc.vessel
        m = np.array([p.m11, p.m22, p.m33])
        coriolis = np.array([-p.m22 * v * r, p.m11 * u * r, (p.m22 - p.m11) * u * v])
        damping = np.array([p.d11 * u, p.d22 * v, p.d33 * r])
        return (np.array([tau1, 0.0, tau3]) - coriolis - damping) / m

    def inverse_kinetics(self, u, v, r, du, dr) -> tuple[float, float]:
        """The (τ1, τ3) that produce surge and yaw accelerations (u̇, ṙ), eq. (2)."""
        p = self.sc.vessel
        return (
            p.m11 * du - p.m22 * v * r + p.d11 * u,
            p.m33 * dr + (p.m22 - p.m11) * u * v + p.d33 * r,
        )

    # --- invader ----------------------------------------------------------------------
    def invader_water_velocity(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """A prescribed invader's velocity through the water and its rate at t."""
        vel = self.sc.invader.velocity
        if isinstance(vel, usvhunt.ConstantVelocity):
            return np.array([vel.vx, vel.vy]), np.zeros(2)
        if isinstance(vel, usvhunt.SinusoidalVelocity):
            px, py = vel.wx * t + vel.phx, vel.wy * t + vel.phy
            w = np.array([vel.vx + vel.ax * math.sin(px), vel.vy + vel.ay * math.sin(py)])
            a = np.array([vel.ax * vel.wx * math.cos(px), vel.ay * vel.wy * math.cos(py)])
            return w, a
        # a function sampled every h and interpolated linearly (the last segment extends)
        h, table = self.table_h, self.table
        j = min(max(math.floor(t / h), 0), len(table) - 2)
        slope = (table[j + 1] - table[j]) / h
        return table[j] + (t - j * h) * slope, slope

    def flee_course(self, p: np.ndarray, hs: np.ndarray) -> float:
        """The evasive invader's desired course (EvasiveMotion docstring)."""
        vel = self.sc.invader.velocity
        rel = p[:2] - hs[:, :2]
        if vel.strategy == "nearest":
            d = np.hypot(rel[:, 0], rel[:, 1])
            f = (rel / d[:, None] ** 3).sum(axis=0)
            return math.atan2(f[1], f[0])
        # bisector of the widest angular gap between the hunters seen from the invader
        theta = sorted(math.atan2(-dy, -dx) for dx, dy in rel)
        gaps = [(theta[(j + 1) % len(theta)] - theta[j]) % (2 * math.pi) for j in range(len(theta))]
        if len(theta) == 1:
            gaps = [2 * math.pi]
        j = int(np.argmax(gaps))
        return theta[j] + 0.5 * gaps[j]

    def pid(self, gains, e_u, e_psi, z_u, z_psi, u, v, r, du_ref, dpsi_ref, on_error):
        """PID (22)–(23) on e = desired − actual; the derivative on the error or on −y.

        The surge derivative k_du (u̇_ref − u̇) involves u̇, itself a function of τ1
        (eq. (2)); the equation τ1 = P + k_du (u̇_ref − u̇(τ1)) is linear in τ1 and is
        solved here by evaluating its residual at two points (one secant step).
        """
        kpu, kiu, kdu, kpp, kip, kdp = gains
        if not on_error:
            du_ref = dpsi_ref = 0.0

        def residual(tau1):
            return tau1 - (
                kpu * e_u + kiu * z_u + kdu * (du_ref - self.kinetics(u, v, r, tau1, 0)[0])
            )

        r0, r1 = residual(0.0), residual(1.0)
        tau1 = -r0 / (r1 - r0)
        tau3 = kpp * e_psi + kip * z_psi + kdp * (dpsi_ref - r)
        return tau1, tau3

    def invader_rates(self, t, p, hs) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(dp/dt, ground velocity, ground acceleration) of the invader."""
        vc, dvc = self.current(t)
        dp = np.zeros(8)
        vel = self.sc.invader.velocity
        if isinstance(vel, usvhunt.invaders.motion.EvasiveMotion):
            psi, u, v, r, zu, zpsi = p[2:8]
            course = self.flee_course(p, hs)
            g = vel.gains
            row = (g.surge.kp, g.surge.ki, g.surge.kd, g.heading.kp, g.heading.ki, g.heading.kd)
            e_u = vel.max_speed - u
            e_psi = wrap_ref(course - psi)
            tau1, tau3 = self.pid(row, e_u, e_psi, zu, zpsi, u, v, r, 0.0, 0.0, False)
            du, dv, dr = self.kinetics(u, v, r, tau1, tau3)
            w = rot(psi) @ [u, v]
            # d/dt R(ψ)(u, v) = R(ψ)(u̇, v̇) + ψ̇ R'(ψ)(u, v)
            a = rot(psi) @ [du, dv] + r * (rot(psi + math.pi / 2) @ [u, v])
            dp[2:8] = [r, du, dv, dr, e_u, e_psi]
        else:
            w, a = self.invader_water_velocity(t)
        ground = w + vc
        dp[:2] = ground
        return dp, ground, a + (dvc if self.exact_current_rate else 0.0)

    # --- the hunting law ----------------------------------------------------------------
    def desired(self, k, omega, xp, vp, xi, alpha_d, l_d):
        """V_id and (e_l, e_α): the velocity giving ė_l = −k e_l, ė_α = −k e_α exactly.

        Solved from the kinematics of range and bearing (eq. (4)): with w = V_p − V the
        velocity of the invader relative to the hunter, l̇ = w·e_r and l α̇ = w·e_θ, where
        e_r = (cos α, sin α), e_θ = (−sin α, cos α); the slot turns at α̇_d = ω.
        """
        d = xp - xi
        dist = math.hypot(d[0], d[1])
        alpha = math.atan2(d[1], d[0])
        e_l, e_a = dist - l_d, wrap_ref(alpha - alpha_d)
        e_r = np.array([math.cos(alpha), math.sin(alpha)])
        e_t = np.array([-math.sin(alpha), math.cos(alpha)])
        # [e_r; e_θ] w = [l̇, l α̇] = [−k e_l, l (ω − k e_α)]
        w = np.linalg.solve(np.stack([e_r, e_t]), [-k * e_l, dist * (omega - k * e_a)])
        return vp - w, e_l, e_a

    def filtered(self, i, hs, ground, vd):
        """The barrier filter: project V_id onto each violated half-plane j ≠ i in turn."""
        s = self.sc.safety
        if not s.active:
            return vd
        radius = s.radius * (1 + s.margin)
        vd = vd.copy()
        for j in range(self.n):
            if j == i:
                continue
            a = 2 * (hs[i, :2] - hs[j, :2])
            h = np.dot(hs[i, :2] - hs[j, :2], hs[i, :2] - hs[j, :2]) - radius**2
            bound = a @ ground[j] - s.gamma * h
            if a @ vd < bound:
                vd = vd + (bound - a @ vd) / (a @ a) * a
        return vd

    def clip(self, tau, limit, err):
        """Saturation with conditional integration (options/limits.py): (τ, ż, saturated)."""
        if limit is None or abs(tau) <= limit:
            return tau, err, False
        clipped = math.copysign(limit, tau)
        pushing = err * tau > 0  # the error drives τ further into the limit
        return clipped, 0.0 if pushing else err, True

    def rates(self, t, hs, p, *, inputs=None, estimate: Estimate | None = None):
        """(dh/dt (N, 8), dp/dt (8), signals (N, 7), saturated) at time t.

        ``inputs`` (N, 2): τ1, τ3 (control "forces") or u_ref, ψ_ref ("references").
        ``estimate``: what Kalman-filtered hunters believe (None: the truth).
        """
        dp, vp_true, ap_true = self.invader_rates(t, p, hs)
        vc, _ = self.current(t)
        if estimate is None:
            believed = (p[:2].copy(), vp_true, ap_true)
        else:
            v_hat = np.array([estimate.vx, estimate.vy])
            x_hat = np.array([estimate.x, estimate.y]) + (t - estimate.t_fix) * v_hat
            believed = (x_hat, v_hat, np.zeros(2))
        ground = np.array([rot(h[2]) @ h[3:5] + vc for h in hs])
        dhs = np.zeros((self.n, 8))
        sig = np.zeros((self.n, 7))
        saturated = False
        for i in range(self.n):
            sat = self.hunter(t, i, hs, p, ground, believed, inputs, dhs[i], sig[i])
            saturated = saturated or sat
        return dhs, dp, sig, saturated

    def hunter(self, t, i, hs, p, ground, believed, inputs, dh, sig) -> bool:
        """Fill hunter i's rates ``dh`` (8) and signals ``sig`` (7); return saturated."""
        sc, g, opts = self.sc, self.sc.gains, self.sc.autopilot
        k, omega = g.k, sc.ring_rate
        xp, vp, ap = believed
        psi, u, v, r, zu, zpsi = hs[i, 2:]
        alpha_d = self.alpha_d0[i] + omega * t
        # the true errors are recorded, whatever the hunters believe
        d = p[:2] - hs[i, :2]
        e_l = math.hypot(*d) - self.l_d[i]
        e_a = wrap_ref(math.atan2(d[1], d[0]) - alpha_d)
        vd_raw, _, _ = self.desired(k, omega, xp, vp, hs[i, :2], alpha_d, self.l_d[i])
        vd = self.filtered(i, hs, ground, vd_raw)
        if sc.hunter_model == "kinematic":
            course = math.atan2(vd[1], vd[0])
            dh[:2] = vd
            dh[2] = KINEMATIC_TURN_RATE * wrap_ref(course - psi)
            sig[:] = [e_l, e_a, math.hypot(*vd), 0.0, course, 0.0, 0.0]
            return False
        compensate = sc.current.active and sc.current.compensate

        def refs(vd_t, tau):
            """(u_ref, ψ_ref) and V_w for the desired velocity vd_t, τ seconds from now."""
            vw = vd_t - (self.current(t + tau)[0] if compensate else 0.0)
            heading = np.array([math.cos(psi + r * tau), math.sin(psi + r * tau)])
            u_ref = vw @ heading if opts.surge_reference == "u_id" else math.hypot(*vw)
            return np.array([u_ref, math.atan2(vw[1], vw[0])]), vw

        (u_ref, psi_ref), vw = refs(vd, 0.0)

        def along(tau):
            """The references τ seconds along the current motion (unfiltered V_id)."""
            vd_t, _, _ = self.desired(
                k, omega, xp + vp * tau, vp + ap * tau, hs[i, :2] + ground[i] * tau,
                alpha_d + omega * tau, self.l_d[i],
            )  # fmt: skip
            out, _ = refs(vd_t, tau)
            out[1] = psi_ref + wrap_ref(out[1] - psi_ref)  # no jump across ±π
            return out

        uses_rates = self.control == "law" and (
            opts.kind == "model" or opts.derivative == "error" or g.surge.kd != 0.0
        )
        if uses_rates and not np.array_equal(vd, vd_raw):
            raise NotImplementedError("the rate of a V_id changed by the safety filter")
        du_ref, dpsi_ref = rate(along)
        u_d, v_d = rot(psi).T @ vw
        pid_gains = (g.surge.kp, g.surge.ki, g.surge.kd, g.heading.kp, g.heading.ki, g.heading.kd)
        if self.control == "forces":
            tau1, tau3 = inputs[i]
            e_u = e_psi = 0.0
            sig[2:5] = [u_d, v_d, psi_ref]
        elif self.control == "references":
            u_in, psi_in = inputs[i]
            e_u, e_psi = u_in - u, wrap_ref(psi_in - psi)
            tau1, tau3 = self.pid(pid_gains, e_u, e_psi, zu, zpsi, u, v, r, 0.0, 0.0, False)
            sig[2:5] = [u_in, 0.0, psi_in]
        else:
            e_u, e_psi = u_ref - u, wrap_ref(psi_ref - psi)
            if opts.kind == "model":
                m = g.model
                du_target = du_ref + m.k_u * e_u
                dr_target = m.omega**2 * e_psi + 2 * m.zeta * m.omega * (dpsi_ref - r)
                tau1, tau3 = self.inverse_kinetics(u, v, r, du_target, dr_target)
            else:
                on_error = opts.derivative == "error"
                tau1, tau3 = self.pid(
                    pid_gains, e_u, e_psi, zu, zpsi, u, v, r, du_ref, dpsi_ref, on_error
                )
            sig[2:5] = [u_d, v_d, psi_ref]
        tau1, zdot_u, s1 = self.clip(tau1, sc.limits.tau1, e_u)
        tau3, zdot_psi, s3 = self.clip(tau3, sc.limits.tau3, e_psi)
        du, dv, dr = self.kinetics(u, v, r, tau1, tau3)
        dist = self.disturbance(t, i)
        dh[:2] = ground[i]
        dh[2:] = [r + dist[3], du + dist[0], dv + dist[1], dr + dist[2], zdot_u, zdot_psi]
        sig[0], sig[1], sig[5], sig[6] = e_l, e_a, tau1, tau3
        return s1 or s3

    def flat(self, t: float, y: np.ndarray) -> np.ndarray:
        """The rates as ``f(t, y)`` for solve_ivp, y = [hunters (N, 8) row-major, invader (8)]."""
        hs, p = y[: 8 * self.n].reshape(self.n, 8), y[8 * self.n :]
        dhs, dp, _, _ = self.rates(t, hs, p)
        return np.concatenate([dhs.ravel(), dp])


# ----------------------------------------------------------------------------------------
# Which pytest-xdist worker runs what (``--dist loadgroup`` in pyproject.toml).

#: Test modules that compile the same kernels, by kernel: each set runs on one worker, so
#: two workers never compile one kernel cold at the same time (about 10 s each, twice that
#: for a lane kernel, and the second worker would not load the first one's result). Every
#: other module is a group of its own: its module fixtures are built once, as with
#: ``--dist loadfile``.
KERNEL_GROUPS: dict[str, tuple[str, ...]] = {
    # the lane kernels (serial and parallel) of paper-constant, paper-sinusoidal and
    # current-compensated, and their per-scenario twins
    "lane-kernels": ("test_lanes.py", "test_kernel_safety.py", "test_sweep.py", "test_bench.py"),
    # the "forces" and "references" kernels of the environments and their compiled
    # observation, reward and restart functions
    "env-kernels": ("test_envs.py", "test_vector_env.py", "test_ppo.py"),
}


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """Mark each test ``xdist_group(<kernel group or its module>)`` (a test's own mark wins)."""
    group_of = {module: group for group, modules in KERNEL_GROUPS.items() for module in modules}
    for item in items:
        module = item.path.name
        item.add_marker(pytest.mark.xdist_group(group_of.get(module, module.removesuffix(".py"))))


def _sigint_state() -> tuple:
    """How this process would treat SIGINT, and what its children would inherit.

    The handler, and on Linux whether SIGINT is blocked or ignored at the kernel level
    (a blocked or ignored signal passes to every subprocess, whose Ctrl-C tests would then
    wait out their timeouts).
    """
    import signal

    bits = ()
    try:
        with open("/proc/self/status") as f:
            fields = dict(line.split(":", 1) for line in f if ":" in line)
        bit = 1 << (signal.SIGINT - 1)
        bits = tuple(bool(int(fields[k].strip(), 16) & bit) for k in ("SigBlk", "SigIgn"))
    except OSError:
        pass
    return signal.getsignal(signal.SIGINT), bits


@pytest.fixture(autouse=True)
def _sigint_left_as_it_was():
    """A test that leaves SIGINT handled, blocked or ignored otherwise fails, by name."""
    before = _sigint_state()
    yield
    after = _sigint_state()
    assert after == before, f"SIGINT changed by this test: {before} -> {after}"


def pytest_configure(config: pytest.Config) -> None:
    """Give SIGINT back its default if the suite was started with it ignored or blocked.

    A process started in the background from a non-interactive shell (``cmd &``) inherits
    SIGINT ignored (POSIX), and passes that on to every subprocess: the Ctrl-C tests would
    then each wait out their timeouts and fail. Python's own handler here (the xdist
    workers run this too) makes the subprocesses start with the default disposition.
    """
    import signal

    if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.default_int_handler)
    if hasattr(signal, "pthread_sigmask"):
        signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})
