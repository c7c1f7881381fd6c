"""SMDP bookkeeping shared by every interface (spec §9.2, §13; DESIGN.md §3).

:class:`Game` holds B fields of one task and the decision interface of §13 over them, as numpy
arrays so that one call serves one field or a batch:

* :meth:`Game.advance` runs the fields that wait for nothing to their next event: a cycle with
  keepers at decision points (``pending``) or the end of an episode (``ended``).
* :meth:`Game.begin` presents the next pending keeper of each field, in increasing uniform-number
  order (§13): its observation, the cycles since its own previous decision (per-keeper reward) and
  since the previous decision point of any keeper (team reward).
* :meth:`Game.act` records that keeper's action. When every pending keeper of a field has acted,
  their commands take effect together at the field's next :meth:`advance`.
* At an episode end, :attr:`final_keeper` holds each keeper's final reward (t_end - its last decision,
  0 if it did not decide) and :attr:`final_team` the team's (t_end - the last decision point).

All rewards here are in cycles. :meth:`Game.run` drives one agent per keeper (the paper's
independent learners) or a native compiled policy on top of the same bookkeeping; the gymnasium,
PettingZoo and vector environments in ``keepaway_bench.envs`` are thin adapters over it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np

from .algorithms.baselines import POLICY_EXTERNAL
from .sim import engine
from .sim.world import (
    CYCLE,
    EP_NUMBER,
    EP_START,
    EV_DECISION,
    EV_END,
    EVENT,
    LAST_END,
    LAST_NUMBER,
    LAST_REASON,
    LAST_START,
    REASON_CHARS,
    World,
    field_seeds,
)
from .task import TaskSpec


@dataclass(frozen=True)
class Episode:
    """One finished episode (spec §3.2, §14.1): cycles on the field's global clock."""

    field: int
    number: int
    start: int
    end: int
    reason: str  # 'o', 't' or 'x'

    @property
    def duration(self) -> int:
        return self.end - self.start


@dataclass(frozen=True)
class Decisions:
    """What :meth:`Game.begin` presents for the fields it was given (arrays over those fields)."""

    fields: np.ndarray  # field indices
    keeper: np.ndarray  # deciding keeper, 0-based
    obs: np.ndarray  # (len, 4n+2m-3) float32 state vectors (§10)
    keeper_reward: np.ndarray  # cycles since this keeper's previous decision; 0 for its first (§13)
    team_reward: np.ndarray  # cycles since the previous decision point of any keeper; 0 for the first
    first: np.ndarray  # bool: the keeper's first decision of the episode
    cycle: np.ndarray  # global cycle of the decision


class Game:
    """B fields of one task with the §13 decision bookkeeping. ``parallel`` spreads fields over cores."""

    def __init__(self, task: TaskSpec, seed: int, batch: int = 1, first_field: int = 0,
                 prm: np.ndarray | None = None, parallel: bool = False) -> None:
        self.task = task
        self.B = batch
        self.n = task.keepers
        self.parallel = parallel
        self._prm = prm
        self.reset(seed, first_field)

    def reset(self, seed: int, first_field: int = 0) -> None:
        """Start afresh: new fields seeded with ``seed`` (spec §2.3), cycle 0, episode 1."""
        B, n = self.B, self.n
        self.world = World(self.task, field_seeds(seed, B, first=first_field), prm=self._prm)
        engine.reset(self.world)
        self.t_dec = np.full((B, n), -1, dtype=np.int64)  # cycle of each keeper's last decision
        self.t_team = np.full(B, -1, dtype=np.int64)  # cycle of the field's last decision point
        self.pending = np.zeros((B, n), dtype=np.bool_)  # keepers at a decision point, not yet acted
        self.ended = np.zeros(B, dtype=np.bool_)  # the last advance of the field ended an episode
        self.final_keeper = np.zeros((B, n), dtype=np.int64)
        self.final_team = np.zeros(B, dtype=np.int64)
        self.keeper_decided = np.zeros((B, n), dtype=np.bool_)  # keepers that decided in the ended episode
        self.episodes: list[Episode | None] = [None] * B  # the episode the last advance ended
        self.last_obs = np.zeros((B, n, self.task.n_features), dtype=np.float32)

    # -- the decision interface ---------------------------------------------------------------
    def waiting(self) -> np.ndarray:
        """(B,) bool: fields with no pending keeper, i.e. ready to advance."""
        return ~self.pending.any(axis=1)

    def advance(self, fields: np.ndarray | None = None) -> None:
        """Advance ``fields`` ((B,) bool; default: every field that waits for no action) to their
        next decision cycle or episode end, and book what they reached."""
        mask = self.waiting() if fields is None else np.asarray(fields, dtype=np.bool_)
        if (mask & ~self.waiting()).any():
            b = int(np.flatnonzero(mask & ~self.waiting())[0])
            raise RuntimeError(f"field {b} has keepers waiting for actions; act for them before advancing")
        w = self.world
        engine.advance(w, POLICY_EXTERNAL, parallel=self.parallel, fields=mask)
        ev = w.fi[:, EVENT]
        dec = mask & (ev == EV_DECISION)
        self.pending[dec] = w.decide[dec] == 1
        self.ended = mask & (ev == EV_END)
        for b in np.flatnonzero(self.ended):
            self._book_end(int(b))

    def _book_end(self, b: int) -> None:
        """Final rewards of the episode field b just ended (§9.2, §13), then clear its bookkeeping."""
        fi = self.world.fi[b]
        t_end = int(fi[LAST_END])
        self.keeper_decided[b] = self.t_dec[b] >= 0
        self.final_keeper[b] = np.where(self.keeper_decided[b], t_end - self.t_dec[b], 0)
        self.final_team[b] = t_end - self.t_team[b] if self.t_team[b] >= 0 else 0
        self.episodes[b] = Episode(b, int(fi[LAST_NUMBER]), int(fi[LAST_START]), t_end,
                                   REASON_CHARS[int(fi[LAST_REASON])])
        self.t_dec[b] = -1
        self.t_team[b] = -1

    def current(self) -> np.ndarray:
        """(B,) the next pending keeper of each field (lowest uniform number first), -1 if none."""
        k = np.argmax(self.pending, axis=1)
        return np.where(self.pending.any(axis=1), k, -1)

    def begin(self, fields: np.ndarray, keepers: np.ndarray | None = None) -> Decisions:
        """Present a pending keeper of each of ``fields`` (indices): by default the next one, or the given
        ``keepers``; book its decision time. Keepers of one cycle all decide from that cycle's beliefs."""
        f = np.asarray(fields, dtype=np.int64)
        k = self.current()[f] if keepers is None else np.asarray(keepers, dtype=np.int64)
        if (k < 0).any() or not self.pending[f, k].all():
            i = int(np.flatnonzero((k < 0) | ~self.pending[f, np.maximum(k, 0)])[0])
            raise RuntimeError(f"field {int(f[i])} has no such keeper at a decision point")
        t = self.world.fi[f, CYCLE]
        first = self.t_dec[f, k] < 0
        keeper_reward = np.where(first, 0, t - self.t_dec[f, k])
        team_reward = np.where(self.t_team[f] < 0, 0, t - self.t_team[f])
        self.t_dec[f, k] = t
        self.t_team[f] = t
        obs = self.world.obs[f, k].astype(np.float32)
        self.last_obs[f, k] = obs
        return Decisions(f, k, obs, keeper_reward, team_reward, first, t)

    def act(self, fields: np.ndarray, keepers: np.ndarray, actions: np.ndarray) -> None:
        """Record the actions of presented keepers. Bad input raises ValueError and changes nothing."""
        f = np.asarray(fields, dtype=np.int64)
        k = np.asarray(keepers, dtype=np.int64)
        a = np.asarray(actions)
        n = self.n
        if a.shape != f.shape:
            raise ValueError(f"actions: shape {a.shape} is not allowed; expected {f.shape}")
        if a.dtype == np.bool_ or not np.issubdtype(a.dtype, np.integer):
            raise ValueError(f"actions: dtype {a.dtype} is not allowed; expected integers 0..{n - 1}")
        bad = (a < 0) | (a >= n)
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise ValueError(f"action: {int(a[i])} for keeper {int(k[i]) + 1} is out of range; allowed: 0..{n - 1}")
        not_pending = ~self.pending[f, k]
        if not_pending.any():
            i = int(np.flatnonzero(not_pending)[0])
            raise ValueError(f"keeper {int(k[i]) + 1} of field {int(f[i])} is not at a decision point")
        self.world.actions[f, k] = a
        self.pending[f, k] = False

    def restart(self, b: int) -> None:
        """Abandon field b's current episode (no record, no rewards) and start the next one (§6.3)."""
        engine.restart_episode(self.world, b)
        self.pending[b] = False
        self.t_dec[b] = -1
        self.t_team[b] = -1

    def info(self, b: int) -> dict:
        """The §13 info of field b now: global cycle, episode number, cycles into the episode."""
        fi = self.world.fi[b]
        return {"cycle": int(fi[CYCLE]), "episode": int(fi[EP_NUMBER]), "episode_cycles": int(fi[CYCLE] - fi[EP_START])}

    # -- agents -------------------------------------------------------------------------------
    def run(self, agents: Sequence[Sequence] | None, policy: int, on_episode: Callable[[Episode], bool]) -> None:
        """Advance until ``on_episode`` returns False for an ended episode.

        agents: for each field a sequence of n agents (keeper 1..n) with POLICY_EXTERNAL, or None
        with a native policy code from ``keepaway_bench.algorithms.baselines``. An agent gets the
        cycles since its own previous decision (§9.2).
        """
        w = self.world
        n = self.n
        if policy == POLICY_EXTERNAL and (agents is None or len(agents) != w.B or any(len(a) != n for a in agents)):
            raise ValueError(f"agents: expected {w.B} sequence(s) of {n} agents (one per keeper) with POLICY_EXTERNAL")
        keep_going = True
        while keep_going:
            if policy != POLICY_EXTERNAL:
                engine.advance(w, policy, parallel=self.parallel)
                for b in range(w.B):
                    self._book_end(b)
                    keep_going = on_episode(self.episodes[b]) and keep_going
                continue
            self.advance()
            for b in np.flatnonzero(self.ended):
                for k in np.flatnonzero(self.keeper_decided[b]):
                    agents[b][k].end_episode(float(self.final_keeper[b, k]))
                keep_going = on_episode(self.episodes[b]) and keep_going
            while self.pending.any():
                d = self.begin(np.flatnonzero(self.pending.any(axis=1)))
                acts = np.empty(len(d.fields), dtype=np.int64)
                for i, (b, k) in enumerate(zip(d.fields, d.keeper)):
                    agent = agents[b][k]
                    a = agent.start_episode(d.obs[i]) if d.first[i] else agent.step(float(d.keeper_reward[i]), d.obs[i])
                    acts[i] = _as_action(a, n, int(k))
                self.act(d.fields, d.keeper, acts)


def _as_action(a: object, n: int, k: int) -> int:
    if isinstance(a, (bool, np.bool_)) or not isinstance(a, (int, np.integer)):
        raise ValueError(f"action: {a!r} from the agent of keeper {k + 1} is not an integer; allowed: 0..{n - 1}")
    if not 0 <= int(a) < n:
        raise ValueError(f"action: {int(a)} from the agent of keeper {k + 1} is out of range; allowed: 0..{n - 1}")
    return int(a)
