"""The shared core of the environments: one scenario stepped by the compiled kernel.

:class:`HuntingCore` is the thin adapter that both :class:`~usvhunt.envs.HuntingParallelEnv`
(PettingZoo, one agent per hunter) and :class:`~usvhunt.envs.HuntingEnv` (Gymnasium, one
centralised agent) wrap. It owns the kernel arrays of a batch of one scenario and advances
them with :class:`usvhunt.simulation.BatchStepper` — the same compiled RK4 closed loop that
:func:`usvhunt.simulate` runs, with ``control="forces"`` or ``control="references"`` so
that the agent's actions enter through the kernel's ``inputs`` array. There is no second
physics.

Actions (per hunter, two numbers in [−1, 1]; values outside are clipped):

===============  ==========================================  ===============================
``action``       a[0]                                        a[1]
===============  ==========================================  ===============================
``"forces"``     surge force τ1 = a[0]·``tau1_max`` [N]       yaw moment τ3 = a[1]·``tau3_max``
                                                             [N·m]
``"references"`` surge speed reference u_ref =               heading change ψ_ref − ψ =
                 a[0]·``speed_max`` [m/s]                    a[1]·π [rad], relative to the
                                                             heading at the start of the step
===============  ==========================================  ===============================

Both are held constant over one environment step of ``substeps`` RK4 steps
(Δt = substeps·dt). With ``"references"`` the scenario's PID autopilot (its gains) tracks
u_ref and ψ_ref inside the kernel at every RK4 stage.

Observation of hunter i (float32, shape (17,), all in hunter i's body frame; bearings are
angles from the hunter's bow, counter-clockwise, wrapped to (−π, π]):

=====  =====================================================================  ============
index  content                                                                unit
=====  =====================================================================  ============
0–3    invader: range l_i, bearing, relative velocity (surge, sway components)  m, rad, m/s
4–7    previous ring neighbour (slot order): range, bearing, relative velocity  m, rad, m/s
8–11   next ring neighbour: the same                                           m, rad, m/s
12–14  own body velocities u, v, r                                            m/s, rad/s
15–16  own hunting errors e_l = l_i − l_id, e_α = wrap(α_i − α_id(t))          m, rad
=====  =====================================================================  ============

"Relative velocity" is the other vehicle's earth velocity minus the hunter's, rotated into
the hunter's body frame. Ring neighbours are the hunters with the adjacent slot angles
α_id(0) around the ring; with one hunter the neighbour entries are 0. Every entry is
clipped to the finite bounds of :data:`OBS_LOW` / :data:`OBS_HIGH`.

Reward of hunter i over one step (a cost, ≤ 0), evaluated at the end of the step:

    r_i = −Δt · (w_l e_l² + w_α e_α² + w_τ ((τ1/τ1_max)² + (τ3/τ3_max)²))

with :class:`RewardWeights` (defaults w_l = 1 1/m², w_α = 1 1/rad², w_τ = 0.01), minus
``failure_penalty`` if the run failed in that step. The centralised env sums r_i.

An episode ends by truncation at the scenario's ``t_final``, or by termination when the
kernel reports a failure (a runaway or non-finite state, or a hunter on the invader).
Stepping after either, or stepping or rendering before the first ``reset()``, raises
:class:`EpisodeError` (a :class:`gymnasium.error.ResetNeeded`) saying which.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Literal

import numpy as np
from gymnasium.error import ResetNeeded

from .. import engine
from ..errors import ConfigError, UsvhuntError, check_integer, check_nonnegative, check_positive
from ..geometry import wrap
from ..scenario import Scenario, get_scenario
from ..simulation import BatchStepper, scenario_arrays

ActionMode = Literal["forces", "references"]


class EpisodeError(ResetNeeded, UsvhuntError):
    """An environment was used outside an episode (a :class:`gymnasium.error.ResetNeeded`).

    Raised by ``step()`` or ``render()`` before ``reset()``, and by ``step()`` after the
    episode terminated or was truncated.
    """


#: Names of the 17 observation entries of one hunter, in order.
OBS_NAMES = (
    "invader_range", "invader_bearing", "invader_rel_u", "invader_rel_v",
    "prev_range", "prev_bearing", "prev_rel_u", "prev_rel_v",
    "next_range", "next_bearing", "next_rel_u", "next_rel_v",
    "u", "v", "r", "e_l", "e_alpha",
)  # fmt: skip
N_OBS = len(OBS_NAMES)
#: Largest range and speed the observation represents [m], [m/s] (values beyond are clipped).
MAX_RANGE, MAX_SPEED = 1.0e4, 2.0 * engine.DIVERGENCE_BOUND
_PI = np.float32(np.pi)
_REL = (MAX_RANGE, _PI, MAX_SPEED, MAX_SPEED)
#: Upper bounds of one hunter's observation (the lower bounds are their negatives, and 0
#: for ranges).
OBS_HIGH = np.array(
    [*_REL, *_REL, *_REL, MAX_SPEED, MAX_SPEED, MAX_SPEED, MAX_RANGE, _PI], dtype=np.float32
)
OBS_LOW = -OBS_HIGH
OBS_LOW[[0, 4, 8]] = 0.0


@dataclass(frozen=True, kw_only=True)
class RewardWeights:
    """Weights of the per-step cost (see the module docstring).

    ``distance`` [1/m²] on e_l², ``bearing`` [1/rad²] on e_α², ``effort`` on the squared
    normalised inputs; ``failure_penalty`` is subtracted once when a run fails.
    """

    distance: float = 1.0
    bearing: float = 1.0
    effort: float = 0.01
    failure_penalty: float = 100.0

    def __post_init__(self) -> None:
        for name in ("distance", "bearing", "effort", "failure_penalty"):
            check_nonnegative(f"reward.{name}", getattr(self, name))


@dataclass(frozen=True, kw_only=True)
class EnvOptions:
    """How an environment wraps a scenario.

    ``action``: ``"forces"`` or ``"references"`` (see the module docstring).
    ``substeps``: RK4 steps of the scenario's ``dt`` per environment step.
    ``tau1_max`` [N], ``tau3_max`` [N·m], ``speed_max`` [m/s]: the action scales (the
    defaults cover the paper's runs: peak τ1 ≈ 18.7 N, τ3 ≈ 0.30 N·m, |u_d| ≤ 1.64 m/s).
    ``position_noise`` [m] and ``heading_noise`` [rad]: half-widths of uniform noise added
    to every hunter's initial x, y and ψ at ``reset`` (0: the scenario's exact start).
    ``resample_disturbance``: draw the disturbance from the reset's generator instead of
    the scenario's own seed.
    """

    action: ActionMode = "references"
    substeps: int = 10
    tau1_max: float = 20.0
    tau3_max: float = 0.5
    speed_max: float = 2.0
    position_noise: float = 0.0
    heading_noise: float = 0.0
    resample_disturbance: bool = False
    reward: RewardWeights = field(default_factory=RewardWeights)

    def __post_init__(self) -> None:
        if self.action not in ("forces", "references"):
            raise ConfigError(f"action must be 'forces' or 'references', got {self.action!r}")
        check_integer("substeps", self.substeps, 1)
        for name in ("tau1_max", "tau3_max", "speed_max"):
            check_positive(name, getattr(self, name))
        for name in ("position_noise", "heading_noise"):
            check_nonnegative(name, getattr(self, name))
        if not isinstance(self.reward, RewardWeights):
            raise ConfigError(f"reward must be a RewardWeights, got {self.reward!r}")


def resolve_scenario(scenario: Scenario | str) -> Scenario:
    """A :class:`Scenario` from itself, a built-in name or a TOML path, checked for envs."""
    sc = get_scenario(scenario) if isinstance(scenario, str) else scenario
    if not isinstance(sc, Scenario):
        raise ConfigError(f"scenario must be a Scenario or a name, got {scenario!r}")
    if sc.hunter_model != "dynamic":
        raise ConfigError(
            f"hunter_model={sc.hunter_model!r}: the environments drive the vessel model, "
            "use hunter_model='dynamic'"
        )
    return sc


def ring_neighbours(slot_angles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Indices of each hunter's previous and next neighbour in ring (slot-angle) order.

    ``slot_angles`` (N,) [rad]; returns two int arrays (N,). With N = 1 both are [0].
    """
    order = np.argsort(np.mod(slot_angles, 2.0 * np.pi), kind="stable")
    rank = np.empty_like(order)
    rank[order] = np.arange(order.size)
    n = order.size
    return order[(rank - 1) % n], order[(rank + 1) % n]


class HuntingCore:
    """One scenario, stepped in pieces by the compiled kernel (a batch of one).

    ``scenario``: a :class:`Scenario`, built-in name or TOML path; ``options``: an
    :class:`EnvOptions`. Call :meth:`reset` before :meth:`step`.
    """

    def __init__(self, scenario: Scenario | str, options: EnvOptions | None = None):
        self.scenario = resolve_scenario(scenario)
        self.options = EnvOptions() if options is None else options
        if not isinstance(self.options, EnvOptions):
            raise ConfigError(f"options must be an EnvOptions, got {self.options!r}")
        sc = self.scenario
        self.config = replace(sc.kernel_config(), control=self.options.action)
        self.n_hunters = sc.n_hunters
        self.dt_env = self.options.substeps * sc.dt
        self.prev, self.next = ring_neighbours(sc.assigned_slots())
        self.tol = (sc.settling.distance, sc.settling.bearing, sc.settling.hold)
        self.stepper: BatchStepper | None = None
        self._last = None  # the kernel's output of the latest advance

    @property
    def arrays(self):
        """The kernel arrays being integrated (a batch of one)."""
        return self.stepper.work

    @property
    def status(self) -> np.ndarray:
        """The kernel's status row (layout.STATUS), shape (1, 6)."""
        return self.stepper.status

    @property
    def step_count(self) -> int:
        """RK4 steps done since :meth:`reset`."""
        return 0 if self.stepper is None else self.stepper.step

    # -- state -------------------------------------------------------------------------
    @property
    def time(self) -> float:
        """Simulated time [s]."""
        return self.step_count * self.scenario.dt

    @property
    def done_steps(self) -> bool:
        """Whether the scenario's ``t_final`` has been reached."""
        return self.step_count >= self.scenario.n_steps

    @property
    def failed(self) -> bool:
        """Whether the kernel reported a failure (see :attr:`failure`)."""
        return int(self.status[0, 0]) != engine.OK

    @property
    def hunters(self) -> np.ndarray:
        """Hunter states (N, 8) in :data:`~usvhunt.engine.STATE` order, at the last sample."""
        return self._last.hunters[-1, 0]

    @property
    def invader(self) -> np.ndarray:
        """Invader record ``[x, y, ψ, vx, vy]`` (5,) at the last sample."""
        return self._last.invader[-1, 0]

    @property
    def signals(self) -> np.ndarray:
        """Hunter signals (N, 7) in :data:`~usvhunt.engine.SIGNALS` order, last sample."""
        return self._last.signals[-1, 0]

    def reset(self, rng: np.random.Generator) -> None:
        """Start the scenario again; initial-state noise and disturbance drawn from ``rng``."""
        sc, opt = self.scenario, self.options
        arrays = scenario_arrays(sc, disturbance_rng=rng if opt.resample_disturbance else None)
        n = self.n_hunters
        if opt.position_noise > 0:
            arrays.hunters[0, :, :2] += rng.uniform(-1.0, 1.0, (n, 2)) * opt.position_noise
        if opt.heading_noise > 0:
            arrays.hunters[0, :, 2] += rng.uniform(-1.0, 1.0, n) * opt.heading_noise
        self.stepper = BatchStepper(self.config, arrays, dt=sc.dt, tol=self.tol)
        self._run(0)
        self.history = [self._positions()]

    def _run(self, n_steps: int) -> None:
        self._last = self.stepper.advance(n_steps)

    def _positions(self) -> np.ndarray:
        """(N + 1, 3): x, y, ψ of each hunter, then of the invader."""
        out = np.empty((self.n_hunters + 1, 3))
        out[:-1] = self.hunters[:, :3]
        out[-1] = self.invader[:3]
        return out

    def set_actions(self, actions: np.ndarray) -> np.ndarray:
        """Scale actions (N, 2) in [−1, 1] into the kernel's inputs; returns the clipped actions."""
        if self.stepper is None:
            raise EpisodeError("step: call reset() before step()")
        a = np.asarray(actions, dtype=np.float64)
        if a.shape != (self.n_hunters, 2):
            raise ConfigError(f"actions must have shape ({self.n_hunters}, 2), got {a.shape}")
        if not np.all(np.isfinite(a)):
            raise ConfigError(f"actions must be finite, got {a.tolist()!r}")
        a = np.clip(a, -1.0, 1.0)
        opt = self.options
        inputs = self.arrays.inputs[0]
        if opt.action == "forces":
            inputs[:, 0] = a[:, 0] * opt.tau1_max
            inputs[:, 1] = a[:, 1] * opt.tau3_max
        else:
            inputs[:, 0] = a[:, 0] * opt.speed_max
            inputs[:, 1] = self.hunters[:, 2] + a[:, 1] * np.pi
        return a

    def require_episode(self, what: str) -> None:
        """Raise :class:`EpisodeError` unless an episode is running (``what``: the call)."""
        if self.stepper is None:
            raise EpisodeError(f"{what}: call reset() before {what}()")
        if self.failed:
            raise EpisodeError(
                f"{what}: the episode terminated at t = {self.time:g} s "
                f"({self.info()['failure']}); call reset() to start a new one"
            )
        if self.done_steps:
            raise EpisodeError(
                f"{what}: the episode was truncated at t_final = {self.scenario.t_final:g} s; "
                "call reset() to start a new one"
            )

    def step(self, actions: np.ndarray) -> np.ndarray:
        """Hold ``actions`` (N, 2) over one env step; returns each hunter's reward (N,).

        Raises :class:`EpisodeError` before :meth:`reset` and after the episode ended.
        """
        self.require_episode("step")
        self.set_actions(actions)
        n = min(self.options.substeps, self.scenario.n_steps - self.step_count)
        was_failed = self.failed
        self._run(n)
        self.history.append(self._positions())
        return self.reward(n * self.scenario.dt, newly_failed=self.failed and not was_failed)

    # -- observation and reward --------------------------------------------------------
    def reward(self, dt: float, *, newly_failed: bool = False) -> np.ndarray:
        """Per-hunter reward (N,) for a step of ``dt`` seconds ending at the last sample."""
        w, opt = self.options.reward, self.options
        s = np.nan_to_num(self.signals, nan=0.0, posinf=0.0, neginf=0.0)
        e_l, e_a = np.clip(s[:, 0], -MAX_RANGE, MAX_RANGE), s[:, 1]
        effort = (s[:, 5] / opt.tau1_max) ** 2 + (s[:, 6] / opt.tau3_max) ** 2
        r = -dt * (w.distance * e_l**2 + w.bearing * e_a**2 + w.effort * np.minimum(effort, 1e6))
        if newly_failed:
            r = r - w.failure_penalty
        return r

    def observations(self, dtype: type = np.float32) -> np.ndarray:
        """Every hunter's observation (N, 17) (layout in the module docstring).

        The environments return float32; ``dtype=np.float64`` gives the unrounded values.
        """
        if self._last is None:
            raise EpisodeError("observations: call reset() first")
        h, p, s = self.hunters, self.invader, self.signals
        n = self.n_hunters
        pos, psi = h[:, :2], h[:, 2]
        c, sn = np.cos(psi), np.sin(psi)
        vel = np.stack([h[:, 3] * c - h[:, 4] * sn, h[:, 3] * sn + h[:, 4] * c], axis=-1)

        def relative(other_pos, other_vel):
            d = other_pos - pos
            w = other_vel - vel
            rng = np.hypot(d[:, 0], d[:, 1])
            bearing = wrap(np.arctan2(d[:, 1], d[:, 0]) - psi)
            wu = w[:, 0] * c + w[:, 1] * sn
            wv = -w[:, 0] * sn + w[:, 1] * c
            return np.stack([rng, bearing, wu, wv], axis=-1)

        obs = np.zeros((n, N_OBS))
        obs[:, 0:4] = relative(np.broadcast_to(p[:2], (n, 2)), np.broadcast_to(p[3:5], (n, 2)))
        if n > 1:
            obs[:, 4:8] = relative(pos[self.prev], vel[self.prev])
            obs[:, 8:12] = relative(pos[self.next], vel[self.next])
        obs[:, 12:15] = h[:, 3:6]
        obs[:, 15] = s[:, 0]
        obs[:, 16] = s[:, 1]
        obs = np.nan_to_num(obs, nan=0.0)
        return np.clip(obs, OBS_LOW, OBS_HIGH).astype(dtype)

    def info(self) -> dict[str, float | str | None]:
        """Diagnostics of the last sample: time [s] and, after a failure, the reason."""
        from ..simulation import failure_reason

        return {"time": self.time, "failure": failure_reason(self.status[0], self.scenario.dt)}

    # -- rendering ---------------------------------------------------------------------
    def render_rgb(self, *, size: int = 480, trail: float = 20.0) -> np.ndarray:
        """The current scene as an RGB image, uint8 (size, size, 3); ``trail`` seconds of paths."""
        from ..animation import render_scene

        if self.stepper is None:
            raise EpisodeError("render: call reset() before render()")
        hist = np.asarray(self.history)
        keep = max(1, math.ceil(trail / self.dt_env))
        hist = hist[-keep - 1 :]
        return render_scene(self.scenario, self.time, hist[-1], hist, size=size, limits=None)
