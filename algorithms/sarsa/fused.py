"""The fused path: simulator and Sarsa learners in one numba loop (spec §13: a native runner must give
the same decision points, rewards and updates as the Python interface).

:func:`train_fused` runs one field with one :class:`SarsaAgent` per keeper until some episodes have
ended, without a Python call per decision. It reads and writes the agents' own arrays (stacked views)
and the Game's ``t_dec``, so the generic path and the fused path can alternate and a checkpoint of
either is the same. A test compares both paths episode by episode and weight by weight.
"""

from __future__ import annotations

import numpy as np

from keepaway_bench.game import Episode, Game
from keepaway_bench.sim.engine import play_field, work_space
from keepaway_bench.sim.kernel import learner_kernel
from keepaway_bench.sim.native_policy import POLICY_EXTERNAL
from keepaway_bench.sim.world import (
    CYCLE,
    EV_DECISION,
    EVENT,
    LAST_END,
    LAST_NUMBER,
    LAST_REASON,
    LAST_START,
    REASON_CHARS,
)
from keepaway_bench.task import CYCLES_PER_HOUR

from .agent import MemoryFullError, SarsaAgent, sarsa_end, sarsa_start, sarsa_step, select_inputs

_OWN = ("e", "trace_idx", "st", "ist", "tiles", "tile_c", "q", "q_last", "rng", "x")  # every keeper's own arrays
_WEIGHTS = ("table", "theta", "used")  # one array for all keepers when they share weights (agents=shared)


def share_storage(agents: list[SarsaAgent]) -> dict[str, np.ndarray]:
    """Stack the agents' arrays (n, ...) and make every agent's arrays views into them (same values).
    Shared weights stay one array (a stack of one), used by every keeper."""
    shared = len(agents) > 1 and agents[1].theta is agents[0].theta
    stacked = {k: np.stack([getattr(a, k) for a in agents]) for k in _OWN}
    for k in _WEIGHTS:
        stacked[k] = np.stack([getattr(a, k) for a in (agents[:1] if shared else agents)])
    for i, a in enumerate(agents):
        for k in _OWN:
            setattr(a, k, stacked[k][i])
        for k in _WEIGHTS:
            setattr(a, k, stacked[k][0 if shared else i])
    return stacked


@learner_kernel
def _run(prm, players, ball, fi, ff, kbook, mem, rng_w, decide, obs, actions, bpl, bball, bage, kpred, msg, seen,
         phase, work, inputs, span, xs, widths, tilings, tables, hash_seeds, useds, thetas, es, trace_idxs, sts, ists,
         tiles, tile_cs, qs, q_lasts, rngs, t_dec, cycles, stop_hours, max_episodes, out, decisions):
    """Play field 0 with Sarsa keepers until ``max_episodes`` episodes ended or the simulated hours reach
    ``stop_hours``; out[i] = (number, start, end, reason) of the i-th ended episode. Returns the count,
    or -1 - count if a keeper's memory filled up. decisions[0] counts the keepers' decisions."""
    n = t_dec.shape[0]
    N = tiles.shape[1]
    shared = tables.shape[0] == 1 and n > 1  # shared weights: keeper k reads and writes stack 0
    count = 0
    while True:
        play_field(0, prm, players, ball, fi, ff, kbook, mem, rng_w, decide, obs, actions, POLICY_EXTERNAL, 0,
                   bpl, bball, bage, kpred, msg, seen, phase, work)
        if fi[0, EVENT] == EV_DECISION:
            t = fi[0, CYCLE]
            for k in range(n):  # increasing uniform number (§13)
                if decide[0, k] == 1:
                    w = 0 if shared else k
                    select_inputs(obs[0, k], inputs, span, rngs[k], xs[k])
                    if t_dec[k] < 0:
                        a = sarsa_start(xs[k], widths, tilings, tables[w], hash_seeds[w], useds[w], thetas[w],
                                        es[k], trace_idxs[k], sts[k], ists[k], tiles[k], tile_cs[k], qs[k], q_lasts[k],
                                        rngs[k])
                    else:
                        a = sarsa_step(float(t - t_dec[k]), xs[k], widths, tilings, tables[w], hash_seeds[w],
                                       useds[w], thetas[w], es[k], trace_idxs[k], sts[k], ists[k], tiles[k],
                                       tile_cs[k], qs[k], q_lasts[k], rngs[k])
                    if a < 0:
                        return -1 - count
                    t_dec[k] = t
                    actions[0, k] = a
                    decisions[0] += 1
        else:  # the episode ended (run_field stops only at decisions and ends)
            t_end = fi[0, LAST_END]
            for k in range(n):
                if t_dec[k] >= 0:
                    sarsa_end(float(t_end - t_dec[k]), thetas[0 if shared else k], es[k], trace_idxs[k], sts[k],
                              ists[k], n, N, q_lasts[k])
                    t_dec[k] = -1
            out[count, 0] = fi[0, LAST_NUMBER]
            out[count, 1] = fi[0, LAST_START]
            out[count, 2] = t_end
            out[count, 3] = fi[0, LAST_REASON]
            cycles += t_end - fi[0, LAST_START]
            count += 1
            if count >= max_episodes or cycles / CYCLES_PER_HOUR >= stop_hours:
                return count


def train_fused(game: Game, agents: list[SarsaAgent], stacked: dict[str, np.ndarray], cycles: int,
                stop_hours: float, max_episodes: int) -> list[Episode]:
    """Episodes of one fused run (see _run); the game must be at an episode boundary (nothing pending)."""
    if game.B != 1 or game.pending.any():
        raise RuntimeError("train_fused: needs one field at an episode boundary")
    if game.world.pymunk is not None:
        raise RuntimeError("train_fused: the fused loop runs the server's physics only (task.physics=rcss)")
    w = game.world
    out = np.zeros((max_episodes, 4), dtype=np.int64)
    a0 = agents[0]
    s = stacked
    hash_seeds = np.array([a.hash_seed for a in agents], dtype=np.uint64)
    decisions = np.zeros(1, dtype=np.int64)
    work = work_space(w.prm)  # one work space for the whole run (engine.play_field)
    c = _run(w.prm, w.players, w.ball, w.fi, w.ff, w.kbook, w.mem, w.rng, w.decide, w.obs, w.actions, w.bpl, w.bball,
             w.bage, w.kpred, w.msg, w.seen, w.phase, work, a0.inputs, a0.span, s["x"], a0.widths, a0.config.tilings,
             s["table"], hash_seeds, s["used"], s["theta"], s["e"], s["trace_idx"], s["st"], s["ist"], s["tiles"],
             s["tile_c"], s["q"], s["q_last"], s["rng"], game.t_dec[0], cycles, float(stop_hours), max_episodes, out,
             decisions)
    game.decisions += int(decisions[0])
    if c < 0:
        raise MemoryFullError(f"sarsa: the tile-coding memory of {a0.config.memory} weights is full (§12.1)")
    return [Episode(0, int(r[0]), int(r[1]), int(r[2]), REASON_CHARS[int(r[3])]) for r in out[:c]]
