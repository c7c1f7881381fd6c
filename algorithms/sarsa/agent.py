"""The reference learner: SMDP Sarsa(lambda) with single-variable tile coding (spec §12.2).

One :class:`SarsaAgent` per keeper (independent learners, as keepaway-0.6's k1/k2/k3 weight files).
The story of one decision, as learning-code-0.1 ``LinearSarsaAgent`` tells it:

    start_episode(s): clear traces; Q(s, .) from the active tiles; a = egreedy(Q); e[tiles(s, a)] = 1
    step(r, s):       delta = r - Q_last + gamma * Q(s, a2) with a2 = egreedy(Q(s, .))
                      theta += alpha / N * delta * e; Q(s, a2) recomputed
                      e *= gamma * lambda (drop traces < cutoff); e[tiles(s, a != a2)] = 0; e[tiles(s, a2)] = 1
    end_episode(r):   theta += alpha / N * (r - Q_last) * e

r is the number of cycles since this keeper's previous decision, so Q estimates the remaining episode
time in cycles. All arithmetic runs in the numba kernels below; the class only holds the arrays.
Weights are saved with numpy's npz format and loaded without pickle.
"""

from __future__ import annotations

import copy
import math
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Optional, Union

import numpy as np

from keepaway_bench.features import RANDOM_INPUT, select_state_vars
from keepaway_bench.sim.kernel import learner_kernel
from keepaway_bench.sim.world import field_seeds, stream_states, uniform
from keepaway_bench.task import ConfigError, TaskSpec

from ..base import AlgorithmConfig
from .tiles import EMPTY, NO_TILE, active_tiles, copy_tiles, tile_widths

TILINGS = 32


@dataclass
class SarsaConfig(AlgorithmConfig):
    """§12.2 parameters (keepaway-0.6 / learning-code-0.1 defaults) and §12.1 tile coding."""

    alpha: float = 0.125  # step size, split over the N active tiles of an action
    gamma: float = 1.0
    lam: float = 0.0  # lambda
    epsilon: float = 0.01
    trace_cutoff: float = 0.01
    max_traces: int = 100_000
    memory: int = 2**20  # weights in all (per keeper)
    tilings: int = TILINGS
    tile_widths: Union[str, list] = "keepaway06"  # keepaway06 | linear | explicit list
    learning: bool = True  # false: greedy (epsilon 0), no updates (frozen evaluation)
    state_vars: str = "all"  # the inputs (§15.2 S4): all | handcoded5 | drop:<group> | all+rand<k>
    random_range: Optional[float] = None  # all+rand<k>: the irrelevant inputs are U(0, this); null: the region length L

    def for_task(self, task: TaskSpec) -> "SarsaConfig":
        """The config of ``task``: random_range null becomes the region length (§15.2 S4)."""
        return replace(self, random_range=task.length) if self.random_range is None else self


RANDOM_WIDTH = 3.0  # tile width of an irrelevant input (§15.2 S4)


def config_key(c: SarsaConfig) -> str:
    """The configuration a weights file is saved for. Inputs that a file can have been saved without
    (state_vars all, random_range without random inputs) are left out, so earlier files still load."""
    items = asdict(c)
    if c.state_vars == "all":
        del items["state_vars"]
    if "+rand" not in str(c.state_vars):
        del items["random_range"]
    return repr(sorted(items.items()))


# learner state scalars, st[...] (float64) and ist[...] (int64)
ST_ALPHA, ST_GAMMA, ST_LAMBDA, ST_EPS, ST_CUTOFF, ST_LEARN = range(6)
IST_LAST, IST_NTRACES = range(2)
AGENT_STREAMS = 2**40  # field index of the agents' random streams: apart from every simulator field (§2.3)


@learner_kernel
def select_inputs(s, inputs, span, rng, x):
    """x = the learner's inputs of state vector s: s[inputs[v]], or U(0, span) where inputs[v] < 0 (an
    irrelevant variable, drawn from the keeper's own stream; §15.2 S4)."""
    for v in range(inputs.shape[0]):
        i = inputs[v]
        x[v] = s[i] if i >= 0 else uniform(rng, 0, 0, 0.0, span)


@learner_kernel
def _q_values(s, widths, tilings, table, hash_seed, used, theta, tiles, q, learn, tile_c=None):
    """tiles (V*T,) of state s (tile_c: their coordinates, tiles.active_tiles' cache) and Q (A,) = sums of
    each action's weights over them; False if memory is full. Not learning, new tiles are not stored
    (slot -1, weights 0): the same Q, the table unchanged."""
    if not active_tiles(s, widths, tilings, table, hash_seed, used, tiles, learn, tile_c):
        return False
    A = q.shape[0]
    for a in range(A):
        q[a] = 0.0
    for i in range(tiles.shape[0]):
        if tiles[i] < 0:
            continue
        base = tiles[i] * A
        for a in range(A):
            q[a] += theta[base + a]
    return True


@learner_kernel
def _egreedy(q, eps, rng):
    """With probability eps a uniform action, else argmax Q with ties broken uniformly (§12.2)."""
    A = q.shape[0]
    if eps > 0.0 and uniform(rng, 0, 0, 0.0, 1.0) < eps:
        return min(int(uniform(rng, 0, 0, 0.0, 1.0) * A), A - 1)
    best = q[0]  # q.max(), NaN included, without numba's runtime (kernel.py)
    for a in range(1, A):
        if q[a] > best or q[a] != q[a]:
            best = q[a]
    ties = 0
    for a in range(A):
        if q[a] == best:
            ties += 1
    pick = min(int(uniform(rng, 0, 0, 0.0, 1.0) * ties), ties - 1) if ties > 1 else 0
    for a in range(A):
        if q[a] == best:
            if pick == 0:
                return a
            pick -= 1
    return 0


@learner_kernel
def _update(theta, e, trace_idx, ist, A, step):
    """theta += step * e over the nonzero traces (step = alpha / N * delta)."""
    for i in range(ist[IST_NTRACES]):
        w = trace_idx[i]
        theta[w] += step * e[w]


@learner_kernel
def _decay_trace(e, trace_idx, k, w, factor, cutoff):
    """e[w] *= factor; kept as list entry k if at least the cutoff, else zeroed. Returns the next k."""
    e[w] *= factor
    if e[w] >= cutoff:
        trace_idx[k] = w
        return k + 1
    e[w] = 0.0
    return k


@learner_kernel
def _update_and_decay(theta, e, trace_idx, ist, step, factor, cutoff):
    """_update then _decay_traces in one pass over the traces: each weight takes its trace before the
    trace decays, as in two passes."""
    k = 0
    for i in range(ist[IST_NTRACES]):
        w = trace_idx[i]
        theta[w] += step * e[w]
        k = _decay_trace(e, trace_idx, k, w, factor, cutoff)
    ist[IST_NTRACES] = k


@learner_kernel
def _decay_traces(e, trace_idx, ist, factor, cutoff):
    """e *= factor; traces below the cutoff are dropped from the list (and zeroed)."""
    k = 0
    for i in range(ist[IST_NTRACES]):
        k = _decay_trace(e, trace_idx, k, trace_idx[i], factor, cutoff)
    ist[IST_NTRACES] = k


@learner_kernel
def _replace_traces(e, trace_idx, ist, st, tiles, A, a2):
    """Replacing traces: e = 0 on the tiles of the other actions, 1 on the tiles of a2. A full trace
    list raises the cutoff by 10% until there is room (§12.2). Every nonzero trace is in the list, so
    with the list empty (lambda 0 empties it at every decision) there is nothing to zero."""
    if ist[IST_NTRACES] > 0:
        for i in range(tiles.shape[0]):
            for a in range(A):
                if a != a2:
                    e[tiles[i] * A + a] = 0.0
        _decay_traces(e, trace_idx, ist, 1.0, st[ST_CUTOFF])  # drop the zeroed entries
    for i in range(tiles.shape[0]):
        w = tiles[i] * A + a2
        if e[w] == 0.0:
            while ist[IST_NTRACES] >= trace_idx.shape[0]:
                st[ST_CUTOFF] *= 1.1
                _decay_traces(e, trace_idx, ist, 1.0, st[ST_CUTOFF])
            trace_idx[ist[IST_NTRACES]] = w
            ist[IST_NTRACES] += 1
        e[w] = 1.0


@learner_kernel
def _clear_traces(e, trace_idx, ist):
    for i in range(ist[IST_NTRACES]):
        e[trace_idx[i]] = 0.0
    ist[IST_NTRACES] = 0


@learner_kernel
def sarsa_start(s, widths, tilings, table, hash_seed, used, theta, e, trace_idx, st, ist, tiles, tile_c, q, q_last,
                rng):
    """start_episode (§12.2); q_last (1,) receives Q[a]; used (2,) = (tiles stored, capacity) of the
    table. -1 if the weight memory is full."""
    _clear_traces(e, trace_idx, ist)
    learn = st[ST_LEARN] > 0.5
    if not _q_values(s, widths, tilings, table, hash_seed, used, theta, tiles, q, learn, tile_c):
        return -1
    a = _egreedy(q, st[ST_EPS] if learn else 0.0, rng)
    if learn:
        _replace_traces(e, trace_idx, ist, st, tiles, q.shape[0], a)
    ist[IST_LAST] = a
    q_last[0] = q[a]
    return a


@learner_kernel
def sarsa_step(r, s, widths, tilings, table, hash_seed, used, theta, e, trace_idx, st, ist, tiles, tile_c, q, q_last,
               rng):
    """step (§12.2): r = cycles since this keeper's previous decision; q_last (1,) holds Q[last]."""
    A = q.shape[0]
    N = tiles.shape[0]
    delta = r - q_last[0]
    learn = st[ST_LEARN] > 0.5
    if not _q_values(s, widths, tilings, table, hash_seed, used, theta, tiles, q, learn, tile_c):
        return -1
    a2 = _egreedy(q, st[ST_EPS] if learn else 0.0, rng)
    if learn:
        delta += st[ST_GAMMA] * q[a2]
        _update_and_decay(theta, e, trace_idx, ist, st[ST_ALPHA] / N * delta, st[ST_GAMMA] * st[ST_LAMBDA],
                          st[ST_CUTOFF])
        q2 = 0.0
        for i in range(N):
            q2 += theta[tiles[i] * A + a2]
        q[a2] = q2
        _replace_traces(e, trace_idx, ist, st, tiles, A, a2)
    ist[IST_LAST] = a2
    q_last[0] = q[a2]
    return a2


@learner_kernel
def sarsa_end(r, theta, e, trace_idx, st, ist, A, N, q_last):
    """end_episode (§12.2): r = t_end - t_dec."""
    if st[ST_LEARN] > 0.5 and ist[IST_LAST] >= 0:
        _update(theta, e, trace_idx, ist, A, st[ST_ALPHA] / N * (r - q_last[0]))
    ist[IST_LAST] = -1


class MemoryFullError(RuntimeError):
    """The tile-coding memory is full (§12.1: the run must stop)."""


class SarsaAgent:
    """One keeper's SMDP Sarsa(lambda) learner (module docstring). ``seed`` seeds its exploration
    stream and its hash function (upstream seeds the hash from the clock; §12.2). The train runner
    can run a team of them inside the simulator's loop (``algorithms/sarsa/fused.py``)."""

    def __init__(self, n_keepers: int, n_takers: int, config: SarsaConfig | None = None, seed: int = 0) -> None:
        c = config or SarsaConfig()
        _check(c)
        self.config = c
        self.n_actions = n_keepers
        try:
            widths = tile_widths(TaskSpec(keepers=n_keepers, takers=n_takers), c.tile_widths)
            self.inputs = select_state_vars(n_keepers, n_takers, c.state_vars)
        except ConfigError as e:
            raise ConfigError(f"algorithm.{e}") from None
        self.widths = np.where(self.inputs >= 0, widths[np.maximum(self.inputs, 0)], RANDOM_WIDTH)
        if c.random_range is None and (self.inputs == RANDOM_INPUT).any():
            raise ConfigError(f"algorithm.random_range: null needs the task's region length; give a number > 0 "
                              f"for state_vars={c.state_vars} (the runners pass the task: SarsaConfig.for_task)")
        self.span = float(c.random_range or 0.0)
        V = len(self.widths)
        self.x = np.zeros(V)  # the inputs of the current decision
        self.n_tiles = V * c.tilings  # N, active tiles per action (416 for 3v2)
        if c.max_traces < self.n_tiles:
            raise ConfigError(f"algorithm.max_traces: {c.max_traces} is out of range; allowed: integers >= "
                              f"{self.n_tiles} (the active tiles of one action)")
        capacity = c.memory // self.n_actions
        slots = table_slots(capacity)
        self.table = np.zeros(slots, dtype=np.int64)
        self.theta = np.zeros(slots * self.n_actions)
        self.e = np.zeros_like(self.theta)
        self.trace_idx = np.zeros(c.max_traces, dtype=np.int64)
        self.st = np.array([c.alpha, c.gamma, c.lam, c.epsilon, c.trace_cutoff, 1.0 if c.learning else 0.0])
        self.ist = np.array([-1, 0], dtype=np.int64)
        self.used = np.array([0, capacity], dtype=np.int64)  # tiles stored in the table, its capacity
        self.tiles = np.zeros(self.n_tiles, dtype=np.int64)
        self.tile_c = np.full(self.n_tiles, NO_TILE, dtype=np.int64)  # active_tiles' cache of tiles' coordinates
        self.q = np.zeros(self.n_actions)
        self.q_last = np.zeros(1)
        self.rng = stream_states(field_seeds(seed, 1, first=AGENT_STREAMS))[:, :1].copy()
        self.hash_seed = np.uint64(int(field_seeds(seed, 1, first=AGENT_STREAMS + 1)[0]))

    @classmethod
    def team(cls, n_keepers: int, n_takers: int, config: SarsaConfig | None, seeds: list[int],
             shared: bool = False) -> list["SarsaAgent"]:
        """One learner per keeper; ``shared`` (train ``agents=shared``): they share keeper 1's weights, tile table,
        tile count and hash function, and keep their own traces, last action and exploration stream
        (§12.2 option). Saved per keeper; the shared arrays are then the same in every file."""
        agents = [cls(n_keepers, n_takers, config, seed=s) for s in seeds]
        if shared:
            first = agents[0]
            for a in agents[1:]:
                a.table, a.theta, a.used, a.hash_seed = first.table, first.theta, first.used, first.hash_seed
        return agents

    # -- the agent protocol (algorithms/base.py) --------------------------------------------------
    def _inputs(self, obs: np.ndarray) -> np.ndarray:
        select_inputs(np.asarray(obs, dtype=np.float64), self.inputs, self.span, self.rng, self.x)
        return self.x

    def start_episode(self, obs: np.ndarray) -> int:
        a = sarsa_start(self._inputs(obs), self.widths, self.config.tilings, self.table,
                        self.hash_seed, self.used, self.theta, self.e, self.trace_idx, self.st, self.ist, self.tiles,
                        self.tile_c, self.q, self.q_last, self.rng)
        return self._checked(a)

    def step(self, reward: float, obs: np.ndarray) -> int:
        a = sarsa_step(float(reward), self._inputs(obs), self.widths, self.config.tilings,
                       self.table, self.hash_seed, self.used, self.theta, self.e, self.trace_idx, self.st, self.ist,
                       self.tiles, self.tile_c, self.q, self.q_last, self.rng)
        return self._checked(a)

    def end_episode(self, reward: float) -> None:
        sarsa_end(float(reward), self.theta, self.e, self.trace_idx, self.st, self.ist, self.n_actions,
                  self.n_tiles, self.q_last)

    def set_learning(self, on: bool) -> None:
        """Learning off: greedy actions (epsilon 0) and no updates (§12.2 evaluation mode)."""
        if on and self._frozen_copy:
            raise RuntimeError("sarsa: a field copy made by for_field is frozen; it cannot learn")
        self.st[ST_LEARN] = 1.0 if on else 0.0

    _frozen_copy = False

    def for_field(self, field: int) -> "SarsaAgent":
        """A frozen copy of this learner for evaluation field ``field`` (base.py, Agent.for_field): it
        reads this learner's weights and tile table (shared, never written: frozen lookups store no
        tile), and has its own decision state and tie-break / random-input stream, drawn from this
        learner's stream and ``field``, so a field plays the same episodes alone or in any batch."""
        twin = copy.copy(self)
        twin._frozen_copy = True
        twin.st = self.st.copy()
        twin.st[ST_LEARN] = 0.0
        twin.ist = np.array([-1, 0], dtype=np.int64)  # no traces: frozen decisions never add any
        twin.e = np.zeros(0)
        twin.trace_idx = np.zeros(0, dtype=np.int64)
        own = (self.x, self.tiles, self.tile_c, self.q, self.q_last)
        twin.x, twin.tiles, twin.tile_c, twin.q, twin.q_last = (a.copy() for a in own)
        twin.rng = stream_states(field_seeds(int(self.rng[0, 0]), 1, first=int(field)))[:, :1].copy()
        return twin

    # -- transfer between tasks (spec §15.2 S7) ------------------------------------------------
    def transfer_from(self, source: "SarsaAgent", variable_map: np.ndarray) -> None:
        """Initialise from a learner of another task (S7): each variable takes its source variable's tile
        width, the weights are copied tile by tile through ``variable_map``
        (features.transfer_variable_map), actions beyond the source's take its last pass, and weights
        are scaled by V_source / V_target (13/19 for 3v2 -> 4v3: the magnitude of Q)."""
        for who in (self, source):
            if who.config.state_vars != "all":
                raise ConfigError(f"init_from: transfer needs state_vars=all, not {who.config.state_vars!r}")
        if source.config.tilings != self.config.tilings:
            raise ConfigError(f"init_from: the source has {source.config.tilings} tilings, this learner {self.config.tilings}")
        self.widths = source.widths[variable_map].copy()
        scale = len(source.widths) / len(self.widths)
        self.table[:] = 0
        self.theta[:] = 0.0
        self.used[0] = 0
        self.tile_c[:] = NO_TILE  # a new table: no cached slot holds
        if not copy_tiles(source.table, source.theta, source.n_actions, self.table, self.theta, self.n_actions,
                          self.hash_seed, self.used, np.asarray(variable_map, dtype=np.int64), scale):
            raise MemoryFullError(f"sarsa: the tile-coding memory of {self.config.memory} weights is full (§12.1)")

    @property
    def tiles_used(self) -> int:
        return int(self.used[0])

    def _checked(self, a: int) -> int:
        if a < 0:
            raise MemoryFullError(f"sarsa: the tile-coding memory of {self.config.memory} weights is full (§12.1)")
        return int(a)

    # -- weights without pickle ---------------------------------------------------------------
    _ARRAYS = ("table", "theta", "used", "e", "trace_idx", "st", "ist", "q", "q_last", "rng")  # the full format
    _SMALL = ("used", "st", "ist", "q", "q_last", "rng")

    def save(self, path: str | Path) -> None:
        """All learner state (weights, hash table, traces, counters, random stream) as an npz file. Only
        the stored tiles and the listed traces are written: ``slots`` (the table's used slots), their
        ``keys`` and ``weights`` (one row of n_actions per slot), and ``traces_at`` / ``traces``. Every
        other weight and trace is 0 (weights change only on stored tiles; every nonzero trace is
        listed): after a 40-hour 3v2 trial 157 kB against the full arrays' 30 MB (docs/speed.md)."""
        slots = np.flatnonzero(self.table != EMPTY)
        at = self.trace_idx[:int(self.ist[IST_NTRACES])]
        np.savez(path, hash_seed=np.array([self.hash_seed], dtype=np.uint64), widths=self.widths,
                 config=np.array(config_key(self.config)), slots=slots, keys=self.table[slots],
                 weights=self.theta.reshape(-1, self.n_actions)[slots], traces_at=at, traces=self.e[at],
                 **{k: getattr(self, k) for k in self._SMALL})

    def load(self, path: str | Path) -> None:
        """Load a file written by save() (or by its earlier full-array format) for the same task and
        config; a mismatch or a corrupt file is a ValueError, and nothing is changed then."""
        with np.load(path, allow_pickle=False) as f:
            if str(f["config"]) != config_key(self.config) or not np.array_equal(f["widths"], self.widths):
                raise ValueError(f"{path}: saved for another sarsa configuration or task")
            full = "theta" in f.files
            for k in self._ARRAYS if full else self._SMALL:
                if f[k].shape != getattr(self, k).shape or f[k].dtype != getattr(self, k).dtype:
                    raise ValueError(f"{path}: array {k!r} has shape {f[k].shape}, expected {getattr(self, k).shape}")
            arrays = {k: f[k] for k in f.files}
            hash_seed = np.uint64(int(f["hash_seed"][0]))
        if not full:
            self._check_sparse(path, arrays)
        for k in self._ARRAYS if full else self._SMALL:
            getattr(self, k)[...] = arrays[k]
        if not full:
            slots, at = arrays["slots"], arrays["traces_at"]
            self.table[:] = 0
            self.table[slots] = arrays["keys"]
            self.theta[:] = 0.0
            self.theta.reshape(-1, self.n_actions)[slots] = arrays["weights"]
            self.e[:] = 0.0
            self.e[at] = arrays["traces"]
            self.trace_idx[:] = 0
            self.trace_idx[:len(at)] = at
        self.hash_seed = hash_seed
        self.tile_c[:] = NO_TILE  # another table: no cached slot holds

    def _check_sparse(self, path: str | Path, f: dict[str, np.ndarray]) -> None:
        """save()'s sparse arrays fit this learner: in range, consistent with the counters."""
        A, size = self.n_actions, self.table.shape[0]
        slots, keys, weights = f.get("slots"), f.get("keys"), f.get("weights")
        at, traces = f.get("traces_at"), f.get("traces")
        if any(x is None for x in (slots, keys, weights, at, traces)):
            raise ValueError(f"{path}: arrays 'slots', 'keys', 'weights', 'traces_at' and 'traces' expected")
        n, m = len(slots), int(f["ist"][IST_NTRACES])
        ok = (slots.dtype == np.int64 and keys.dtype == np.int64 and at.dtype == np.int64
              and weights.dtype == np.float64 and traces.dtype == np.float64
              and slots.shape == keys.shape == (n,) and weights.shape == (n, A) and at.shape == traces.shape == (m,)
              and n == int(f["used"][0]) and m <= self.trace_idx.shape[0]
              and (n == 0 or (slots[0] >= 0 and slots[-1] < size and bool(np.all(np.diff(slots) > 0))))
              and bool(np.all(keys != EMPTY)) and (m == 0 or (at.min() >= 0 and at.max() < self.theta.shape[0])))
        if not ok:
            raise ValueError(f"{path}: the stored tiles or traces do not fit this learner "
                             f"({size} slots, {A} actions, {self.trace_idx.shape[0]} traces)")


def weights_in(path: str | Path) -> np.ndarray:
    """The full weight vector (theta) stored in a file written by SarsaAgent.save, either format, without
    building a learner: every weight of a tile not stored is 0."""
    with np.load(path, allow_pickle=False) as f:
        if "theta" in f.files:
            return f["theta"]
        slots, weights = f["slots"], f["weights"]
        theta = np.zeros((table_slots(int(f["used"][1])), weights.shape[1]))
        theta[slots] = weights
        return theta.ravel()


def table_slots(capacity: int) -> int:
    """The hash table's slot count for ``capacity`` tiles: a power of two >= capacity (for the probe)."""
    return 1 << max(0, (capacity - 1).bit_length())


def _check(c: SarsaConfig) -> None:
    """One-line errors naming the field and the allowed values (§12.2)."""
    def number(v: object) -> bool:  # finite: nan fails every comparison below, but inf passes "> 0"
        return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)

    def integer(v: object) -> bool:
        return isinstance(v, int) and not isinstance(v, bool)

    rules = [("alpha", number(c.alpha) and c.alpha > 0, "a number > 0"),
             ("gamma", number(c.gamma) and 0 <= c.gamma <= 1, "a number in [0, 1]"),
             ("lam", number(c.lam) and 0 <= c.lam <= 1, "a number in [0, 1]"),
             ("epsilon", number(c.epsilon) and 0 <= c.epsilon <= 1, "a number in [0, 1]"),
             ("trace_cutoff", number(c.trace_cutoff) and 0 < c.trace_cutoff < 1, "a number in (0, 1)"),
             ("max_traces", integer(c.max_traces) and c.max_traces >= 1, "integers >= 1"),
             ("memory", integer(c.memory) and c.memory >= 1024, "integers >= 1024"),
             ("tilings", integer(c.tilings) and 1 <= c.tilings <= 64, "integers 1..64"),
             ("learning", isinstance(c.learning, bool), "true, false"),
             ("random_range", c.random_range is None or (number(c.random_range) and c.random_range > 0),
              "a number > 0, or null (the region length)")]
    for name, ok, allowed in rules:
        if not ok:
            raise ConfigError(f"algorithm.{name}: {getattr(c, name)!r} is out of range; allowed: {allowed}")
