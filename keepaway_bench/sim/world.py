"""Batched world state: a struct of arrays over B independent fields, with per-field RNG (spec §2.3).

Every field carries its own counter-based random streams (splitmix64), so field i gives the
same episodes whether it runs alone or inside a batch of any size. The streams are
independent per purpose: physics noise, referee resets, perception, stochastic policies.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from . import params as prm_mod
from .kernel import kernel

if TYPE_CHECKING:  # the task is read by attribute only: the simulator imports nothing outside sim/
    from ..task import TaskSpec

# players[b, p, :]
PX, PY, PVX, PVY, PBODY, PNECK = range(6)
N_PCOLS = 6
# ball[b, :]
BX, BY, BVX, BVY = range(4)
# field integers fi[b, :]
(
    CYCLE,  # global cycle counter (§3.2)
    EP_START,  # start cycle of the current episode
    EP_NUMBER,  # number of the current episode, from 1
    TAKE_COUNT,  # keepaway referee count (§6.1)
    STUCK_COUNT,  # ball-stuck referee count (§6.2)
    PENDING,  # 1 while keepers wait for actions at a decision point
    EVENT,  # what stopped the field in the last advance call (EV_*)
    LAST_START,  # the last ended episode: start, end, reason, number
    LAST_END,
    LAST_REASON,
    LAST_NUMBER,
    ELAPSED,  # cycles the field advanced in the last advance call
) = range(12)
N_FI = 12
# field floats ff[b, :]
STUCK_X, STUCK_Y = range(2)
N_FF = 2
# keeper decision bookkeeping kbook[b, k, :] (§9.2)
LAST_EXEC_CYCLE, LAST_EXEC_ACTION, PASS_TARGET = range(3)
N_KB = 3
# skill memory mem[b, p, :] (§7.4): intercept's old point (§8.9), ball search (§8.2)
M_SEARCH_CALL, M_POLD_X, M_POLD_Y, M_POLD_VALID, M_SEARCH_CYCLE, M_SEARCH_SIDE = range(6)
N_MEM = 6
# per-observer beliefs of the noisy perception modes (§7.4): bpl[b, q] (P, 6) is player q's belief of
# every player (its own row exact), bball[b, q] (4,) of the ball, bage[b, q] (P + 1, 2) the ages
# (cycles since the last position / velocity information) of the players and, in row P, the ball.
AGE_UNKNOWN = 10**6  # a cleared belief (§7.5: "all ages infinite")
# world.decide[b, k], keeper k this cycle: no decision, a decision of the policy (an SMDP decision point,
# §13), or (version 1) the ball kickable in the middle of a pass but no state vector: hold (engine.py)
DECIDE_NONE, DECIDE_POLICY, DECIDE_CLUELESS = range(3)
# the message each player said last cycle, heard next cycle (§7.6): msg[b, q, :]
# (MSG_BCYCLES: the cycles from the said ball to the cycle it is heard)
(MSG_SAID, MSG_BALL, MSG_BX, MSG_BY, MSG_BVX, MSG_BVY, MSG_OPP, MSG_OX, MSG_OY, MSG_SX, MSG_SY,
 MSG_BCYCLES) = range(12)
N_MSG = 12
# what a player's see of this cycle told it about the ball (for its message, §7.6): seen[b, q, :]
SEEN_BALL_VEL_DQ, SEEN_BALL_DQ = range(2)  # reported distance with velocity / with any report; inf if none
N_SEEN = 2
# the noise-free ball after the player's own kick of the previous cycle (§7.5 (a)): kpred[b, q, :];
# and (version 1) the player's own state predicted after its command, for the collision test of its
# next sense_body (docs/fidelity.md 5.13)
KP_VALID, KP_X, KP_Y, KP_VX, KP_VY, KP_ME_VALID, KP_ME_X, KP_ME_Y, KP_ME_VX, KP_ME_VY = range(10)
N_KPRED = 10
# random streams rng[b, :]
RNG_PHYSICS, RNG_REFEREE, RNG_PERCEPTION, RNG_POLICY = range(4)
N_STREAMS = 4

# events (EV_PHYSICS: the field's commands are applied and it waits for another physics backend to move
# it; engine.advance does that before it returns, so a caller never sees it)
EV_NONE, EV_DECISION, EV_END, EV_PHYSICS = 0, 1, 2, 3
# episode end reasons (§6.1, §3.2)
REASON_OUT, REASON_TAKEN, REASON_TRUNCATED = 1, 2, 3
REASON_CHARS = {REASON_OUT: "o", REASON_TAKEN: "t", REASON_TRUNCATED: "x"}

_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_M1 = np.uint64(0xBF58476D1CE4E5B9)
_M2 = np.uint64(0x94D049BB133111EB)
_S30 = np.uint64(30)
_S27 = np.uint64(27)
_S31 = np.uint64(31)
_S11 = np.uint64(11)
_INV53 = 1.0 / 9007199254740992.0


@kernel
def mix64(z):
    """The splitmix64 finaliser: 64 well-mixed bits of z (uint64)."""
    z = (z ^ (z >> _S30)) * _M1
    z = (z ^ (z >> _S27)) * _M2
    return z ^ (z >> _S31)


@kernel
def next_u64(rng, b, s):
    """splitmix64: advance stream s of field b and return 64 random bits."""
    x = rng[b, s] + _GOLDEN
    rng[b, s] = x
    return mix64(x)


@kernel
def uniform(rng, b, s, lo, hi):
    """U(lo, hi) from stream s of field b (53-bit resolution)."""
    return lo + (hi - lo) * (float(next_u64(rng, b, s) >> _S11) * _INV53)


@kernel
def randint(rng, b, s, n):
    """Uniform integer in {0, ..., n-1}."""
    k = int(uniform(rng, b, s, 0.0, 1.0) * n)
    return k if k < n else n - 1


def _mix(x: int) -> int:
    m = (1 << 64) - 1
    x = (x + 0x9E3779B97F4A7C15) & m
    z = ((x ^ (x >> 30)) * 0xBF58476D1CE4E5B9) & m
    z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & m
    return z ^ (z >> 31)


def field_seeds(seed: int, count: int, first: int = 0) -> np.ndarray:
    """Seeds of fields first..first+count-1 of a run seeded with ``seed``.

    Field i of a batch seeded with s has the seed ``field_seeds(s, 1, first=i)[0]``, so a batch
    field can be re-run alone.
    """
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed: {seed!r} is not allowed; allowed: integers >= 0")
    return np.array([_mix(_mix(int(seed)) ^ (first + i)) for i in range(count)], dtype=np.uint64)


def stream_states(seeds: np.ndarray) -> np.ndarray:
    """Initial rng array (B, N_STREAMS) from per-field seeds: one independent stream per purpose."""
    out = np.empty((len(seeds), N_STREAMS), dtype=np.uint64)
    for b, s in enumerate(seeds):
        for k in range(N_STREAMS):
            out[b, k] = _mix(_mix(int(s)) + 0x632BE59BD9B4E019 * (k + 1))
    return out


class World:
    """The state arrays of B fields of one task. The kernels in engine.py mutate them in place."""

    def __init__(self, task: TaskSpec, seeds: np.ndarray, prm: np.ndarray | None = None) -> None:
        self.task = task
        self.prm = prm_mod.build(task) if prm is None else prm
        n, m = task.keepers, task.takers
        B = len(seeds)
        P = n + m
        self.B = B
        self.players = np.zeros((B, P, N_PCOLS))
        self.ball = np.zeros((B, 4))
        self.fi = np.zeros((B, N_FI), dtype=np.int64)
        self.ff = np.zeros((B, N_FF))
        self.kbook = np.zeros((B, n, N_KB), dtype=np.int64)
        self.mem = np.zeros((B, P, N_MEM))
        self.rng = stream_states(np.asarray(seeds, dtype=np.uint64))
        self.decide = np.zeros((B, n), dtype=np.int64)
        self.obs = np.zeros((B, n, task.n_features))
        self.actions = np.zeros((B, n), dtype=np.int64)
        # perception state (§7.2-§7.6); unused in `full` perception
        self.bpl = np.zeros((B, P, P, N_PCOLS))
        self.bball = np.zeros((B, P, 4))
        self.bage = np.full((B, P, P + 1, 2), AGE_UNKNOWN, dtype=np.int64)
        self.kpred = np.zeros((B, P, N_KPRED))
        self.msg = np.zeros((B, P, N_MSG))
        self.seen = np.full((B, P, N_SEEN), np.inf)
        self.phase = np.zeros((B, P), dtype=np.int64)  # see phase of each player, drawn at reset (§7.2)
        self.all_fields = np.ones(B, dtype=np.bool_)
        self.pymunk = None  # task.physics=pymunk: the fields' pymunk spaces (pymunk_physics.py)
        if task.physics == "pymunk":
            from .pymunk_physics import PymunkFields

            self.pymunk = PymunkFields(B, P, task.contact("contact_elasticity"), task.contact("contact_friction"))

    def fresh_contacts(self, b: int | None = None) -> None:
        """Under pymunk, a new space for field b (all fields with None): nothing of Chipmunk's contact
        cache or spatial index goes on (pymunk_physics.py). Nothing to do under `rcss`."""
        if self.pymunk is not None:
            for f in range(self.B) if b is None else (b,):
                self.pymunk.rebuild(f)

    def state_arrays(self) -> dict[str, np.ndarray]:
        """Every array that holds the fields' state, by attribute name: what a checkpoint saves and
        restores for an exact continuation. A new array is in it without a change here; the parameter
        array and the constant all-fields mask are not state. Under pymunk the spaces start afresh
        (fresh_contacts), both where a state is saved and where it is restored, so the two go on alike."""
        self.fresh_contacts()
        return {name: v for name, v in vars(self).items()
                if isinstance(v, np.ndarray) and name not in ("prm", "all_fields")}
