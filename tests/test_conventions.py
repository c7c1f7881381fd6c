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
IDS_V1 = ["keepaway_bench/Keepaway-3v2-v1", "keepaway_bench/Keepaway-4v3-v1", "keepaway_bench/Keepaway-5v4-v1"]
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


# -- 2. registration on import ------------------------------------------------------------------------
def run_python(code: str) -> str:
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    return done.stdout.strip()


def test_import_keepaway_bench_registers_the_ids_and_loads_no_env_module():
    """gymnasium finds the ids after ``import keepaway_bench`` alone; the string entry points leave the
    env modules and PettingZoo unloaded until make."""
    out = run_python(
        "import sys, gymnasium as gym, keepaway_bench\n"
        "print(sorted(k for k in gym.registry if k.startswith('keepaway_bench/')))\n"
        "print(any(m.startswith(('keepaway_bench.envs', 'pettingzoo')) for m in sys.modules))\n"
        "env = gym.make('keepaway_bench/Keepaway-3v2-v0')\n"
        "print(env.reset(seed=0)[0].shape, type(env.unwrapped).__module__)\n"
        "print(type(gym.make_vec('keepaway_bench/Keepaway-4v3-v0', num_envs=2)).__name__)\n"
        "print(sorted(keepaway_bench.ENV_IDS))")
    assert out.splitlines() == [str(sorted(IDS + IDS_V1)), "False", "(13,) keepaway_bench.envs.gym_env",
                                "KeepawayVectorEnv", str(sorted(IDS + IDS_V1))]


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


# -- 4. autoreset modes ----------------------------------------------------------------------------------
def test_the_vector_env_declares_its_autoreset_mode_as_attribute_and_metadata():
    same, nxt = small_vector_env(), small_vector_env(autoreset_mode=AutoresetMode.NEXT_STEP)
    assert same.autoreset_mode == same.metadata["autoreset_mode"] == AutoresetMode.SAME_STEP
    assert nxt.autoreset_mode == nxt.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    assert KeepawayVectorEnv.metadata["autoreset_mode"] == AutoresetMode.SAME_STEP  # the class default
    with pytest.raises(ConfigError, match=r"^autoreset_mode: .*allowed: AutoresetMode.SAME_STEP \('SameStep'\), "
                                          r"AutoresetMode.NEXT_STEP \('NextStep'\)$"):
        small_vector_env(autoreset_mode=AutoresetMode.DISABLED)


def test_gymnasium_normalize_observation_wraps_and_steps_a_next_step_vector_env():
    """gymnasium's vector observation wrappers take NEXT_STEP (or DISABLED) only: they cannot reach the
    observations inside a SAME_STEP final_obs. make_vec gives NEXT_STEP, so they wrap its env as it comes."""
    from gymnasium.wrappers.vector import NormalizeObservation

    for venv in (small_vector_env(autoreset_mode=AutoresetMode.NEXT_STEP),
                 gymnasium.make_vec(ID, num_envs=4, perception="full", parallel=False)):
        env = NormalizeObservation(venv)
        obs, _ = env.reset(seed=0)
        rng = np.random.default_rng(0)
        ends = 0
        for _ in range(100):
            obs, rewards, terminated, truncated, _ = env.step(rng.integers(3, size=4))
            ends += int((terminated | truncated).sum())
            assert obs.shape == (4, 13) and np.isfinite(obs).all()
        assert ends >= 1
        assert abs(float(obs.mean())) < 3.0  # normalised: the raw distances are up to ~20 m
    with pytest.raises(ValueError, match="NEXT_STEP or DISABLED"):
        NormalizeObservation(small_vector_env())


def test_torchrl_gym_wrapper_resets_and_steps_the_vector_env():
    """TorchRL's GymWrapper reads the autoreset_mode attribute and takes SAME_STEP (the default); across an
    episode end its ("next", "observation") is the ended episode's last observation."""
    import torch
    from torchrl.envs import GymWrapper

    env = GymWrapper(small_vector_env(), categorical_action_encoding=True)
    assert env.batch_size == torch.Size([4])
    td = env.reset(seed=3)
    assert td["observation"].shape == (4, 13)
    rollout = env.rollout(60, break_when_any_done=False)
    assert rollout.batch_size == torch.Size([4, 60])
    done = rollout["next", "done"].squeeze(-1)
    assert done.any()
    b, t = (int(x) for x in torch.nonzero(done)[0])
    if t + 1 < 60:  # the next step starts from the next episode's first decision, not the ended one's last
        assert not torch.equal(rollout["next", "observation"][b, t], rollout["observation"][b, t + 1])


def assert_same_info(info_a: dict, info_b: dict, num_envs: int) -> None:
    for i in range(num_envs):
        ea, eb = env_entry(info_a, i), env_entry(info_b, i)
        assert ("final_obs" in ea) == ("final_obs" in eb), i
        if "final_obs" in ea:
            np.testing.assert_array_equal(ea.pop("final_obs"), eb.pop("final_obs"))
        assert ea == eb, i


def assert_same_steps(a: gymnasium.vector.VectorEnv, b: gymnasium.vector.VectorEnv, seed, n_steps: int = 150) -> int:
    """Equal observations, rewards, flags and every env's info (final_obs included) for one seed and one
    action sequence; returns the number of episode ends seen."""
    (obs_a, info_a), (obs_b, info_b) = a.reset(seed=seed), b.reset(seed=seed)
    np.testing.assert_array_equal(obs_a, obs_b)
    assert_same_info(info_a, info_b, a.num_envs)
    rng = np.random.default_rng(1)
    ends = 0
    for _ in range(n_steps):
        acts = rng.integers(3, size=a.num_envs)
        (obs_a, *rest_a, info_a), (obs_b, *rest_b, info_b) = a.step(acts), b.step(acts)
        np.testing.assert_array_equal(obs_a, obs_b)
        for x, y in zip(rest_a, rest_b):  # rewards, terminated, truncated
            np.testing.assert_array_equal(x, y)
        assert_same_info(info_a, info_b, a.num_envs)
        ends += int((rest_a[1] | rest_a[2]).sum())
    return ends


@pytest.mark.parametrize("mode", [None, AutoresetMode.SAME_STEP], ids=["default", "same_step"])
def test_make_vec_gives_the_same_episodes_in_sync_and_vector_entry_point_modes(mode):
    """make_vec's modes have one semantics: NEXT_STEP by default in both, SAME_STEP when asked (sync:
    vector_kwargs, the vector entry point: a keyword); per-env seeds give each env KeepawayEnv's episodes."""
    extra = {} if mode is None else {"autoreset_mode": mode}
    sync = gymnasium.make_vec(ID, num_envs=4, vectorization_mode="sync", vector_kwargs=extra, perception="full")
    ours = gymnasium.make_vec(ID, num_envs=4, vectorization_mode="vector_entry_point", perception="full",
                              parallel=False, **extra)
    assert isinstance(sync, SyncVectorEnv) and isinstance(ours, KeepawayVectorEnv)
    expected = mode or AutoresetMode.NEXT_STEP
    assert sync.metadata["autoreset_mode"] == ours.metadata["autoreset_mode"] == expected
    assert isinstance(gymnasium.make_vec(ID, num_envs=2), KeepawayVectorEnv)  # no mode: the vector entry point
    assert assert_same_steps(sync, ours, seed=[5, 6, 7, 8]) >= 10


def test_an_integer_seed_agrees_with_sync_mode_on_env_0_only():
    """Vector env docstring: an integer seeds the batch as fields 0..B-1 of one run (§2.3); SyncVectorEnv
    seeds env i with seed + i, so env 0 plays the same episodes and the others do not."""
    sync = gymnasium.make_vec(ID, num_envs=2, vectorization_mode="sync", perception="full")
    ours = gymnasium.make_vec(ID, num_envs=2, perception="full", parallel=False)
    (a, _), (b, _) = sync.reset(seed=11), ours.reset(seed=11)
    np.testing.assert_array_equal(a[0], b[0])
    assert not np.array_equal(a[1], b[1])
    assert ours.reset(seed=[11, 12])[0].tolist() == sync.reset(seed=[11, 12])[0].tolist()


def test_both_autoreset_modes_play_the_same_episodes():
    """The mode changes when the next episode is presented, not what a field plays: the same seed and
    actions on the steps that carry one give the same episode ends (episode, cycle, reason) per field."""
    def episodes(mode: AutoresetMode) -> list[list[tuple]]:
        env = small_vector_env(autoreset_mode=mode)
        env.reset(seed=2)
        rngs = [np.random.default_rng(100 + b) for b in range(4)]  # one action stream per field
        restarting = np.zeros(4, dtype=bool)  # NEXT_STEP: the step after an end ignores the field's action
        out: list[list[tuple]] = [[] for _ in range(4)]
        while min(len(e) for e in out) < 6:
            acts = np.array([0 if restarting[b] else rngs[b].integers(3) for b in range(4)])
            _, _, te, tr, info = env.step(acts)
            final = info.get("final_info", info)
            for b in np.flatnonzero(te | tr):
                out[b].append((int(final["episode_number"][b]), int(final["cycle"][b]), str(final["reason"][b])))
            restarting = (te | tr) & (mode == AutoresetMode.NEXT_STEP)
        return [e[:6] for e in out]

    assert episodes(AutoresetMode.SAME_STEP) == episodes(AutoresetMode.NEXT_STEP)


def test_the_sb3_adapter_refuses_a_next_step_vector_env():
    with pytest.raises(ValueError, match="^venv: autoreset_mode .* needs AutoresetMode.SAME_STEP"):
        KeepawaySB3VecEnv(small_vector_env(autoreset_mode="NextStep"))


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


def test_a_list_of_seeds_needs_one_integer_per_field():
    with pytest.raises(ValueError, match=r"^seed: 3 seeds given; expected 4"):
        small_vector_env().reset(seed=[1, 2, 3])
    with pytest.raises(ValueError, match=r"^seed\[2\]: 3.0 is not allowed; allowed: integers >= 0 or None$"):
        small_vector_env().reset(seed=[1, 2, 3.0, 4])
    with pytest.raises(ValueError, match=r"^seed\[1\]: None is not allowed in a list"):
        small_vector_env().reset(seed=[1, None, 3, 4])
    np_seed = small_vector_env().reset(seed=np.int64(4))[0]  # numpy integers are integers
    np.testing.assert_array_equal(np_seed, small_vector_env().reset(seed=4)[0])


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
