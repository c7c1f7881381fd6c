"""A batched gymnasium VectorEnv: B keepaway fields advanced together, one numba call per step (a second
one for the fields that end an episode and run on to the next one's first decision)."""

from __future__ import annotations

from typing import Any, Callable

import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from ..game import Episode, Game
from ..sim import engine
from ..sim.world import CYCLE, EP_NUMBER, EP_START, World, field_seeds
from ..task import ConfigError, TaskSpec
from .common import (check_options, check_render_mode, check_seed, end_info, env_state, load_env_state, make_task,
                     observation_space, reward_scale)

AUTORESET_MODES = (AutoresetMode.SAME_STEP, AutoresetMode.NEXT_STEP)


class KeepawayVectorEnv(VectorEnv):
    """B independent fields of the `shared` :class:`~keepaway_bench.envs.gym_env.KeepawayEnv`.

    ## Seeds

    ``reset(seed=s)`` (an integer) seeds the whole batch: field i gives the same episodes as
    ``Game(task, s, first_field=i)`` (spec §2.3) and field 0 the same as ``KeepawayEnv.reset(seed=s)``.
    (gymnasium's ``SyncVectorEnv`` seeds its env i with s + i instead, so only env 0 agrees.)
    ``reset(seed=[s_0, ..., s_B-1])``, gymnasium's per-env form, gives field i the episodes of
    ``KeepawayEnv.reset(seed=s_i)``: the same as a ``SyncVectorEnv`` of KeepawayEnv reset with that list.

    ## Autoreset

    ``autoreset_mode`` (gymnasium 1.x, https://farama.org/Vector-Autoreset-Mode; also the attribute
    and ``metadata["autoreset_mode"]``):

    * `SAME_STEP` (default: the SB3 adapter and TorchRL's ``GymWrapper`` need it): on a step that ends an
      episode the returned observation is already the first decision of the next episode, the ended
      one's last observation is in ``info["final_obs"]`` and its info in ``info["final_info"]``
      (gymnasium's layout: a dict of batched arrays with ``_key`` masks).
    * `NEXT_STEP` (gymnasium's default, what ``make_vec`` gives in every mode, and what gymnasium's
      vector observation wrappers need): the step that ends an episode returns its last observation
      and end info (``reason``, ``duration``); the next step ignores that field's action and returns
      the next episode's first decision with reward 0, as ``reset`` would.

    Either way a field plays the same episodes. Observations, actions, team rewards and info are
    those of the single env, batched. ``parallel=True`` spreads the fields over all cores (numba
    prange). ``on_episode_end`` is called with every episode a field plays
    (:class:`~keepaway_bench.game.Episode`). ``render_mode``: None only. Other keywords: TaskSpec fields.
    """

    metadata = {"render_modes": [], "autoreset_mode": AutoresetMode.SAME_STEP}

    def __init__(self, num_envs: int = 64, task: TaskSpec | None = None, reward_unit: str = "seconds",
                 parallel: bool = True, on_episode_end: Callable[[Episode], None] | None = None,
                 autoreset_mode: AutoresetMode | str = AutoresetMode.SAME_STEP, render_mode: str | None = None,
                 **task_kwargs: Any) -> None:
        if isinstance(num_envs, bool) or not isinstance(num_envs, int) or num_envs < 1:
            raise ValueError(f"num_envs: {num_envs!r} is not allowed; allowed: integers >= 1")
        self.render_mode = check_render_mode(render_mode, self.metadata)
        self.task = make_task(task, task_kwargs, type(self))
        self.autoreset_mode = _autoreset_mode(autoreset_mode)
        self.metadata = {**type(self).metadata, "autoreset_mode": self.autoreset_mode}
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
        self._ended = np.zeros(num_envs, dtype=np.bool_)  # NEXT_STEP: the field's episode ended last step

    def reset(self, *, seed: int | list[int] | None = None, options: dict | None = None) -> tuple[np.ndarray, dict]:
        """Start all fields: a new batch for a seed (class docstring), else the next episode of every
        field (one in mid-episode is abandoned, §3.2)."""
        check_options(options)
        if isinstance(seed, (list, tuple)):
            if len(seed) != self.num_envs:
                raise ValueError(f"seed: {len(seed)} seeds given; expected {self.num_envs} (one per field) "
                                 "or one integer")
            seed = [check_seed(s, f"seed[{i}]") for i, s in enumerate(seed)]
            if None in seed:
                raise ValueError(f"seed[{seed.index(None)}]: None is not allowed in a list; allowed: integers >= 0")
        else:
            seed = check_seed(seed)
        if seed is None and self.game is None:
            seed = int(np.random.default_rng().integers(2**62))
        if seed is not None:
            self.game = self._new_game(seed)
        else:
            for b in np.flatnonzero(~self._ended):
                self.game.restart(int(b))
        self._ended[:] = False
        ends, _ = self._to_decisions(np.ones(self.num_envs, dtype=np.bool_), stop=self._ended)
        # episodes that end before their first decision are played and skipped (as in KeepawayEnv.reset)
        return self._obs.copy(), self._infos(np.zeros(self.num_envs, dtype=np.int64), ends)

    def step(self, actions: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict]:
        if self.game is None:
            raise RuntimeError("step: reset() was not called")
        a = np.asarray(actions)
        if a.shape != (self.num_envs,):
            raise ValueError(f"actions: shape {a.shape} is not allowed; expected ({self.num_envs},)")
        g = self.game
        restarting = self._ended.copy()  # NEXT_STEP: their actions are ignored, they start the next episode
        live = ~restarting
        g.act(self._all[live], self._keeper[live], a[live])
        prev_cycle = self._cycle.copy()
        last_obs = self._obs.copy()
        prev_keeper = self._keeper.copy()
        next_step = self.autoreset_mode == AutoresetMode.NEXT_STEP
        ends, rewards = self._to_decisions(g.waiting(), stop=live & next_step)
        ended = (ends > 0) & live
        self._ended = ended & next_step
        skipped = np.where(restarting, ends, np.maximum(ends - 1, 0))
        rewards[restarting] = 0.0
        elapsed = np.where(ended | restarting, 0, self._cycle - prev_cycle)
        infos = self._infos(elapsed, skipped)
        terminated = np.zeros(self.num_envs, dtype=np.bool_)
        truncated = np.zeros(self.num_envs, dtype=np.bool_)
        for b in np.flatnonzero(ended):
            ep = self._first_end[b]
            terminated[b] = ep.reason != "x"
            truncated[b] = ep.reason == "x"
            final = end_info(ep, int(prev_keeper[b]) + 1, ep.end - int(prev_cycle[b]))
            if next_step:  # the last observation stays (not presented anew) with the end's info, as KeepawayEnv.step
                infos = self._add_info(infos, final, int(b))
            else:
                infos = self._add_info(infos, {"final_obs": last_obs[b], "final_info": final}, int(b))
        return self._obs.copy(), rewards * self._scale, terminated, truncated, infos

    # -- state, for checkpoints ------------------------------------------------------------------
    _OWN_STATE = ("_keeper", "_cycle", "_obs", "_ended")

    def state_arrays(self) -> dict[str, np.ndarray]:
        """The batch's state between two steps, as named arrays (every field's simulator state and
        decision bookkeeping): an env of the same task and size given them with :meth:`load_state` plays
        on exactly as this one does (a framework learner's checkpoint, docs/training.md "Resume")."""
        return env_state(self, self._OWN_STATE)

    def load_state(self, arrays: Any) -> None:
        """Continue from :meth:`state_arrays` (KeyError or ValueError naming a missing or mis-shaped array)."""
        load_env_state(self, arrays, self._OWN_STATE, lambda: self._new_game(0))

    def _new_game(self, seed: int | list[int]) -> Game:
        """The fields of a seed (class docstring). For a list, field i is field 0 of seed i: Game takes one
        run seed, so its world is rebuilt from those fields' seeds before anything is played, as Game.reset
        builds it."""
        if isinstance(seed, int):
            return Game(self.task, seed, batch=self.num_envs, parallel=self.parallel,
                        on_episode_end=self._on_episode_end)
        game = Game(self.task, seed[0], batch=self.num_envs, parallel=self.parallel,
                    on_episode_end=self._on_episode_end)
        game.world = World(self.task, np.concatenate([field_seeds(s, 1) for s in seed]), prm=game.world.prm)
        engine.reset(game.world)
        return game

    def _to_decisions(self, need: np.ndarray, stop: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Advance the fields in ``need`` until each has a keeper at a decision point; present it. Fields
        in ``stop`` stop instead at their first episode end (NEXT_STEP) and are not presented.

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
            for b in np.flatnonzero(g.ended & need):
                if ends[b] == 0:
                    rewards[b] = g.final_team[b]
                    self._first_end[b] = g.episodes[b]
                ends[b] += 1
            need &= ~g.pending.any(axis=1) & ~(stop & (ends > 0))
        show = self._all[~(stop & (ends > 0))]
        d = g.begin(show)
        rewards[show] += np.where(ends[show] > 0, 0, d.team_reward)
        self._keeper[show] = d.keeper
        self._cycle[show] = d.cycle
        self._obs[show] = d.obs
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


def _autoreset_mode(mode: AutoresetMode | str) -> AutoresetMode:
    """An AutoresetMode or its value ("SameStep", "NextStep"), as SyncVectorEnv takes it."""
    try:
        known = AutoresetMode(mode)
    except ValueError:
        known = None
    if known not in AUTORESET_MODES:
        allowed = ", ".join(f"AutoresetMode.{m.name} ({m.value!r})" for m in AUTORESET_MODES)
        raise ConfigError(f"autoreset_mode: {mode!r} is not supported; allowed: {allowed}")
    return known


def make_vector_env(num_envs: int = 1, autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
                    **kwargs: Any) -> KeepawayVectorEnv:
    """The registered ``vector_entry_point`` of the gymnasium ids: ``gymnasium.make_vec`` gives gymnasium's
    default NEXT_STEP autoreset in "vector_entry_point" mode as it does in "sync" and "async" modes (its
    SyncVectorEnv's default), so the mode does not change the semantics; ``autoreset_mode=`` picks SAME_STEP
    (in "sync" mode: ``vector_kwargs={"autoreset_mode": ...}``)."""
    return KeepawayVectorEnv(num_envs, autoreset_mode=autoreset_mode, **kwargs)
