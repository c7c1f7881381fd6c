"""The gymnasium environment: keepaway as a single-agent SMDP (spec §13)."""

from __future__ import annotations

from typing import Any, Callable

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from ..game import Decisions, Episode, Game
from ..task import ConfigError, TaskSpec
from .common import (check_action, check_options, check_render_mode, check_seed, check_teammates, end_info, env_state,
                     load_env_state, make_task, make_teammates, observation_space, reward_scale)

MODES = ("shared", "learner")


class KeepawayEnv(gym.Env):
    """RoboCup keepaway (Stone, Sutton & Kuhlmann 2005): n keepers keep the ball from m takers.

    The simulator runs every fixed behaviour inside (takers, keepers off the ball); the agent acts
    only at decision points: a keeper that believes the ball kickable (§9.2, §13). One ``step`` is one
    decision, and the SMDP time between decisions is in the reward and in ``info["elapsed_cycles"]``.

    ## Modes

    | mode | who the agent decides for | reward of a step |
    |---|---|---|
    | `shared` (default) | whichever keeper has the ball (one policy for all keepers) | team convention: time since the previous decision point of any keeper |
    | `learner` | keeper ``learner`` only; the others follow ``teammates`` (a registered policy such as `handcoded`, or n agent objects) | per-keeper convention: time since this keeper's previous decision |

    Several keepers can be at decision points in the same cycle; they are presented one step each,
    in increasing uniform number, and act together (the steps between them have 0 elapsed time).

    ## Observation

    `Box(0, inf, (4n+2m-3,), float32)`: the deciding keeper's state variables (§10), computed from its
    own beliefs (§7): for 3v2, dist(K1,C), dist(K1,K2..K3), dist(K1,T1..T2), dist(K2..K3,C),
    dist(T1..T2,C), min_j dist(K2..K3,Tj), min_j ang(K2..K3,K1,Tj) (degrees, in [0, 180]).

    ## Actions

    `Discrete(n)`: 0 = hold the ball; a = pass to the a-th closest teammate (§9.2).

    ## Rewards

    The elapsed time in ``reward_unit`` (`seconds`, default, or `cycles`). The return of a `shared`
    episode is its duration minus the time before the first decision. There is no discount here.

    ## Starting state

    The reset layout of §6.3 (keepers in three corners, takers in the fourth, ball 4 m from the
    keepers' corner); the first observation is the first decision of the episode. An episode that ends
    before the agent's keeper decides is played but not shown (``info["skipped_episodes"]``).

    ## Episode end

    Terminated when the referee ends the episode: the ball leaves the region ('o') or the takers hold
    it for 4 counted cycles ('t') (§6.1). Truncated only when ``max_episode_cycles`` is set ('x').
    The observation returned at the end is the last decision's (no state is computed at the end).

    ## Info

    ``cycle`` (global), ``episode_number``, ``episode_cycles``, ``keeper`` (uniform number of the
    deciding keeper), ``elapsed_cycles``, ``skipped_episodes`` (episodes played without a decision of
    the agent's keeper before this observation); at the end ``reason`` ('o', 't', 'x') and ``duration``.
    (``info["episode"]`` is left to SB3's Monitor, which reserves it.)

    ## Arguments

    ``task`` (a TaskSpec) or TaskSpec fields as keywords (``keepers``, ``takers``, ``length``,
    ``width``, ``profile``, ``perception``, ...); ``mode``; ``learner`` (learner mode: uniform number, default 1);
    ``teammates`` (learner mode; default `handcoded`; both are refused in shared mode): a benchmark policy by name (a registered algorithm
    that does not learn, e.g. `handcoded`) or n agent objects, checked when the env is built (a learner's
    name is refused: it would give untrained teammates that learn);
    ``reward_unit``; ``on_episode_end``, called with every episode the field plays
    (:class:`~keepaway_bench.game.Episode`, also those without a decision of the agent); ``render_mode``:
    None only, the env draws nothing (``metadata["render_modes"]`` is empty; ``keepaway-bench render``
    replays a run's episodes). Any other keyword raises a TypeError, as for any Python callable (gymnasium
    tools such as SB3's ``make_vec_env`` and TorchRL's ``GymEnv`` retry without theirs on a TypeError).

    ## Version History

    The suffix of the registered ids (``keepaway_bench/Keepaway-{3v2,4v3,5v4}-v<k>``, ``keepaway_bench.ENV_IDS``)
    names the dynamics. The ids give ``profile`` and ``version`` explicitly, so a change of TaskSpec's
    defaults moves none of them. ``keepaway_bench.task.env_version(task)`` gives the suffix of any task;
    run.json records it as ``env_version`` and the leaderboard as its ``env`` column.

    * v1 (package 0.2.0): ``profile="modern"`` (rcssserver 19's parameters) with ``version=1``: the real
      server's mechanisms, as measured by the validation harness against rcssserver 19.0.0 with the
      keepaway-0.6 players, replace the spec's one at a time. docs/fidelity.md section 5 lists each
      change and its evidence, and the rest of that page the differences still open. It is TaskSpec's
      default, so an env built without ``profile`` and ``version`` plays it too. Version 1 changes
      until issue 16 is closed, so cite the package version and commit with a v1 number.
    * v0: the pre-validation dynamics: the spec's rules (``version=0``) with ``profile="classic"``
      (rcssserver 9.4.5-era parameters). Every result made before version 0.2.0 of the package has version
      0's dynamics (most with the classic profile; the comparisons of docs/fidelity.md use
      ``profile="modern"``), and ``tests/sim/test_v0_dynamics.py`` keeps version 0 playing the episodes
      recorded then.
    """

    metadata = {"render_modes": []}

    def __init__(self, task: TaskSpec | None = None, mode: str = "shared", learner: int | None = None,
                 teammates: Any = None, reward_unit: str = "seconds",
                 on_episode_end: Callable[[Episode], None] | None = None, render_mode: str | None = None,
                 **task_kwargs: Any) -> None:
        self.render_mode = check_render_mode(render_mode, self.metadata)
        self.task = make_task(task, task_kwargs, type(self))
        self._on_episode_end = on_episode_end
        n = self.task.keepers
        if mode not in MODES:
            raise ConfigError(f"mode: {mode!r} is unknown; allowed: {', '.join(MODES)}")
        if mode == "shared":  # options only learner mode honours are refused, not ignored
            for name, value in (("learner", learner), ("teammates", teammates)):
                if value is not None:
                    raise ConfigError(f"{name}: {value!r} is not allowed in mode='shared' (every keeper is the "
                                      f"agent); allowed: None, or mode='learner'")
        learner = 1 if learner is None else learner
        teammates = "handcoded" if teammates is None else teammates
        if mode == "learner" and (isinstance(learner, bool) or not isinstance(learner, int) or not 1 <= learner <= n):
            raise ConfigError(f"learner: {learner!r} is not allowed; allowed: keeper uniform numbers 1..{n}")
        self.mode = mode
        self.learner = learner - 1 if mode == "learner" else -1
        if mode == "learner":
            check_teammates(teammates, self.task, learner - 1)
        self._teammates_spec = teammates
        self._scale = reward_scale(reward_unit)
        self.reward_unit = reward_unit
        self.observation_space = observation_space(self.task)
        self.action_space = spaces.Discrete(n)
        self.game: Game | None = None
        self._teammates: list = []
        self._keeper = -1  # the keeper whose action the next step carries
        self._cycle = 0  # cycle of that keeper's decision
        self._obs = np.zeros(self.task.n_features, dtype=np.float32)
        self._active = False
        self._skipped = 0

    # -- gymnasium API ------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[np.ndarray, dict]:
        seed = check_seed(seed)
        check_options(options)
        super().reset(seed=seed)
        if seed is not None or self.game is None:
            s = seed if seed is not None else int(self.np_random.integers(2**62))
            self.game = Game(self.task, s, on_episode_end=self._on_episode_end)
            if self.mode == "learner":
                self._teammates = make_teammates(self._teammates_spec, self.task, s)
        elif self._active:
            self.game.restart(0)
        self._skipped = 0
        while True:
            d = self._to_decision()
            if d is not None:
                break
            self._skipped += 1
        self._active = True
        return self._present(d), self._info(0)

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict]:
        if not self._active:
            raise RuntimeError("step: the episode has ended or reset() was not called; call reset() first")
        a = check_action(action, self.task.keepers)
        g = self.game
        g.act(np.array([0]), np.array([self._keeper]), np.array([a]))
        self._skipped = 0
        d = self._to_decision()
        if d is None:  # the episode ended (§6.1)
            ep = g.episodes[0]
            cycles = g.final_keeper[0, self.learner] if self.mode == "learner" else g.final_team[0]
            info = end_info(ep, self._keeper + 1, ep.end - self._cycle)
            self._active = False
            return self._obs.copy(), float(cycles) * self._scale, ep.reason != "x", ep.reason == "x", info
        reward = d.keeper_reward[0] if self.mode == "learner" else d.team_reward[0]
        elapsed = int(d.cycle[0]) - self._cycle
        obs = self._present(d)
        return obs, float(reward) * self._scale, False, False, self._info(elapsed)

    # -- state, for checkpoints ------------------------------------------------------------------
    _OWN_STATE = ("_keeper", "_cycle", "_obs", "_active", "_skipped")

    def state_arrays(self) -> dict[str, np.ndarray]:
        """The env's state between two steps, as named arrays (its fields' simulator state and the
        decision bookkeeping): a `shared`-mode env given them with :meth:`load_state` plays on exactly as
        this one does. A framework learner's checkpoint saves it (docs/training.md, "Resume"). Only in
        `shared` mode: a `learner`-mode env's teammates keep their own state."""
        if self.mode != "shared":
            raise RuntimeError("state_arrays: only a mode='shared' env can be saved (the teammates of "
                               "mode='learner' keep their own state)")
        return env_state(self, self._OWN_STATE)

    def load_state(self, arrays: Any) -> None:
        """Continue from :meth:`state_arrays` of an env of the same task (KeyError or ValueError naming a
        missing or mis-shaped array)."""
        if self.mode != "shared":
            raise RuntimeError("load_state: only a mode='shared' env can be restored")
        load_env_state(self, arrays, self._OWN_STATE,
                       lambda: Game(self.task, 0, on_episode_end=self._on_episode_end))

    # -- internals ----------------------------------------------------------------------------
    def _to_decision(self) -> Decisions | None:
        """Play on until the agent's keeper is at a decision point (returned) or the episode ends (None).
        In `learner` mode the teammates' decisions are taken on the way."""
        g = self.game
        one = np.array([0])
        while True:
            if not g.pending[0].any():
                g.advance()
                if g.ended[0]:
                    if self.mode == "learner":
                        for k in np.flatnonzero(g.keeper_decided[0]):
                            if k != self.learner:
                                self._teammates[k].end_episode(float(g.final_keeper[0, k]))
                    return None
            d = g.begin(one)
            k = int(d.keeper[0])
            if self.mode == "shared" or k == self.learner:
                return d
            agent = self._teammates[k]
            a = agent.start_episode(d.obs[0]) if d.first[0] else agent.step(float(d.keeper_reward[0]), d.obs[0])
            g.act(one, d.keeper, np.array([check_action(a, self.task.keepers)]))

    def _present(self, d: Decisions) -> np.ndarray:
        self._keeper = int(d.keeper[0])
        self._cycle = int(d.cycle[0])
        self._obs = d.obs[0].copy()
        return d.obs[0]

    def _info(self, elapsed: int) -> dict:
        info = self.game.info(0)
        info.update(keeper=self._keeper + 1, elapsed_cycles=int(elapsed), skipped_episodes=self._skipped)
        return info
