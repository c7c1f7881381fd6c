"""SMDP bookkeeping shared by every interface (spec §9.2, §13; DESIGN.md §3).

:class:`Game` drives a :class:`~keepaway_bench.sim.world.World` with one agent per keeper
(the paper's independent learners) or a native compiled policy, and turns the engine's events
into agent calls with per-keeper rewards: at a keeper's decision it gets the cycles since its
own previous decision; at the episode end every keeper that decided gets ``t_end - t_dec``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np

from .algorithms.baselines import POLICY_EXTERNAL
from .sim import engine
from .sim.world import (
    CYCLE,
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


class Game:
    """B fields of one task, advanced together; each field has its own agents or a native policy.

    agents: for each field a sequence of n agents (keeper 1..n), or None with a native policy
    code from ``keepaway_bench.algorithms.baselines``.
    """

    def __init__(self, task: TaskSpec, seed: int, batch: int = 1, first_field: int = 0,
                 prm: np.ndarray | None = None) -> None:
        self.task = task
        self.world = World(task, field_seeds(seed, batch, first=first_field), prm=prm)
        engine.reset(self.world)
        n = task.keepers
        self.t_dec = np.full((batch, n), -1, dtype=np.int64)  # cycle of each keeper's last decision

    def run(self, agents: Sequence[Sequence] | None, policy: int, on_episode: Callable[[Episode], bool],
            parallel: bool = False) -> None:
        """Advance until ``on_episode`` returns False for an ended episode."""
        w = self.world
        n = self.task.keepers
        if policy == POLICY_EXTERNAL and (agents is None or len(agents) != w.B or any(len(a) != n for a in agents)):
            raise ValueError(f"agents: expected {w.B} sequence(s) of {n} agents (one per keeper) with POLICY_EXTERNAL")
        actions = np.zeros((w.B, n), dtype=np.int64)
        keep_going = True
        while keep_going:
            engine.advance(w, policy, parallel=parallel)
            for b in range(w.B):
                ev = w.fi[b, EVENT]
                if ev == EV_DECISION:
                    self._decide(b, agents[b], actions)
                elif ev == EV_END:
                    t_end = int(w.fi[b, LAST_END])
                    if policy == POLICY_EXTERNAL:
                        for k in range(n):
                            if self.t_dec[b, k] >= 0:
                                agents[b][k].end_episode(float(t_end - self.t_dec[b, k]))
                        self.t_dec[b, :] = -1
                    ep = Episode(b, int(w.fi[b, LAST_NUMBER]), int(w.fi[b, LAST_START]), t_end,
                                 REASON_CHARS[int(w.fi[b, LAST_REASON])])
                    keep_going = on_episode(ep) and keep_going
            if policy == POLICY_EXTERNAL:
                engine.set_actions(w, actions)

    def _decide(self, b: int, agents: Sequence, actions: np.ndarray) -> None:
        """Ask each deciding keeper of field b for its action (increasing uniform number, §13)."""
        w = self.world
        t = int(w.fi[b, CYCLE])
        for k in np.flatnonzero(w.decide[b]):
            obs = w.obs[b, k].astype(np.float32)
            if self.t_dec[b, k] < 0:
                a = agents[k].start_episode(obs)
            else:
                a = agents[k].step(float(t - self.t_dec[b, k]), obs)
            self.t_dec[b, k] = t
            actions[b, k] = _as_action(a, self.task.keepers, k)


def _as_action(a: object, n: int, k: int) -> int:
    if isinstance(a, (bool, np.bool_)) or not isinstance(a, (int, np.integer)):
        raise ValueError(f"action: {a!r} from the agent of keeper {k + 1} is not an integer; allowed: 0..{n - 1}")
    if not 0 <= int(a) < n:
        raise ValueError(f"action: {int(a)} from the agent of keeper {k + 1} is out of range; allowed: 0..{n - 1}")
    return int(a)
