"""The reference learner: tile coding and SMDP Sarsa(lambda) (spec §12.1, §12.2; checklist §18 items 15, 16).

Expected values come from the spec's formulas: tile coordinates by hand or from ``ref_tiles``, learning
from ``RefSarsa``, a plain-Python §12.2 learner whose weights and traces are dicts keyed by the tile tuple
(c_j, j, action, variable). Package code is used only as the thing under test.
"""

import math
import zipfile

import numpy as np
import pytest

from keepaway_bench.algorithms.sarsa.agent import (
    IST_NTRACES,
    ST_CUTOFF,
    MemoryFullError,
    SarsaAgent,
    SarsaConfig,
    config_key,
)
from keepaway_bench.algorithms.sarsa.tiles import active_tiles, slot_of, tile_key, tile_widths
from keepaway_bench.task import ConfigError, TaskSpec

T = 32  # tilings per variable (§12.1)
ALPHA = 0.125
TASKS = [(3, 2), (4, 3), (5, 4)]
LOAD_ERRORS = (ValueError, KeyError, OSError, EOFError, zipfile.BadZipFile)


# ------------------------------------------------------------------------------------------------
# helpers: states, a standalone tile coder, a plain-Python §12 learner
# ------------------------------------------------------------------------------------------------
def n_vars(n, m):
    return 4 * n + 2 * m - 3


def random_state(rng, n=3, m=2):
    """A plausible §10 state: distances in [0, 25) m, the last n-1 entries angles in [0, 180) degrees."""
    V = n_vars(n, m)
    s = rng.uniform(0.0, 25.0, V)
    s[V - (n - 1):] = rng.uniform(0.0, 180.0, n - 1)
    return s


def far_state(widths, k):
    """State k of a family whose members share no tile: q = floor(32 s/w) is about 80 + 64k on every
    variable, so two members differ by more than 32 tiles everywhere."""
    return np.asarray(widths) * (2.5 + 2.0 * k)


def moved_var0(widths, k=1):
    """far_state(0) with only variable 0 moved far away: shares the tiles of the other V-1 variables."""
    s = far_state(widths, 0)
    s[0] = far_state(widths, k)[0]
    return s


def ref_tiles(s, widths, tilings=T):
    """§12.1 by hand: tiling j of variable v has tile c_j = q - ((q - j) mod T), q = floor(T s_v / w_v)."""
    out = []
    for v, (x, w) in enumerate(zip(s, widths)):
        q = math.floor(tilings * (float(x) / float(w)))
        out += [(q - ((q - j) % tilings), j, v) for j in range(tilings)]
    return out


class Coder:
    """``active_tiles`` on a table of its own: the slots of a state's tiles, in the order v*T + j."""

    def __init__(self, widths, size=1 << 16, seed=12345):
        self.widths = np.asarray(widths, dtype=np.float64)
        self.table = np.zeros(size, dtype=np.int64)
        self.used = np.array([0, size], dtype=np.int64)  # (tiles stored, capacity)
        self.seed = np.uint64(seed)

    def slots(self, s):
        out = np.empty(len(self.widths) * T, dtype=np.int64)
        assert active_tiles(np.asarray(s, dtype=np.float64), self.widths, T, self.table, self.seed, self.used, out)
        return out


def make_agent(n=3, m=2, seed=0, **cfg):
    cfg.setdefault("epsilon", 0.0)
    return SarsaAgent(n, m, SarsaConfig(**cfg), seed=seed)


def widx(agent, slots, a):
    """Weight (and trace) indices of action a at the given tile slots."""
    return np.asarray(slots) * agent.n_actions + a


class RefSarsa:
    """§12.2 in plain Python. ``choose(q)`` returns the action for Q values q (the test's egreedy)."""

    def __init__(self, widths, n_actions, alpha=ALPHA, gamma=1.0, lam=0.0, cutoff=0.01):
        self.widths, self.A = widths, n_actions
        self.alpha, self.gamma, self.lam, self.cutoff = alpha, gamma, lam, cutoff
        self.N = len(widths) * T
        self.w, self.e = {}, {}
        self.last, self.q_last = None, 0.0

    def feats(self, s, a):
        return [(c, j, a, v) for c, j, v in ref_tiles(s, self.widths)]

    def qa(self, s, a):
        return sum(self.w.get(f, 0.0) for f in self.feats(s, a))

    def start(self, s, choose):
        self.e.clear()
        q = [self.qa(s, a) for a in range(self.A)]
        a = choose(q)
        self._replace(s, a)
        self.last, self.q_last = a, q[a]
        return q

    def step(self, r, s, choose):
        delta = r - self.q_last
        q = [self.qa(s, a) for a in range(self.A)]
        a = choose(q)
        self._add(delta + self.gamma * q[a])
        q[a] = self.qa(s, a)
        f = self.gamma * self.lam
        self.e = {k: x * f for k, x in self.e.items() if x * f >= self.cutoff}
        self._replace(s, a)
        self.last, self.q_last = a, q[a]
        return q

    def end(self, r):
        if self.last is not None:
            self._add(r - self.q_last)
        self.last = None

    def _add(self, delta):
        step = self.alpha / self.N * delta
        for k, x in self.e.items():
            self.w[k] = self.w.get(k, 0.0) + step * x

    def _replace(self, s, a):
        for b in range(self.A):
            for k in self.feats(s, b):
                if b == a:
                    self.e[k] = 1.0
                else:
                    self.e.pop(k, None)


def episode_plan(seed, lengths, n=3, m=2, walk=0.3):
    """Random-walk episodes: each a list of (reward, state) decisions (reward None at the start) and an
    end reward. Consecutive states move by ~walk tile widths per variable, so they share tiles."""
    rng = np.random.default_rng(seed)
    w = tile_widths(TaskSpec(keepers=n, takers=m))
    plan = []
    for L in lengths:
        s = random_state(rng, n, m)
        decisions = []
        for k in range(L):
            decisions.append((None if k == 0 else float(rng.integers(1, 30)), s.copy()))
            s = np.abs(s + rng.normal(0.0, walk, s.size) * w)
        plan.append((decisions, float(rng.integers(0, 10))))
    return plan


def drive(agent, plan, observe=None):
    """Feed the plan to the agent; observe(r, s, a) after each decision and observe(r, None, None) at ends."""
    actions = []
    for decisions, r_end in plan:
        for r, s in decisions:
            a = agent.start_episode(s) if r is None else agent.step(r, s)
            actions.append(a)
            if observe:
                observe(r, s, a)
        agent.end_episode(r_end)
        if observe:
            observe(r_end, None, None)
    return actions


def assert_freq(counts, probs, sigmas=5.0):
    """Each count within `sigmas` binomial standard deviations of n p."""
    n = counts.sum()
    for c, p in zip(counts, probs):
        sd = math.sqrt(n * p * (1 - p))
        assert abs(c - n * p) <= sigmas * sd + 1e-9, (counts, probs)


# ------------------------------------------------------------------------------------------------
# §12.1 tile coding (§18 item 15)
# ------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("n,m", TASKS)
def test_active_tiles_per_action(n, m):
    """§12.1/§18.15: N = 32 x variables distinct active tiles (416 for 3v2, 608 for 4v3, 800 for 5v4)."""
    ag = make_agent(n, m)
    ag.start_episode(random_state(np.random.default_rng(n), n, m))
    N = 32 * n_vars(n, m)
    assert N == {3: 416, 4: 19 * 32, 5: 25 * 32}[n]
    assert ag.n_tiles == N and ag.tiles.shape == (N,)
    assert len(set(ag.tiles.tolist())) == N and ag.tiles_used == N


def test_nearby_values_share_tiles():
    """§12.1/§18.15: values closer than w_v/32 share >= 31 of the variable's 32 tiles; in general the two
    share exactly max(0, 32 - |q1 - q2|) tiles, and nothing changes on the other variables."""
    w = tile_widths(TaskSpec())
    coder = Coder(w)
    rng = np.random.default_rng(1)
    V = len(w)
    close_pairs = 0
    for _ in range(120):
        s1 = random_state(rng)
        t1 = coder.slots(s1)
        for v in range(V):
            s2 = s1.copy()
            close = rng.random() < 0.5
            s2[v] = abs(s1[v] + rng.uniform(-1, 1) * w[v] * (0.999 / 32 if close else 1.5))
            t2 = coder.slots(s2)
            own = slice(v * T, (v + 1) * T)
            shared = int(np.sum(t1[own] == t2[own]))
            assert len(set(t1[own]) & set(t2[own])) == shared  # a slot only matches in its own tiling
            dq = abs(math.floor(T * s1[v] / w[v]) - math.floor(T * s2[v] / w[v]))
            assert shared == max(0, T - dq)
            if close:
                close_pairs += 1
                assert shared >= 31
            rest = np.r_[0:v * T, (v + 1) * T:V * T]
            assert np.array_equal(t1[rest], t2[rest])
    assert close_pairs > 500


KEEPAWAY06 = {
    (3, 2): [2, 2, 3, 2, 3, 2, 3, 3, 3, 4, 4, 10, 10],
    (4, 3): [2, 2, 2, 3, 3, 3, 3, 2, 2, 3, 3, 3, 3, 4, 4, 4, 10, 10, 10],
    (5, 4): [2, 2, 2, 2, 3, 3, 3, 3, 3, 2, 2, 2, 3, 3, 3, 3, 3, 4, 4, 4, 4, 10, 10, 10, 10],
}
LINEAR = {
    (3, 2): KEEPAWAY06[(3, 2)],
    (4, 3): [2, 2, 2.5, 3, 2.5, 3, 3.5, 2, 2.5, 3, 3, 3, 3, 4, 4, 4, 10, 10, 10],
    (5, 4): [2, 2, 7 / 3, 8 / 3, 3, 8 / 3, 3, 10 / 3, 11 / 3, 2, 7 / 3, 8 / 3, 3] + [3] * 4 + [4] * 4 + [10] * 4,
}


@pytest.mark.parametrize("n,m", TASKS)
def test_tile_widths_tables(n, m):
    """§12.1 tables: keepaway06 (C++ integer division, the default) and linear (real division)."""
    task = TaskSpec(keepers=n, takers=m)
    assert tile_widths(task).tolist() == KEEPAWAY06[(n, m)]
    assert make_agent(n, m).widths.tolist() == KEEPAWAY06[(n, m)]
    np.testing.assert_allclose(tile_widths(task, "linear"), LINEAR[(n, m)], rtol=1e-12, atol=0)
    np.testing.assert_allclose(make_agent(n, m, tile_widths="linear").widths, LINEAR[(n, m)], rtol=1e-12, atol=0)


def test_tile_widths_explicit_and_invalid():
    """§12.1: an explicit list of positive widths is used as given; a bad list or rule is a ValueError."""
    task = TaskSpec()
    explicit = [1.5] * 12 + [7.0]
    assert tile_widths(task, explicit).tolist() == explicit
    assert make_agent(tile_widths=explicit).widths.tolist() == explicit
    for bad in ([1.0] * 12, [1.0] * 14, [1.0] * 12 + [0.0], [1.0] * 12 + [-2.0], [1.0] * 12 + [math.nan], "wide"):
        with pytest.raises(ValueError):
            tile_widths(task, bad)
        with pytest.raises(ValueError):
            make_agent(tile_widths=bad)


# (s, w, expected c_j for j = 0..31), written out from "c_j = largest integer <= q congruent to j mod 32"
HAND_TILES = [
    (0.0, 2.0, [0] + [j - 32 for j in range(1, 32)]),  # q = 0
    (1.999, 2.0, [0] + list(range(1, 32))),  # q = 31
    (2.0, 2.0, [32] + list(range(1, 32))),  # q = 32, s = w: tiling 0 steps to its next tile
    (0.3, 2.0, [j if j <= 4 else j - 32 for j in range(32)]),  # 32 * 0.15 = 4.8, q = 4
    (45.0, 10.0, [128 + j if j <= 16 else 96 + j for j in range(32)]),  # q = 144
    (-0.05, 2.0, [j - 32 for j in range(32)]),  # q = -1: floor and floor-mod below 0
]


@pytest.mark.parametrize("s,w,expected", HAND_TILES)
def test_tile_coordinates_by_hand(s, w, expected):
    """§12.1: c_j = q - ((q - j) mod 32), q = floor(32 s/w), floor-mod; the reference matches the hand values."""
    assert [c for c, _, _ in ref_tiles([s], [w])] == expected


def assert_slots_track_tiles(widths, states):
    """Over all the states' tiles: same (c_j, j, v) -> same slot, different -> different slots."""
    coder = Coder(widths)
    slot_of_key = {}
    for s in states:
        for k, sl in zip(ref_tiles(s, widths), coder.slots(s).tolist()):
            assert slot_of_key.setdefault(k, sl) == sl
    assert len(set(slot_of_key.values())) == len(slot_of_key) == coder.used[0]
    return coder


def test_same_slot_exactly_when_tiles_agree():
    """§12.1: two tiles share a slot iff their (c_j, j, v) agree -- on the hand values, put on two variables of
    width 2 (equal (c, j), different v: different slots), and on random 3v2 states and near neighbours."""
    hand = [[2.0 * s / w] * 2 for s, w, _ in HAND_TILES]
    coder = assert_slots_track_tiles([2.0, 2.0], hand)
    w3 = tile_widths(TaskSpec())
    rng = np.random.default_rng(2)
    states = [random_state(rng) for _ in range(60)]
    assert_slots_track_tiles(w3, states + [s + rng.normal(0, 0.05, s.size) * w3 for s in states[:30]])
    # the hand pair s = 1.999 and s = 2.0 (w = 2) differs in tiling 0 only
    t1, t2 = coder.slots([1.999, 0.0]), coder.slots([2.0, 0.0])
    assert np.flatnonzero(t1 != t2).tolist() == [0]


def test_slot_lookup_agrees_with_active_tiles():
    """§12.1: slot_of(tile_key(c, j, v)) finds the slot active_tiles gave, without inserting anything."""
    w = tile_widths(TaskSpec())
    coder = Coder(w)
    s = random_state(np.random.default_rng(3))
    slots = coder.slots(s)
    used = coder.used[0]
    for (c, j, v), sl in zip(ref_tiles(s, w), slots):
        assert slot_of(coder.table, tile_key(c, j, v), coder.seed, coder.used) == sl
    assert coder.used[0] == used


def test_tile_keys_are_distinct_and_positive():
    """§12.1: the key of (c_j, j, v) names one tile (injective, never the empty key 0)."""
    keys = [tile_key(c, j, v) for c in range(-70, 70) for j in range(0, 64, 3) for v in range(0, 64, 3)]
    assert len(set(keys)) == len(keys) and min(keys) > 0


def test_table_is_collision_free_until_full():
    """§12.1: distinct tiles get distinct slots until the table is full; then a new tile gets -1 and known
    tiles are still found."""
    table, used, seed = np.zeros(512, dtype=np.int64), np.array([0, 512], dtype=np.int64), np.uint64(99)
    rng = np.random.default_rng(4)
    tiles = {(int(c), int(j), int(v)) for c, j, v in zip(rng.integers(-3000, 3000, 2000), rng.integers(0, 32, 2000),
                                                          rng.integers(0, 13, 2000))}
    keys = [tile_key(*t) for t in sorted(tiles)][:513]
    slots = [slot_of(table, k, seed, used) for k in keys[:512]]
    assert sorted(slots) == list(range(512)) and used[0] == 512 and np.all(table != 0)
    assert slot_of(table, keys[512], seed, used) == -1 and used[0] == 512
    assert [slot_of(table, k, seed, used) for k in keys[:512]] == slots


def test_memory_full_raises():
    """§12.1: memory 1536 with 3 actions is a 512-slot table (capacity 1536 // 3 = 512 tiles); filled
    completely, its known tiles still work and the next new tile stops the run with MemoryFullError."""
    ag = make_agent(memory=1536)
    assert ag.table.size == 512 and ag.theta.size == 512 * 3
    s1 = far_state(ag.widths, 0)
    ag.start_episode(s1)
    f1 = ag.tiles.copy()
    used = ag.used  # (count, capacity); slot_of counts into the agent's own counter
    filler = [slot_of(ag.table, tile_key(10**6 + i, 0, 0), ag.hash_seed, used) for i in range(512 - 416)]
    assert ag.tiles_used == 512 and len(set(f1.tolist()) | set(filler)) == 512
    ag.step(3, s1)  # every tile known: still works
    assert np.array_equal(ag.tiles, f1)
    with pytest.raises(MemoryFullError):
        ag.step(3, far_state(ag.widths, 1))
    with pytest.raises(MemoryFullError):
        ag.start_episode(far_state(ag.widths, 2))
    assert ag.start_episode(s1) in range(3) and np.array_equal(ag.tiles, f1)


# ------------------------------------------------------------------------------------------------
# §12.2 updates (§18 item 16)
# ------------------------------------------------------------------------------------------------
def test_two_decision_episode_disjoint_states():
    """§18.16: start(s1); step(7, s2) moves each of (s1, a1)'s 416 weights by exactly (0.125/416)*7 and nothing
    else; end(4) then moves (s2, a2)'s by (0.125/416)*(4 - Q(s2, a2)) with Q(s2, a2) = 0."""
    ag = make_agent()
    c = ALPHA / 416
    s1, s2 = far_state(ag.widths, 0), far_state(ag.widths, 1)
    a1 = ag.start_episode(s1)
    f1 = ag.tiles.copy()
    assert not ag.theta.any() and np.all(ag.q == 0.0) and ag.q_last[0] == 0.0
    a2 = ag.step(7, s2)
    f2 = ag.tiles.copy()
    assert not set(f1.tolist()) & set(f2.tolist())
    expected = np.zeros_like(ag.theta)
    expected[widx(ag, f1, a1)] = c * 7
    assert np.array_equal(ag.theta, expected)
    assert ag.q_last[0] == 0.0
    ag.end_episode(4)
    expected[widx(ag, f2, a2)] = c * 4
    assert np.array_equal(ag.theta, expected)
    assert ag.start_episode(s1) == a1 and ag.q[a1] == pytest.approx(7 * ALPHA, rel=1e-12)  # Q(s1, a1) = 416 * 7c


def test_two_decision_episode_shared_tiles_accumulate():
    """§18.16 with s2 sharing 384 of s1's tiles: Q(s2, a2) after the step is 384*7c if a2 = a1, else 0, and
    end(4) adds c*(4 - Q(s2, a2)) on top of the 7c already on the shared tiles. Seeds give both cases."""
    c = ALPHA / 416
    cases = set()
    for seed in range(20):
        ag = make_agent(seed=seed)
        a1 = ag.start_episode(far_state(ag.widths, 0))
        f1 = ag.tiles.copy()
        a2 = ag.step(7, moved_var0(ag.widths))
        f2 = ag.tiles.copy()
        n_shared = len(np.intersect1d(f1, f2))
        assert n_shared == 12 * 32
        expected = np.zeros_like(ag.theta)
        expected[widx(ag, f1, a1)] = c * 7
        assert np.array_equal(ag.theta, expected)
        q2 = n_shared * 7 * c if a2 == a1 else 0.0
        assert ag.q_last[0] == pytest.approx(q2, rel=1e-12, abs=0)
        ag.end_episode(4)
        expected[widx(ag, f2, a2)] += c * (4 - q2)
        np.testing.assert_allclose(ag.theta, expected, rtol=1e-12, atol=0)
        cases.add(a2 == a1)
    assert cases == {True, False}


@pytest.mark.parametrize("lam", [0.0, 0.5])
def test_matches_reference_learner(lam):
    """§12.2: 50 greedy decisions over 3 episodes give the Q values, actions, weights and traces of the
    plain-Python learner (the agent's tie-breaks must be greedy for the reference and are then followed)."""
    ag = make_agent(lam=lam, seed=3)
    ref = RefSarsa(ag.widths, ag.n_actions, lam=lam)
    slot = {}
    distinct_q = []

    def observe(r, s, a):
        if s is None:
            ref.end(r)
            return

        def follow(q):
            assert q[a] >= max(q) - 1e-9, (q, a)
            distinct_q.append(max(q) - min(q) > 1e-6)
            return a

        q = ref.start(s, follow) if r is None else ref.step(r, s, follow)
        np.testing.assert_allclose(ag.q, q, rtol=1e-9, atol=1e-9)
        assert ag.q_last[0] == pytest.approx(q[a], rel=1e-9, abs=1e-9)
        slot.update(zip(ref_tiles(s, ag.widths), ag.tiles.tolist()))

    drive(ag, episode_plan(11, [20, 15, 15]), observe)
    assert len(distinct_q) == 50 and sum(distinct_q) >= 30  # most choices are real argmaxes, not ties

    def as_array(d):
        out = np.zeros_like(ag.theta)
        for (cj, j, a, v), x in d.items():
            out[slot[(cj, j, v)] * ag.n_actions + a] = x
        return out

    np.testing.assert_allclose(ag.theta, as_array(ref.w), rtol=1e-9, atol=1e-12)
    np.testing.assert_array_equal(ag.e, as_array(ref.e))
    assert np.count_nonzero(ag.theta) > 416


@pytest.mark.parametrize("same_action", [True, False])
def test_replacing_traces_after_step(same_action):
    """§12.2, lambda 0.9, gamma 1: after step, (s2, a2)'s traces are 1, the other actions' traces at s2's tiles
    are 0 (also a1's on shared tiles), s1's other traces decayed to 0.9; the trace list is the nonzero set."""
    ag = make_agent(lam=0.9)
    a1 = ag.start_episode(far_state(ag.widths, 0))
    f1 = ag.tiles.copy()
    ag.theta[a1::3] = 1e-3 if same_action else -1e-3  # steer a2 to (or away from) a1
    a2 = ag.step(3, moved_var0(ag.widths))
    f2 = ag.tiles.copy()
    assert (a2 == a1) == same_action
    expected = np.zeros_like(ag.e)
    expected[widx(ag, f1, a1)] = 0.9
    for b in range(3):
        expected[widx(ag, f2, b)] = 0.0
    expected[widx(ag, f2, a2)] = 1.0
    assert np.array_equal(ag.e, expected)
    n = ag.ist[IST_NTRACES]
    assert sorted(ag.trace_idx[:n].tolist()) == np.flatnonzero(expected).tolist()


@pytest.mark.parametrize("lam,cutoff,n_held", [(0.0, 0.01, 1), (0.9, 0.01, 44), (0.5, 0.25, 3)])
def test_trace_decay_and_cutoff(lam, cutoff, n_held):
    """§12.2: traces decay by gamma*lambda at each decision and are dropped below the cutoff: 0.9^44 < 0.01 <=
    0.9^43; a trace equal to the cutoff (0.5^2 = 0.25) is kept; with lambda 0 only the last action's 416 remain."""
    ag = make_agent(lam=lam, trace_cutoff=cutoff)
    held = []  # [slots, action, trace] of past decisions, states pairwise disjoint
    for k in range(50):
        s = far_state(ag.widths, k)
        a = ag.start_episode(s) if k == 0 else ag.step(1, s)
        for h in held:
            h[2] *= lam
        held = [h for h in held if h[2] >= cutoff] + [[ag.tiles.copy(), a, 1.0]]
        expected = np.zeros_like(ag.e)
        for slots, b, x in held:
            expected[widx(ag, slots, b)] = x
        assert np.array_equal(ag.e, expected), k
        assert ag.ist[IST_NTRACES] == 416 * len(held)
    assert len(held) == n_held
    assert ag.st[ST_CUTOFF] == cutoff


def test_full_trace_list_raises_cutoff():
    """§12.2: with room for 500 traces, 416 decayed (0.9) + 416 new do not fit: the cutoff grows by 10% steps
    until the decayed ones drop (first 0.01*1.1^k above 0.9), leaving room for the new 416; it stays raised."""
    ag = make_agent(lam=0.9, max_traces=500)
    ag.start_episode(far_state(ag.widths, 0))
    a2 = ag.step(1, far_state(ag.widths, 1))
    cutoff = 0.01
    while not 0.9 < cutoff:
        cutoff *= 1.1
    assert 0.9 < ag.st[ST_CUTOFF] == cutoff < 1.0
    expected = np.zeros_like(ag.e)
    expected[widx(ag, ag.tiles, a2)] = 1.0
    assert np.array_equal(ag.e, expected) and ag.ist[IST_NTRACES] == 416
    a3 = ag.step(1, far_state(ag.widths, 2))  # 0.9 < cutoff: the old ones drop at the decay, no raise
    assert ag.st[ST_CUTOFF] == cutoff and ag.ist[IST_NTRACES] == 416
    assert np.all(ag.e[widx(ag, ag.tiles, a3)] == 1.0)


def test_trace_list_must_hold_one_action():
    """§12.2: e[F[last]] = 1 on all N = 416 tiles of the chosen action, whatever the cutoff does; a trace list
    smaller than N cannot give that, so such a max_traces must be rejected (or the list must still hold N)."""
    try:
        ag = make_agent(max_traces=100)
    except ValueError as err:
        assert str(err).startswith("algorithm.max_traces:")
        return
    a = ag.start_episode(far_state(ag.widths, 0))
    assert np.count_nonzero(ag.e[widx(ag, ag.tiles, a)] == 1.0) == 416
    assert ag.st[ST_CUTOFF] <= 1.0


def test_end_episode_updates_once_after_a_decision():
    """§12.2 end_episode: no update before any decision, one update c*(r - Q[last]) after one, none on a
    repeated end_episode, none when learning was switched off before the end."""
    c = ALPHA / 416
    ag = make_agent()
    ag.end_episode(5)
    assert not ag.theta.any()
    s = far_state(ag.widths, 0)
    a = ag.start_episode(s)
    ag.end_episode(5)
    expected = np.zeros_like(ag.theta)
    expected[widx(ag, ag.tiles, a)] = c * 5
    assert np.array_equal(ag.theta, expected)
    ag.end_episode(5)
    assert np.array_equal(ag.theta, expected)
    assert ag.start_episode(s) == a  # Q(s, a) = 416 * 5c > 0: greedy
    ag.set_learning(False)
    ag.end_episode(100)
    assert np.array_equal(ag.theta, expected)


def test_learning_off_is_greedy_and_frozen():
    """§12.2 evaluation mode: with epsilon 1 and learning off, start and step always take the argmax and
    theta does not change; with learning on the same agent explores."""
    ag = make_agent(epsilon=1.0, seed=5)
    ag.theta[1::3] = 1e-3  # action 1 is best in every state
    rng = np.random.default_rng(6)
    states = [random_state(rng) for _ in range(200)]
    explored = [ag.start_episode(s) for s in states]
    assert set(explored) == {0, 1, 2}
    ag.set_learning(False)
    theta0 = ag.theta.copy()
    actions = [ag.start_episode(s) for s in states[:100]] + [ag.step(10, s) for s in states[100:]]
    ag.end_episode(10)
    assert set(actions) == {1}
    assert np.array_equal(ag.theta, theta0)


# ------------------------------------------------------------------------------------------------
# egreedy, determinism, persistence, config
# ------------------------------------------------------------------------------------------------
def start_counts(agent, s, draws):
    return np.bincount([agent.start_episode(s) for _ in range(draws)], minlength=agent.n_actions)


def test_tie_breaking_is_uniform():
    """§12.2 egreedy: ties are broken uniformly -- 1/3 each among 3 tied actions, 1/2 each among 2 -- 5 sigma."""
    ag = make_agent(seed=7)
    s = far_state(ag.widths, 0)
    assert_freq(start_counts(ag, s, 6000), [1 / 3] * 3)
    ag.theta[0::3] = -1e-3  # actions 1 and 2 tie above action 0
    counts = start_counts(ag, s, 4000)
    assert counts[0] == 0
    assert_freq(counts[1:], [0.5, 0.5])


def test_epsilon_greedy_frequencies():
    """§12.2 egreedy: with epsilon 0.3 and action 2 strictly best, P(2) = 0.7 + 0.3/3, P(0) = P(1) = 0.1."""
    ag = make_agent(epsilon=0.3, seed=8)
    ag.theta[2::3] = 1e-3
    assert_freq(start_counts(ag, far_state(ag.widths, 0), 6000), [0.1, 0.1, 0.8])


def test_same_seed_same_run_other_seed_other_ties():
    """§2.3/§12.2: same seed and inputs give identical choices, weights and tables; another seed breaks the
    zero-weight ties differently."""
    plan = episode_plan(12, [12, 12, 12])
    runs = []
    for seed in (4, 4):
        ag = make_agent(seed=seed, epsilon=0.1, lam=0.5)
        runs.append((drive(ag, plan), ag))
    (acts1, ag1), (acts2, ag2) = runs
    assert acts1 == acts2
    for name in ("theta", "e", "table", "q"):
        assert np.array_equal(getattr(ag1, name), getattr(ag2, name))
    s = far_state(ag1.widths, 0)
    ties = [make_agent(seed=seed).start_episode(s) for seed in range(40)]  # first tie-break per seed
    assert len(set(ties)) == 3
    a, b = make_agent(seed=0), make_agent(seed=1)
    assert [a.start_episode(s) for _ in range(30)] != [b.start_episode(s) for _ in range(30)]


def test_save_load_continues_exactly(tmp_path):
    """Saved mid-episode (npz, loadable with allow_pickle=False), a loaded agent with another seed continues
    exactly as the original: same actions, weights, traces and cutoff."""
    cfg = dict(epsilon=0.2, lam=0.5)
    plan = episode_plan(13, [10, 10, 8, 8])
    ag = make_agent(seed=1, **cfg)
    drive(ag, plan[:2])
    (decisions, r_end) = plan[2]
    ag.start_episode(decisions[0][1])
    for r, s in decisions[1:4]:
        ag.step(r, s)
    path = tmp_path / "k1.npz"
    ag.save(path)
    with np.load(path, allow_pickle=False) as f:  # the stored tiles' weights, every other weight 0
        weights = np.zeros((ag.table.shape[0], ag.n_actions))
        weights[f["slots"]] = f["weights"]
        assert np.array_equal(weights.ravel(), ag.theta) and len(f["slots"]) == ag.tiles_used
    old = tmp_path / "full.npz"  # the earlier format, every array in full, still loads
    np.savez(old, hash_seed=np.array([ag.hash_seed], dtype=np.uint64), widths=ag.widths,
             config=np.array(config_key(ag.config)), **{k: getattr(ag, k) for k in SarsaAgent._ARRAYS})
    assert path.stat().st_size * 10 < old.stat().st_size
    other, other_full = make_agent(seed=77, **cfg), make_agent(seed=78, **cfg)
    other.load(path)
    other_full.load(old)
    rest = [(decisions[4:], r_end)] + plan[3:]

    def cont(agent):
        acts = [agent.step(r, s) for r, s in rest[0][0]]
        agent.end_episode(rest[0][1])
        return acts + drive(agent, rest[1:])

    acts = cont(ag)
    assert acts == cont(other) == cont(other_full)
    for loaded in (other, other_full):
        for name in ("theta", "e", "table", "q", "st", "ist", "rng"):
            assert np.array_equal(getattr(ag, name), getattr(loaded, name)), name
        assert ag.trace_idx[:ag.ist[IST_NTRACES]].tolist() == loaded.trace_idx[:loaded.ist[IST_NTRACES]].tolist()


def test_load_rejects_other_config_task_and_corrupt_files(tmp_path):
    """A file saved for 3v2 does not load into 4v3 or into another config; corrupt files raise."""
    ag = make_agent()
    drive(ag, episode_plan(14, [5]))
    path = tmp_path / "k1.npz"
    ag.save(path)
    for wrong in (make_agent(4, 3), make_agent(alpha=0.1), make_agent(tile_widths="linear")):
        with pytest.raises(ValueError):
            wrong.load(path)
    data = path.read_bytes()
    truncated, garbage = tmp_path / "cut.npz", tmp_path / "junk.npz"
    truncated.write_bytes(data[: len(data) // 2])
    garbage.write_bytes(b"not a weight file" * 10)
    with np.load(path, allow_pickle=False) as f:
        arrays = {k: f[k] for k in f.files}
    missing = tmp_path / "missing.npz"
    np.savez(missing, **{k: v for k, v in arrays.items() if k != "weights"})
    reshaped = tmp_path / "reshaped.npz"
    np.savez(reshaped, **{**arrays, "weights": arrays["weights"][:-1]})
    outside = tmp_path / "outside.npz"  # a slot beyond the table
    np.savez(outside, **{**arrays, "slots": arrays["slots"] + make_agent().table.shape[0]})
    for bad in (truncated, garbage, missing, reshaped, outside):
        fresh = make_agent()
        with pytest.raises(LOAD_ERRORS):
            fresh.load(bad)
        assert not fresh.theta.any() and fresh.tiles_used == 0  # nothing half-loaded


BAD_CONFIG = [("alpha", 0.0), ("alpha", -0.5), ("epsilon", 1.5), ("epsilon", -0.1),
              ("lam", -0.1), ("lam", 1.5), ("gamma", 1.5), ("tilings", 0),
              ("tilings", 65), ("memory", 1000), ("max_traces", 0),
              ("trace_cutoff", 0.0), ("alpha", True), ("memory", 2048.0),
              ("learning", "yes"), ("tile_widths", "wide"),
              ("tile_widths", [1.0] * 12), ("tile_widths", [1.0] * 12 + [0.0])]


@pytest.mark.parametrize("field,value", BAD_CONFIG,
                         ids=[f"{f}=list{v[-2:]}" if isinstance(v, list) else f"{f}={v!r}" for f, v in BAD_CONFIG])
def test_config_validation(field, value):
    """Config errors are ValueErrors whose message starts with 'algorithm.<field>:'."""
    with pytest.raises(ValueError, match=rf"^algorithm\.{field}:"):
        SarsaAgent(3, 2, SarsaConfig(**{field: value}))


def test_default_memory_holds_two_to_the_twenty_weights():
    """§12.1: 2^20 weights per keeper: 3v2 stores at most 2^20 // 3 tiles (3 weights each) in a 2^19-slot table."""
    ag = make_agent()
    assert ag.used[1] == 2**20 // 3 and ag.table.size == 2**19
    assert ag.used[1] * 3 <= 2**20 < (ag.used[1] + 1) * 3


def test_agent_streams_are_apart_from_the_simulator_streams():
    """§2.3: an agent seeded s explores with a stream of its own, not one of the fields of a World seeded s."""
    from keepaway_bench.sim.world import field_seeds, stream_states

    ag = make_agent(seed=0)
    world_streams = stream_states(field_seeds(0, 64)).ravel()
    assert ag.rng[0, 0] not in set(world_streams.tolist())


def test_shared_team_shares_weights_and_keeps_own_traces():
    """§12.2 option (train agents=shared): one weight vector and tile table for all keepers, own traces each."""
    team = SarsaAgent.team(3, 2, SarsaConfig(epsilon=0.0), seeds=[0, 1, 2], shared=True)
    assert all(a.theta is team[0].theta and a.table is team[0].table and a.used is team[0].used for a in team)
    assert not np.shares_memory(team[0].e, team[1].e)
    s1 = np.full(13, 5.0)
    a1 = team[0].start_episode(s1)
    team[0].step(7.0, s1 + 10.0)  # keeper 1 learns from its first transition
    team[1].start_episode(s1)  # keeper 2 sees keeper 1's update in its own Q values
    assert team[1].q[a1] == pytest.approx(7.0 * 0.125, rel=1e-12)  # 416 tiles x (0.125/416) x 7
    assert np.count_nonzero(team[1].e) == 416 and np.count_nonzero(team[0].e) == 416
    independent = SarsaAgent.team(3, 2, SarsaConfig(), seeds=[0, 1, 2])
    assert not np.shares_memory(independent[0].theta, independent[1].theta)


# -- state-variable subsets (spec §15.2 S4) -------------------------------------------------------
def test_state_var_subsets_3v2():
    """§10's groups and §15.2 S4's input sets, by index into the 13 variables of 3v2."""
    from keepaway_bench.features import RANDOM_INPUT, feature_groups, select_state_vars

    groups = feature_groups(3, 2)
    assert sum(len(g) for g in groups.values()) == 13 and sorted(i for g in groups.values() for i in g) == list(range(13))
    assert groups["lane_dist"] == [9, 10] and groups["lane_angle"] == [11, 12] and groups["k1_takers"] == [3, 4]
    assert select_state_vars(3, 2, "handcoded5").tolist() == [3, 9, 10, 11, 12]  # §10: the hand-coded policy's 5
    assert select_state_vars(3, 2, "drop:takers_center").tolist() == [0, 1, 2, 3, 4, 5, 6, 9, 10, 11, 12]
    assert select_state_vars(3, 2, "all+rand2").tolist() == list(range(13)) + [RANDOM_INPUT] * 2
    assert len(select_state_vars(5, 4, "handcoded5")) == 9  # 1 + 2(n - 1)
    for n, m in ((4, 3), (5, 4)):  # the groups partition the 4n + 2m - 3 variables in §10's order
        assert [i for g in feature_groups(n, m).values() for i in g] == list(range(4 * n + 2 * m - 3))
    for bad in ("some", "drop:lanes", "all+rand0", "all+randx"):
        with pytest.raises(ConfigError, match=r"^state_vars: .* is not allowed; allowed: all, handcoded5, drop:<group> "):
            select_state_vars(3, 2, bad)


def test_agent_inputs_and_random_variables():
    """The agent tiles only its inputs (widths of the chosen variables, 3 m for irrelevant ones) and draws
    each irrelevant variable U(0, L) at every decision from its own stream."""
    cfg = SarsaConfig(state_vars="handcoded5")
    ag = SarsaAgent(3, 2, cfg, seed=0)
    assert ag.widths.tolist() == tile_widths(TaskSpec(), "keepaway06")[[3, 9, 10, 11, 12]].tolist()
    assert ag.n_tiles == 5 * 32
    s = np.arange(13, dtype=np.float64)
    assert ag._inputs(s).tolist() == [3.0, 9.0, 10.0, 11.0, 12.0]
    rnd = SarsaAgent(3, 2, SarsaConfig(state_vars="all+rand5").for_task(TaskSpec(length=25.0, width=25.0)), seed=0)
    assert rnd.widths[13:].tolist() == [3.0] * 5 and rnd.span == 25.0
    draws = np.array([rnd._inputs(s)[13:].copy() for _ in range(400)])
    assert (draws >= 0).all() and (draws <= 25.0).all()
    assert draws.std() > 5 and len(np.unique(draws)) == draws.size  # fresh draws every decision
    with pytest.raises(ConfigError, match="^algorithm.random_range: null needs the task's region length"):
        SarsaAgent(3, 2, SarsaConfig(state_vars="all+rand2"))
    with pytest.raises(ConfigError, match="^algorithm.state_vars: 'drop:x' is not allowed"):
        SarsaAgent(3, 2, SarsaConfig(state_vars="drop:x"))


def test_weights_files_of_the_full_input_set_keep_their_key():
    """Files saved before state_vars existed load: the key of the default inputs is the old key."""
    from dataclasses import asdict

    c = SarsaConfig().for_task(TaskSpec())
    old = {k: v for k, v in asdict(c).items() if k not in ("state_vars", "random_range")}
    assert config_key(c) == repr(sorted(old.items()))
    assert config_key(SarsaConfig(state_vars="drop:lane_dist")) != config_key(c)


# -- transfer between tasks (spec §15.2 S7) -------------------------------------------------------
def test_transfer_variable_map_3v2_to_4v3():
    """Each 4v3 variable takes the 3v2 variable of its group, index min(i, last): K4 -> K3, T3 -> T2."""
    from keepaway_bench.features import transfer_variable_map

    assert transfer_variable_map((3, 2), (4, 3)).tolist() == [0, 1, 2, 2, 3, 4, 4, 5, 6, 6, 7, 8, 8, 9, 10, 10, 11, 12, 12]
    assert transfer_variable_map((3, 2), (3, 2)).tolist() == list(range(13))


def test_transferred_weights_are_the_source_tiles_scaled():
    """Q of the 4v3 learner = 13/19 x the sum over its variables of the source weights of the same
    tile (same coordinate and tiling, the source variable of the group) for action min(a, 2); every
    variable has its source variable's tile width."""
    from keepaway_bench.algorithms.sarsa.agent import _q_values
    from keepaway_bench.features import transfer_variable_map

    rng = np.random.default_rng(5)
    src = SarsaAgent(3, 2, SarsaConfig(), seed=1)
    for _ in range(30):  # store tiles of some states, then give every weight its own value
        src.start_episode(random_state(rng))
    src.theta[:] = rng.normal(size=src.theta.shape)
    vmap = transfer_variable_map((3, 2), (4, 3))
    dst = SarsaAgent(4, 3, SarsaConfig(), seed=2)
    dst.transfer_from(src, vmap)
    assert dst.widths.tolist() == src.widths[vmap].tolist() and dst.tiles_used > 0
    slot_of_key = {int(k): i for i, k in enumerate(src.table) if k != 0}
    for _ in range(5):
        s_src = random_state(rng)
        s = s_src[vmap]  # a 4v3 state whose variables equal their source variables
        expected = np.zeros(4)
        for c, j, v in ref_tiles(s, dst.widths):
            slot = slot_of_key.get(int(tile_key(c, j, vmap[v])))
            for a in range(4):
                expected[a] += 0.0 if slot is None else src.theta[slot * 3 + min(a, 2)]
        for learning in (False, True):  # frozen: new tiles are read as 0 and not stored; learning: stored
            q = np.zeros(4)
            tiles = np.zeros(19 * T, dtype=np.int64)
            used = int(dst.used[0])
            assert _q_values(s, dst.widths, T, dst.table, dst.hash_seed, dst.used, dst.theta, tiles, q, learning)
            assert np.allclose(q, expected * 13 / 19)
            assert learning or int(dst.used[0]) == used
    with pytest.raises(ConfigError, match="^init_from: transfer needs state_vars=all"):
        SarsaAgent(4, 3, SarsaConfig(state_vars="handcoded5"), seed=0).transfer_from(src, vmap)


def test_the_tile_cache_gives_the_slots_of_a_fresh_lookup():
    """active_tiles' cache (a learner's tile coordinates of its previous call): along a random walk of
    small and large steps, learning and frozen, the same slots and the same table as looking every tile
    up; a tile a frozen learner read as missing (-1) is found once another learner stores it."""
    from keepaway_bench.algorithms.sarsa.tiles import NO_TILE

    rng = np.random.default_rng(3)
    widths = np.full(13, 3.0)
    cached, fresh = Coder(widths, seed=7), Coder(widths, seed=7)
    out = np.zeros(13 * T, dtype=np.int64)
    cache = np.full(13 * T, NO_TILE, dtype=np.int64)
    s = random_state(rng)
    for step in range(300):
        s = s + rng.normal(scale=0.05 if step % 7 else 3.0, size=s.shape)  # mostly small moves, some jumps
        assert active_tiles(s, widths, T, cached.table, cached.seed, cached.used, out, True, cache)
        assert np.array_equal(out, fresh.slots(s)) and np.array_equal(cached.table, fresh.table)
        assert np.array_equal(cache, [c for c, _, _ in ref_tiles(s, widths)])
    frozen_out = np.zeros(13 * T, dtype=np.int64)
    frozen_cache = np.full(13 * T, NO_TILE, dtype=np.int64)
    new = 1000.0 + np.arange(13.0)  # tiles nobody stored yet (the walk stays within tens of metres)
    assert active_tiles(new, widths, T, fresh.table, fresh.seed, fresh.used, frozen_out, False, frozen_cache)
    assert (frozen_out == -1).all()
    stored = fresh.slots(new)  # another learner of the same table (same hash seed) stores them
    assert active_tiles(new, widths, T, fresh.table, fresh.seed, fresh.used, frozen_out, False, frozen_cache)
    assert np.array_equal(frozen_out, stored)
