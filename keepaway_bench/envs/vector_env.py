"""A batched gymnasium VectorEnv: B keepaway fields advanced together, one numba call per step (a second
one for the fields that end an episode and run on to the next one's first decision)."""

from __future__ import annotations

from typing import Any, Callable

import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from ..game import Episode, Game
from ..sim.world import CYCLE, EP_NUMBER, EP_START
from ..task import TaskSpec
from .common import check_render_mode, check_seed, end_info, make_task, observation_space, reward_scale


class KeepawayVectorEnv(VectorEnv):
    """B independent fields of the `shared` :class:`~keepaway_bench.envs.gym_env.KeepawayEnv`.

    Field i gives the same episodes as ``Game(task, seed, first_field=i)`` and field 0 the same as
    ``KeepawayEnv.reset(seed)``. Observations, actions, team rewards and info are those of the single
    env, batched. Autoreset is `SAME_STEP` (gymnasium 1.x): on a step that ends an episode the
    returned observation is already the first decision of the next episode, the ended one's last
    observation is in ``info["final_obs"]`` and its info in ``info["final_info"]`` (gymnasium's
    layout: a dict of batched arrays with ``_key`` masks).
    ``parallel=True`` spreads the fields over all cores (numba prange). ``on_episode_end`` is called with
    every episode a field plays (:class:`~keepaway_bench.game.Episode`). ``render_mode``: None only.
    Other keywords: TaskSpec fields.
    """

    metadata = {"render_modes": [], "autoreset_mode": AutoresetMode.SAME_STEP}

    def __init__(self, num_envs: int = 64, task: TaskSpec | None = None, reward_unit: str = "seconds",
                 parallel: bool = True, on_episode_end: Callable[[Episode], None] | None = None,
                 render_mode: str | None = None, **task_kwargs: Any) -> None:
        if isinstance(num_envs, bool) or not isinstance(num_envs, int) or num_envs < 1:
            raise ValueError(f"num_envs: {num_envs!r} is not allowed; allowed: integers >= 1")
        self.render_mode = check_render_mode(render_mode, self.metadata)
        self.task = make_task(task, task_kwargs, type(self))
        self.num_envs = num_envs
        self._scale = reward_scale(reward_unit)
        self.parallel = parallel
        self._on_episode_end = on_episode_end
        self.single_observation_space = observation_space(self.task)
        self.single_action_space = spaces.Discrete(self.task.keepers)
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)
        self.game: Game | None = None
        self._keeper = np.full(num_envs, -1, dtype=np.int64)
        self._cycle = np.zeros(num_envs, dtype=np.int64)
        self._obs = np.zeros((num_envs, self.task.n_features), dtype=np.float32)
        self._all = np.arange(num_envs)
        self._first_end: list = [None] * num_envs

    def reset(self, *, seed: int | list[int] | None = None, options: dict | None = None) -> tuple[np.ndarray, dict]:
        """Start all fields. ``seed`` seeds the whole batch (field i = field i of that seed)."""
        if isinstance(seed, (list, tuple)):
            raise ValueError("seed: one integer seeds the whole batch (fields get independent streams, §2.3); "
                             "a list of seeds is not supported")
        seed = check_seed(seed)
        if seed is None:
            seed = int(np.random.default_rng().integers(2**62)) if self.game is None else None
        if seed is not None:
            self.game = Game(self.task, int(seed), batch=self.num_envs, parallel=self.parallel,
                             on_episode_end=self._on_episode_end)
        else:
            for b in range(self.num_envs):
                self.game.restart(b)
        ends, _ = self._to_decisions(np.ones(self.num_envs, dtype=np.bool_))
        # episodes that end before their first decision are played and skipped (as in KeepawayEnv.reset)
        return self._obs.copy(), self._infos(np.zeros(self.num_envs, dtype=np.int64), ends)

    def step(self, actions: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict]:
        if self.game is None:
            raise RuntimeError("step: reset() was not called")
        a = np.asarray(actions)
        if a.shape != (self.num_envs,):
            raise ValueError(f"actions: shape {a.shape} is not allowed; expected ({self.num_envs},)")
        g = self.game
        g.act(self._all, self._keeper, a)
        prev_cycle = self._cycle.copy()
        last_obs = self._obs.copy()
        prev_keeper = self._keeper.copy()
        ends, rewards = self._to_decisions(g.waiting())
        ended = ends > 0
        skipped = np.maximum(ends - 1, 0)
        elapsed = np.where(ended, 0, self._cycle - prev_cycle)
        infos = self._infos(elapsed, skipped)
        terminated = np.zeros(self.num_envs, dtype=np.bool_)
        truncated = np.zeros(self.num_envs, dtype=np.bool_)
        for b in np.flatnonzero(ended):
            ep = self._first_end[b]
            terminated[b] = ep.reason != "x"
            truncated[b] = ep.reason == "x"
            final = end_info(ep, int(prev_keeper[b]) + 1, ep.end - int(prev_cycle[b]))
            infos = self._add_info(infos, {"final_obs": last_obs[b], "final_info": final}, int(b))
        return self._obs.copy(), rewards * self._scale, terminated, truncated, infos

    def _to_decisions(self, need: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Advance the fields in ``need`` until each has a keeper at a decision point; present it.

        Returns, per field, the number of episode ends on the way (the first one ends the current
        transition; any later one is an episode without a decision, played and skipped) and the team
        reward in cycles of the transition: the final reward of the first end, else the time since
        the previous decision point. The first ended episode of each field is in ``_first_end``.
        """
        g = self.game
        B = self.num_envs
        need = need.copy()
        rewards = np.zeros(B)
        ends = np.zeros(B, dtype=np.int64)
        while need.any():
            g.advance(need)
            for b in np.flatnonzero(g.ended):
                if ends[b] == 0:
                    rewards[b] = g.final_team[b]
                    self._first_end[b] = g.episodes[b]
                ends[b] += 1
            need &= ~g.pending.any(axis=1)
        d = g.begin(self._all)
        rewards += np.where(ends > 0, 0, d.team_reward)
        self._keeper = d.keeper
        self._cycle = d.cycle
        self._obs = d.obs
        return ends, rewards

    def _infos(self, elapsed: np.ndarray, skipped: np.ndarray) -> dict:
        fi = self.game.world.fi
        mask = np.ones(self.num_envs, dtype=np.bool_)
        out = {"cycle": fi[:, CYCLE].copy(), "episode_number": fi[:, EP_NUMBER].copy(),
               "episode_cycles": fi[:, CYCLE] - fi[:, EP_START], "keeper": self._keeper + 1,
               "elapsed_cycles": elapsed, "skipped_episodes": skipped}
        for k in list(out):
            out["_" + k] = mask
        return out
