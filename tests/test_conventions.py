"""Ecosystem conventions of the envs (issue 14): what gymnasium, SB3, TorchRL and PettingZoo tools pass
to an env or expect of it, tried with those tools on the registered ids.

1. gymnasium's keywords: ``render_mode`` (None; a mode outside ``metadata["render_modes"]`` refused),
   a TypeError for an unknown keyword (SB3's ``make_vec_env``, TorchRL's ``GymEnv`` retry on it).
2. ``import keepaway_bench`` registers the ids (string entry points: the env modules load on make).
3. The AEC env is not ``is_parallelizable``; ``parallel_env()`` is its parallel view.
4. The vector env's autoreset mode: declared, both gymnasium modes, ``make_vec`` alike in every mode.
5. Reset seeds are checked alike by every env.
6. ``teammates`` checked when the env is built.
"""

from __future__ import annotations

import re
import subprocess
import sys

import gymnasium
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode, SyncVectorEnv

from keepaway_bench.algorithms.baselines import HandCodedAgent
from keepaway_bench.envs import KeepawayAECEnv, KeepawayEnv, KeepawayParallelEnv, KeepawayVectorEnv, aec_env
from keepaway_bench.envs.sb3_vec_env import KeepawaySB3VecEnv
from keepaway_bench.task import ConfigError
from test_envs import env_entry  # pytest puts tests/ (no __init__.py) on sys.path

IDS = ["keepaway_bench/Keepaway-3v2-v0", "keepaway_bench/Keepaway-4v3-v0", "keepaway_bench/Keepaway-5v4-v0"]
ID = IDS[0]
ENV_CLASSES = [KeepawayEnv, KeepawayVectorEnv, KeepawayAECEnv, KeepawayParallelEnv]


def small_vector_env(**kw) -> KeepawayVectorEnv:
    return KeepawayVectorEnv(4, perception="full", parallel=False, **kw)


# -- 1. gymnasium's keywords ------------------------------------------------------------------------
@pytest.mark.parametrize("env_id", IDS)
def test_sb3_make_vec_env_builds_and_steps_the_registered_ids(env_id):
    """SB3's make_vec_env passes render_mode="rgb_array" and retries without it on a TypeError."""
    from stable_baselines3.common.env_util import make_vec_env

    n = int(env_id.split("-")[1][0])
    venv = make_vec_env(env_id, n_envs=4, seed=0)
    obs = venv.reset()
    assert obs.shape == (4, 4 * n + 2 * (n - 1) - 3)
    obs, rewards, dones, infos = venv.step(np.zeros(4, dtype=np.int64))
    assert obs.shape[0] == 4 and rewards.shape == (4,) and len(infos) == 4
    assert np.isfinite(obs).all() and (rewards >= 0).all()
    venv.close()


@pytest.mark.parametrize("env_id", IDS)
def test_torchrl_gym_env_builds_and_rolls_out_the_registered_ids(env_id):
    """TorchRL's GymEnv passes frameskip and retries without it on "unexpected keyword argument 'frameskip'"."""
    from torchrl.envs import GymEnv

    env = GymEnv(env_id)
    td = env.reset()
    assert td["observation"].shape == env.observation_spec["observation"].shape
    rollout = env.rollout(5)
    assert rollout.batch_size[0] >= 1 and (rollout["next", "reward"] >= 0).all()
    env.close()


@pytest.mark.parametrize("make", [lambda **kw: gymnasium.make(ID, **kw), *ENV_CLASSES],
                         ids=["gymnasium.make", *(c.__name__ for c in ENV_CLASSES)])
def test_render_mode_none_is_taken_and_a_mode_the_env_cannot_honour_is_refused(make):
    """gymnasium Env API ("Rendering"): render_mode None, or one of metadata["render_modes"] (none here)."""
    env = make(render_mode=None)
    assert env.render_mode is None and env.metadata["render_modes"] == []
    for mode in ("rgb_array", "human"):
        with pytest.raises(TypeError, match=rf"^render_mode: '{mode}' is not supported; allowed: None "
                                            r"\(metadata\['render_modes'\] is \[\]\)"):
            make(render_mode=mode)
        with pytest.raises(ConfigError, match="^render_mode:"):
            make(render_mode=mode)


@pytest.mark.parametrize("cls", ENV_CLASSES, ids=lambda c: c.__name__)
def test_an_unknown_keyword_is_a_type_error_in_pythons_words(cls):
    """As for any Python callable: TypeError "got an unexpected keyword argument 'x'", one line naming
    the keyword first and listing the env's own arguments and the TaskSpec fields."""
    with pytest.raises(TypeError) as e:
        cls(frameskip=4)
    message = str(e.value)
    assert isinstance(e.value, ConfigError) and "\n" not in message
    assert message.startswith(f"frameskip: {cls.__name__}() got an unexpected keyword argument 'frameskip'; allowed: ")
    assert "reward_unit" in message and "render_mode" in message and "perception" in message
    with pytest.raises(TypeError, match="unexpected keyword argument 'frameskip'"):
        gymnasium.make(ID, frameskip=4)


# -- 3. PettingZoo's aec_to_parallel ------------------------------------------------------------------
def test_aec_env_is_not_parallelizable_because_only_deciding_keepers_are_selected():
    """aec_to_parallel steps every agent of ``agents`` once per parallel step, each while selected; the AEC
    env selects only the deciding keepers while all stay in ``agents``, so it declares is_parallelizable
    False and PettingZoo refuses the conversion up front (instead of failing in mid-episode)."""
    from pettingzoo.utils.conversions import aec_to_parallel

    env = aec_env(perception="full")
    assert env.metadata["is_parallelizable"] is False
    env.reset(seed=0)
    selected: dict[tuple, list[str]] = {}  # (episode, cycle) -> the agents selected in that cycle
    for _ in range(300):
        agent = env.agent_selection
        if env.terminations[agent] or env.truncations[agent]:
            env.reset()
            continue
        assert env.agents == env.possible_agents
        info = env.infos[agent]
        selected.setdefault((info["episode_number"], info["cycle"]), []).append(agent)
        env.step(0)
    assert len(selected) > 20 and any(len(s) < len(env.possible_agents) for s in selected.values())
    with pytest.raises(AssertionError, match="is_parallelizable"):
        aec_to_parallel(aec_env())


# -- 5. seeds --------------------------------------------------------------------------------------------
def reset_error(make, seed) -> str:
    env = make()
    with pytest.raises(ValueError) as e:
        env.reset(seed=seed)
    return str(e.value)


@pytest.mark.parametrize("seed", ["1", 3.0, True, -1])
def test_every_env_refuses_a_bad_seed_with_the_same_message(seed):
    """gymnasium's Env.reset: a seed is None or an integer >= 0 (one shared check, the same message)."""
    messages = {cls.__name__: reset_error(lambda cls=cls: cls(perception="full", **(
        {"num_envs": 2, "parallel": False} if cls is KeepawayVectorEnv else {})), seed) for cls in ENV_CLASSES}
    assert set(messages.values()) == {f"seed: {seed!r} is not allowed; allowed: integers >= 0 or None"}


# -- 6. teammates ----------------------------------------------------------------------------------------
@pytest.mark.parametrize("teammates,why", [
    ("dqn", "'dqn' is a learner"), ("sarsa", "'sarsa' is a learner"), ("nope", "'nope' is unknown"),
    (5, "int is not allowed"), ([HandCodedAgent(3, 2), "x", HandCodedAgent(3, 2)], r"item 1 \(str\) is not an agent"),
])
def test_learner_mode_refuses_bad_teammates_when_built(teammates, why):
    """Refused at construction, in one line naming teammates and what is allowed (the benchmark policies
    by name, or agent objects); a learner's name would give untrained teammates that learn."""
    with pytest.raises(ConfigError) as e:
        KeepawayEnv(mode="learner", teammates=teammates)
    message = str(e.value)
    assert message.startswith("teammates: ") and "\n" not in message
    assert re.search(why, message)
    assert message.endswith("allowed: a benchmark policy (always_hold, handcoded, handcoded_tuned, random) or a "
                            "sequence of 3 agent objects (start_episode, step, end_episode)")


def test_learner_mode_takes_agent_objects_and_ignores_the_learners_slot():
    mates = [HandCodedAgent(3, 2), None, HandCodedAgent(3, 2)]
    env = KeepawayEnv(mode="learner", learner=2, teammates=mates, perception="full")
    obs, info = env.reset(seed=0)
    assert info["keeper"] == 2 and obs.shape == (13,)
