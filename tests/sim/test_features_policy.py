"""State variables, keeper policies, get-open grid and task configuration
(spec §3.1, §8.10, §10, §11, §13; checklist §18 items 12-14)."""

import math

import numpy as np
import pytest

from keepaway_bench import features
from keepaway_bench.algorithms.baselines import HandCodedAgent, HandCodedConfig
from keepaway_bench.sim.native_policy import POLICY_EXTERNAL, handcoded_action
from keepaway_bench.sim import engine, params, skills, state_vector
from keepaway_bench.sim.world import EV_DECISION, EVENT, PENDING, World, field_seeds
from keepaway_bench.task import ConfigError, TaskSpec


# ------------------------------------------------------------------------------------------------
# an independent implementation of the §10 table
# ------------------------------------------------------------------------------------------------
def ref_state(keepers, takers, k=0):
    K = [np.asarray(p, dtype=float) for p in keepers]
    T = [np.asarray(p, dtype=float) for p in takers]
    n, m = len(K), len(T)
    k1 = K[k]

    def d(a, b):
        return float(np.linalg.norm(a - b))

    def ang(a, o, b):  # angle at o between the rays to a and to b, via atan2(|cross|, dot)
        u, v = a - o, b - o
        return math.degrees(math.atan2(abs(u[0] * v[1] - u[1] * v[0]), u[0] * v[0] + u[1] * v[1]))

    others = sorted([i for i in range(n) if i != k], key=lambda i: (d(K[i], k1), i))
    tk = sorted(range(m), key=lambda j: (d(T[j], k1), j))
    C = np.zeros(2)
    s = [d(k1, C)]
    s += [d(k1, K[i]) for i in others]
    s += [d(k1, T[j]) for j in tk]
    s += [d(K[i], C) for i in others]
    s += [d(T[j], C) for j in tk]
    s += [min(d(K[i], T[j]) for j in tk) for i in others]
    s += [min(ang(K[i], k1, T[j]) for j in tk) for i in others]
    assert len(s) == 4 * n + 2 * m - 3
    return np.array(s)


@pytest.mark.parametrize("n,m,length", [(3, 2, 13), (4, 3, 19), (5, 4, 25), (3, 3, 15), (6, 2, 25)])
def test_state_length(n, m, length):
    rng = np.random.default_rng(n * 10 + m)
    s = features.state_of_positions(rng.uniform(-10, 10, (n, 2)), rng.uniform(-10, 10, (m, 2)))
    assert s.shape == (length,)
    assert TaskSpec(keepers=n, takers=m).n_features == length
    assert len(features.feature_names(n, m)) == length


def test_feature_names_3v2_order():
    assert features.feature_names(3, 2) == [
        "d(K1,C)", "d(K1,K2)", "d(K1,K3)", "d(K1,T1)", "d(K1,T2)", "d(K2,C)", "d(K3,C)", "d(T1,C)", "d(T2,C)",
        "minD(K2)", "minD(K3)", "minA(K2)", "minA(K3)",
    ]


def test_state_hand_computed_3v2():
    K1, K2, K3 = (3.0, 4.0), (3.0, -4.0), (6.0, 8.0)  # d(K1,K2) = 8, d(K1,K3) = 5 -> order K3, K2
    Ta, Tb = (0.0, 0.0), (3.0, 7.0)  # d(K1,Ta) = 5, d(K1,Tb) = 3 -> order Tb, Ta
    s = features.state_of_positions([K1, K2, K3], [Ta, Tb])
    a = math.degrees(math.acos(0.8))  # 36.87 deg
    expected = [
        5.0,  # d(K1, C)
        5.0, 8.0,  # d(K1, K3), d(K1, K2)
        3.0, 5.0,  # d(K1, Tb), d(K1, Ta)
        10.0, 5.0,  # d(K3, C), d(K2, C)
        math.sqrt(58.0), 0.0,  # d(Tb, C), d(Ta, C)
        math.sqrt(10.0), 5.0,  # minD(K3) to Tb, minD(K2) to Ta
        a, a,  # K3-K1-Tb: cos = 12/15; K2-K1-Ta: cos = 32/40
    ]
    np.testing.assert_allclose(s, expected, atol=1e-9)


def test_state_min_angle_picks_smallest_over_takers():
    K1, K2, K3 = (0.0, 0.0), (10.0, 0.0), (0.0, -12.0)
    T1, T2 = (4.0, 4.0), (-3.0, -3.0)  # seen from K1: K2 at 0 deg, K3 at -90, T1 at 45, T2 at -135
    s = features.state_of_positions([K1, K2, K3], [T1, T2])
    # others: K2 (10 m) then K3 (12 m); takers: T2 (sqrt 18) before T1 (sqrt 32)
    assert s[3] == pytest.approx(math.sqrt(18.0), abs=1e-12)
    assert s[4] == pytest.approx(math.sqrt(32.0), abs=1e-12)
    assert s[11] == pytest.approx(45.0, abs=1e-9)  # K2: min(45, 135)
    assert s[12] == pytest.approx(45.0, abs=1e-9)  # K3: min(135, 45)
    assert s[9] == pytest.approx(math.hypot(6.0, 4.0), abs=1e-12)  # K2 to T1
    assert s[10] == pytest.approx(math.hypot(3.0, 9.0), abs=1e-12)  # K3 to T2


def test_state_ties_keep_lower_index():
    K1, Ka, Kb = (1.0, 1.0), (4.0, 5.0), (-2.0, -3.0)  # both exactly 5 m from K1
    s = features.state_of_positions([K1, Ka, Kb], [(20.0, 0.0), (0.0, 20.0)])
    assert s[1] == s[2] == 5.0
    assert s[5] == pytest.approx(math.sqrt(41.0), abs=1e-12)  # Ka (lower index) first
    assert s[6] == pytest.approx(math.sqrt(13.0), abs=1e-12)
    s = features.state_of_positions([K1, Kb, Ka], [(20.0, 0.0), (0.0, 20.0)])
    assert s[5] == pytest.approx(math.sqrt(13.0), abs=1e-12)
    assert s[6] == pytest.approx(math.sqrt(41.0), abs=1e-12)
    # takers tied at 5 m from K1
    s = features.state_of_positions([K1, (9.0, 9.0), (-9.0, 9.0)], [(4.0, 5.0), (-2.0, -3.0)])
    assert s[7] == pytest.approx(math.sqrt(41.0), abs=1e-12)
    assert s[8] == pytest.approx(math.sqrt(13.0), abs=1e-12)


@pytest.mark.parametrize("n,m", [(3, 2), (4, 3), (5, 4)])
@pytest.mark.parametrize("k", [0, 1, 2])
def test_state_matches_geometry_random(n, m, k):
    rng = np.random.default_rng(1000 + 100 * n + 10 * m + k)
    for _ in range(50):
        K = rng.uniform(-12, 12, (n, 2))
        T = rng.uniform(-12, 12, (m, 2))
        s = features.state_of_positions(K, T, k=k)
        np.testing.assert_allclose(s, ref_state(K, T, k), atol=1e-9, rtol=0)
        assert np.all(s[3 * n + 2 * m - 2:] >= 0.0) and np.all(s[3 * n + 2 * m - 2:] <= 180.0)


@pytest.mark.parametrize("stale", [1, 2, 3, 4])
def test_no_state_vector_when_a_player_is_not_usable(stale):
    """§10: a teammate or taker older than 12 cycles means no state vector; 12 is still usable (§7.4)."""
    n, m = 3, 2
    rng = np.random.default_rng(stale)
    pl = np.zeros((n + m, 6))
    pl[:, :2] = rng.uniform(-9, 9, (n + m, 2))
    out = np.zeros(4 * n + 2 * m - 3)
    order = np.zeros(n + m, dtype=np.int64)
    age = np.zeros((n + m + 1, 2), dtype=np.int64)
    age[stale, 0] = 12
    assert state_vector.state_vector(pl, age, 0, n, m, out, order)
    np.testing.assert_allclose(out, ref_state(pl[:n, :2], pl[n:, :2]), atol=1e-9)
    age[stale, 0] = 13
    assert not state_vector.state_vector(pl, age, 0, n, m, out, order)


# ------------------------------------------------------------------------------------------------
# hand-coded policy (§11, §18.14)
# ------------------------------------------------------------------------------------------------
def make_s(n, m, d_t1, minD, minA):
    """A state vector with d(K1,T1), minD(K2..Kn), minA(K2..Kn) at the indices of the §10 table."""
    s = np.full(4 * n + 2 * m - 3, 99.0)
    s[n] = d_t1
    s[2 * n + 2 * m - 1: 3 * n + 2 * m - 2] = minD
    s[3 * n + 2 * m - 2: 4 * n + 2 * m - 3] = minA
    return s


def hc(s, n, m, hold_distance=5.0, dist_weight=4.0, hold_score=90.0):
    return int(handcoded_action(s, n, m, hold_distance, dist_weight, hold_score))


def test_handcoded_3v2_indices():
    s = make_s(3, 2, 4.0, [5.0, 10.0], [20.0, 60.0])
    np.testing.assert_array_equal(np.nonzero(s != 99.0)[0], [3, 9, 10, 11, 12])


def test_handcoded_far_taker_holds():
    assert hc(make_s(3, 2, 6.0, [20.0, 20.0], [180.0, 180.0]), 3, 2) == 0


def test_handcoded_passes_to_best_lane():
    assert hc(make_s(3, 2, 4.0, [5.0, 10.0], [20.0, 60.0]), 3, 2) == 2  # scores 40 and 100
    assert hc(make_s(3, 2, 4.0, [10.0, 5.0], [60.0, 20.0]), 3, 2) == 1  # scores 100 and 40


def test_handcoded_score_exactly_90_holds():
    assert hc(make_s(3, 2, 4.0, [10.0, 5.0], [50.0, 20.0]), 3, 2) == 0  # 90 is not > 90
    assert hc(make_s(3, 2, 4.0, [10.0, 5.0], [50.0 + 1e-9, 20.0]), 3, 2) == 1


def test_handcoded_hold_distance_is_strict():
    assert hc(make_s(3, 2, 5.0, [10.0, 5.0], [60.0, 20.0]), 3, 2) == 1  # 5 is not > 5: a pass is allowed
    assert hc(make_s(3, 2, 5.0 + 1e-9, [10.0, 5.0], [60.0, 20.0]), 3, 2) == 0


def test_handcoded_ties_keep_lower_index():
    assert hc(make_s(3, 2, 4.0, [10.0, 10.0], [60.0, 60.0]), 3, 2) == 1


def test_handcoded_4v3_and_5v4():
    assert hc(make_s(4, 3, 2.0, [5.0, 10.0, 12.0], [20.0, 60.0, 70.0]), 4, 3) == 3  # 40, 100, 118
    assert hc(make_s(4, 3, 2.0, [5.0, 10.0, 1.0], [20.0, 60.0, 70.0]), 4, 3) == 2  # 40, 100, 74
    assert hc(make_s(5, 4, 2.0, [1.0, 1.0, 30.0, 1.0], [1.0, 1.0, 1.0, 1.0]), 5, 4) == 3
    assert hc(make_s(5, 4, 7.0, [1.0, 1.0, 30.0, 1.0], [1.0, 1.0, 1.0, 1.0]), 5, 4) == 0


def test_handcoded_parameters():
    s = make_s(3, 2, 4.0, [5.0, 6.0], [20.0, 10.0])  # scores 40 and 34 with weight 4
    assert hc(s, 3, 2) == 0
    assert hc(s, 3, 2, hold_score=30.0) == 1
    assert hc(s, 3, 2, hold_score=30.0, dist_weight=8.0) == 1  # 60 and 58
    assert hc(s, 3, 2, hold_score=30.0, dist_weight=12.0) == 2  # 80 and 82
    assert hc(s, 3, 2, hold_score=30.0, hold_distance=3.0) == 0


def test_handcoded_agent_wrapper():
    agent = HandCodedAgent(3, 2, HandCodedConfig(hold_distance=5.0, dist_weight=4.0, hold_score=90.0))
    assert agent.start_episode(make_s(3, 2, 4.0, [5.0, 10.0], [20.0, 60.0])) == 2
    assert agent.step(3.0, make_s(3, 2, 6.0, [5.0, 10.0], [20.0, 60.0])) == 0


def test_handcoded_on_positions():
    rng = np.random.default_rng(77)
    seen = set()
    for _ in range(300):
        K = rng.uniform(-10, 10, (3, 2))
        T = K[0] + rng.uniform(-6, 6, (2, 2))
        s = features.state_of_positions(K, T)
        r = ref_state(K, T)
        # the rule of §11 on the independently computed state
        if r[3] > 5.0:
            want = 0
        else:
            scores = [4 * r[9] + r[11], 4 * r[10] + r[12]]
            want = 0
            best = 90.0
            for i, sc in enumerate(scores):
                if sc > best:
                    want, best = i + 1, sc
        assert hc(s, 3, 2) == want
        seen.add(want)
    assert seen == {0, 1, 2}


# ------------------------------------------------------------------------------------------------
# decision interface: observations and set_actions (§13)
# ------------------------------------------------------------------------------------------------
def _to_decision(task, seed=5, B=2):
    w = World(task, field_seeds(seed, B))
    engine.reset(w)
    for _ in range(50):
        engine.advance(w, POLICY_EXTERNAL)
        if (w.fi[:, EVENT] == EV_DECISION).any():
            return w
    raise AssertionError("no decision point reached")


def test_observation_is_deciders_state_vector():
    task = TaskSpec(perception="full")
    w = _to_decision(task)
    checked = 0
    for b in range(w.B):
        if w.fi[b, EVENT] != EV_DECISION:
            continue
        for k in range(task.keepers):
            if w.decide[b, k] == 1:
                K = w.players[b, :task.keepers, :2]
                T = w.players[b, task.keepers:, :2]
                # stored at float32 precision (the interfaces' observation dtype)
                np.testing.assert_allclose(w.obs[b, k], ref_state(K, T, k), rtol=1e-7, atol=1e-6)
                np.testing.assert_array_equal(w.obs[b, k], w.obs[b, k].astype(np.float32))
                # the decider has the ball within kickable distance (§13)
                assert math.hypot(*(w.ball[b, :2] - w.players[b, k, :2])) <= 1.085
                checked += 1
    assert checked >= 1


def test_set_actions_validation():
    task = TaskSpec()
    w = _to_decision(task)
    n = task.keepers
    b = int(np.nonzero(w.fi[:, EVENT] == EV_DECISION)[0][0])
    k = int(np.nonzero(w.decide[b] == 1)[0][0])
    before = w.actions.copy()
    with pytest.raises(ValueError):
        engine.set_actions(w, np.zeros((w.B, n + 1), dtype=np.int64))
    with pytest.raises(ValueError):
        engine.set_actions(w, np.zeros((w.B, n)))  # float dtype
    for bad in (n, -1):
        a = np.zeros((w.B, n), dtype=np.int64)
        a[b, k] = bad
        with pytest.raises(ValueError):
            engine.set_actions(w, a)
    np.testing.assert_array_equal(w.actions, before)  # a refused call changes nothing
    assert w.fi[b, PENDING] == 1
    a = np.zeros((w.B, n), dtype=np.int64)
    a[b, k] = n - 1
    engine.set_actions(w, a)
    assert w.actions[b, k] == n - 1


# ------------------------------------------------------------------------------------------------
# get open grid (§8.10, §18.12)
# ------------------------------------------------------------------------------------------------
def ref_in_cone(o, A, B, w):
    o, A, B = (np.asarray(v, dtype=float) for v in (o, A, B))
    ab = B - A
    u = float(np.dot(o - A, ab) / np.dot(ab, ab))
    f = A + u * ab
    return (np.linalg.norm(o - f) < w * np.linalg.norm(f - A) and 0.0 <= u <= 1.0
            and np.linalg.norm(o - A) < np.linalg.norm(B - A))


def ref_get_open(L, W, pos, me, opponents, frm):
    best, best_cong = None, 1000.0
    for i in range(5):
        for j in range(5):
            P = np.array([-L / 2 + 0.15 * L + i * 0.7 * L / 4, -W / 2 + 0.15 * W + j * 0.7 * W / 4])
            cong = sum(1.0 / np.linalg.norm(pos[q] - P) for q in range(len(pos))
                       if q != me and not np.array_equal(pos[q], P))
            if cong < best_cong and not any(ref_in_cone(pos[q], frm, P, 0.3) for q in opponents):
                best, best_cong = P, cong
    return (0.0, 0.0) if best is None else tuple(best)


def test_fill_open_grid_points_and_inverse_distances(open_grid):
    """The grid of §8.10, and 1 / d exactly as a scalar square root and division give it (0 at d = 0)."""
    task = TaskSpec(length=25.0, width=15.0)
    prm = params.build(task, noise=False)
    P = task.n_players
    pl = np.zeros((P, 6))
    pl[:, :2] = np.random.default_rng(3).uniform(-7.0, 7.0, (P, 2))
    pl[2, :2] = (-8.75, 0.0)  # on grid point 5 * 0 + 2
    grid = open_grid(prm, pl)
    xs = [-8.75, -4.375, 0.0, 4.375, 8.75]
    ys = [-5.25, -2.625, 0.0, 2.625, 5.25]
    assert grid[P] == pytest.approx([x for x in xs for _ in ys], abs=1e-12)
    assert grid[P + 1] == pytest.approx([y for _ in xs for y in ys], abs=1e-12)
    for q in range(P):
        for g in range(25):
            dx, dy = pl[q, 0] - grid[P, g], pl[q, 1] - grid[P + 1, g]
            d = math.sqrt(dx * dx + dy * dy)
            assert grid[q, g] == (1.0 / d if d > 0.0 else 0.0)
    assert grid[2, 2] == 0.0


@pytest.mark.parametrize("L,W,grid_x,grid_y", [
    (20.0, 20.0, [-7.0, -3.5, 0.0, 3.5, 7.0], [-7.0, -3.5, 0.0, 3.5, 7.0]),
    (25.0, 15.0, [-8.75, -4.375, 0.0, 4.375, 8.75], [-5.25, -2.625, 0.0, 2.625, 5.25]),
])
def test_get_open_grid(L, W, grid_x, grid_y, open_grid):
    task = TaskSpec(length=L, width=W)
    prm = params.build(task, noise=False)
    n, P = task.keepers, task.n_players
    rng = np.random.default_rng(int(L * 100 + W))
    age = np.zeros((P + 1, 2), dtype=np.int64)
    chosen = set()
    for _ in range(60):
        pl = np.zeros((P, 6))
        pl[:, 0] = rng.uniform(-L / 2, L / 2, P)
        pl[:, 1] = rng.uniform(-W / 2, W / 2, P)
        pl[:, 4] = rng.uniform(-180, 180, P)
        bl = np.array([pl[0, 0] + 0.5, pl[0, 1], 0.0, 0.0])  # a stopped ball next to keeper 1: From = ball
        memo = np.full((P, params.INTERCEPT_HORIZON + 1), skills.MEMO_EMPTY, dtype=np.int64)
        me = 1
        gx, gy = skills.get_open_point(prm, pl, bl, age, me, 0, memo, open_grid(prm, pl))
        ex, ey = ref_get_open(L, W, pl[:, :2], me, range(n, P), bl[:2])
        assert (gx, gy) == pytest.approx((ex, ey), abs=1e-9)
        assert min(abs(gx - v) for v in grid_x) < 1e-9
        assert min(abs(gy - v) for v in grid_y) < 1e-9
        chosen.add((round(gx, 6), round(gy, 6)))
    assert len(chosen) >= 5  # the tests visit several grid points


def test_get_open_blocked_lane_moves_to_next_point(open_grid):
    task = TaskSpec()
    prm = params.build(task, noise=False)
    P = task.n_players
    pl = np.zeros((P, 6))
    # keeper 1 (fastest, with the ball) at the centre; everybody else crowded near (7, 7)
    pl[0, :2] = (0.0, 0.0)
    pl[1, :2] = (6.0, 5.0)  # me
    pl[2, :2] = (7.5, 6.5)
    pl[3, :2] = (6.5, 7.5)
    pl[4, :2] = (7.0, 6.0)
    bl = np.array([0.5, 0.0, 0.0, 0.0])
    age = np.zeros((P + 1, 2), dtype=np.int64)
    memo = np.full((P, params.INTERCEPT_HORIZON + 1), skills.MEMO_EMPTY, dtype=np.int64)
    got = skills.get_open_point(prm, pl, bl, age, 1, 0, memo, open_grid(prm, pl))
    assert got == pytest.approx(ref_get_open(20.0, 20.0, pl[:, :2], 1, range(3, 5), bl[:2]), abs=1e-9)
    assert got == pytest.approx((-7.0, -7.0), abs=1e-9)  # the far corner of the grid
    # a taker in the lane from the ball to (-7, -7) blocks it
    pl[4, :2] = (-3.0, -3.2)
    memo[:] = skills.MEMO_EMPTY
    got2 = skills.get_open_point(prm, pl, bl, age, 1, 0, memo, open_grid(prm, pl))
    want2 = ref_get_open(20.0, 20.0, pl[:, :2], 1, range(3, 5), bl[:2])
    assert want2 != pytest.approx((-7.0, -7.0))
    assert got2 == pytest.approx(want2, abs=1e-9)


# ------------------------------------------------------------------------------------------------
# TaskSpec (§3.1, A.1)
# ------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("kwargs,field", [
    (dict(keepers=2), "task.keepers"),
    (dict(takers=1), "task.takers"),
    (dict(length=-5.0), "task.length"),
    (dict(length=8.0), "task.length"),
    (dict(length=0), "task.length"),
    (dict(width=8), "task.width"),
    (dict(width=-20.0), "task.width"),
    (dict(width=float("nan")), "task.width"),
    (dict(profile="vintage"), "task.profile"),
    (dict(profile="Classic"), "task.profile"),
    (dict(perception="telepathy"), "task.perception"),
    (dict(perception="Full"), "task.perception"),
    (dict(see_phase="sometimes"), "task.see_phase"),
    (dict(communication=1), "task.communication"),
    (dict(turnover_cycles=0), "task.turnover_cycles"),
    (dict(possession_radius=0.0), "task.possession_radius"),
    (dict(possession_radius=-1.0), "task.possession_radius"),
    (dict(max_episode_cycles=-1), "task.max_episode_cycles"),
])
def test_taskspec_validation(kwargs, field):
    with pytest.raises(ConfigError) as e:
        TaskSpec(**kwargs)
    msg = str(e.value)
    assert msg.startswith(field + ":") or msg.startswith(field + " "), msg
    assert "\n" not in msg


def test_taskspec_perception_modes_and_default():
    assert TaskSpec().perception == "unrestricted"  # the spec's default (§7.1)
    assert (TaskSpec().profile, TaskSpec().version) == ("modern", 1)  # the validated default (issue 16)
    for mode in ("full", "unrestricted", "narrow"):
        assert TaskSpec(perception=mode).name == f"3v2-20x20/modern/{mode}/v1"
    with pytest.raises(ConfigError, match=r"task.perception: 'telepathy' is unknown; allowed: full, unrestricted, narrow"):
        TaskSpec(perception="telepathy")


@pytest.mark.parametrize("kwargs", [dict(length=8.5), dict(width=8.01), dict(keepers=3, takers=2),
                                    dict(keepers=5, takers=4, length=35, width=35), dict(profile="modern")])
def test_taskspec_valid(kwargs):
    t = TaskSpec(**kwargs)
    assert t.n_features == 4 * t.keepers + 2 * t.takers - 3


@pytest.mark.parametrize("kwargs,task_id,name", [
    (dict(), "3v2-20x20", "3v2-20x20/modern/unrestricted/v1"),  # the default
    (dict(profile="classic", version=0), "3v2-20x20", "3v2-20x20/classic/unrestricted"),
    (dict(keepers=4, takers=3, length=30.0, width=30.0, profile="modern", perception="full", version=0), "4v3-30x30",
     "4v3-30x30/modern/full"),
    (dict(length=25, width=25, perception="narrow", profile="classic", version=0), "3v2-25x25",
     "3v2-25x25/classic/narrow"),
    (dict(length=22.5, width=20.0, profile="classic", version=0), "3v2-22.5x20", "3v2-22.5x20/classic/unrestricted"),
    (dict(keepers=5, takers=4, length=35.0, width=17.25, profile="classic", version=0), "5v4-35x17.25",
     "5v4-35x17.25/classic/unrestricted"),
])
def test_task_id_and_name(kwargs, task_id, name):
    t = TaskSpec(**kwargs)
    assert t.task_id == task_id
    assert t.name == name
