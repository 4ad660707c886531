"""A distributed hunting law: each hunter knows the others only through delayed, lossy messages.

Hunter i knows the invader (``target``, as every law here) and its own state, but of the
other hunters only what their messages said: the neighbours j of i on a communication
graph (``"ring"``: i ± 1 mod N; ``"line"``: i ± 1 without wrap; ``"complete"``;
``"random"``: Erdős–Rényi G(N, p) drawn from a seed, made connected) send their position
and velocity over ground every ``period`` seconds; each message arrives ``delay`` seconds
later (rounded to a whole number D of periods) and is lost with probability ``loss``. The
receiver keeps the last message it got from each neighbour and knows its age a; it moves
the message on for that age (``extrapolate``: with the invader's velocity by default,
or with the sender's own, or not at all) and ignores a neighbour whose last message is
older than ``max_age``.

The law is the paper's eq. (17) (ERRATA 5's earth form) with the absolute slot error
replaced by a consensus on the ring's phase. With r_i = p_i − p_T, ρ_i = |r_i|, θ_i the
hunter's polar angle seen from the target (θ = α + π, α the bearing of eq. (4)),
e_ρ = (cos θ_i, sin θ_i) and e_θ = (−sin θ_i, cos θ_i):

    V_id = V_T − k (ρ_i − l_d) e_ρ + ρ_i (ω + Ω_i) e_θ,
    Ω_i = (k_φ / |K_i|) Σ_{j ∈ K_i} e_ij,   e_ij = [(θ̂_j − θ_i) mod 2π] − 2π m_ij / N,

with m_ij = (j − i) mod N, K_i the neighbours of i heard from within ``max_age`` and θ̂_j
the polar angle of where i believes j is now. The term drives the counter-clockwise angle
from i to each known neighbour j towards (j − i)·2π/N: the even ring in index order, at a
phase the hunters agree on instead of a pre-assigned one. The paper's radial term is kept
as it is; with ω the scenario's ``ring_rate``. With no neighbour heard from (K_i empty:
``loss`` = 1, or N = 1) Ω_i = 0: the hunter closes onto the ring radius at its own bearing
and turns with the ring at ω — the paper's law with a slot that sits where the hunter is.

Under ideal tracking (ṗ_i = V_id) ρ̇_i = −k (ρ_i − l_d) exactly and θ̇_i = ω + Ω_i. With
perfect messages and while no two neighbours pass each other in angle, φ_i = θ_i − 2πi/N
obeys φ̇ = −k_φ D⁻¹ L φ (D⁻¹L the random-walk Laplacian of the graph), so the ring's
spacing converges at the rate k_φ λ₂(D⁻¹L) (:func:`consensus_rate`: ring 1 − cos(2π/N),
line 1 − cos(π/(N − 1)), complete N/(N − 1)). On the ring graph the index gaps
g_i = (θ_{i+1} − θ_i) mod 2π obey ġ = −(k_φ/2) L g exactly, which never lets a gap reach
0: they tend to 2πw/N, w the winding number of the starting index order around the target
(w = 1 when the hunters are numbered counter-clockwise). On the complete graph the
numbering drops out and every angular gap relaxes on its own, γ̇ = −k_φ N/(N − 1) (γ − 2π/N).
With ``extrapolate = "target"`` a delay is stable whatever its length; ``"sender"`` needs
k_φ·a < 1 (``docs/laws.md`` §5 has the derivations, the delay analysis and the measured
cost of each communication limit: :func:`usvhunt.studies.distributed.study`).

Sources: T.-H. Kim, T. Sugie, "Cooperative control for target-capturing task based on a
cyclic pursuit strategy", Automatica 43(8), 2007 (hunters that capture a target by
regulating the angle to the next hunter in index order, with the resulting equally spaced
rotating formation); W. Ren, R. W. Beard, "Distributed Consensus in Multi-vehicle
Cooperative Control", Springer, 2008 (consensus over a graph, its Laplacian and the rate
λ₂); R. Olfati-Saber, R. M. Murray, "Consensus problems in networks of agents with
switching topology and time-delays", IEEE Trans. Automatic Control 49(9), 2004 (consensus
with communication delays); F. Dörfler, F. Bullo, "Synchronization in complex networks of
phase oscillators: a survey", Automatica 50(6), 2014 (phase consensus on a circle: twisted
states on ring graphs, which the index gaps here exclude); S. Vigna, "splitmix64.c",
prng.di.unimi.it, 2015 (the counter-based hash, G. Steele, D. Lea, C. Flood's SplitMix).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal, get_args

import numpy as np
from pydantic import ConfigDict

from .._jit import part
from ..errors import (
    ConfigError,
    check_choice,
    check_integer,
    check_nonnegative,
    check_positive,
    set_checked,
)
from ..geometry.planar import TWO_PI
from ..geometry.trig import atan2, sincos
from ..parts import HuntingLaw, register
from .standoff import spacing_errors

Graph = Literal["ring", "line", "complete", "random"]
#: The graph kinds, by their code in the packed row (index).
GRAPHS: tuple[str, ...] = get_args(Graph)
Extrapolation = Literal["none", "sender", "target"]
#: How a message is moved on for its age (:func:`believed`), by code.
EXTRAPOLATIONS: tuple[str, ...] = get_args(Extrapolation)

# ----------------------------------------------------------------------------------------
# The counter-based hash: splitmix64 (Vigna's splitmix64.c, the finaliser of SplitMix).

_GAMMA = np.uint64(0x9E3779B97F4A7C15)
_MIX1 = np.uint64(0xBF58476D1CE4E5B9)
_MIX2 = np.uint64(0x94D049BB133111EB)
_S30, _S27, _S31, _S11 = np.uint64(30), np.uint64(27), np.uint64(31), np.uint64(11)
#: 2⁻⁵³: 53 random bits as a double in [0, 1).
_UNIT = 1.0 / 9007199254740992.0
#: Streams of :func:`counter_uniform`: the random graph's edges, the messages' losses.
STREAM_GRAPH, STREAM_LOSS = 1, 2
#: Largest seed (integers up to 2⁵³ survive the float parameter row exactly).
MAX_SEED = 2**53


@part(inline=True)
def splitmix64(state):
    """splitmix64's output for the state ``state`` (uint64): Vigna's ``next()`` from it.

    ``z = state + 0x9E3779B97F4A7C15`` then the two xor-shift-multiply rounds of the
    finaliser; a bijection of the 64-bit integers (``splitmix64(0)`` = 0xE220A8397B1DCDAF).
    """
    z = np.uint64(state) + _GAMMA
    z = (z ^ (z >> _S30)) * _MIX1
    z = (z ^ (z >> _S27)) * _MIX2
    return z ^ (z >> _S31)


@part(inline=True)
def counter_uniform(seed, stream, k, i, j):
    """A uniform draw in [0, 1) determined by the integers (seed, stream, k, i, j) ≥ 0.

    Each integer is absorbed in turn (xor into the state, then :func:`splitmix64`), and
    the top 53 bits of the result are the draw: no state, so a draw does not depend on the
    order in which draws are made nor on how a run is cut into calls.
    """
    z = splitmix64(np.uint64(seed))
    z = splitmix64(z ^ np.uint64(stream))
    z = splitmix64(z ^ np.uint64(k))
    z = splitmix64(z ^ np.uint64(i))
    z = splitmix64(z ^ np.uint64(j))
    return np.float64(z >> _S11) * _UNIT


# ----------------------------------------------------------------------------------------
# Communication graphs.


@part
def _root(parent, v):
    while parent[v] != v:
        v = parent[v]
    return v


@part
def build_graph(code, n, seed, prob, adj, at):
    """Write the N × N adjacency (0.0/1.0, row-major, symmetric) into ``adj[at:at + N²]``.

    ``code`` indexes :data:`GRAPHS`: ring (i ± 1 mod N; N = 2: one edge), line (i ± 1),
    complete, random. The random graph is Erdős–Rényi: edge {i, j} (i < j) when
    :func:`counter_uniform` (seed, :data:`STREAM_GRAPH`, 0, i, j) < ``prob``; then, for
    v = 1 … N − 1 in turn, the edge {v − 1, v} is added where v is not yet connected to
    v − 1, so the graph is connected (and a draw that is already connected is left alone).
    """
    for c in range(n * n):
        adj[at + c] = 0.0
    for i in range(n):
        for j in range(n):
            if i == j:
                continue
            d = abs(i - j)
            if code == 0:
                edge = d == 1 or d == n - 1
            elif code == 1:
                edge = d == 1
            elif code == 2:
                edge = True
            else:
                lo, hi = min(i, j), max(i, j)
                edge = counter_uniform(seed, STREAM_GRAPH, 0, lo, hi) < prob
            if edge:
                adj[at + i * n + j] = 1.0
    if code == 3:
        parent = np.arange(n)
        for i in range(n):
            for j in range(i + 1, n):
                if adj[at + i * n + j] != 0.0:
                    parent[_root(parent, j)] = _root(parent, i)
        for v in range(1, n):
            a, b = _root(parent, v - 1), _root(parent, v)
            if a != b:
                adj[at + (v - 1) * n + v] = 1.0
                adj[at + v * n + v - 1] = 1.0
                parent[b] = a


def adjacency(graph: str, n: int, *, seed: int = 0, edge_probability: float = 0.5) -> np.ndarray:
    """The communication graph of N hunters as an (N, N) 0/1 matrix (what the law builds)."""
    graph = check_choice("graph", graph, GRAPHS)
    n = check_integer("n", n, 1)
    seed = check_integer("seed", seed, 0, MAX_SEED)
    prob = check_positive("edge_probability", edge_probability)
    out = np.zeros(n * n)
    build_graph(GRAPHS.index(graph), n, seed, prob, out, 0)
    return out.reshape(n, n)


def consensus_rate(adj: np.ndarray, k_phase: float = 1.0) -> float:
    """k_φ λ₂(D⁻¹L) [1/s]: the slowest decay rate of the phase error on the graph ``adj``.

    λ₂ is the second-smallest eigenvalue of the random-walk Laplacian I − D⁻¹A (real: it
    is similar to the symmetric D^(−1/2) L D^(−1/2)); 0 for a disconnected graph or N = 1.
    """
    adj = np.asarray(adj, dtype=float)
    n = adj.shape[0]
    if n < 2:
        return 0.0
    deg = adj.sum(axis=1)
    if np.any(deg == 0):
        return 0.0
    scale = 1.0 / np.sqrt(deg)
    sym = np.eye(n) - scale[:, None] * adj * scale[None, :]
    return float(check_nonnegative("k_phase", k_phase) * np.sort(np.linalg.eigvalsh(sym))[1])


# ----------------------------------------------------------------------------------------
# The packed row and the memory after it.

#: Packed parameters: k, k_phase, graph code, edge probability, seed, period [s], delay in
#: periods D, loss, max_age [s], extrapolation code (:data:`EXTRAPOLATIONS`).
K, K_PHASE, GRAPH, PROB, SEED, PERIOD, DELAY, LOSS, MAX_AGE, EXTRAPOLATE = range(10)
N_PARAMS = 10
#: Memory header (offsets from :data:`N_PARAMS`): last sampled step + 1 (0: none yet),
#: messages sent so far, time of the last sampled step point [s].
LAST_STEP, SENT, LAST_T = range(3)
N_HEADER = 3
#: Fields of a message: sender's x, y [m], vx, vy [m/s] over ground, sampling time [s];
#: a received one adds 1.0 (0.0: nothing received yet).
N_MESSAGE, N_RECEIVED = 5, 6


@part(inline=True)
def layout(n, depth):
    """Offsets in ``row`` of (adjacency, previous positions, send buffer, received table).

    Adjacency N² (row-major); previous step point's positions 2N (x, y per hunter); send
    buffer ``depth`` = D + 1 slots × N senders × :data:`N_MESSAGE`; received table
    N receivers × N senders × :data:`N_RECEIVED`.
    """
    adj = N_PARAMS + N_HEADER
    prev = adj + n * n
    send = prev + 2 * n
    recv = send + depth * n * N_MESSAGE
    return adj, prev, send, recv


def memory_slots(n: int, delay_periods: int) -> int:
    """Memory floats the law needs for N hunters and a delay of D periods."""
    return N_HEADER + n * n + 2 * n + (delay_periods + 1) * n * N_MESSAGE + n * n * N_RECEIVED


@part(inline=True)
def distributed_sample(step, t, others, row):
    """The law's memory update at the step point t = step·dt (a :class:`HuntingLaw` sample).

    On the first call the graph is built (:func:`build_graph`). A message is due at the
    first step point with t ≥ m·period, m the number sent so far: every hunter's position
    and velocity over ground (its displacement since the previous step point over the time
    between, or R(ψ)(u, v) at the first one) is stored in slot m mod (D + 1) of the send
    buffer, and message m − D (if m ≥ D) is delivered from there to every neighbour of each
    sender, except where :func:`counter_uniform` (seed, :data:`STREAM_LOSS`, m − D, i, j) <
    ``loss``. A second call at the same step changes nothing. With ``period`` shorter than
    the step, one message is sent per step point (and the delay is D steps).
    """
    n = others.shape[1]
    mem = N_PARAMS
    if row[mem + LAST_STEP] == step + 1.0:
        return
    depth = int(row[DELAY]) + 1
    adj, prev, send, recv = layout(n, depth)
    seed = np.int64(row[SEED])
    first = row[mem + LAST_STEP] == 0.0
    if first:
        build_graph(int(row[GRAPH]), n, seed, row[PROB], row, adj)
    period = row[PERIOD]
    sent = np.int64(row[mem + SENT])
    if t + 1e-9 * period >= sent * period:
        slot = send + (sent % depth) * n * N_MESSAGE
        dt_prev = t - row[mem + LAST_T]
        for j in range(n):
            x, y = others[0, j], others[1, j]
            if first or dt_prev <= 0.0:
                s, c = sincos(others[2, j])
                vx = others[3, j] * c - others[4, j] * s
                vy = others[3, j] * s + others[4, j] * c
            else:
                vx = (x - row[prev + 2 * j]) / dt_prev
                vy = (y - row[prev + 2 * j + 1]) / dt_prev
            q = slot + j * N_MESSAGE
            row[q], row[q + 1], row[q + 2], row[q + 3], row[q + 4] = x, y, vx, vy, t
        m = sent - int(row[DELAY])
        if m >= 0:
            src = send + (m % depth) * n * N_MESSAGE
            for i in range(n):
                for j in range(n):
                    if row[adj + i * n + j] == 0.0:
                        continue
                    if counter_uniform(seed, STREAM_LOSS, m, i, j) < row[LOSS]:
                        continue  # lost: i keeps what it last heard from j
                    q, r = src + j * N_MESSAGE, recv + (i * n + j) * N_RECEIVED
                    for f in range(N_MESSAGE):
                        row[r + f] = row[q + f]
                    row[r + N_MESSAGE] = 1.0
        row[mem + SENT] = sent + 1
    for j in range(n):
        row[prev + 2 * j] = others[0, j]
        row[prev + 2 * j + 1] = others[1, j]
    row[mem + LAST_T] = t
    row[mem + LAST_STEP] = step + 1.0


# ----------------------------------------------------------------------------------------
# The law.


@part(inline=True)
def neighbour_term(i, j, n, rx, ry, xj, yj, wjx, wjy, xt, yt):
    """(e_ij [rad], θ̇_j [rad/s]) for a neighbour believed at (xj, yj) moving at (wjx, wjy).

    ``(rx, ry)`` is hunter i's position relative to the target (xt, yt) [m], (wjx, wjy)
    [m/s] neighbour j's believed velocity relative to the target. e_ij is the
    counter-clockwise angle from i to j in [0, 2π) less 2π((j − i) mod N)/N.
    """
    sx, sy = xj - xt, yj - yt
    d = atan2(rx * sy - ry * sx, rx * sx + ry * sy)
    if d < 0.0:
        d += TWO_PI
    m = (j - i) % n
    return d - TWO_PI * m / n, (sx * wjy - sy * wjx) / (sx * sx + sy * sy)


@part(inline=True)
def ring_velocity(x, y, vx, vy, target, l_d, omega, k, k_phase, count, sum_e, sum_rate):
    """V_id and V̇_id of the law from the sums over the known neighbours.

    ``count`` = |K_i|, ``sum_e`` = Σ e_ij [rad], ``sum_rate`` = Σ θ̇_j [rad/s]; (vx, vy)
    [m/s] the hunter's velocity over ground (V̇_id is exact along the motion given it, the
    target's acceleration and the neighbours' believed velocities). At ρ = 0: NaN.
    """
    xt, yt, vtx, vty, atx, aty = target
    rx, ry = x - xt, y - yt
    rho = math.sqrt(rx * rx + ry * ry)
    c, s = rx / rho, ry / rho
    wx, wy = vx - vtx, vy - vty
    drho = wx * c + wy * s
    dtheta = (-wx * s + wy * c) / rho
    if count > 0:
        gain = k_phase / count
        big_omega = omega + gain * sum_e
        d_omega = gain * (sum_rate - count * dtheta)
    else:
        big_omega, d_omega = omega, 0.0
    f = -k * (rho - l_d)
    g = rho * big_omega
    vdx = vtx + f * c - g * s
    vdy = vty + f * s + g * c
    df = -k * drho
    dg = drho * big_omega + rho * d_omega
    # d/dt e_ρ = θ̇ e_θ and d/dt e_θ = −θ̇ e_ρ.
    adx = atx + df * c - f * dtheta * s - dg * s - g * dtheta * c
    ady = aty + df * s + f * dtheta * c + dg * c - g * dtheta * s
    return vdx, vdy, adx, ady


@part(inline=True)
def believed(xm, ym, vxm, vym, age, mode, target):
    """Where the receiver believes a neighbour is, from a message of age ``age`` [s].

    The message said (xm, ym) [m] and (vxm, vym) [m/s] over ground. ``mode`` indexes
    :data:`EXTRAPOLATIONS`: 0 ``"none"`` (where it was), 1 ``"sender"`` (moved on by its
    own velocity × age), 2 ``"target"`` (moved on with the invader's velocity now × age:
    where it would be had it kept its place around the invader). Returns (x, y) and the
    believed velocity relative to the invader (x, y rates minus the invader's), [m], [m/s].
    """
    vtx, vty, atx, aty = target[2], target[3], target[4], target[5]
    if mode == 1:
        return xm + vxm * age, ym + vym * age, vxm - vtx, vym - vty
    if mode == 2:
        return xm + vtx * age, ym + vty * age, atx * age, aty * age
    return xm, ym, -vtx, -vty


@part(inline=True)
def distributed_velocity(t, i, x, y, vx, vy, target, l_d, alpha_d, alpha_rate, others, row):
    """The distributed law as a :class:`~usvhunt.parts.HuntingLaw`: V_id and V̇_id.

    Reads the other hunters only from the memory in ``row`` (what :func:`distributed_sample`
    delivered), never from ``others`` (only its width N). A neighbour's message of age
    a = t − t_sample ≤ ``max_age`` counts, where :func:`believed` puts it
    (``extrapolate``). ``alpha_d`` is not used (no pre-assigned slot);
    ``alpha_rate`` is the ring's rotation rate ω [rad/s].
    """
    n = others.shape[1]
    adj, _, _, recv = layout(n, int(row[DELAY]) + 1)
    xt, yt = target[0], target[1]
    rx, ry = x - xt, y - yt
    max_age = row[MAX_AGE]
    mode = int(row[EXTRAPOLATE])
    count = 0
    sum_e = 0.0
    sum_rate = 0.0
    for j in range(n):
        q = recv + (i * n + j) * N_RECEIVED
        if j == i or row[adj + i * n + j] == 0.0 or row[q + N_MESSAGE] == 0.0:
            continue
        age = t - row[q + 4]
        if age > max_age:
            continue
        xj, yj, wjx, wjy = believed(row[q], row[q + 1], row[q + 2], row[q + 3], age, mode, target)
        e, rate = neighbour_term(i, j, n, rx, ry, xj, yj, wjx, wjy, xt, yt)
        count += 1
        sum_e += e
        sum_rate += rate
    return ring_velocity(
        x, y, vx, vy, target, l_d, alpha_rate, row[K], row[K_PHASE], count, sum_e, sum_rate
    )


@part(inline=True)
def informed_velocity(i, x, y, vx, vy, target, l_d, omega, pos, adj, k, k_phase):
    """The same law from perfect information: neighbours at their true positions.

    ``pos`` (4, N): every hunter's x, y [m] and vx, vy [m/s] over ground; ``adj`` (N, N)
    the graph. What :func:`distributed_velocity` computes when every message is fresh
    (loss 0, delay 0, age 0); the tests hold the two to that.
    """
    n = pos.shape[1]
    xt, yt, vtx, vty = target[0], target[1], target[2], target[3]
    rx, ry = x - xt, y - yt
    count = 0
    sum_e = 0.0
    sum_rate = 0.0
    for j in range(n):
        if j == i or adj[i, j] == 0.0:
            continue
        e, rate = neighbour_term(
            i, j, n, rx, ry, pos[0, j], pos[1, j], pos[2, j] - vtx, pos[3, j] - vty, xt, yt
        )
        count += 1
        sum_e += e
        sum_rate += rate
    return ring_velocity(x, y, vx, vy, target, l_d, omega, k, k_phase, count, sum_e, sum_rate)


# ----------------------------------------------------------------------------------------
# Parameters.


@dataclass(frozen=True, kw_only=True)
class DistributedLawParams:
    """The distributed law's gains and its communication limits.

    - ``k`` [1/s]: the paper's gain on the range error (ρ̇ = −k (ρ − l_d)); None takes the
      scenario's ``gains.k``.
    - ``k_phase`` [1/s]: the gain of the consensus term; None takes ``k`` (the paper's
      tangential gain, so the complete graph of many hunters spaces them at about the
      paper's rate). 0 switches spacing off.
    - ``graph``: ``"ring"``, ``"line"``, ``"complete"`` or ``"random"`` (Erdős–Rényi with
      ``edge_probability`` ∈ (0, 1], drawn from ``seed``, made connected:
      :func:`build_graph`).
    - ``seed``: integer in [0, 2⁵³] for the random graph and the losses.
    - ``period`` [s] > 0: messages are sampled every ``period`` (at the first step point at
      or after each multiple; make it a multiple of the scenario's dt).
    - ``delay`` [s] ≥ 0: rounded to D = ⌊delay/period + ½⌋ whole periods (at most 10⁴);
      a message sampled at t arrives at t + D·period.
    - ``loss`` ∈ [0, 1]: the probability that a message from j to i is lost (independent
      per message and receiver; 1: nothing is ever heard).
    - ``max_age`` [s]: a neighbour whose last message is older is ignored; at least
      (D + 1)·period, so that a neighbour heard every period always counts.
    - ``extrapolate``: how a message is moved on for its age a: ``"target"`` with the
      invader's velocity (the neighbour kept its place around the invader: in the
      invader's frame the message is only delayed), ``"sender"`` with the sender's own
      velocity (a prediction; needs k_φ·a < 1, ``docs/laws.md``), ``"none"`` (held where
      it was: biased by the invader's motion during a).
    """

    __pydantic_config__ = ConfigDict(extra="forbid")

    k: float | None = None
    k_phase: float | None = None
    graph: Graph = "ring"
    edge_probability: float = 0.5
    seed: int = 0
    period: float = 0.1
    delay: float = 0.0
    loss: float = 0.0
    max_age: float = 5.0
    extrapolate: Extrapolation = "target"

    def __post_init__(self) -> None:
        if self.k is not None:
            set_checked(self, "k", check_positive("k", self.k))
        if self.k_phase is not None:
            set_checked(self, "k_phase", check_nonnegative("k_phase", self.k_phase))
        set_checked(self, "graph", check_choice("graph", self.graph, GRAPHS))
        prob = check_positive("edge_probability", self.edge_probability)
        if prob > 1.0:
            raise ConfigError(
                f"edge_probability must be in (0, 1], got {self.edge_probability!r}",
                field="edge_probability",
            )
        set_checked(self, "edge_probability", prob)
        set_checked(self, "seed", check_integer("seed", self.seed, 0, MAX_SEED))
        set_checked(self, "period", check_positive("period", self.period))
        set_checked(self, "delay", check_nonnegative("delay", self.delay))
        loss = check_nonnegative("loss", self.loss)
        if loss > 1.0:
            raise ConfigError(f"loss must be in [0, 1], got {self.loss!r}", field="loss")
        set_checked(self, "loss", loss)
        if self.delay / self.period > 1e4:
            raise ConfigError(
                f"delay must be at most 1e4 periods ({1e4 * self.period:g} s), got {self.delay!r}",
                field="delay",
            )
        set_checked(self, "max_age", check_positive("max_age", self.max_age))
        shortest = (self.delay_periods + 1) * self.period
        if self.max_age < shortest:
            raise ConfigError(
                f"max_age must be >= (D + 1)·period = {shortest:g} s (D = {self.delay_periods} "
                f"periods of delay), got {self.max_age!r}",
                field="max_age",
            )
        check_choice("extrapolate", self.extrapolate, EXTRAPOLATIONS)

    @property
    def delay_periods(self) -> int:
        """D: the delay as a whole number of periods (half up)."""
        return math.floor(self.delay / self.period + 0.5)


def _pack_distributed(params: DistributedLawParams, gains) -> np.ndarray:
    k = gains.k if params.k is None else params.k
    row = np.zeros(N_PARAMS)
    row[K] = k
    row[K_PHASE] = k if params.k_phase is None else params.k_phase
    row[GRAPH] = GRAPHS.index(params.graph)
    row[PROB] = params.edge_probability
    row[SEED] = params.seed
    row[PERIOD] = params.period
    row[DELAY] = params.delay_periods
    row[LOSS] = params.loss
    row[MAX_AGE] = params.max_age
    row[EXTRAPOLATE] = EXTRAPOLATIONS.index(params.extrapolate)
    return row


def _memory(params: DistributedLawParams, n_hunters: int) -> int:
    return memory_slots(n_hunters, params.delay_periods)


#: The distributed law (communication graph, delay, loss). Its loops over the neighbours
#: and its memory do not vectorise across lanes: batches run on the per-scenario kernel.
#: It has no slots: the engine records and settles on the standoff law's slot-free errors
#: (distance to the ring, offset from the middle of the two neighbours, true positions).
DISTRIBUTED_LAW = register(
    HuntingLaw(
        "distributed", params=DistributedLawParams, velocity=distributed_velocity,
        pack=_pack_distributed, sample=distributed_sample, memory=_memory,
        errors=spacing_errors, min_params=N_PARAMS, builtin=True, lanes=False,
        description="eq. (17) with the slot replaced by phase consensus over a "
        "communication graph with delay and loss",
    )
)  # fmt: skip
