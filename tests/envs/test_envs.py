"""The RL environment adapters over the §13 decision interface (spec §3.2, §9.2, §13).

Every interface (gymnasium shared and learner modes, VectorEnv, PettingZoo AEC and parallel, SB3,
TorchRL) is driven through a small *driver* that presents the pending decisions and takes one
action per decision, so one seeded action sequence can be replayed through all of them and the
records compared decision by decision (EnvPool-style alignment).
"""

from __future__ import annotations

import dataclasses
import warnings
from dataclasses import dataclass, field
from typing import Any, Callable

import gymnasium
import numpy as np
import pytest

from keepaway_bench.algorithms.baselines import HandCodedAgent
from keepaway_bench.sim.native_policy import POLICY_EXTERNAL, handcoded_action
from keepaway_bench.envs import KeepawayEnv, KeepawayVectorEnv, aec_env, parallel_env
from keepaway_bench.envs.sb3_vec_env import KeepawaySB3VecEnv
from keepaway_bench.game import Game
from keepaway_bench.task import ConfigError, TaskSpec

N_KEEPERS = 3
REGISTERED_IDS = {"keepaway_bench/Keepaway-3v2-v0": (3, 2), "keepaway_bench/Keepaway-4v3-v0": (4, 3),
                  "keepaway_bench/Keepaway-5v4-v0": (5, 4), "keepaway_bench/Keepaway-3v2-v1": (3, 2),
                  "keepaway_bench/Keepaway-4v3-v1": (4, 3), "keepaway_bench/Keepaway-5v4-v1": (5, 4)}
REGION = {3: 20.0, 4: 30.0, 5: 35.0}  # the standard tasks' square regions (spec §3.1)
DYNAMICS = {"v0": ("classic", 0), "v1": ("modern", 1)}  # id suffix -> (profile, version): KeepawayEnv's version history
DYNAMICS_KW = {k: {"profile": p, "version": v} for k, (p, v) in DYNAMICS.items()}
PZ_REASONS = {1: "o", 2: "t", 3: "x"}  # info["reason"] codes of the PettingZoo envs
# Seeds (env seed = action-rng seed) whose first episode has two keepers deciding in one cycle (§13),
# found by searching the shared env with uniform random actions under MULTI_DECISION_TASK, the default
# when they were found (profile classic, version 0); the alignment test asserts it.
MULTI_DECISION_SEEDS = {"full": 932, "unrestricted": 2943}
MULTI_DECISION_TASK = {"profile": "classic", "version": 0}
KINDS = ("gym", "aec", "parallel", "vector", "vector_next")  # vector_next: NEXT_STEP autoreset


# -- records ------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Decision:
    """One presented decision: the info fields of §13 and the reward that arrives with it."""

    episode: int
    cycle: int
    keeper: int  # uniform number of the deciding keeper
    obs: np.ndarray
    reward: float  # team or per-keeper convention, by interface; 0 at an episode's first presentation
    elapsed: int | None = None  # info["elapsed_cycles"] where the interface has it


@dataclass(frozen=True)
class End:
    """One episode end: info at the end and the final reward(s)."""

    episode: int
    end: int  # global cycle of the end
    reason: str
    duration: int
    final: Any  # team convention: float; per keeper: {uniform number: float}
    elapsed: int | None = None


@dataclass
class Trace:
    decisions: list[Decision] = field(default_factory=list)
    ends: list[End] = field(default_factory=list)


# -- drivers: one per interface, all with reset(seed) / pending() / act(actions) ------------------
class GymDriver:
    """KeepawayEnv; after an episode end it calls reset() to go on (same fields, §3.2)."""

    def __init__(self, env: KeepawayEnv) -> None:
        self.env = env
        self.skipped_total = 0  # episodes played but not shown (no decision of the agent's keeper)

    def reset(self, seed: int | None) -> None:
        obs, info = self.env.reset(seed=seed)
        self.skipped_total += info["skipped_episodes"]
        self._present(obs, 0.0, info)

    def _present(self, obs, reward, info) -> None:
        assert self.env.observation_space.contains(obs)
        self.current = Decision(info["episode_number"], info["cycle"], info["keeper"], obs.copy(), reward,
                                info["elapsed_cycles"])

    def pending(self) -> list[Decision]:
        return [self.current]

    def act(self, actions: list[int]) -> End | None:
        (a,) = actions
        obs, reward, terminated, truncated, info = self.env.step(a)
        if not (terminated or truncated):
            self._present(obs, reward, info)
            return None
        np.testing.assert_array_equal(obs, self.current.obs)  # the last decision's obs (docstring)
        assert terminated == (info["reason"] != "x") and truncated == (info["reason"] == "x")
        final = reward if self.env.mode == "shared" else {self.env.learner + 1: reward}
        end = End(info["episode_number"], info["cycle"], info["reason"], info["duration"], final, info["elapsed_cycles"])
        self.reset(None)
        return end


class AECDriver:
    """KeepawayAECEnv: the selected agent takes the next action."""

    def __init__(self, env) -> None:
        self.env = env

    def reset(self, seed: int | None) -> None:
        self.env.reset(seed=seed)

    def pending(self) -> list[Decision]:
        env = self.env
        obs, reward, terminated, truncated, info = env.last()
        assert not (terminated or truncated)
        deciding = [a for a in env.agents if env.infos[a]["deciding"]]
        assert deciding == [env.agent_selection]  # exactly the selected agent decides
        return [Decision(info["episode_number"], info["cycle"], info["keeper"], obs, reward)]

    def act(self, actions: list[int]) -> End | None:
        (a,) = actions
        env = self.env
        env.step(a)
        if not any(env.terminations.values()) and not any(env.truncations.values()):
            return None
        info = env.infos[env.agents[0]]
        reason = PZ_REASONS[info["reason"]]
        assert all(env.truncations[x] == (reason == "x") != env.terminations[x] for x in env.agents)
        final = {int(x.split("_")[1]): env.rewards[x] for x in env.agents}
        end = End(info["episode_number"], info["cycle"], reason, info["duration"], final)
        env.reset()
        return end


class ParallelDriver:
    """KeepawayParallelEnv: the deciding keepers of a cycle take the next actions in increasing
    uniform number; the others send 0 (their mask allows only 0)."""

    def __init__(self, env) -> None:
        self.env = env

    def reset(self, seed: int | None) -> None:
        self.obs, self.infos = self.env.reset(seed=seed)
        self.rewards = dict.fromkeys(self.env.possible_agents, 0.0)

    def _deciding(self) -> list[str]:
        return [a for a in self.env.possible_agents if self.infos[a]["deciding"]]

    def pending(self) -> list[Decision]:
        out = []
        for a in self._deciding():
            i = self.infos[a]
            np.testing.assert_array_equal(i["action_mask"], np.ones(N_KEEPERS))
            out.append(Decision(i["episode_number"], i["cycle"], i["keeper"], self.obs[a], self.rewards[a]))
        return out

    def act(self, actions: list[int]) -> End | None:
        deciding = self._deciding()
        acts = dict.fromkeys(self.env.possible_agents, 0)
        acts.update(zip(deciding, actions))
        self.obs, self.rewards, terms, truncs, self.infos = self.env.step(acts)
        if not any(terms.values()) and not any(truncs.values()):
            for a in set(self.env.possible_agents) - set(self._deciding()):
                assert self.rewards[a] == 0.0  # a keeper not deciding now gets nothing (per keeper)
                np.testing.assert_array_equal(self.infos[a]["action_mask"], [1, 0, 0])
            return None
        info = self.infos["keeper_1"]
        reason = PZ_REASONS[info["reason"]]
        assert all(truncs[a] == (reason == "x") != terms[a] for a in self.env.possible_agents)
        assert self.env.agents == []
        final = {int(a.split("_")[1]): r for a, r in self.rewards.items()}
        end = End(info["episode_number"], info["cycle"], reason, info["duration"], final)
        self.reset(None)
        return end


class VectorDriver:
    """Field ``index`` of a KeepawayVectorEnv; the other fields take random actions."""

    def __init__(self, env: KeepawayVectorEnv, index: int = 0, others_seed: int = 12345) -> None:
        self.env, self.index = env, index
        self.others = np.random.default_rng(others_seed)

    def reset(self, seed: int | None) -> None:
        self.obs, self.infos = self.env.reset(seed=seed)
        self.reward = 0.0

    def pending(self) -> list[Decision]:
        i, info = self.index, self.infos
        return [Decision(int(info["episode_number"][i]), int(info["cycle"][i]), int(info["keeper"][i]), self.obs[i].copy(),
                         self.reward, int(info["elapsed_cycles"][i]))]

    def act(self, actions: list[int]) -> End | None:
        i = self.index
        last_obs = self.obs[i].copy()
        rewards, terminated, truncated = self._step(actions[0])
        if not (terminated[i] or truncated[i]):
            self.reward = float(rewards[i])
            return None
        fi = self._ended(last_obs)
        assert terminated[i] == (fi["reason"] != "x") and truncated[i] == (fi["reason"] == "x")
        self.reward = 0.0
        return End(fi["episode_number"], fi["cycle"], fi["reason"], fi["duration"], float(rewards[i]), fi["elapsed_cycles"])

    def _step(self, action: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Step every field: field ``index`` takes ``action``, the others random actions."""
        acts = self.others.integers(self.env.single_action_space.n, size=self.env.num_envs)
        acts[self.index] = action
        self.obs, rewards, terminated, truncated, self.infos = self.env.step(acts)
        return rewards, terminated, truncated

    def _ended(self, last_obs: np.ndarray) -> dict:
        """The ended episode's info. SAME_STEP autoreset: obs is already the next episode's first decision."""
        i = self.index
        np.testing.assert_array_equal(self.infos["final_obs"][i], last_obs)
        assert self.infos["_final_info"][i] and self.infos["elapsed_cycles"][i] == 0
        return {k: v[i] for k, v in self.infos["final_info"].items() if not k.startswith("_")}


class NextStepVectorDriver(VectorDriver):
    """Field ``index`` of a NEXT_STEP KeepawayVectorEnv (gymnasium's default autoreset): the step that
    ends an episode returns its last observation and end info; the next step, whose action for the
    field is ignored, presents the next episode's first decision with reward 0."""

    def _ended(self, last_obs: np.ndarray) -> dict:
        i = self.index
        np.testing.assert_array_equal(self.obs[i], last_obs)
        assert "final_obs" not in self.infos and "final_info" not in self.infos
        fi = env_entry(self.infos, i)
        rewards, terminated, truncated = self._step(0)  # the action is ignored: the next episode starts
        assert (rewards[i], terminated[i], truncated[i], self.infos["elapsed_cycles"][i]) == (0.0, False, False, 0)
        assert "reason" not in env_entry(self.infos, i)
        return fi


class GameDriver:
    """The bare Game of one field (``first_field``), team convention: the reference bookkeeping."""

    def __init__(self, task: TaskSpec, first_field: int = 0) -> None:
        self.task, self.first_field = task, first_field
        self.one = np.array([0])

    def reset(self, seed: int | None) -> None:
        """A new Game for a seed; None: go on to the next episode with a decision."""
        if seed is not None:
            self.game = Game(self.task, seed, first_field=self.first_field)
        self.reward = 0.0
        self.current = self._next()
        while self.current is None:  # an episode with no decision is played and skipped
            self.current = self._next()

    def _next(self):
        """Begin the next pending keeper's decision, advancing if none waits; None at an episode end."""
        g = self.game
        if not g.pending[0].any():
            g.advance()
            if g.ended[0]:
                return None
        return g.begin(self.one)

    def pending(self) -> list[Decision]:
        d = self.current
        info = self.game.info(0)
        return [Decision(info["episode_number"], int(d.cycle[0]), int(d.keeper[0]) + 1, d.obs[0].copy(),
                         self.reward)]

    def act(self, actions: list[int]) -> End | None:
        g = self.game
        g.act(self.one, self.current.keeper, np.array(actions))
        self.current = self._next()
        if self.current is not None:
            self.reward = float(self.current.team_reward[0]) * 0.1
            return None
        ep = g.episodes[0]
        end = End(ep.number, ep.end, ep.reason, ep.duration, float(g.final_team[0]) * 0.1)
        self.reset(None)
        return end


def make_driver(kind: str, perception: str = "full", **kw):
    if kind == "gym":
        return GymDriver(KeepawayEnv(perception=perception, **kw))
    if kind == "aec":
        return AECDriver(aec_env(perception=perception, **kw))
    if kind == "parallel":
        return ParallelDriver(parallel_env(perception=perception, **kw))
    if kind == "vector":
        return VectorDriver(KeepawayVectorEnv(4, perception=perception, **kw))
    if kind == "vector_next":
        return NextStepVectorDriver(KeepawayVectorEnv(4, perception=perception, autoreset_mode="NextStep", **kw))
    raise ValueError(kind)


# -- replay ---------------------------------------------------------------------------------------
def random_policy(seed: int, n: int = N_KEEPERS) -> Callable[[Decision], int]:
    """One seeded action sequence: the i-th decision presented gets the i-th draw."""
    rng = np.random.default_rng(seed)
    return lambda d: int(rng.integers(n))


def handcoded_policy(n: int = 3, m: int = 2) -> Callable[[Decision], int]:
    return lambda d: int(handcoded_action(d.obs.astype(np.float64), n, m, 5.0, 4.0, 90.0))


def run(driver, policy, trace: Trace | None = None, n_episodes: int | None = None,
        n_decisions: int | None = None) -> Trace:
    """Play on from the driver's current state until n_episodes ended or n_decisions were taken."""
    trace = trace if trace is not None else Trace()
    while True:
        if n_episodes is not None and len(trace.ends) >= n_episodes:
            return trace
        if n_decisions is not None and len(trace.decisions) >= n_decisions:
            return trace
        batch = driver.pending()
        trace.decisions.extend(batch)
        end = driver.act([policy(d) for d in batch])
        if end is not None:
            trace.ends.append(end)


def replay(driver, seed: int, policy, n_episodes: int | None = None, n_decisions: int | None = None) -> Trace:
    driver.reset(seed)
    return run(driver, policy, n_episodes=n_episodes, n_decisions=n_decisions)


def keys(trace: Trace) -> list[tuple]:
    return [(d.episode, d.cycle, d.keeper) for d in trace.decisions]


def ends(trace: Trace) -> list[tuple]:
    return [(e.episode, e.end, e.reason, e.duration) for e in trace.ends]


def assert_same_play(a: Trace, b: Trace) -> None:
    """Identical decisions (episode, cycle, keeper), observations (exact) and episode ends."""
    assert keys(a) == keys(b)
    np.testing.assert_array_equal(np.stack([d.obs for d in a.decisions]), np.stack([d.obs for d in b.decisions]))
    assert ends(a) == ends(b)


def assert_same_rewards(a: Trace, b: Trace) -> None:
    assert [d.reward for d in a.decisions] == [d.reward for d in b.decisions]
    assert [e.final for e in a.ends] == [e.final for e in b.ends]


def signature(trace: Trace) -> tuple:
    return (keys(trace), [d.obs.tobytes() for d in trace.decisions], [d.reward for d in trace.decisions],
            ends(trace), [e.final for e in trace.ends])


def by_episode(trace: Trace) -> list[tuple[End, list[Decision]]]:
    """Each ended episode with its decisions (in presentation order)."""
    out = []
    for e in trace.ends:
        ds = [d for d in trace.decisions if d.episode == e.episode]
        assert ds, f"episode {e.episode} ended without a presented decision"
        out.append((e, ds))
    return out


def assert_team_rewards(trace: Trace, unit: float = 0.1) -> None:
    """§13 team convention: cycles since the previous decision point of any keeper (0 for the first);
    final = t_end - the last decision point; the return = duration - cycles before the first decision."""
    for e, ds in by_episode(trace):
        prev = None
        for d in ds:
            assert d.reward == pytest.approx(0.0 if prev is None else (d.cycle - prev) * unit, abs=1e-9), d
            prev = d.cycle
        assert e.final == pytest.approx((e.end - ds[-1].cycle) * unit, abs=1e-9)
        start = e.end - e.duration
        total = sum(d.reward for d in ds) + e.final
        assert total == pytest.approx((e.duration - (ds[0].cycle - start)) * unit, abs=1e-9)


def assert_keeper_rewards(trace: Trace, keepers, unit: float = 0.1) -> None:
    """§13 per-keeper convention: cycles since this keeper's own previous decision (0 for its first);
    at the end every keeper gets t_end - its last decision (0 if it did not decide)."""
    for e, ds in by_episode(trace):
        last: dict[int, int] = {}
        for d in ds:
            expected = 0.0 if d.keeper not in last else (d.cycle - last[d.keeper]) * unit
            assert d.reward == pytest.approx(expected, abs=1e-9), d
            last[d.keeper] = d.cycle
        expected_final = {k: (e.end - last[k]) * unit if k in last else 0.0 for k in keepers}
        assert e.final == pytest.approx(expected_final, abs=1e-9)


# -- 1. API checkers --------------------------------------------------------------------------------
@pytest.mark.parametrize("env_id", sorted(REGISTERED_IDS))
def test_gymnasium_check_env_on_registered_ids(env_id):
    """The registered standard tasks (§3.1) pass gymnasium's checker; spaces follow §13."""
    from gymnasium.utils.env_checker import check_env

    n, m = REGISTERED_IDS[env_id]
    env = gymnasium.make(env_id, perception="full")
    assert env.action_space == gymnasium.spaces.Discrete(n)
    assert env.observation_space.shape == (4 * n + 2 * m - 3,)
    check_env(env.unwrapped, skip_render_check=True)


@pytest.mark.parametrize("env_id", sorted(REGISTERED_IDS))
def test_each_registered_id_builds_the_task_of_its_dynamics(env_id):
    """Version history (KeepawayEnv docstring): -v0 is profile classic with version 0 (the pre-validation
    dynamics), -v1 profile modern with version 1; the id sets both itself (not through TaskSpec's defaults),
    and gymnasium.make and make_vec (vector entry point and sync) build the same task; keywords go on top."""
    import keepaway_bench
    from keepaway_bench.task import env_version

    n, m = REGISTERED_IDS[env_id]
    suffix = env_id.rsplit("-", 1)[1]
    profile, version = DYNAMICS[suffix]
    expected = TaskSpec(keepers=n, takers=m, length=REGION[n], width=REGION[n], profile=profile, version=version)
    assert expected.name == f"{n}v{m}-{REGION[n]:g}x{REGION[n]:g}/{profile}/unrestricted" + ("/v1" if version else "")
    kwargs = gymnasium.spec(env_id).kwargs
    assert (kwargs["profile"], kwargs["version"]) == (profile, version) and keepaway_bench.ENV_IDS[env_id] == kwargs
    env = gymnasium.make(env_id)
    assert env.unwrapped.task == expected and env_version(env.unwrapped.task) == suffix
    venv = gymnasium.make_vec(env_id, num_envs=2, parallel=False)
    assert isinstance(venv, KeepawayVectorEnv) and venv.task == expected
    sync = gymnasium.make_vec(env_id, num_envs=2, vectorization_mode="sync")
    assert [e.unwrapped.task for e in sync.envs] == [expected, expected]
    full = dataclasses.replace(expected, perception="full")
    assert gymnasium.make(env_id, perception="full").unwrapped.task == full
    assert gymnasium.make_vec(env_id, num_envs=2, perception="full", parallel=False).task == full
    obs, _ = venv.reset(seed=0)
    assert obs.shape == (2, 4 * n + 2 * m - 3) and np.isfinite(obs).all()
    for e in (env, venv, sync):
        e.close()


def test_gymnasium_check_env_learner_mode():
    from gymnasium.utils.env_checker import check_env

    check_env(KeepawayEnv(mode="learner", learner=2, perception="full"), skip_render_check=True)


def test_sb3_check_env():
    from stable_baselines3.common.env_checker import check_env

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(KeepawayEnv(perception="full"))
    assert [str(w.message) for w in caught if issubclass(w.category, UserWarning)] == []


@pytest.mark.parametrize("task", ["3v2", "5v4"])
def test_pettingzoo_api_and_seed_tests(task):
    from pettingzoo.test import api_test, parallel_api_test, parallel_seed_test, seed_test

    n = int(task[0])
    assert aec_env(task, perception="full").possible_agents == [f"keeper_{k}" for k in range(1, n + 1)]
    api_test(aec_env(task, perception="full"), num_cycles=300)
    parallel_api_test(parallel_env(task, perception="full"), num_cycles=300)
    seed_test(lambda: aec_env(task, perception="full"), num_cycles=200)
    parallel_seed_test(lambda: parallel_env(task, perception="full"), num_cycles=200)


def paired_vector_steps(n_steps: int = 150, seed: int = 4):
    """Step KeepawayVectorEnv (built by gymnasium.make_vec from the registered vector entry point)
    and gymnasium's own SAME_STEP SyncVectorEnv over KeepawayEnv with the same seed and actions;
    yield both step results. Field 0 of both is KeepawayEnv(seed) (vector env docstring)."""
    from gymnasium.vector import AutoresetMode, SyncVectorEnv

    ours = gymnasium.make_vec("keepaway_bench/Keepaway-3v2-v0", num_envs=4, vectorization_mode="vector_entry_point",
                              autoreset_mode=AutoresetMode.SAME_STEP, perception="full")
    assert isinstance(ours, KeepawayVectorEnv) and ours.task.perception == "full"
    theirs = SyncVectorEnv([lambda: KeepawayEnv(perception="full", **DYNAMICS_KW["v0"]) for _ in range(4)],
                           autoreset_mode=AutoresetMode.SAME_STEP)
    assert ours.metadata["autoreset_mode"] == theirs.metadata["autoreset_mode"] == AutoresetMode.SAME_STEP
    assert ours.observation_space == theirs.observation_space and ours.action_space == theirs.action_space
    a, b = ours.reset(seed=seed), theirs.reset(seed=seed)
    yield a, b
    rng = np.random.default_rng(seed)
    for _ in range(n_steps):
        acts = rng.integers(3, size=4)
        yield ours.step(acts), theirs.step(acts)


def env_entry(infos: dict, i: int) -> dict:
    """Env i's entries of a gymnasium 1.x batched info dict (arrays with `_key` masks, nested dicts)."""
    out = {}
    for k, v in infos.items():
        if k.startswith("_") or not infos.get("_" + k, np.ones(i + 1, dtype=bool))[i]:
            continue
        out[k] = env_entry(v, i) if isinstance(v, dict) else v[i]
    return out


def test_vector_env_field_0_steps_as_gymnasium_sync_vector_env():
    """gymnasium 1.4 has no vector env checker: instead field 0 is compared with gymnasium's own
    SAME_STEP SyncVectorEnv over KeepawayEnv (obs, rewards, flags, cycle, keeper, final_obs)."""
    n_ends = 0
    for (obs_a, *rest_a), (obs_b, *rest_b) in paired_vector_steps():
        np.testing.assert_array_equal(obs_a[0], obs_b[0])
        info_a, info_b = rest_a[-1], rest_b[-1]
        assert (info_a["cycle"][0], info_a["keeper"][0]) == (info_b["cycle"][0], info_b["keeper"][0])
        if len(rest_a) == 1:  # reset
            continue
        (r_a, te_a, tr_a), (r_b, te_b, tr_b) = rest_a[:3], rest_b[:3]
        assert (r_a[0], te_a[0], tr_a[0]) == (r_b[0], te_b[0], tr_b[0])
        if te_a[0]:
            n_ends += 1
            np.testing.assert_array_equal(info_a["final_obs"][0], info_b["final_obs"][0])
            assert info_a["_final_obs"][0] and info_b["_final_obs"][0]
    assert n_ends >= 3


def test_vector_env_info_has_the_single_envs_keys():
    """Vector env docstring: "info [is] that of the single env, batched" -- the same keys per step
    as gymnasium's SyncVectorEnv over KeepawayEnv gives."""
    def keys(info: dict) -> list[str]:  # final_obs / final_info appear only on steps where some field ended
        return sorted(k for k in info if not k.startswith("_") and not k.startswith("final_"))

    for (*_, info_a), (*_, info_b) in paired_vector_steps(n_steps=20):
        assert keys(info_a) == keys(info_b)


def test_vector_env_final_info_has_the_gymnasium_layout():
    """SAME_STEP autoreset (gymnasium 1.x): info["final_info"] holds the ended episode's info in the
    layout SyncVectorEnv builds, a dict of batched arrays with `_key` masks, equal for field 0."""
    n_ends = 0
    for (*_, info_a), (*_, info_b) in paired_vector_steps():
        if "final_info" in info_b and info_b["_final_info"][0]:
            n_ends += 1
            assert info_a["_final_info"][0]
            assert isinstance(info_a["final_info"], dict), (
                f"final_info is a {type(info_a['final_info']).__name__}, not gymnasium's dict of arrays")
            assert env_entry(info_a["final_info"], 0) == env_entry(info_b["final_info"], 0)
    assert n_ends >= 3


def test_sb3_ppo_trains_on_the_batched_env_and_logs_episode_durations():
    """SB3's episode record on the batched adapter: t = the keepaway duration in seconds (D/10, §3.2),
    r = the team return = duration - cycles before the first decision (§13)."""
    import stable_baselines3 as sb3
    from stable_baselines3.common.logger import Logger
    from stable_baselines3.common.callbacks import BaseCallback

    class DoneLog(BaseCallback):
        """The infos of episode ends, each with the cycles before its episode's first decision."""

        def __init__(self) -> None:
            super().__init__()
            self.done_infos: list = []
            self.offsets: dict[int, int] = {}  # per field: unknown for the first episode (SB3 reset infos are {})

        def _on_step(self) -> bool:
            for b, (info, done) in enumerate(zip(self.locals["infos"], self.locals["dones"])):
                if done:
                    self.done_infos.append((b, info, self.offsets.get(b)))
                    self.offsets[b] = info["episode_cycles"]  # the next episode's first decision
            return True

    venv = KeepawaySB3VecEnv(KeepawayVectorEnv(4, perception="full"))
    venv.seed(0)
    model = sb3.PPO("MlpPolicy", venv, n_steps=32, batch_size=64, n_epochs=1, seed=0, device="cpu")
    model.set_logger(Logger(folder=None, output_formats=[]))  # SB3's default makes a /tmp/SB3-<time> folder
    log = DoneLog()
    model.learn(256, callback=log)
    assert model.num_timesteps == 256
    records = list(model.ep_info_buffer)
    assert len(records) == len(log.done_infos) >= 4
    checked = 0
    for rec, (b, info, offset) in zip(records, log.done_infos):
        assert set(rec) == {"r", "l", "t"} and rec == info["episode"]
        assert rec["t"] == info["final_info"]["duration"] / 10.0
        assert rec["l"] >= 1 and 0 < rec["r"] <= rec["t"] + 1e-9
        if offset is not None:
            assert rec["r"] == pytest.approx((info["final_info"]["duration"] - offset) / 10.0, abs=1e-9)
            checked += 1
    assert checked >= 1


def test_sb3_dqn_trains_on_the_single_env():
    """SB3 wraps a single env in Monitor, whose episode record lives in info["episode"]; the env's
    info must not put anything else there."""
    import stable_baselines3 as sb3
    from stable_baselines3.common.logger import Logger

    model = sb3.DQN("MlpPolicy", KeepawayEnv(perception="full"), learning_starts=50, buffer_size=1000,
                    train_freq=4, seed=0, device="cpu")
    model.set_logger(Logger(folder=None, output_formats=[]))
    model.learn(300)
    assert model.num_timesteps == 300
    assert len(model.ep_info_buffer) >= 1 and all(isinstance(e, dict) and "r" in e for e in model.ep_info_buffer)


# -- 2. TorchRL ------------------------------------------------------------------------------------
def test_torchrl_gym_wrapper_rollout_matches_the_plain_env():
    """GymWrapper steps the same SMDP: 50 steps with action 1 give the plain env's observations,
    rewards and done flags (auto-reset on done continues the same fields, §3.2)."""
    import torch
    from torchrl.envs import GymWrapper
    from torchrl.envs.utils import check_env_specs

    wrapped = GymWrapper(KeepawayEnv(perception="full"), categorical_action_encoding=True)
    check_env_specs(wrapped)
    td0 = wrapped.reset(seed=5)
    td = wrapped.rollout(50, lambda observation: torch.tensor(1), auto_reset=False, tensordict=td0,
                         break_when_any_done=False)
    plain = KeepawayEnv(perception="full")
    obs, _ = plain.reset(seed=5)
    seen, rewards, dones = [], [], []
    for _ in range(50):
        seen.append(obs)
        obs, r, te, tr, _ = plain.step(1)
        rewards.append(r)
        dones.append(te or tr)
        if te or tr:
            obs, _ = plain.reset()
    assert td["observation"].shape == (50, 13)
    np.testing.assert_array_equal(td["observation"].numpy(), np.stack(seen))
    np.testing.assert_array_equal(td["next", "done"].numpy().reshape(50), dones)
    np.testing.assert_allclose(td["next", "reward"].numpy().reshape(50), rewards, rtol=1e-6)
    assert sum(dones) >= 2


@pytest.mark.parametrize("make", [aec_env, parallel_env], ids=["aec", "parallel"])
def test_torchrl_pettingzoo_wrapper(make):
    """PettingZooWrapper over both envs: specs check, 100-step rollouts across episode ends; in the AEC
    env the mask marks exactly the selected (deciding) keeper, in the parallel env every keeper is
    present and at least one decides per step (§13)."""
    from torchrl.envs.libs.pettingzoo import PettingZooWrapper
    from torchrl.envs.utils import check_env_specs

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # TorchRL's "tested with pettingzoo 1.24.3"
        env = PettingZooWrapper(make(perception="full"), use_mask=True, categorical_actions=True,
                                group_map={"keepers": ["keeper_1", "keeper_2", "keeper_3"]})
    check_env_specs(env, seed=0)
    env.set_seed(1)
    td = env.rollout(100, break_when_any_done=False)
    assert td.batch_size == (100,)
    mask = td["keepers", "mask"].numpy()
    deciding = td["keepers", "info", "deciding"].numpy() > 0
    if make is aec_env:
        assert (mask.sum(axis=1) == 1).all()
        np.testing.assert_array_equal(mask, deciding)
    else:
        assert mask.all()
        assert (deciding.sum(axis=1) >= 1).all()
        idle_masks = td["keepers", "action_mask"].numpy()[~deciding]
        assert len(idle_masks) > 0 and (idle_masks == [True, False, False]).all()  # only 0 for the others
    reward = td["next", "keepers", "reward"].numpy()
    assert np.isfinite(reward).all() and (reward >= 0).all() and reward.sum() > 0
    assert td["next", "done"].sum() >= 2


# -- 3. alignment across interfaces -----------------------------------------------------------------
@pytest.mark.parametrize("perception", ["full", "unrestricted"])
def test_one_action_sequence_gives_the_same_play_in_every_interface(perception):
    """§13: the same seed and action sequence give the same decision points (cycle, keeper, exact
    observations) and episode ends in the gym env, the AEC env, the parallel env and field 0 of the
    vector env (either autoreset mode) over 10 episodes, including a cycle where two keepers decide (increasing uniform
    number); rewards follow the team (gym, vector) and per-keeper (AEC, parallel) conventions."""
    seed = MULTI_DECISION_SEEDS[perception]
    traces = {kind: replay(make_driver(kind, perception, **MULTI_DECISION_TASK), seed, random_policy(seed), n_episodes=10)
              for kind in KINDS}
    gym_trace = traces["gym"]
    for kind in ("aec", "parallel", "vector", "vector_next"):
        assert_same_play(gym_trace, traces[kind])
    assert [e.episode for e in gym_trace.ends] == list(range(1, 11))
    assert all(e.reason in "ot" for e in gym_trace.ends)
    same_cycle = [(a.keeper, b.keeper) for a, b in zip(gym_trace.decisions, gym_trace.decisions[1:])
                  if (a.episode, a.cycle) == (b.episode, b.cycle)]
    assert same_cycle, "the seed no longer gives a cycle with two deciding keepers; pick another"
    assert all(k1 < k2 for k1, k2 in same_cycle)

    assert_same_rewards(gym_trace, traces["vector"])
    assert_same_rewards(gym_trace, traces["vector_next"])
    assert_same_rewards(traces["aec"], traces["parallel"])
    assert_team_rewards(gym_trace)
    assert_keeper_rewards(traces["aec"], keepers=range(1, N_KEEPERS + 1))
    # info["elapsed_cycles"] of the shared env is the team reward in cycles
    for d in gym_trace.decisions + traces["vector"].decisions + traces["vector_next"].decisions:
        assert d.elapsed == round(d.reward * 10)
    for e in gym_trace.ends + traces["vector"].ends + traces["vector_next"].ends:
        assert e.elapsed == round(e.final * 10)


@pytest.mark.parametrize("perception", ["full", "unrestricted"])
def test_every_interface_plays_the_same_episodes_under_pymunk(perception):
    """The alignment above under the pymunk backend (task.physics=pymunk, docs/physics.md): the same decision
    points, observations, episode ends and rewards in every interface over 6 episodes."""
    traces = {kind: replay(make_driver(kind, perception, physics="pymunk"), 5, random_policy(5), n_episodes=6)
              for kind in KINDS}
    for kind in ("aec", "parallel", "vector", "vector_next"):
        assert_same_play(traces["gym"], traces[kind])
    assert len(traces["gym"].ends) == 6  # episodes without a decision are played, not shown (gym env docstring)
    assert_same_rewards(traces["gym"], traces["vector"])
    assert_same_rewards(traces["gym"], traces["vector_next"])
    assert_same_rewards(traces["aec"], traces["parallel"])
    assert_team_rewards(traces["gym"])


def test_truncation_is_aligned_across_interfaces():
    """§3.2, §13: with max_episode_cycles an episode that reaches the limit is truncated ('x'),
    identically in every interface, with the same reward conventions as a terminated one."""
    traces = {kind: replay(make_driver(kind, max_episode_cycles=50), 8, random_policy(8), n_episodes=8)
              for kind in KINDS}
    for kind in ("aec", "parallel", "vector", "vector_next"):
        assert_same_play(traces["gym"], traces[kind])
    reasons = [e.reason for e in traces["gym"].ends]
    assert "x" in reasons and ("o" in reasons or "t" in reasons)
    assert all(e.duration <= 50 and (e.reason != "x" or e.duration == 50) for e in traces["gym"].ends)
    assert_team_rewards(traces["gym"])
    assert_same_rewards(traces["gym"], traces["vector"])
    assert_same_rewards(traces["gym"], traces["vector_next"])
    assert_keeper_rewards(traces["aec"], keepers=range(1, N_KEEPERS + 1))
    assert_same_rewards(traces["aec"], traces["parallel"])


# -- 4. determinism ------------------------------------------------------------------------------------
@pytest.mark.parametrize("kind", KINDS)
def test_same_seed_same_episodes_different_seed_differs(kind):
    """§2.3: every interface replays exactly from a seed; another seed gives other episodes."""
    def play(seed):
        return signature(replay(make_driver(kind), seed, random_policy(0), n_episodes=4))

    assert play(7) == play(7)
    assert play(7)[0] != play(8)[0]


@pytest.mark.parametrize("index, physics", [(0, "rcss"), (2, "rcss"), (2, "pymunk")])
def test_vector_field_equals_the_game_run_alone(index, physics):
    """Vector env docstring: field i gives the episodes of that seed's field i run alone
    (Game(first_field=i); KeepawayEnv itself has no first_field and equals field 0); under pymunk each
    field has its own space."""
    task = TaskSpec(perception="unrestricted", physics=physics)
    vec = replay(VectorDriver(KeepawayVectorEnv(3, task=task, parallel=False), index), 21, random_policy(1),
                 n_episodes=4)
    alone = replay(GameDriver(task, first_field=index), 21, random_policy(1), n_episodes=4)
    assert_same_play(vec, alone)
    assert_same_rewards(vec, alone)
    other = replay(GameDriver(task, first_field=1), 21, random_policy(1), n_episodes=4)
    assert ends(other) != ends(vec)


# -- 5. learner mode ---------------------------------------------------------------------------------
def reference_episodes(task: TaskSpec, seed: int, n_episodes: int) -> list[tuple]:
    """Game.run with HandCodedAgent for every keeper: (number, end, reason, keeper 2 decided)."""
    game = Game(task, seed)
    out = []

    def on_episode(ep):
        out.append((ep.number, ep.end, ep.reason, bool(game.keeper_decided[0, 1])))
        return len(out) < n_episodes

    game.run([[HandCodedAgent(3, 2) for _ in range(3)]], POLICY_EXTERNAL, on_episode)
    return out


@pytest.mark.parametrize("teammates", ["handcoded", "agents"])
def test_learner_mode_with_handcoded_learner_reproduces_game_run(teammates):
    """Learner mode (§13 per keeper): only keeper 2 is presented; its rewards are the cycles since its
    own previous decision; with the hand-coded action it replays Game.run's episodes, showing exactly
    those in which keeper 2 decided."""
    mates = "handcoded" if teammates == "handcoded" else [HandCodedAgent(3, 2) for _ in range(3)]
    env = KeepawayEnv(mode="learner", learner=2, teammates=mates, perception="full")
    driver = GymDriver(env)
    trace = replay(driver, 13, handcoded_policy(), n_episodes=25)
    assert {d.keeper for d in trace.decisions} == {2}
    assert_keeper_rewards(trace, keepers=[2])
    for d in trace.decisions:
        assert d.elapsed == round(d.reward * 10)
    for e in trace.ends:
        assert e.elapsed == round(e.final[2] * 10)
    shown = ends(trace)
    ref = reference_episodes(TaskSpec(perception="full"), 13, shown[-1][0])
    assert [(num, end, reason) for num, end, reason, k2 in ref if k2] == [s[:3] for s in shown]
    assert driver.skipped_total == len(ref) - len(shown)  # the others: keeper 2 never decided


@pytest.mark.parametrize("teammates", ["nope", "wrong_length"])
def test_learner_mode_refuses_bad_teammates(teammates):
    spec = teammates if teammates == "nope" else [HandCodedAgent(3, 2)] * 2
    with pytest.raises(ConfigError, match=r"^teammates:"):
        KeepawayEnv(mode="learner", learner=2, teammates=spec, perception="full").reset(seed=0)


# -- 6. bad input ------------------------------------------------------------------------------------
def game_state(game: Game) -> dict[str, np.ndarray]:
    """Copies of every array of a Game and its World."""
    out = {f"world.{k}": v.copy() for k, v in vars(game.world).items() if isinstance(v, np.ndarray)}
    out.update({f"game.{k}": v.copy() for k, v in vars(game).items() if isinstance(v, np.ndarray)})
    return out


def assert_state_unchanged(before: dict, game: Game) -> None:
    after = game_state(game)
    assert before.keys() == after.keys()
    for k in before:
        np.testing.assert_array_equal(before[k], after[k], err_msg=k)


def assert_same_future(driver, twin, n_decisions: int = 40) -> None:
    """The driver that got bad input plays on exactly as a twin that did not."""
    assert signature(run(driver, random_policy(5), n_decisions=n_decisions)) == \
        signature(run(twin, random_policy(5), n_decisions=n_decisions))


BAD_ACTIONS = [(3, "out of range"), (-1, "out of range"), (np.array([0, 1]), "shape"), (0.5, "dtype"),
               (True, "dtype"), ("1", "dtype")]


def test_gym_env_refuses_bad_actions_without_changing_state():
    driver, twin = make_driver("gym"), make_driver("gym")
    driver.reset(3)
    twin.reset(3)
    before = game_state(driver.env.game)
    for action, what in BAD_ACTIONS:
        with pytest.raises(ValueError, match=f"^action: .*{what}"):
            driver.env.step(action)
        assert_state_unchanged(before, driver.env.game)
    assert_same_future(driver, twin)


def test_gym_env_step_before_reset_and_after_the_end():
    env = KeepawayEnv(perception="full")
    with pytest.raises(RuntimeError, match="reset"):
        env.step(0)
    env.reset(seed=0)
    done = False
    while not done:
        _, _, terminated, truncated, _ = env.step(0)
        done = terminated or truncated
    before = game_state(env.game)
    with pytest.raises(RuntimeError, match="reset"):
        env.step(0)
    assert_state_unchanged(before, env.game)


@pytest.mark.parametrize("actions,what", [(np.zeros(3, dtype=np.int64), "shape"),
                                          (np.zeros((4, 1), dtype=np.int64), "shape"),
                                          (np.zeros(4), "dtype"), (np.zeros(4, dtype=bool), "dtype"),
                                          (np.array([0, 1, 3, 0]), "out of range"),
                                          (np.array([0, -1, 0, 0]), "out of range")])
def test_vector_env_refuses_bad_actions_without_changing_state(actions, what):
    driver, twin = make_driver("vector"), make_driver("vector")
    driver.reset(3)
    twin.reset(3)
    before = game_state(driver.env.game)
    with pytest.raises(ValueError, match=what):
        driver.env.step(actions)
    assert_state_unchanged(before, driver.env.game)
    assert_same_future(driver, twin)


def test_vector_env_step_before_reset():
    with pytest.raises(RuntimeError, match="reset"):
        KeepawayVectorEnv(2, perception="full").step(np.zeros(2, dtype=np.int64))


def test_aec_env_refuses_bad_actions_and_live_actions_for_dead_agents():
    driver, twin = make_driver("aec"), make_driver("aec")
    driver.reset(3)
    twin.reset(3)
    env = driver.env
    selected, infos = env.agent_selection, {a: dict(i) for a, i in env.infos.items()}
    for action, what in BAD_ACTIONS:
        with pytest.raises(ValueError, match=what):
            env.step(action)
        assert env.agent_selection == selected
        assert env.infos.keys() == infos.keys() and all(env.infos[a]["cycle"] == infos[a]["cycle"] for a in infos)
    assert_same_future(driver, twin)
    # play to the end of an episode, then a dead agent may only step with None
    while not any(env.terminations.values()):
        env.step(0)
    agents = list(env.agents)
    with pytest.raises(ValueError, match="None"):
        env.step(0)
    assert env.agents == agents
    for _ in agents:
        env.step(None)
    assert env.agents == []
    with pytest.raises(RuntimeError, match="reset"):
        env.step(None)


def test_parallel_env_refuses_bad_action_dicts():
    driver, twin = make_driver("parallel"), make_driver("parallel")
    driver.reset(3)
    twin.reset(3)
    env = driver.env
    deciding = [a for a in env.possible_agents if driver.infos[a]["deciding"]]
    full = dict.fromkeys(env.possible_agents, 0)
    bad = {
        "no action for": {a: 0 for a in env.possible_agents if a != deciding[0]},
        "is not an agent": {**full, "keeper_9": 0},
        "out of range": {**full, deciding[0]: 3},
    }
    for what, actions in bad.items():
        with pytest.raises(ValueError, match=what):
            env.step(actions)
    assert_same_future(driver, twin)
    env.reset(seed=0)
    terms = {}
    while not any(terms.values()):
        _, _, terms, _, _ = env.step(dict.fromkeys(env.possible_agents, 0))
    assert env.agents == []
    with pytest.raises(RuntimeError, match="reset"):
        env.step(dict.fromkeys(env.possible_agents, 0))


@pytest.mark.parametrize("make,kwargs,name", [
    (KeepawayEnv, {"mode": "bogus"}, "mode"),
    (KeepawayEnv, {"mode": "learner", "learner": 0}, "learner"),
    (KeepawayEnv, {"mode": "learner", "learner": 4}, "learner"),
    (KeepawayEnv, {"mode": "learner", "learner": True}, "learner"),
    (KeepawayEnv, {"reward_unit": "minutes"}, "reward_unit"),
    (KeepawayVectorEnv, {"reward_unit": "minutes"}, "reward_unit"),
    (aec_env, {"reward_unit": "minutes"}, "reward_unit"),
    (parallel_env, {"reward_unit": "minutes"}, "reward_unit"),
    (KeepawayEnv, {"colour": "red"}, "colour"),
    (KeepawayVectorEnv, {"colour": "red"}, "colour"),
    (aec_env, {"colour": "red"}, "colour"),
    (parallel_env, {"colour": "red"}, "colour"),
    (lambda **kw: gymnasium.make("keepaway_bench/Keepaway-4v3-v0", **kw), {"colour": "red"}, "colour"),
    (KeepawayVectorEnv, {"autoreset_mode": "Disabled"}, "autoreset_mode"),
    (KeepawayEnv, {"mode": "learner", "teammates": "sarsa"}, "teammates"),
])
def test_bad_configuration_raises_config_error_naming_the_field(make, kwargs, name):
    with pytest.raises(ConfigError, match=rf"^{name}:"):
        make(**kwargs)


# -- 7. reward units ---------------------------------------------------------------------------------
@pytest.mark.parametrize("kind", KINDS)
def test_reward_unit_cycles_is_ten_times_seconds(kind):
    """Rewards in cycles are 10x those in seconds, integers, for the same seed and actions (§3.2)."""
    seconds = replay(make_driver(kind, reward_unit="seconds"), 2, random_policy(2), n_episodes=3)
    cycles = replay(make_driver(kind, reward_unit="cycles"), 2, random_policy(2), n_episodes=3)
    assert_same_play(seconds, cycles)

    def flat(trace):
        finals = [v for e in trace.ends for v in (e.final.values() if isinstance(e.final, dict) else [e.final])]
        return np.array([d.reward for d in trace.decisions] + finals)

    s, c = flat(seconds), flat(cycles)
    assert c.sum() > 0
    np.testing.assert_array_equal(c, np.round(c))
    np.testing.assert_allclose(c, 10 * s, rtol=0, atol=1e-9)
    if kind in ("gym", "vector", "vector_next"):
        assert_team_rewards(cycles, unit=1.0)
        assert all(d.elapsed == d.reward for d in cycles.decisions)
        assert all(e.elapsed == e.final for e in cycles.ends)
    else:
        assert_keeper_rewards(cycles, keepers=range(1, N_KEEPERS + 1), unit=1.0)


# -- 8. several keepers deciding in one cycle --------------------------------------------------------------
@pytest.mark.parametrize("perception", ["full", "unrestricted"])
def test_several_keepers_deciding_in_one_cycle(perception):
    """§13: keepers at decision points in the same cycle are presented one step each in increasing
    uniform number; the step between them has 0 elapsed cycles and team reward 0 (shared mode), while
    in the per-keeper convention each still gets the time since its own previous decision."""
    seed = MULTI_DECISION_SEEDS[perception]
    env = KeepawayEnv(perception=perception, **MULTI_DECISION_TASK)
    obs, info = env.reset(seed=seed)
    pick = random_policy(seed)
    found = None
    for _ in range(2000):
        prev = info
        obs, reward, terminated, truncated, info = env.step(pick(None))
        if terminated or truncated:
            obs, info = env.reset()
        elif info["elapsed_cycles"] == 0:
            found = (prev, info, reward)
            break
    assert found is not None, "no cycle with two deciding keepers in 2000 decisions"
    first, second, reward = found
    assert second["cycle"] == first["cycle"] and second["episode_number"] == first["episode_number"]
    assert second["keeper"] > first["keeper"]
    assert reward == 0.0
    # the same cycle through the AEC env: both keepers selected one after the other
    aec = replay(make_driver("aec", perception, **MULTI_DECISION_TASK), seed, random_policy(seed), n_decisions=2000)
    at_cycle = [d for d in aec.decisions if (d.episode, d.cycle) == (first["episode_number"], first["cycle"])]
    assert [d.keeper for d in at_cycle] == [first["keeper"], second["keeper"]]


# -- 9. reset in mid-episode ---------------------------------------------------------------------------------
@pytest.mark.parametrize("kind", KINDS)
def test_reset_in_mid_episode_abandons_it_on_the_same_clock(kind):
    """§3.2: a reset() without seed in mid-episode starts the next episode on the same global clock:
    the episode number goes up, the cycle does not go back, the new episode starts at the reset."""
    driver = make_driver(kind)
    trace = replay(driver, 6, random_policy(6), n_decisions=4)
    assert not trace.ends
    at_reset = driver.pending()[0]  # presented, not acted on
    assert at_reset.cycle > trace.decisions[-1].cycle
    driver.reset(None)
    new = driver.pending()[0]
    assert new.episode == at_reset.episode + 1
    assert new.cycle >= at_reset.cycle
    assert new.reward == 0.0
    after = run(driver, random_policy(7), n_episodes=1)
    end = after.ends[0]
    assert end.episode == new.episode
    assert end.end - end.duration == at_reset.cycle  # the abandoned episode's time is not in the new one
