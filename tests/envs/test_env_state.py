"""The envs' state_arrays / load_state: an env restored mid-episode plays on as the saved one does (the
framework learners' resume, docs/training.md)."""

import numpy as np
import pytest

from keepaway_bench.envs.gym_env import KeepawayEnv
from keepaway_bench.envs.vector_env import KeepawayVectorEnv


def _play(env, actions):
    """Observations, rewards and end flags of the steps with ``actions`` (the gym env resets on an end)."""
    out = []
    for a in actions:
        obs, r, term, trunc, info = env.step(a)
        out.append((np.asarray(obs).copy(), np.asarray(r).copy(), np.asarray(term).copy(), info["cycle"]))
        if isinstance(env, KeepawayEnv) and (term or trunc):
            obs, info = env.reset()
            out.append((obs.copy(), info["cycle"]))
    return out


def _same(a, b):
    assert len(a) == len(b)
    for x, y in zip(a, b):
        assert all(np.array_equal(u, v) for u, v in zip(x, y))


@pytest.mark.parametrize("perception, physics", [("full", "rcss"), ("unrestricted", "rcss"), ("full", "pymunk"),
                                                 ("unrestricted", "pymunk")])
def test_a_restored_gym_env_plays_on_as_the_saved_one(perception, physics):
    """Under pymunk too, where the saved state holds no pymunk space (sim/pymunk_physics.py)."""
    rng = np.random.default_rng(0)
    env = KeepawayEnv(perception=perception, physics=physics)
    env.reset(seed=5)
    _play(env, rng.integers(0, 3, 37))
    assert env.unwrapped.game.world.fi[0, 0] > env.unwrapped.game.world.fi[0, 1] + 3  # mid-episode
    saved = {k: v.copy() for k, v in env.state_arrays().items()}
    later = rng.integers(0, 3, 200)
    fresh = KeepawayEnv(perception=perception, physics=physics)
    fresh.load_state(saved)
    _same(_play(env, later), _play(fresh, later))


@pytest.mark.parametrize("physics", ["rcss", "pymunk"])
def test_a_restored_vector_env_plays_on_as_the_saved_one(physics):
    rng = np.random.default_rng(1)
    env = KeepawayVectorEnv(4, parallel=False, physics=physics)
    env.reset(seed=2)
    _play(env, rng.integers(0, 3, (23, 4)))
    saved = {k: v.copy() for k, v in env.state_arrays().items()}
    later = rng.integers(0, 3, (150, 4))
    fresh = KeepawayVectorEnv(4, parallel=False, physics=physics)
    fresh.load_state(saved)
    _same(_play(env, later), _play(fresh, later))


def test_load_state_refuses_another_size_and_changes_nothing():
    env = KeepawayVectorEnv(4, parallel=False)
    env.reset(seed=2)
    saved = env.state_arrays()
    other = KeepawayVectorEnv(2, parallel=False)
    other.reset(seed=3)
    before = {k: v.copy() for k, v in other.state_arrays().items()}
    with pytest.raises(ValueError, match=r"env_keeper: shape \(4,\) int64, expected \(2,\) int64"):
        other.load_state(saved)
    assert all(np.array_equal(v, before[k]) for k, v in other.state_arrays().items())
    learner = KeepawayEnv(mode="learner")
    learner.reset(seed=0)
    with pytest.raises(RuntimeError, match="only a mode='shared' env can be saved"):
        learner.state_arrays()


def test_a_restored_parallel_env_plays_on_as_the_saved_one():
    from keepaway_bench.envs.pettingzoo_env import KeepawayParallelEnv

    def play(env, infos, steps, rng):
        out = []
        for _ in range(steps):
            acts = {a: int(rng.integers(3)) for a in env.possible_agents if infos[a]["deciding"]}
            obs, rewards, ended, _, infos = env.step(acts)
            out.append((np.stack(list(obs.values())), np.array(list(rewards.values())), env.state()))
            if all(ended.values()):
                _, infos = env.reset()
        return out, infos

    env = KeepawayParallelEnv(perception="unrestricted", field=1)
    _, infos = env.reset(seed=3)
    _, infos = play(env, infos, 41, np.random.default_rng(0))
    saved = env.state_arrays()
    fresh = KeepawayParallelEnv(perception="unrestricted", field=1)
    fresh.load_state(saved)
    fresh_infos = fresh._infos()
    assert all(np.array_equal(fresh_infos[a][key], infos[a][key]) for a in infos for key in infos[a])
    a, _ = play(env, infos, 120, np.random.default_rng(1))
    b, _ = play(fresh, fresh_infos, 120, np.random.default_rng(1))
    _same(a, b)


def test_the_gymnasium_envs_refuse_reset_options_they_cannot_honour():
    """(The PettingZoo envs take and ignore them: PettingZoo's own api_test resets with arbitrary options.)"""
    for env in (KeepawayEnv(), KeepawayVectorEnv(2, parallel=False)):
        with pytest.raises(ValueError, match=r"options: \{'reset_mask': 1\} is not supported; allowed: None"):
            env.reset(seed=0, options={"reset_mask": 1})
        env.reset(seed=0, options={})  # an empty dict, as some wrappers pass, is taken
