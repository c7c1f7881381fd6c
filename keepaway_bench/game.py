"""SMDP bookkeeping shared by every interface (spec §9.2, §13; docs/python.md).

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
from typing import Any, Callable, Mapping, Sequence

import numpy as np
from numba import njit

from .sim import engine
from .sim.native_policy import POLICY_EXTERNAL
from .sim.world import (
    CYCLE,
    DECIDE_POLICY,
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
    """B fields of one task with the §13 decision bookkeeping. ``parallel`` spreads fields over cores.
    ``on_episode_end`` (optional) is called with every episode that ends, in field order per advance
    (a train run's records of a learner that drives an env, docs/training.md)."""

    def __init__(self, task: TaskSpec, seed: int, batch: int = 1, first_field: int = 0,
                 prm: np.ndarray | None = None, parallel: bool = False,
                 on_episode_end: Callable[[Episode], None] | None = None) -> None:
        self.task = task
        self.on_episode_end = on_episode_end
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
        self.decisions = 0  # actions booked by act (and by a fused learner's loop) since this reset

    # -- state, for checkpoints -----------------------------------------------------------------
    # outputs of the last advance, read right after it: a state saved between steps does not need them,
    # and checkpoints written before they were saved lack them
    _ADVANCE_OUTPUTS = ("ended", "final_keeper", "final_team", "keeper_decided", "last_obs")

    def state_arrays(self) -> dict[str, np.ndarray]:
        """Every array of the fields' state and bookkeeping (``world_<name>``, ``game_<name>``, and
        ``game_decisions``): what a checkpoint saves for an exact continuation (load_state)."""
        out = {f"world_{k}": v for k, v in self.world.state_arrays().items()}
        out.update({f"game_{k}": v for k, v in vars(self).items() if isinstance(v, np.ndarray)})
        out["game_decisions"] = np.array(self.decisions, dtype=np.int64)
        return out

    def load_state(self, arrays: Mapping[str, np.ndarray]) -> None:
        """Restore what state_arrays gave (a Game of the same task and batch). A missing array or one of
        another shape or dtype raises KeyError or ValueError naming it; the outputs of the last advance
        and ``game_decisions`` may be missing (an older checkpoint)."""
        for name, dst in self.state_arrays().items():
            optional = name == "game_decisions" or name.removeprefix("game_") in self._ADVANCE_OUTPUTS
            if optional and name not in arrays:
                continue
            src = saved_array(arrays, name, dst)
            if name == "game_decisions":
                self.decisions = int(src)
            else:
                dst[...] = src
        self.episodes = [None] * self.B

    # -- the decision interface ---------------------------------------------------------------
    def waiting(self) -> np.ndarray:
        """(B,) bool: fields with no pending keeper, i.e. ready to advance."""
        return ~self.pending.any(axis=1)

    def advance(self, fields: np.ndarray | None = None, until: int | None = None) -> None:
        """Advance ``fields`` ((B,) bool; default: every field that waits for no action) to their
        next decision cycle or episode end, and book what they reached. ``until`` (a global cycle > 0)
        also stops a field when its clock reaches it (engine.advance's ``until``: nothing pending then,
        nothing ended), for cycle-by-cycle inspection (the replays of ``keepaway_bench.render``)."""
        waiting = self.waiting()
        mask = waiting if fields is None else np.asarray(fields, dtype=np.bool_)
        if fields is not None and (mask & ~waiting).any():
            b = int(np.flatnonzero(mask & ~waiting)[0])
            raise RuntimeError(f"field {b} has keepers waiting for actions; act for them before advancing")
        w = self.world
        engine.advance(w, POLICY_EXTERNAL, parallel=self.parallel, until=0 if until is None else int(until),
                       fields=mask)
        if _book_advance(mask, w.fi, w.decide, self.pending, self.ended, self.t_dec, self.t_team,
                         self.final_keeper, self.final_team, self.keeper_decided):
            for b in np.flatnonzero(self.ended):
                self.episodes[b] = ended_episode(w, int(b))
                if self.on_episode_end is not None:
                    self.on_episode_end(self.episodes[b])

    def begin(self, fields: np.ndarray, keepers: np.ndarray | None = None) -> Decisions:
        """Present a pending keeper of each of ``fields`` (indices): by default the next one, or the given
        ``keepers``; book its decision time. Keepers of one cycle all decide from that cycle's beliefs."""
        f = np.asarray(fields, dtype=np.int64)
        k = np.full(len(f), -1, dtype=np.int64) if keepers is None else np.asarray(keepers, dtype=np.int64).copy()
        m = len(f)
        obs = np.empty((m, self.task.n_features), dtype=np.float32)
        keeper_reward = np.empty(m, dtype=np.int64)
        team_reward = np.empty(m, dtype=np.int64)
        first = np.empty(m, dtype=np.bool_)
        cycle = np.empty(m, dtype=np.int64)
        w = self.world
        bad = _book_begin(f, k, w.fi, w.obs, self.pending, self.t_dec, self.t_team, self.last_obs,
                          obs, keeper_reward, team_reward, first, cycle)
        if bad >= 0:
            raise RuntimeError(f"field {int(f[bad])} has no such keeper at a decision point")
        return Decisions(f, k, obs, keeper_reward, team_reward, first, cycle)

    def act(self, fields: np.ndarray, keepers: np.ndarray, actions: np.ndarray) -> None:
        """Record the actions of presented keepers. Bad input raises ValueError and changes nothing."""
        f = np.asarray(fields, dtype=np.int64)
        k = np.asarray(keepers, dtype=np.int64)
        a = np.asarray(actions)
        n = self.n
        if a.shape != f.shape:
            raise ValueError(f"actions: shape {a.shape} is not allowed; expected {f.shape}")
        if a.dtype.kind not in "iu":
            raise ValueError(f"actions: dtype {a.dtype} is not allowed; expected integers 0..{n - 1}")
        i, why = _book_act(f, k, a.astype(np.int64), n, self.pending, self.world.actions)
        if why == _ACT_RANGE:
            raise ValueError(f"action: {int(a[i])} for keeper {int(k[i]) + 1} is out of range; allowed: 0..{n - 1}")
        if why == _ACT_NOT_PENDING:
            raise ValueError(f"keeper {int(k[i]) + 1} of field {int(f[i])} is not at a decision point")
        self.decisions += len(f)

    def restart(self, b: int) -> None:
        """Abandon field b's current episode (no record, no rewards) and start the next one (§6.3)."""
        engine.restart_episode(self.world, b)
        self.pending[b] = False
        self.t_dec[b] = -1
        self.t_team[b] = -1

    def info(self, b: int) -> dict:
        """The §13 info of field b now: global cycle, episode number, cycles into the episode. (The key is
        ``episode_number``: SB3 reserves ``info["episode"]`` for its episode records.)"""
        fi = self.world.fi[b]
        return {"cycle": int(fi[CYCLE]), "episode_number": int(fi[EP_NUMBER]),
                "episode_cycles": int(fi[CYCLE] - fi[EP_START])}

    # -- agents -------------------------------------------------------------------------------
    def run(self, agents: Sequence[Sequence] | None, policy: int, on_episode: Callable[[Episode], bool]) -> None:
        """Advance each field until ``on_episode`` returns False for one of its ended episodes; that field
        then stops (it is not advanced again), and the call returns when every field has stopped.

        agents: for each field a sequence of n agents (keeper 1..n) with POLICY_EXTERNAL, or None
        with a native policy code from ``keepaway_bench.algorithms.baselines``. An agent gets the
        cycles since its own previous decision (§9.2). Fields are independent (§2.3), so a field plays
        the same episodes whichever other fields run beside it.
        """
        w = self.world
        n = self.n
        if policy == POLICY_EXTERNAL and (agents is None or len(agents) != w.B or any(len(a) != n for a in agents)):
            raise ValueError(f"agents: expected {w.B} sequence(s) of {n} agents (one per keeper) with POLICY_EXTERNAL")
        active = np.ones(w.B, dtype=np.bool_)
        while active.any():
            if policy != POLICY_EXTERNAL:
                engine.advance(w, policy, parallel=self.parallel, fields=active)
                for b in np.flatnonzero(active):
                    ep = ended_episode(w, int(b))
                    if self.on_episode_end is not None:
                        self.on_episode_end(ep)
                    active[b] = on_episode(ep)
                continue
            self.advance(fields=active & self.waiting())
            for b in np.flatnonzero(self.ended):
                for k in np.flatnonzero(self.keeper_decided[b]):
                    agents[b][k].end_episode(float(self.final_keeper[b, k]))
                active[b] = on_episode(self.episodes[b])
            while self.pending.any():
                d = self.begin(np.flatnonzero(self.pending.any(axis=1)))
                acts = np.empty(len(d.fields), dtype=np.int64)
                for i, (b, k) in enumerate(zip(d.fields, d.keeper)):
                    agent = agents[b][k]
                    a = agent.start_episode(d.obs[i]) if d.first[i] else agent.step(float(d.keeper_reward[i]), d.obs[i])
                    acts[i] = as_action(a, n, int(k))
                self.act(d.fields, d.keeper, acts)


def saved_array(arrays: Mapping[str, Any], name: str, like: Any) -> np.ndarray:
    """``arrays[name]``, an array of a saved state, checked against ``like`` (the array or value it
    restores): KeyError if it is missing, ValueError naming it if its shape or dtype differ."""
    src, like = np.asarray(arrays[name]), np.asarray(like)
    if src.shape != like.shape or src.dtype != like.dtype:
        raise ValueError(f"{name}: shape {src.shape} {src.dtype}, expected {like.shape} {like.dtype}")
    return src


def ended_episode(world: World, b: int) -> Episode:
    """The episode field b ended in its last advance (the engine's LAST_* record, §6.1)."""
    fi = world.fi[b]
    return Episode(b, int(fi[LAST_NUMBER]), int(fi[LAST_START]), int(fi[LAST_END]), REASON_CHARS[int(fi[LAST_REASON])])


# -- bookkeeping kernels: one implementation for a single field and for batches ----------------
_ACT_OK, _ACT_RANGE, _ACT_NOT_PENDING = 0, 1, 2


@njit(cache=True)
def _book_advance(mask, fi, decide, pending, ended, t_dec, t_team, final_keeper, final_team, keeper_decided):
    """After engine.advance: the pending keepers of fields at a decision cycle; for fields that ended
    an episode, each keeper's final reward t_end - t_dec (0 if it did not decide) and the team's
    t_end - t_team (§9.2, §13), then cleared bookkeeping. Returns whether some field ended."""
    any_end = False
    for b in range(mask.shape[0]):
        ended[b] = False
        if not mask[b]:
            continue
        if fi[b, EVENT] == EV_DECISION:
            for k in range(pending.shape[1]):
                pending[b, k] = decide[b, k] == DECIDE_POLICY
        elif fi[b, EVENT] == EV_END:
            ended[b] = True
            any_end = True
            t_end = fi[b, LAST_END]
            for k in range(pending.shape[1]):
                keeper_decided[b, k] = t_dec[b, k] >= 0
                final_keeper[b, k] = t_end - t_dec[b, k] if t_dec[b, k] >= 0 else 0
                t_dec[b, k] = -1
            final_team[b] = t_end - t_team[b] if t_team[b] >= 0 else 0
            t_team[b] = -1
    return any_end


@njit(cache=True)
def _book_begin(fields, keepers, fi, world_obs, pending, t_dec, t_team, last_obs, obs, keeper_reward, team_reward,
                first, cycle):
    """Present keepers[i] (or, if -1, the lowest pending keeper) of fields[i]: its observation, its
    per-keeper and team rewards since the previous decisions, and its decision time booked (§13).
    Returns the index of the first field without such a keeper (nothing changed then), else -1."""
    for i in range(fields.shape[0]):
        b = fields[i]
        if keepers[i] < 0:
            for k in range(pending.shape[1]):
                if pending[b, k]:
                    keepers[i] = k
                    break
        if keepers[i] < 0 or not pending[b, keepers[i]]:
            return i
    for i in range(fields.shape[0]):
        b = fields[i]
        k = keepers[i]
        t = fi[b, CYCLE]
        first[i] = t_dec[b, k] < 0
        keeper_reward[i] = 0 if first[i] else t - t_dec[b, k]
        team_reward[i] = 0 if t_team[b] < 0 else t - t_team[b]
        t_dec[b, k] = t
        t_team[b] = t
        cycle[i] = t
        for j in range(obs.shape[1]):
            obs[i, j] = world_obs[b, k, j]
            last_obs[b, k, j] = obs[i, j]
    return -1


@njit(cache=True)
def _book_act(fields, keepers, actions, n, pending, world_actions):
    """Store the actions of pending keepers; (index, reason) of the first bad entry, nothing stored then."""
    for i in range(fields.shape[0]):
        if actions[i] < 0 or actions[i] >= n:
            return i, _ACT_RANGE
        if not pending[fields[i], keepers[i]]:
            return i, _ACT_NOT_PENDING
    for i in range(fields.shape[0]):
        world_actions[fields[i], keepers[i]] = actions[i]
        pending[fields[i], keepers[i]] = False
    return -1, _ACT_OK


def as_action(a: object, n: int, k: int) -> int:
    """Agent k's (0-based) answer as an action 0..n-1 (§9.2); anything else is a one-line ValueError."""
    if isinstance(a, (bool, np.bool_)) or not isinstance(a, (int, np.integer)):
        raise ValueError(f"action: {a!r} from the agent of keeper {k + 1} is not an integer; allowed: 0..{n - 1}")
    if not 0 <= int(a) < n:
        raise ValueError(f"action: {int(a)} from the agent of keeper {k + 1} is out of range; allowed: 0..{n - 1}")
    return int(a)
