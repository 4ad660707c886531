"""The batched environments: to the bit against a numpy reference and against Gymnasium's own
SyncVectorEnv, autoreset modes, seeding, the lane kernel with clocks apart, the shared form.

The reference, :class:`NumpyCore`, is the single-scenario core as it was before the batched
one: :class:`usvhunt.simulation.BatchStepper` advanced one scenario at a time, observations
and rewards assembled in numpy from the definitions in the docstring of
:mod:`usvhunt.envs.core`. Kernel configurations compiled here: the per-scenario kernel with
``control="references"`` and ``"forces"`` (as tests/test_envs.py) and the serial lane kernel
with ``"references"``.
"""

from __future__ import annotations

import dataclasses
import math

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import data_equivalence
from gymnasium.utils.seeding import np_random
from gymnasium.vector import AutoresetMode, SyncVectorEnv

import usvhunt
from usvhunt import ConfigError, engine
from usvhunt.envs import (
    ENV_ID,
    BatchCore,
    EnvOptions,
    EpisodeError,
    HuntingCore,
    HuntingEnv,
    HuntingParallelEnv,
    HuntingSharedVectorEnv,
    HuntingVectorEnv,
)
from usvhunt.envs.core import MAX_RANGE, N_OBS, OBS_HIGH, OBS_LOW, ring_neighbours
from usvhunt.geometry import wrap
from usvhunt.simulation import BatchStepper, scenario_arrays


def short(t_final: float = 1.0, **changes) -> usvhunt.Scenario:
    return dataclasses.replace(usvhunt.get_scenario("paper-constant"), t_final=t_final, **changes)


NOISY = EnvOptions(substeps=5, position_noise=0.5, heading_noise=0.2)
# Forces this large make a hunter given a[0] = 1 run away within a step (DIVERGED): a real
# termination, at a step the test chooses.
RUNAWAY = EnvOptions(substeps=5, action="forces", tau1_max=1e6, position_noise=0.5)


class NumpyCore:
    """The single-scenario core before the batched one (numpy observations and rewards)."""

    def __init__(self, scenario, options):
        self.sc, self.opt = scenario, options
        self.config = dataclasses.replace(scenario.kernel_config(), control=options.action)
        self.prev, self.next = ring_neighbours(scenario.assigned_slots())
        self.tol = (scenario.settling.distance, scenario.settling.bearing, scenario.settling.hold)

    def reset(self, rng):
        sc, opt, n = self.sc, self.opt, self.sc.n_hunters
        arrays = scenario_arrays(sc, disturbance_rng=rng if opt.resample_disturbance else None)
        if opt.position_noise > 0:
            arrays.hunters[0, :, :2] += rng.uniform(-1.0, 1.0, (n, 2)) * opt.position_noise
        if opt.heading_noise > 0:
            arrays.hunters[0, :, 2] += rng.uniform(-1.0, 1.0, n) * opt.heading_noise
        self.stepper = BatchStepper(self.config, arrays, dt=sc.dt, tol=self.tol)
        self.last = self.stepper.advance(0)

    @property
    def failed(self):
        return int(self.stepper.status[0, 0]) != engine.OK

    @property
    def truncated(self):
        return self.stepper.step >= self.sc.n_steps and not self.failed

    def step(self, actions):
        opt = self.opt
        a = np.clip(np.asarray(actions, dtype=np.float64), -1.0, 1.0)
        inputs = self.stepper.work.inputs[0]
        if opt.action == "forces":
            inputs[:, 0], inputs[:, 1] = a[:, 0] * opt.tau1_max, a[:, 1] * opt.tau3_max
        else:
            inputs[:, 0] = a[:, 0] * opt.speed_max
            inputs[:, 1] = self.last.hunters[-1, 0, :, 2] + a[:, 1] * np.pi
        n = min(opt.substeps, self.sc.n_steps - self.stepper.step)
        self.last = self.stepper.advance(n)
        w, dt = opt.reward, n * self.sc.dt
        s = np.nan_to_num(self.last.signals[-1, 0], nan=0.0, posinf=0.0, neginf=0.0)
        e_l, e_a = np.clip(s[:, 0], -MAX_RANGE, MAX_RANGE), s[:, 1]
        effort = (s[:, 5] / opt.tau1_max) ** 2 + (s[:, 6] / opt.tau3_max) ** 2
        r = -dt * (w.distance * e_l**2 + w.bearing * e_a**2 + w.effort * np.minimum(effort, 1e6))
        return r - w.failure_penalty if self.failed else r

    def observations(self):
        h, p, s = self.last.hunters[-1, 0], self.last.invader[-1, 0], self.last.signals[-1, 0]
        n = h.shape[0]
        pos, psi = h[:, :2], h[:, 2]
        c, sn = np.cos(psi), np.sin(psi)
        vel = np.stack([h[:, 3] * c - h[:, 4] * sn, h[:, 3] * sn + h[:, 4] * c], axis=-1)

        def relative(other_pos, other_vel):
            d, w = other_pos - pos, other_vel - vel
            bearing = wrap(np.arctan2(d[:, 1], d[:, 0]) - psi)
            wu, wv = w[:, 0] * c + w[:, 1] * sn, -w[:, 0] * sn + w[:, 1] * c
            return np.stack([np.hypot(d[:, 0], d[:, 1]), bearing, wu, wv], axis=-1)

        obs = np.zeros((n, N_OBS))
        obs[:, 0:4] = relative(np.broadcast_to(p[:2], (n, 2)), np.broadcast_to(p[3:5], (n, 2)))
        if n > 1:
            obs[:, 4:8] = relative(pos[self.prev], vel[self.prev])
            obs[:, 8:12] = relative(pos[self.next], vel[self.next])
        obs[:, 12:15], obs[:, 15], obs[:, 16] = h[:, 3:6], s[:, 0], s[:, 1]
        return np.clip(np.nan_to_num(obs, nan=0.0), OBS_LOW, OBS_HIGH)


def same(a, b) -> bool:
    return np.array_equal(a, b, equal_nan=True) and np.asarray(a).dtype == np.asarray(b).dtype


@pytest.mark.parametrize("options", [NOISY, dataclasses.replace(NOISY, action="forces")])
def test_single_env_is_the_numpy_reference_to_the_bit(options):
    sc = short()
    core, ref = HuntingCore(sc, options), NumpyCore(sc, options)
    core.reset(np.random.default_rng(3))
    ref.reset(np.random.default_rng(3))
    assert same(core.observations(np.float64), ref.observations())
    assert same(core.observations(), ref.observations().astype(np.float32))
    rng = np.random.default_rng(0)
    steps = 0
    while not core.done_steps:
        a = rng.uniform(-1.3, 1.3, (3, 2))  # some outside [-1, 1]: clipped
        assert same(core.step(a), ref.step(a))
        assert same(core.observations(np.float64), ref.observations())
        assert core.failed == ref.failed and not core.failed
        steps += 1
    assert steps == 20 and ref.truncated
    assert np.ptp(core.hunters[:, 0]) > 0  # the hunters moved: not a trivial agreement


def drive(core: BatchCore, refs, actions, gens):
    """Step ``core`` and the references in lock step (NEXT_STEP or SAME_STEP); compare."""
    b = core.batch
    restart = np.zeros(b, dtype=bool)
    for k, a in enumerate(actions):
        obs, rew, term, trunc = core.step(a)
        for i, ref in enumerate(refs):
            if restart[i]:  # NEXT_STEP: the step after the end restarts
                ref.reset(gens[i])
                r, te, tr = np.zeros(3), False, False
            else:
                r = ref.step(a[i])
                te, tr = ref.failed, ref.truncated
            assert same(rew[i], r), (k, i)
            assert (term[i], trunc[i]) == (te, tr), (k, i)
            if core.autoreset == AutoresetMode.SAME_STEP and (te or tr):
                assert same(core.final_obs[i], ref.observations().astype(np.float32))
                ref.reset(gens[i])
            assert same(core.obs64[i], ref.observations()), (k, i)
            assert same(obs[i], ref.observations().astype(np.float32)), (k, i)
            restart[i] = (te or tr) and core.autoreset == AutoresetMode.NEXT_STEP


@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP])
def test_batch_of_four_is_four_single_envs_through_failures_and_autoresets(mode):
    # Sub-environment i seeded 20 + i starts as a single env seeded 20 + i. Runaway forces
    # terminate env 2 at steps 3 and 17 and env 1 at step 9: their clocks then differ from
    # the others' (several kernel calls per step), and truncations come at different steps.
    sc, b = short(), 4
    core = BatchCore(sc, RUNAWAY, batch=b, autoreset=mode)
    refs = [NumpyCore(sc, RUNAWAY) for _ in range(b)]
    gens = [np_random(20 + i)[0] for i in range(b)]
    core.reset([20 + i for i in range(b)])
    for i, ref in enumerate(refs):
        ref.reset(gens[i])
        assert same(core.obs64[i], ref.observations())
    rng = np.random.default_rng(1)
    actions = rng.uniform(-1e-4, 1e-4, (45, b, 3, 2))
    actions[[3, 17], 2, 0, 0] = 1.0
    actions[9, 1, 0, 0] = 1.0
    drive(core, refs, actions, gens)
    # The clocks did come apart, and the runaways were real terminations.
    assert len(set(core.clock.tolist())) > 1


def test_make_vec_is_gymnasiums_sync_vector_env_to_the_bit():
    # Gymnasium's own vectoriser over single envs is the reference for both autoreset modes:
    # observations, rewards, flags and infos (keys, masks, final_obs/final_info) equal exactly.
    sc = short(t_final=0.5)
    for mode in (AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP):
        vec = gymnasium.make_vec(ENV_ID, num_envs=3, vectorization_mode="vector_entry_point",
                                 scenario=sc, options=NOISY, autoreset_mode=mode)  # fmt: skip
        assert isinstance(vec, HuntingVectorEnv) and vec.metadata["autoreset_mode"] == mode
        ref = SyncVectorEnv([lambda: HuntingEnv(sc, NOISY) for _ in range(3)], autoreset_mode=mode)
        assert vec.single_observation_space == ref.single_observation_space
        assert vec.action_space == ref.action_space
        got, want = vec.reset(seed=5), ref.reset(seed=5)
        assert data_equivalence(got, want, exact=True)
        vec.action_space.seed(1)
        ended = 0
        for k in range(25):  # episodes of 10 steps: two autoresets of every sub-env
            action = vec.action_space.sample()
            got, want = vec.step(action), ref.step(action)
            for name, x, y in zip(("obs", "rew", "term", "trunc", "info"), got, want, strict=True):
                assert data_equivalence(x, y, exact=True), (mode, k, name)
            assert got[0] in vec.observation_space
            ended += int(got[3].sum())
        assert ended == 6


def test_next_step_autoreset_semantics():
    env = HuntingVectorEnv(2, short(t_final=0.5), NOISY)
    first, _ = env.reset(seed=[7, 8])
    zeros = np.zeros((2, 6), np.float32)
    for _ in range(9):
        *_, trunc, _ = env.step(zeros)
        assert not trunc.any()
    obs, rew, term, trunc, infos = env.step(zeros)
    assert trunc.all() and not term.any() and infos["time"] == pytest.approx([0.5, 0.5])
    # The step after: actions ignored, the next start, reward 0, neither flag, time 0.
    obs, rew, term, trunc, infos = env.step(np.ones((2, 6), np.float32))
    assert not (term.any() or trunc.any()) and np.all(rew == 0.0) and np.all(infos["time"] == 0)
    assert "rewards" not in infos
    single = HuntingEnv(short(t_final=0.5), NOISY)
    single.reset(seed=7)
    second_start, _ = single.reset()  # the second start of the same generator
    assert same(obs[0], second_start) and not same(obs[0], first[0])


def test_disabled_mode_resets_by_mask_and_clocks_apart_stay_exact():
    # Sub-env 1 is reset at step 4 (the others run on): from then on each step is two kernel
    # calls, and every sub-env still equals its single reference.
    sc, b = short(), 3
    core = BatchCore(sc, NOISY, batch=b, autoreset=AutoresetMode.DISABLED)
    refs = [NumpyCore(sc, NOISY) for _ in range(b)]
    gens = [np_random(30 + i)[0] for i in range(b)]
    core.reset([30 + i for i in range(b)])
    for ref, gen in zip(refs, gens, strict=True):
        ref.reset(gen)
    rng = np.random.default_rng(2)
    for k in range(20):
        if k == 4:
            core.reset(mask=np.array([False, True, False]))
            refs[1].reset(gens[1])
        a = rng.uniform(-1, 1, (b, 3, 2))
        _, rew, _, _ = core.step(a)
        for i, ref in enumerate(refs):
            assert same(rew[i], ref.step(a[i])) and same(core.obs64[i], ref.observations())
    assert core.clock.tolist() == [100, 80, 100] and core.done.tolist() == [True, False, True]
    with pytest.raises(EpisodeError, match=r"env 0 was truncated at t = 1 s \(2 envs ended\)"):
        core.step(np.zeros((b, 3, 2)))


def test_lane_kernel_with_clocks_apart_matches_the_per_scenario_kernel():
    # 128 sub-envs (one lane block) with masked resets at three different steps: the lane
    # kernel integrates held rows' law and sensing samples too, which must not leak. On one
    # thread: the parallel lane kernel runs the same blocks (test_lanes.py checks it to the
    # bit) and costs twice the compile time.
    sc, b = short(), 128
    cores = [BatchCore(sc, NOISY, batch=b, autoreset=AutoresetMode.DISABLED, lanes=lanes,
                       threads=1)
             for lanes in (True, False)]  # fmt: skip
    assert [c.lanes for c in cores] == [True, False]
    rng = np.random.default_rng(4)
    for core in cores:
        core.reset(list(range(b)))
    for k in range(20):
        a = rng.uniform(-1, 1, (b, 3, 2))
        if k in (3, 7, 12):
            mask = np.zeros(b, dtype=bool)
            mask[k::5] = True
            for core in cores:
                core.reset(mask=mask)
        outs = [tuple(np.copy(x) for x in core.step(a)) for core in cores]
        for x, y in zip(*outs, strict=True):
            assert same(x, y), k
    lane, scen = cores
    for x, y in zip(lane.arrays, scen.arrays, strict=True):
        assert same(x, y)
    assert same(lane.stats, scen.stats) and same(lane.status, scen.status)
    assert len(set(lane.clock.tolist())) == 4


def test_restarts_restore_every_state_row_and_nothing_else_changes():
    sc = short(t_final=0.3)
    core = BatchCore(sc, NOISY, batch=2)
    core.reset([1, 2])
    start, stats, status = core.arrays.copy(), core.stats.copy(), core.status.copy()
    for _ in range(6):  # 6 steps: ended at the 6th, restarted at the 7th (NEXT_STEP)
        core.step(np.full((2, 3, 2), 0.5))
    moved, moved_stats = core.arrays.copy(), core.stats.copy()
    core.step(np.zeros((2, 3, 2)))
    assert core.fresh.all() and np.all(core.clock == 0)
    for name in start._fields:
        now, then, before = getattr(core.arrays, name), getattr(start, name), getattr(moved, name)
        if name == "hunters":  # the next starts: new noise, same scenario
            assert not same(now, then) and not same(now, before)
            assert np.abs(now[..., :3] - then[..., :3]).max() < 2 * 0.5 + 1e-12
        else:
            assert same(now, then), name
    # The bookkeeping (stats, status) of a fresh start, as a second reset() makes it.
    other = BatchCore(sc, NOISY, batch=2)
    other.reset([1, 2])
    assert same(other.stats, stats) and same(other.status, status)
    other.reset()
    assert same(other.arrays.hunters, core.arrays.hunters)
    assert same(core.stats, other.stats) and same(core.status, other.status)
    assert not same(core.stats, moved_stats)
    # ... which is a fresh stepper's that has observed the same start: reset() and the
    # autoreset share the restart, so only an outside reference tells a wrong one.
    fresh = BatchStepper(core.config, core.arrays.copy(), dt=sc.dt, tol=core.tol)
    fresh.advance(0)
    assert same(core.stats, fresh.stats) and same(core.status, fresh.status)
    # and the restarted episode measures its own minimum separation (not the first's, not 0)
    core.step(np.zeros((2, 3, 2)))
    other.step(np.zeros((2, 3, 2)))
    assert same(core.stats, other.stats)
    h = core.arrays.hunters
    apart = [np.hypot(*(h[:, i, :2] - h[:, j, :2]).T) for i, j in ((0, 1), (0, 2), (1, 2))]
    assert np.all(core.stats[:, 0] > 0) and np.all(core.stats[:, 0] <= np.min(apart, axis=0))


def test_seeding_per_sub_environment():
    sc = short(t_final=0.2)
    # A SeedSequence spawns one child per sub-env; each child reproduces its sub-env alone.
    root = np.random.SeedSequence(11)
    batch = HuntingVectorEnv(3, sc, NOISY)
    obs, _ = batch.reset(seed=root)
    for i, child in enumerate(np.random.SeedSequence(11).spawn(3)):
        one = HuntingCore(sc, NOISY)
        one.reset(child)
        assert same(obs[i], one.observations().ravel())
    # The bank of starts drawn ahead changes no start: 1 or 3 at a time, over 7 episodes.
    starts = []
    for bank in (1, 3):
        core = BatchCore(sc, NOISY, batch=2, start_bank=bank)
        core.reset([5, 6])
        seen = [core.arrays.hunters.copy()]
        for _ in range(7 * 5):  # 4 steps an episode, then the restart
            core.step(np.zeros((2, 3, 2)))
            if core.fresh.any():
                seen.append(core.arrays.hunters.copy())
        starts.append(np.array(seen))
    assert starts[0].shape == (8, 2, 3, 8) and same(starts[0], starts[1])
    assert len({s.tobytes() for s in starts[0][:, 0]}) == 8  # every start differs
    # Same seed, same starts; the int seed s gives sub-env i the seed s + i.
    a, _ = HuntingVectorEnv(2, sc, NOISY).reset(seed=3)
    b, _ = HuntingVectorEnv(2, sc, NOISY).reset(seed=[3, 4])
    assert same(a, b) and not same(a[0], a[1])


def test_shared_form_is_the_centralised_one_row_per_hunter():
    sc = short(t_final=0.3)
    central = HuntingVectorEnv(2, sc, NOISY, autoreset_mode="SameStep")
    shared = HuntingSharedVectorEnv(2, sc, NOISY, autoreset_mode=AutoresetMode.SAME_STEP)
    assert shared.num_envs == 6 and shared.single_observation_space.shape == (17,)
    o1, _ = central.reset(seed=9)
    o2, _ = shared.reset(seed=9)
    assert same(o1.reshape(6, 17), o2)
    rng = np.random.default_rng(0)
    for _ in range(12):  # 6 steps an episode, restarted in the step that ends it
        a = rng.uniform(-1, 1, (2, 6)).astype(np.float32)
        c = central.step(a)
        s = shared.step(a.reshape(6, 2))
        assert same(c[0].reshape(6, 17), s[0]) and s[0] in shared.observation_space
        assert same(c[1], s[1].reshape(2, 3).sum(axis=1))
        assert same(np.repeat(c[2], 3), s[2]) and same(np.repeat(c[3], 3), s[3])
    assert "final_obs" in s[4] and s[4]["_final_obs"].tolist() == [True] * 6


def test_gymnasium_episode_statistics_wrapper_reads_the_autoreset_mode():
    env = gymnasium.wrappers.vector.RecordEpisodeStatistics(HuntingVectorEnv(2, short(0.3)))
    env.reset(seed=0)
    lengths = []
    for _ in range(10):  # ends at steps 3 and 7, restarts at 4 and 8 (not counted)
        *_, infos = env.step(np.zeros((2, 6), np.float32))
        if "episode" in infos:
            lengths += infos["episode"]["l"][infos["_episode"]].tolist()
    assert lengths == [3, 3, 3, 3]


@pytest.mark.parametrize(
    ("make", "match"),
    [
        (lambda: HuntingVectorEnv(0, short()), "num_envs"),
        (lambda: HuntingVectorEnv(2, short(), autoreset_mode="later"), "autoreset_mode"),
        (lambda: HuntingVectorEnv(2, short(), render_mode="rgb_array"), "render_mode"),
        (lambda: BatchCore(short(), batch=2, autoreset="NextStep"), "autoreset"),
        (lambda: BatchCore(short(), batch=2, start_bank=0), "start_bank"),
        (lambda: HuntingVectorEnv(2, short()).step(np.zeros((2, 6))), r"reset\(\) before"),
    ],
)
def test_bad_input_names_the_field(make, match):
    with pytest.raises((ConfigError, EpisodeError), match=match):
        make()


def test_bad_steps_and_resets():
    env = HuntingVectorEnv(2, short())
    env.reset(seed=0)
    with pytest.raises(ConfigError, match=r"actions must have shape \(2, 6\)"):
        env.step(np.zeros(6))
    bad = np.zeros((2, 6))
    bad[1, 3] = math.nan
    with pytest.raises(ConfigError, match=r"finite.*env 1, hunter 1"):
        env.step(bad)
    with pytest.raises(ConfigError, match="reset_mask"):
        env.reset(options={"reset_mask": np.zeros(2, dtype=bool)})
    with pytest.raises(ConfigError, match="3 seeds for 2 sub-environments"):
        env.reset(seed=[1, 2, 3])


def test_sb3_adapter():
    pytest.importorskip("stable_baselines3")
    from stable_baselines3.common.vec_env import VecEnv

    from usvhunt.envs.sb3 import SB3VecEnv

    with pytest.raises(ConfigError, match="SameStep"):
        SB3VecEnv(HuntingSharedVectorEnv(2, short(t_final=0.3), NOISY))
    shared = HuntingSharedVectorEnv(2, short(t_final=0.3), NOISY, autoreset_mode="SameStep")
    venv = SB3VecEnv(shared)
    assert isinstance(venv, VecEnv) and venv.num_envs == 6
    venv.seed(4)
    obs = venv.reset()
    assert obs.shape == (6, 17)
    for _ in range(3):
        obs, _, done, infos = venv.step(np.zeros((6, 2), np.float32))
    assert done.all() and all(i["TimeLimit.truncated"] for i in infos)
    assert all(i["terminal_observation"].shape == (17,) for i in infos)
    assert not np.array_equal(infos[0]["terminal_observation"], obs[0])  # obs: the new start


@pytest.mark.parametrize("form", [HuntingVectorEnv, HuntingSharedVectorEnv])
@pytest.mark.parametrize(
    ("seed", "match"),
    [
        (1.5, r"^seed must be None, an int >= 0 or a list of 4 of them .* got float 1\.5"),
        (True, r"^seed must be None, an int >= 0 or a list of 4 of them .* got bool True"),
        ("x", r"^seed must be None, an int >= 0 or a list of 4 .* got str 'x'"),
        (-1, r"^seed must be an int >= 0, got -1"),
        ([1, 2, -1, 4], r"^seed must be an int >= 0, got -1"),
        ([1, 2, 2.5, 4], r"^seed\[2\] must be None or an int >= 0, got float 2\.5"),
        ([1, 2, True, 4], r"^seed\[2\] must be None or an int >= 0, got bool True"),
    ],
)
def test_a_seed_of_the_wrong_type_is_refused_naming_seed(form, seed, match):
    env = form(4, short())
    with pytest.raises(ConfigError, match=match) as caught:
        env.reset(seed=seed)
    assert caught.value.field == "seed"
    obs, _ = env.reset(seed=[0, None, np.int64(2), 3])  # what Gymnasium allows still works
    assert np.isfinite(obs).all()


@pytest.mark.parametrize(
    ("value", "kind"),
    [(1j, "complex"), ("0.5", "str"), (True, "bool"), (None, "object")],
)
def test_actions_that_are_not_real_numbers_are_refused_in_every_form(value, kind):
    central, shared = HuntingVectorEnv(2, short()), HuntingSharedVectorEnv(2, short())
    single, parallel = HuntingEnv(short()), HuntingParallelEnv(short())
    for env in (central, shared, single):
        env.reset(seed=0)
    parallel.reset(seed=0)
    cases = [
        (central.step, np.full((2, 6), value, dtype=object).tolist(), "actions"),
        (shared.step, np.full((6, 2), value, dtype=object).tolist(), "actions"),
        (single.step, [value] * 6, "action"),
        (parallel.step, {"hunter_0": [value, value]}, r"actions\['hunter_0'\]"),
    ]
    for step, action, name in cases:
        with pytest.raises(ConfigError, match=rf"^{name} must be real numbers .* got {kind}"):
            step(action)
    # real numbers of any numeric dtype still step
    assert central.step(np.zeros((2, 6), dtype=np.int64))[0].shape == (2, 3 * N_OBS)


def test_shared_form_sets_final_info_under_same_step():
    sc = short(t_final=0.3)
    central = HuntingVectorEnv(2, sc, NOISY, autoreset_mode="SameStep")
    shared = HuntingSharedVectorEnv(2, sc, NOISY, autoreset_mode="SameStep")
    central.reset(seed=9)
    shared.reset(seed=9)
    ended = 0
    for _ in range(12):  # 6 steps an episode: ends at steps 6 and 12
        a = np.zeros((2, 6), np.float32)
        *_, ci = central.step(a)
        *_, si = shared.step(a.reshape(6, 2))
        assert ("final_info" in si) == ("final_info" in ci) == ("final_obs" in si)
        if "final_info" in si:
            ended += 1
            final = si["final_info"]
            assert si["_final_info"].tolist() == [True] * 6
            assert same(final["time"], np.repeat(ci["final_info"]["time"], 3))
            assert final["time"].tolist() == [pytest.approx(0.3)] * 6  # the ended episode's
            assert si["time"].tolist() == [0.0] * 6  # the new episode's
            assert final["failure"].tolist() == [None] * 6 and final["_failure"].all()
    assert ended == 2


def test_an_oversized_vector_env_is_refused_before_it_is_built():
    from usvhunt.simulation import available_memory

    with pytest.raises(ConfigError, match=r"^num_envs: 1000000000 sub-environments .* GiB") as e:
        gymnasium.make_vec(
            "usvhunt/Hunting-v0", num_envs=10**9, vectorization_mode="vector_entry_point"
        )
    assert "KiB each" in str(e.value) and "of memory available" in str(e.value)
    with pytest.raises(ConfigError, match=r"^batch: 1000000000 sub-environments"):
        HuntingSharedVectorEnv(10**9, short())
    with pytest.raises(ConfigError, match=r"^batch: 1000000000 sub-environments"):
        BatchCore(short(), batch=10**9)
    # the estimate covers what a built batch holds in its arrays and buffers
    from usvhunt.envs.core import batch_bytes

    core = BatchCore(short(), batch=64)
    held = sum(a.nbytes for a in core.arrays) + sum(a.nbytes for a in core._rec_step)
    held += core.obs64.nbytes + core.obs.nbytes + core.final_obs.nbytes
    estimate = 64 * batch_bytes(scenario_arrays(short()), 3)
    assert held < estimate < 3 * held
    assert 64 * batch_bytes(scenario_arrays(short()), 3) < 0.5 * available_memory()
