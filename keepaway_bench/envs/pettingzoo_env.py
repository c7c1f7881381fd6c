"""PettingZoo environments: one agent per keeper, ``keeper_1`` .. ``keeper_n`` (spec §13).

Both use the per-keeper reward convention of the reference learner: at its decision a keeper gets
the time since its own previous decision, and at the episode end every keeper gets the time since
its last decision (0 if it did not decide). Observations, actions and info are those of
:class:`~keepaway_bench.envs.gym_env.KeepawayEnv`.

* :class:`KeepawayAECEnv`: ``agent_selection`` is the keeper that must decide; keepers at decision
  points in the same cycle are selected one after the other in increasing uniform number.
* :class:`KeepawayParallelEnv`: every keeper is present for the whole episode (PettingZoo's rule:
  an agent leaves only by terminating); each step, the keepers at a decision point act together.
  ``info[agent]["deciding"]`` says which; their ``action_mask`` allows every action, the others'
  allows only 0 and their actions are ignored.

Info keys are fixed and numeric (for TorchRL): ``cycle``, ``episode_number``, ``episode_cycles``, ``keeper``,
``deciding``, ``action_mask``, ``reason`` (0 while running; 1 'o', 2 't', 3 'x' at the end) and
``duration`` (cycles, at the end).

The AEC env is not ``is_parallelizable``: PettingZoo's ``aec_to_parallel`` steps every live agent once per
parallel step, each while it is ``agent_selection``, which here is only ever a deciding keeper (the
others are not selected, yet stay in ``agents`` until the episode ends). :class:`KeepawayParallelEnv` is
the parallel view of the same game: the same seed and actions give the same play (tests/envs/test_envs.py).
"""

from __future__ import annotations

from typing import Any, Callable

import numpy as np
from gymnasium import spaces
from pettingzoo import AECEnv, ParallelEnv

from ..game import Episode, Game, saved_array
from ..sim.world import REASON_CHARS
from ..task import TaskSpec
from .common import check_action, check_render_mode, check_seed, make_task, observation_space, reward_scale


REASON_CODES = {c: code for code, c in REASON_CHARS.items()}  # 'o' 1, 't' 2, 'x' 3


class _KeeperField:
    """One field with per-keeper rewards, presented one decision cycle at a time (shared by both envs)."""

    def __init__(self, task: TaskSpec, reward_unit: str, on_episode_end: Callable[[Episode], None] | None = None,
                 field: int = 0) -> None:
        self.task = task
        self.on_episode_end, self.field = on_episode_end, field
        self.n = task.keepers
        self.scale = reward_scale(reward_unit)
        self.agents = [f"keeper_{k + 1}" for k in range(self.n)]
        self.game: Game | None = None
        self.obs = np.zeros((self.n, task.n_features), dtype=np.float32)
        self.deciders: list[int] = []  # keepers of the current decision cycle, increasing number
        self.reward = np.zeros(self.n)  # this cycle's per-keeper rewards (unit applied)
        self.episode: Episode | None = None  # the ended episode, after the last cycle

    def start(self, seed: int | None, fallback_seed: int, in_episode: bool) -> None:
        """New fields for a seed; otherwise continue on the same fields (abandoning a running episode)."""
        if seed is not None or self.game is None:
            self.game = Game(self.task, seed if seed is not None else fallback_seed, first_field=self.field,
                             on_episode_end=self.on_episode_end)
        elif in_episode:
            self.game.restart(0)
        self.obs[:] = 0.0
        while not self.next_cycle():  # an episode with no decision is played and skipped
            self.obs[:] = 0.0

    def act(self, actions: dict[int, int]) -> None:
        g = self.game
        ks = np.array(sorted(actions), dtype=np.int64)
        g.act(np.zeros(len(ks), dtype=np.int64), ks, np.array([actions[k] for k in ks], dtype=np.int64))

    def next_cycle(self) -> bool:
        """Advance to the next decision cycle and present its keepers (True), or to the episode end (False)."""
        g = self.game
        g.advance()
        self.reward[:] = 0.0
        if g.ended[0]:
            self.episode = g.episodes[0]
            self.reward[:] = g.final_keeper[0] * self.scale
            self.deciders = []
            return False
        ks = np.flatnonzero(g.pending[0])
        d = g.begin(np.zeros(len(ks), dtype=np.int64), ks)
        self.obs[ks] = d.obs
        self.reward[ks] = d.keeper_reward * self.scale
        self.deciders = [int(k) for k in ks]
        return True

    def info(self, k: int, deciding: bool) -> dict:
        """The same numeric keys on every step (TorchRL's PettingZooWrapper needs a fixed info spec):
        ``reason`` is 0 while the episode runs, then 1 'o', 2 't', 3 'x'; ``duration`` 0, then the
        episode's duration in cycles."""
        if self.deciders:
            info = self.game.info(0)
            info.update(reason=0, duration=0)
        else:
            ep = self.episode
            info = {"cycle": ep.end, "episode_number": ep.number, "episode_cycles": ep.duration,
                    "reason": REASON_CODES[ep.reason], "duration": ep.duration}
        mask = np.ones(self.n, dtype=np.int8)
        if not deciding:
            mask[1:] = 0
        info.update(keeper=k + 1, deciding=deciding, action_mask=mask)
        return info


class _Keepers:
    """What both PettingZoo envs share: the task, the field, agent names and the (one) spaces object each."""

    def _setup(self, task: TaskSpec | None, reward_unit: str, render_mode: str | None,
               task_kwargs: dict[str, Any], on_episode_end: Callable[[Episode], None] | None = None,
               field: int = 0) -> None:
        self.render_mode = check_render_mode(render_mode, self.metadata)
        self.task = make_task(task, task_kwargs, type(self))
        self._field = _KeeperField(self.task, reward_unit, on_episode_end, field)
        self.possible_agents = list(self._field.agents)
        self._index = {a: k for k, a in enumerate(self.possible_agents)}
        self._obs_space = observation_space(self.task)
        self._act_space = spaces.Discrete(self.task.keepers)

    def observation_space(self, agent: str) -> spaces.Box:
        return self._obs_space

    def action_space(self, agent: str) -> spaces.Discrete:
        return self._act_space


class KeepawayAECEnv(_Keepers, AECEnv):
    """Keepaway as an AEC game of the n keepers (module docstring). Arguments as KeepawayEnv:
    ``task`` or TaskSpec fields, ``reward_unit`` (`seconds` or `cycles`), ``render_mode`` (None only);
    any other keyword raises a TypeError. Not ``is_parallelizable`` (module docstring): use
    :class:`KeepawayParallelEnv`."""

    metadata = {"name": "keepaway_v0", "render_modes": [], "is_parallelizable": False}

    def __init__(self, task: TaskSpec | None = None, reward_unit: str = "seconds", render_mode: str | None = None,
                 **task_kwargs: Any) -> None:
        super().__init__()
        self._setup(task, reward_unit, render_mode, task_kwargs)
        self._queue: list[int] = []
        self._running = False  # an episode is in play
        self.agents = []

    def reset(self, seed: int | None = None, options: dict | None = None) -> None:
        seed = check_seed(seed)  # options are taken and ignored: PettingZoo's api_test passes arbitrary ones
        rng = np.random.default_rng(seed)
        self._field.start(seed, int(rng.integers(2**62)), self._running)
        self._running = True
        self.agents = list(self.possible_agents)
        self.rewards = dict.fromkeys(self.agents, 0.0)
        self._cumulative_rewards = dict.fromkeys(self.agents, 0.0)
        self.terminations = dict.fromkeys(self.agents, False)
        self.truncations = dict.fromkeys(self.agents, False)
        self._begin_cycle()

    def observe(self, agent: str) -> np.ndarray:
        return self._field.obs[self._index[agent]].copy()

    def step(self, action: Any) -> None:
        agent = self.agent_selection
        if not self.agents:
            raise RuntimeError("step: the episode has ended; call reset() first")
        if self.terminations[agent] or self.truncations[agent]:
            self._was_dead_step(action)
            return
        k = self._index[agent]
        a = check_action(action, self.task.keepers)
        f = self._field
        f.act({k: a})
        self._cumulative_rewards[agent] = 0.0
        self._queue.pop(0)
        self.rewards = dict.fromkeys(self.agents, 0.0)
        if self._queue:
            self.agent_selection = self.possible_agents[self._queue[0]]
            self._set_infos()
        elif f.next_cycle():
            self._begin_cycle()
            return
        else:  # the episode ended: every keeper gets its final reward (§13)
            done = f.episode.reason != "x"
            for a_ in self.agents:
                self.rewards[a_] = float(f.reward[self._index[a_]])
                self.terminations[a_] = done
                self.truncations[a_] = not done
            self.infos = {a_: f.info(self._index[a_], False) for a_ in self.agents}
            self.agent_selection = self.agents[0]
            self._running = False
        self._accumulate_rewards()

    def _begin_cycle(self) -> None:
        f = self._field
        self._queue = list(f.deciders)
        self.rewards = {a: float(f.reward[self._index[a]]) for a in self.agents}
        self.agent_selection = self.possible_agents[self._queue[0]]
        self._set_infos()
        self._accumulate_rewards()

    def _set_infos(self) -> None:
        sel = self._index[self.agent_selection]
        self.infos = {a: self._field.info(self._index[a], self._index[a] == sel) for a in self.agents}


class KeepawayParallelEnv(_Keepers, ParallelEnv):
    """Keepaway as a parallel game of the n keepers (module docstring). Arguments as KeepawayAECEnv, and:
    ``on_episode_end``, called with every episode the field plays (:class:`~keepaway_bench.game.Episode`,
    also those without a decision); ``field``, which field of a reset seed the env plays (``Game``'s
    ``first_field``, spec §2.3: envs of one seed and fields 0..B-1 are a batch of independent fields).

    ``state()`` is PettingZoo's global state (``state_space``): the true positions of every player
    (keepers 1..n, then takers 1..m) and the ball's position and velocity, in the region's fixed frame
    (origin at its centre, metres divided by its longer side, the ball's velocity in metres per cycle),
    whatever the perception mode: the input of MAPPO's centralised critic (algorithms/marl.py)."""

    metadata = {"name": "keepaway_v0", "render_modes": []}

    def __init__(self, task: TaskSpec | None = None, reward_unit: str = "seconds", render_mode: str | None = None,
                 on_episode_end: Callable[[Episode], None] | None = None, field: int = 0,
                 **task_kwargs: Any) -> None:
        if isinstance(field, bool) or not isinstance(field, int) or field < 0:
            raise ValueError(f"field: {field!r} is not allowed; allowed: integers >= 0")
        self._setup(task, reward_unit, render_mode, task_kwargs, on_episode_end, field)
        self.agents: list[str] = []
        self._ended = True
        p = self.task.keepers + self.task.takers
        self.state_space = spaces.Box(-np.inf, np.inf, (2 * p + 4,), dtype=np.float32)

    def state(self) -> np.ndarray:
        """The global state (class docstring); RuntimeError before the first reset."""
        if self._field.game is None:
            raise RuntimeError("state: reset() was not called")
        w = self._field.game.world
        scale = float(max(self.task.length, self.task.width))
        return np.concatenate([w.players[0, :, :2].ravel() / scale, w.ball[0, :2] / scale,
                               w.ball[0, 2:4]]).astype(np.float32)

    # -- state, for checkpoints ------------------------------------------------------------------
    def state_arrays(self) -> dict[str, np.ndarray]:
        """The env's state between two steps (its field and bookkeeping): an env of the same task and
        field given them with :meth:`load_state` plays on exactly as this one does (a learner's resume)."""
        f = self._field
        if f.game is None:
            raise RuntimeError("state_arrays: reset() was not called; there is no state yet")
        deciders = np.zeros(self.task.keepers, dtype=np.bool_)
        deciders[f.deciders] = True
        return {**f.game.state_arrays(), "env_obs": f.obs.copy(), "env_reward": f.reward.copy(),
                "env_deciders": deciders, "env_ended": np.array(self._ended)}

    def load_state(self, arrays: Any) -> None:
        """Continue from :meth:`state_arrays` (KeyError or ValueError naming a missing or mis-shaped array)."""
        f = self._field
        own = {k: saved_array(arrays, k, like) for k, like in (
            ("env_obs", f.obs), ("env_reward", f.reward), ("env_deciders", np.zeros(self.task.keepers, dtype=np.bool_)),
            ("env_ended", np.array(self._ended)))}
        if f.game is None:
            f.game = Game(self.task, 0, first_field=f.field, on_episode_end=f.on_episode_end)
        f.game.load_state(arrays)
        f.obs[:], f.reward[:] = own["env_obs"], own["env_reward"]
        f.deciders = [int(k) for k in np.flatnonzero(own["env_deciders"])]
        self._ended = bool(own["env_ended"])
        self.agents = [] if self._ended else list(self.possible_agents)

    def reset(self, seed: int | None = None, options: dict | None = None) -> tuple[dict, dict]:
        seed = check_seed(seed)  # options are taken and ignored: PettingZoo's api_test passes arbitrary ones
        rng = np.random.default_rng(seed)
        self._field.start(seed, int(rng.integers(2**62)), not self._ended)
        self._ended = False
        self.agents = list(self.possible_agents)
        return self._observations(), self._infos()

    def step(self, actions: dict[str, Any]) -> tuple[dict, dict, dict, dict, dict]:
        if self._ended:
            raise RuntimeError("step: the episode has ended or reset() was not called; call reset() first")
        f = self._field
        unknown = sorted(set(actions) - set(self.agents))
        if unknown:
            raise ValueError(f"actions: {unknown[0]!r} is not an agent; agents: {', '.join(self.agents)}")
        missing = [self.possible_agents[k] for k in f.deciders if self.possible_agents[k] not in actions]
        if missing:
            raise ValueError(f"actions: no action for {missing[0]}, which is at a decision point")
        checked = {self._index[a]: check_action(v, self.task.keepers) for a, v in actions.items()}
        f.act({k: checked[k] for k in f.deciders})
        alive = f.next_cycle()
        obs = self._observations()
        rewards = {a: float(f.reward[self._index[a]]) for a in self.agents}
        infos = self._infos()
        if alive:
            terms = dict.fromkeys(self.agents, False)
            truncs = dict.fromkeys(self.agents, False)
        else:
            done = f.episode.reason != "x"
            terms = dict.fromkeys(self.agents, done)
            truncs = dict.fromkeys(self.agents, not done)
            self.agents = []
            self._ended = True
        return obs, rewards, terms, truncs, infos

    def _observations(self) -> dict:
        return {a: self._field.obs[self._index[a]].copy() for a in self.possible_agents}

    def _infos(self) -> dict:
        f = self._field
        return {a: f.info(self._index[a], self._index[a] in f.deciders) for a in self.possible_agents}
