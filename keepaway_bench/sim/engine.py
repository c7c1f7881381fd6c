"""Advance B fields until each reaches its next keeper decision or the end of an episode (spec §5.2, §13).

One call of :func:`advance` runs every field of a :class:`~keepaway_bench.sim.world.World` until
it stops with an event (``world.fi[b, EVENT]``):

* ``EV_DECISION``: keepers ``world.decide[b]`` are at SMDP decision points (§13); their state
  vectors, computed from their own beliefs (§10), are in ``world.obs[b]``. Write their actions with :func:`set_actions` before the next call.
* ``EV_END``: the episode ended (the ``LAST_*`` columns of ``world.fi[b]``) and the field was reset.

Under ``task.physics=pymunk`` the compiled loop stops every field once per cycle (``EV_PHYSICS``) after
the commands are applied, :func:`advance` moves it in its pymunk space (sim/pymunk_physics.py) and the
loop finishes the cycle (decay, referees); the events a caller sees are the same.

``world.fi[b, ELAPSED]`` holds the cycles field b advanced in the call.

With a native policy (POLICY_RANDOM, POLICY_ALWAYS_HOLD, POLICY_HANDCODED) the keepers' decisions
are taken inside the compiled loop and fields stop only at episode ends.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from . import physics, referee
from .behaviours import follows_through, keeper_command, taker_command
from .kernel import kernel
from .native_policy import NATIVE_POLICIES, POLICY_EXTERNAL, native_action
from .params import (
    CONTROLLED_BALL_STOPS,
    INTERCEPT_HORIZON,
    N_KEEPERS,
    N_TAKERS,
    PERCEPTION,
    PHYSICS,
    PHYSICS_PYMUNK,
    PERCEPTION_FULL,
    VERSION,
)
from .perception import N_REP, after_command, clear_beliefs, draw_phases, update_world_models
from .skills import BALL_USABLE_AGE, MEMO_EMPTY, OPEN_GRID, ball_kickable, fill_open_grid
from .state_vector import state_vector
from .world import (
    CYCLE,
    DECIDE_CLUELESS,
    DECIDE_NONE,
    DECIDE_POLICY,
    ELAPSED,
    EP_NUMBER,
    EP_START,
    EV_DECISION,
    EV_END,
    EV_NONE,
    EV_PHYSICS,
    EVENT,
    PENDING,
    World,
)

@kernel
def ball_view(pl, bl, q, n, keeper_ctrl, taker_ctrl):
    """Which ball player q acts on in `full` perception: 0 the true ball, 1 the ball stopped.

    Project rule (departure, docs/fidelity.md 5.11; TaskSpec.controlled_ball_stops, by default on in version 0 and
    off in version 1, docs/fidelity.md 5.11):
    a player that does not have the ball kickable itself predicts a ball that an opponent has within
    kickable distance as stopping, as the world model of §7.5 does between sees. Without it, exact
    beliefs lock the hold skill (§8.4) and the takers' intercept (§8.9) into a cycle in which the
    takers never close in.
    """
    if ball_kickable(pl, bl, q):
        return 0
    opp_ctrl = taker_ctrl if q < n else keeper_ctrl
    return 1 if opp_ctrl else 0


@njit(cache=True, error_model="numpy")
def work_space(prm):
    """The work space of :func:`play_field` for one field: cmds (P, 4) the commands, scratch (P + 1, 5),
    memo (2, P, horizon + 1) one per ball view, views (2, 4) the ball views, age (P + 1, 2) the ages of
    `full` perception (all 0, §7.8), order (P,), and rep (P + 1, N_REP) and matched (P,) of the world
    models, and grid (P + 3, 25) the get-open grid (skills.fill_open_grid). Allocated here, since kernels
    cannot allocate (kernel.py)."""
    P = int(prm[N_KEEPERS]) + int(prm[N_TAKERS])
    return (np.zeros((P, 4)), np.zeros((P + 1, 5)), np.empty((2, P, INTERCEPT_HORIZON + 1), dtype=np.int64),
            np.zeros((2, 4)), np.zeros((P + 1, 2), dtype=np.int64), np.zeros(P, dtype=np.int64),
            np.zeros((P + 1, N_REP)), np.zeros(P, dtype=np.bool_), np.zeros((P + 3, OPEN_GRID * OPEN_GRID)))


@njit(cache=True, error_model="numpy")
def run_field(b, prm, players, ball, fi, ff, kbook, mem, rng, decide, obs, actions, policy, until,
              bpl, bball, bage, kpred, msg, seen, phase):
    """:func:`play_field` on a fresh :func:`work_space`."""
    play_field(b, prm, players, ball, fi, ff, kbook, mem, rng, decide, obs, actions, policy, until,
               bpl, bball, bage, kpred, msg, seen, phase, work_space(prm))


@kernel
def play_field(b, prm, players, ball, fi, ff, kbook, mem, rng, decide, obs, actions, policy, until,
               bpl, bball, bage, kpred, msg, seen, phase, work):
    """Run field b until its next event (module docstring), or EV_NONE at global cycle ``until`` (> 0).

    In `full` perception every player acts on the true state (§7.8); in the noisy modes each acts on
    its own world model (bpl, bball, bage), updated once per cycle before anyone decides (§5.2, §7.5).
    ``work`` is a :func:`work_space` of the field's task; a caller that runs many calls keeps one.
    """
    cmds, scratch, memo, views, age, order, rep, matched, grid = work
    n = int(prm[N_KEEPERS])
    m = int(prm[N_TAKERS])
    P = n + m
    noisy = prm[PERCEPTION] != PERCEPTION_FULL
    pl = players[b]
    bl = ball[b]
    kb = kbook[b]
    mb = mem[b]
    external = prm[PHYSICS] == PHYSICS_PYMUNK
    t_start = fi[b, CYCLE]
    while True:
        if fi[b, EVENT] == EV_PHYSICS:  # another backend moved the field (module docstring): end the cycle
            fi[b, EVENT] = EV_NONE
            physics.decay_velocities(pl, bl)
        else:
            t = fi[b, CYCLE]
            fi[b, ELAPSED] = t - t_start
            if until > 0 and t >= until and fi[b, PENDING] == 0:
                fi[b, EVENT] = EV_NONE
                return
            if fi[b, PENDING] == 0:
                if noisy:
                    update_world_models(b, prm, players, ball, t, rng, bpl, bball, bage, kpred, msg, seen, phase,
                                        rep, matched, memo[0])
                waiting = False
                for k in range(n):
                    decide[b, k] = DECIDE_NONE
                    plk, blk, agek = (bpl[b, k], bball[b, k], bage[b, k]) if noisy else (pl, bl, age)
                    if agek[P, 0] > BALL_USABLE_AGE or not ball_kickable(plk, blk, k):  # §9.1: a lost ball is searched
                        continue
                    if follows_through(kb, k, t):
                        # version 1: keepaway-0.6 follows a pass through only with a state vector, else it
                        # holds (KeepawayPlayer::keeperWithBall, KeepawayPlayer.cc:354-374; docs/fidelity.md 5.5)
                        if prm[VERSION] >= 1.0 and not state_vector(plk, agek, k, n, m, obs[b, k], order):
                            decide[b, k] = DECIDE_CLUELESS
                        continue
                    if state_vector(plk, agek, k, n, m, obs[b, k], order):
                        decide[b, k] = DECIDE_POLICY
                        waiting = True
                        # float32 precision, the observation dtype of every interface: native and Python
                        # policies then decide on the same numbers, also where quantised beliefs put a
                        # variable exactly on a threshold (e.g. d(K1, T1) = 5.0 for the hand-coded policy)
                        for i in range(obs.shape[2]):
                            obs[b, k, i] = np.float32(obs[b, k, i])
                if waiting:
                    if policy == POLICY_EXTERNAL:
                        fi[b, PENDING] = 1
                        fi[b, EVENT] = EV_DECISION
                        return
                    for k in range(n):
                        if decide[b, k] == DECIDE_POLICY:
                            actions[b, k] = native_action(prm, policy, rng, b, obs[b, k], n, m)
            fi[b, PENDING] = 0
            # ball views (`full`, project rule, see ball_view): 0 the true ball, 1 the ball stopped
            keeper_ctrl = False
            taker_ctrl = False
            if not noisy:
                for i in range(4):
                    views[0, i] = bl[i]
                    views[1, i] = bl[i]
                views[1, 2] = 0.0
                views[1, 3] = 0.0
                if prm[CONTROLLED_BALL_STOPS] > 0.5:
                    for q in range(P):
                        if ball_kickable(pl, bl, q):
                            if q < n:
                                keeper_ctrl = True
                            else:
                                taker_ctrl = True
                memo[:] = MEMO_EMPTY  # beliefs are shared in `full` mode: one memo per ball view serves all
                fill_open_grid(prm, pl, grid)  # and one get-open grid (the ball views do not enter it)
            for q in range(P):
                if noisy:  # every player has its own beliefs, so its own memo
                    memo[0, :, :] = MEMO_EMPTY
                    plq, blq, ageq, mq = bpl[b, q], bball[b, q], bage[b, q], memo[0]
                else:
                    v = ball_view(pl, bl, q, n, keeper_ctrl, taker_ctrl)
                    plq, blq, ageq, mq = pl, views[v], age, memo[v]
                if q < n:
                    c, neck = keeper_command(prm, plq, blq, ageq, mb, kb, q, t, decide[b, q], actions[b, q], mq,
                                             order, grid)
                    decide[b, q] = DECIDE_NONE
                else:
                    c, neck = taker_command(prm, plq, blq, ageq, mb, q, t, mq)
                if noisy:
                    after_command(b, prm, q, c, bpl, bball, bage, kpred, msg, seen)
                cmds[q, 0] = c[0]
                cmds[q, 1] = c[1]
                cmds[q, 2] = c[2]
                cmds[q, 3] = neck
            if external:
                physics.accelerate(rng, b, prm, pl, bl, cmds, scratch)
                fi[b, EVENT] = EV_PHYSICS
                return
            physics.step(rng, b, prm, pl, bl, cmds, scratch)
        # the cycle after the objects moved (§5.2): the clock, the ball-stuck referee (§6.2), the keepaway referee (§6.1)
        fi[b, CYCLE] += 1
        if referee.ball_stuck_enabled(prm):
            referee.ball_stuck_referee(b, prm, players, ball, fi, ff)
        reason = referee.judge(b, prm, players, ball, fi)
        if reason != 0:
            referee.end_episode(b, prm, players, ball, fi, ff, kbook, mem, rng, reason)
            clear_beliefs(b, bpl, bball, bage, kpred, msg, seen, prm[VERSION] >= 1.0)
            fi[b, EVENT] = EV_END
            fi[b, ELAPSED] = fi[b, CYCLE] - t_start
            return


@njit(cache=True, error_model="numpy")
def _advance_serial(prm, players, ball, fi, ff, kbook, mem, rng, decide, obs, actions, policy, until,
                   bpl, bball, bage, kpred, msg, seen, phase, active):
    for b in range(players.shape[0]):
        if active[b]:
            run_field(b, prm, players, ball, fi, ff, kbook, mem, rng, decide, obs, actions, policy, until,
                      bpl, bball, bage, kpred, msg, seen, phase)


# A separate function, not a second dispatcher of the same one: numba's on-disk cache is keyed by the
# function, so a parallel and a serial compilation of one function would overwrite each other.
@njit(cache=True, parallel=True, error_model="numpy")
def _advance_parallel(prm, players, ball, fi, ff, kbook, mem, rng, decide, obs, actions, policy, until,
                     bpl, bball, bage, kpred, msg, seen, phase, active):
    for b in prange(players.shape[0]):
        if active[b]:
            run_field(b, prm, players, ball, fi, ff, kbook, mem, rng, decide, obs, actions, policy, until,
                      bpl, bball, bage, kpred, msg, seen, phase)


@kernel
def _reset_all(prm, players, ball, fi, ff, kbook, mem, rng, bpl, bball, bage, kpred, msg, seen, phase):
    for b in range(players.shape[0]):
        if prm[PERCEPTION] != PERCEPTION_FULL:
            draw_phases(b, prm, rng, phase)
        clear_beliefs(b, bpl, bball, bage, kpred, msg, seen, False)
        fi[b, :] = 0
        fi[b, EP_NUMBER] = 1
        fi[b, EP_START] = 0
        fi[b, CYCLE] = 0
        fi[b, EVENT] = EV_NONE
        referee.reset_field(b, prm, players, ball, fi, ff, kbook, mem, rng)


def reset(world: World) -> None:
    """Start every field: cycle 0, episode 1, the reset layout of §6.3; see phases drawn (§7.2)."""
    w = world
    _reset_all(w.prm, w.players, w.ball, w.fi, w.ff, w.kbook, w.mem, w.rng, w.bpl, w.bball, w.bage, w.kpred,
               w.msg, w.seen, w.phase)
    w.fresh_contacts()


@kernel
def _restart_episode(b, prm, players, ball, fi, ff, kbook, mem, rng, bpl, bball, bage, kpred, msg, seen, decide):
    fi[b, EP_NUMBER] += 1
    fi[b, EP_START] = fi[b, CYCLE]
    fi[b, PENDING] = 0
    fi[b, EVENT] = EV_NONE
    decide[b, :] = 0
    referee.reset_field(b, prm, players, ball, fi, ff, kbook, mem, rng)
    clear_beliefs(b, bpl, bball, bage, kpred, msg, seen, False)


def restart_episode(world: World, b: int) -> None:
    """Abandon field b's current episode without recording it and start the next one in the reset
    layout (§6.3), on the same global clock (§3.2). For an environment reset in mid-episode."""
    w = world
    _restart_episode(b, w.prm, w.players, w.ball, w.fi, w.ff, w.kbook, w.mem, w.rng, w.bpl, w.bball, w.bage,
                     w.kpred, w.msg, w.seen, w.decide)
    w.fresh_contacts(b)


def set_actions(world: World, actions: np.ndarray) -> None:
    """Validate and store actions (B, n) for the keepers waiting at decision points.

    Only the entries of deciding keepers are read; an out-of-range one raises ValueError and
    changes no state.
    """
    n = world.task.keepers
    a = np.asarray(actions)
    if a.shape != (world.B, n):
        raise ValueError(f"actions: shape {a.shape} is not allowed; expected ({world.B}, {n})")
    if not np.issubdtype(a.dtype, np.integer):
        raise ValueError(f"actions: dtype {a.dtype} is not allowed; expected integers 0..{n - 1}")
    pending = (world.fi[:, PENDING] == 1)[:, None] & (world.decide == 1)
    bad = pending & ((a < 0) | (a >= n))
    if bad.any():
        b, k = map(int, np.argwhere(bad)[0])
        raise ValueError(f"action: {int(a[b, k])} for keeper {k + 1} of field {b} is out of range; allowed: 0..{n - 1}")
    world.actions[pending] = a[pending]


def advance(world: World, policy: int = POLICY_EXTERNAL, parallel: bool = False, until: int = 0,
            fields: np.ndarray | None = None) -> None:
    """Run every field to its next event (module docstring). ``parallel`` spreads fields over cores.

    ``until`` > 0 also stops a field (event EV_NONE) when its global cycle reaches ``until``, for
    cycle-by-cycle inspection; a field waiting for actions is not stopped by it. ``fields`` (B,) bool
    limits the call to some fields; the others keep their state and their last event.
    """
    if policy != POLICY_EXTERNAL and policy not in NATIVE_POLICIES:
        raise ValueError(f"policy: {policy!r} is unknown; allowed: {POLICY_EXTERNAL}, {NATIVE_POLICIES}")
    w = world
    active = w.all_fields if fields is None else np.asarray(fields, dtype=np.bool_)
    if active.shape != (w.B,):
        raise ValueError(f"fields: shape {active.shape} is not allowed; expected ({w.B},)")
    fn = _advance_parallel if parallel else _advance_serial
    args = (w.prm, w.players, w.ball, w.fi, w.ff, w.kbook, w.mem, w.rng, w.decide, w.obs, w.actions, policy, int(until),
            w.bpl, w.bball, w.bage, w.kpred, w.msg, w.seen, w.phase)
    if w.pymunk is None:
        fn(*args, active)
        return
    start = w.fi[:, CYCLE].copy()
    moving = active
    while moving.any():  # pymunk: every field stops once per cycle to be moved (module docstring)
        fn(*args, moving)
        moving = active & (w.fi[:, EVENT] == EV_PHYSICS)
        for b in np.flatnonzero(moving):
            w.pymunk.step(b, w.players[b], w.ball[b])
    for b in np.flatnonzero(active & (w.fi[:, EVENT] == EV_END)):
        w.fresh_contacts(b)  # every episode starts in fresh spaces (sim/pymunk_physics.py)
    w.fi[active, ELAPSED] = w.fi[active, CYCLE] - start[active]
