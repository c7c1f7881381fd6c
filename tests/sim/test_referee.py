"""The keepaway referee: reset layout, out of bounds, taker possession (spec §3.2, §6.1, §6.3, §6.4;
checklist §18 items 8 and 9)."""

import math

import numpy as np
import pytest

from keepaway_bench.sim.native_policy import POLICY_HANDCODED, POLICY_RANDOM
from keepaway_bench.sim import engine, params, referee
from keepaway_bench.sim.world import (
    BVX,
    BVY,
    BX,
    BY,
    CYCLE,
    EP_NUMBER,
    EP_START,
    EVENT,
    EV_END,
    LAST_END,
    LAST_NUMBER,
    LAST_REASON,
    LAST_START,
    PBODY,
    PNECK,
    PVX,
    PVY,
    PX,
    PY,
    REASON_OUT,
    REASON_TAKEN,
    STUCK_COUNT,
    STUCK_X,
    STUCK_Y,
    TAKE_COUNT,
    World,
    field_seeds,
)
from keepaway_bench.task import TaskSpec


# ------------------------------------------------------------------------------------------------
# reset layout (§6.3, §18.9)
# ------------------------------------------------------------------------------------------------
def corner_slot(x, y, L, W):
    """Which of the slots 0..2 (the three keeper corners) or 3 (centre) the point (x, y) lies in, per §6.3."""
    hl, hw = L / 2, W / 2
    if -hl <= x <= -hl + 3 and -hw <= y <= -hw + 3:
        return 0
    if hl - 3 <= x <= hl and -hw <= y <= -hw + 3:
        return 1
    if hl - 3 <= x <= hl and hw - 3 <= y <= hw:
        return 2
    if -1 <= x <= 1 and -1 <= y <= 1:
        return 3
    return -1


def run_resets(task, count, seed=42):
    w = World(task, field_seeds(seed, 1))
    engine.reset(w)
    n, m = task.keepers, task.takers
    P = n + m
    pos = np.empty((count, P, 2))
    vel = np.empty((count, P, 2))
    body = np.empty((count, P))
    neck = np.empty((count, P))
    ball = np.empty((count, 4))
    take = np.empty(count, dtype=np.int64)
    for r in range(count):
        # dirty the state so that a reset that forgets something shows up
        w.players[0, :, PVX] = 0.7
        w.players[0, :, PVY] = -0.3
        w.players[0, :, PNECK] = 45.0
        w.ball[0, BVX] = 1.5
        w.ball[0, BVY] = -2.0
        w.ball[0, BX] = 3.0
        w.fi[0, TAKE_COUNT] = 3
        referee.reset_field(0, w.prm, w.players, w.ball, w.fi, w.ff, w.kbook, w.mem, w.rng)
        pos[r] = w.players[0, :, :2]
        vel[r] = w.players[0, :, 2:4]
        body[r] = w.players[0, :, PBODY]
        neck[r] = w.players[0, :, PNECK]
        ball[r] = w.ball[0]
        take[r] = w.fi[0, TAKE_COUNT]
    return pos, vel, body, neck, ball, take


@pytest.mark.parametrize("keepers,takers,L,W", [(3, 2, 20.0, 20.0), (3, 2, 25.0, 15.0), (4, 3, 30.0, 30.0),
                                                (5, 4, 35.0, 35.0)])
def test_reset_layout(keepers, takers, L, W):
    task = TaskSpec(keepers=keepers, takers=takers, length=L, width=W, profile="classic", version=0)  # §6.3: v0
    N = 10_000
    pos, vel, body, neck, ball, take = run_resets(task, N)
    n, m = keepers, takers
    hl, hw = L / 2, W / 2
    # keepers: slot of keeper i is (k0 + i) mod n
    slots = np.array([[corner_slot(x, y, L, W) for x, y in pos[r, :n]] for r in range(N)])
    assert np.all(slots >= 0), "a keeper outside every corner / centre box"
    slot_of = np.minimum(np.arange(n), 3)  # slot s >= 3 all map to the centre box
    k0 = np.empty(N, dtype=np.int64)
    for r in range(N):
        # find the rotation that explains the slots
        cands = [c for c in range(n) if all(slots[r, i] == slot_of[(c + i) % n] for i in range(n))]
        assert cands, (r, slots[r])
        k0[r] = cands[0]
    counts = np.bincount(k0, minlength=n)
    sd = math.sqrt(N * (1 / n) * (1 - 1 / n))
    assert np.all(np.abs(counts - N / n) < 5 * sd), counts
    # per corner, the jitter of U(0, 3) fills the 3 m box
    kp = pos[:, :n]
    sl = slots
    for s, (cx, cy) in enumerate([(-hl, -hw), (hl, -hw), (hl, hw)]):
        sel = kp[sl == s]
        assert len(sel) == N
        dx, dy = np.abs(sel[:, 0] - cx), np.abs(sel[:, 1] - cy)
        assert dx.max() <= 3.0 and dy.max() <= 3.0
        assert dx.min() < 0.01 and dy.min() < 0.01 and dx.max() > 2.99 and dy.max() > 2.99
        assert dx.mean() == pytest.approx(1.5, abs=0.05) and dy.mean() == pytest.approx(1.5, abs=0.05)
    if n > 3:
        sel = kp[sl == 3]
        assert len(sel) == N * (n - 3)
        assert np.abs(sel).max() <= 1.0
        assert sel[:, 0].min() < -0.98 and sel[:, 0].max() > 0.98
        assert np.abs(sel.mean(axis=0)).max() < 0.03
    # takers in the 4th corner: x in [-L/2, -L/2+3], y in [W/2-3, W/2]
    tp = pos[:, n:]
    assert tp[..., 0].min() >= -hl and tp[..., 0].max() <= -hl + 3
    assert tp[..., 1].min() >= hw - 3 and tp[..., 1].max() <= hw
    assert tp[..., 0].max() > -hl + 2.99 and tp[..., 1].min() < hw - 2.99
    if m >= 2:  # independent draws
        assert not np.allclose(tp[:, 0], tp[:, 1])
        c = np.corrcoef(tp[:, 0, 0], tp[:, 1, 0])[0, 1]
        assert abs(c) < 0.05
    # ball, velocities, necks, body angles, take count
    np.testing.assert_array_equal(ball[:, BX], np.full(N, -hl + 4.0))
    np.testing.assert_array_equal(ball[:, BY], np.full(N, -hw + 4.0))
    np.testing.assert_array_equal(ball[:, 2:], 0.0)
    np.testing.assert_array_equal(vel, 0.0)
    np.testing.assert_array_equal(neck, 0.0)
    assert body.min() >= -180.0 and body.max() <= 180.0
    assert body.min() < -179.0 and body.max() > 179.0
    np.testing.assert_array_equal(take, 0)


def test_version_1_reset_keeps_body_and_neck():
    """Version 1 (TaskSpec.version): rcssserver's KeepawayRef::resetField places the players and keeps their
    angles (the physics probe measured it, docs/fidelity.md 1); version 0 draws the bodies, zeroes the necks."""
    for version in (0, 1):
        w = World(TaskSpec(profile="modern", version=version), field_seeds(3, 1))
        engine.reset(w)
        w.players[0, :, PBODY] = np.arange(5) * 30.0 - 60.0
        w.players[0, :, PNECK] = [45.0, -20.0, 0.0, 90.0, -90.0]
        referee.reset_field(0, w.prm, w.players, w.ball, w.fi, w.ff, w.kbook, w.mem, w.rng)
        kept = np.array_equal(w.players[0, :, PBODY], np.arange(5) * 30.0 - 60.0)
        assert kept == (version == 1)
        assert np.array_equal(w.players[0, :, PNECK], [45.0, -20.0, 0.0, 90.0, -90.0] if version else [0.0] * 5)
        np.testing.assert_array_equal(w.players[0, :, 2:4], 0.0)


def test_reset_ball_position_20x20():
    pos, vel, body, neck, ball, take = run_resets(TaskSpec(), 3)
    np.testing.assert_array_equal(ball[:, :2], [[-6.0, -6.0]] * 3)


def test_engine_reset_starts_episode_one_at_cycle_zero():
    task = TaskSpec()
    w = World(task, field_seeds(3, 4))
    engine.reset(w)
    np.testing.assert_array_equal(w.fi[:, CYCLE], 0)
    np.testing.assert_array_equal(w.fi[:, EP_START], 0)
    np.testing.assert_array_equal(w.fi[:, EP_NUMBER], 1)
    np.testing.assert_array_equal(w.fi[:, TAKE_COUNT], 0)
    np.testing.assert_array_equal(w.ball[:, :2], [[-6.0, -6.0]] * 4)


# ------------------------------------------------------------------------------------------------
# judge: out of bounds and the take count (§6.1, §18.8)
# ------------------------------------------------------------------------------------------------
class Ref:
    """A single 3v2 field (or other task) whose players are placed by hand for the referee."""

    def __init__(self, task=None):
        self.task = task or TaskSpec()
        self.w = World(self.task, field_seeds(0, 1))
        self.prm = params.build(self.task, noise=False)
        self.n, self.m = self.task.keepers, self.task.takers
        self.park()
        self.w.ball[0] = (0.0, 0.0, 0.0, 0.0)
        self.w.fi[0, :] = 0

    def park(self):
        """Everybody at least 5 m from the origin."""
        for p in range(self.n + self.m):
            a = 2 * math.pi * p / (self.n + self.m)
            self.w.players[0, p, :] = (6.0 * math.cos(a), 6.0 * math.sin(a), 0.0, 0.0, 0.0, 0.0)

    def near(self, keeper=False, taker=False, dk=0.5, dt=0.5):
        """Put keeper 1 and/or taker 1 at the given distances from the ball; the rest parked."""
        self.park()
        bx, by = self.w.ball[0, BX], self.w.ball[0, BY]
        if keeper:
            self.w.players[0, 0, PX:PY + 1] = (bx + dk, by)
        if taker:
            self.w.players[0, self.n, PX:PY + 1] = (bx, by + dt)

    def judge(self):
        self.w.fi[0, CYCLE] += 1  # the referee runs with the counter already incremented
        return referee.judge(0, self.prm, self.w.players, self.w.ball, self.w.fi)

    @property
    def count(self):
        return int(self.w.fi[0, TAKE_COUNT])


@pytest.mark.parametrize("L,W", [(20.0, 20.0), (25.0, 15.0), (15.0, 30.0)])
def test_out_of_bounds_at_boundary(L, W):
    r = Ref(TaskSpec(length=L, width=W))
    hl, hw = L / 2, W / 2
    eps = 1e-9
    inside = [(hl - eps, 0.0), (-hl + eps, 0.0), (0.0, hw - eps), (0.0, -hw + eps), (hl - eps, hw - eps), (0, 0)]
    outside = [(hl, 0.0), (-hl, 0.0), (0.0, hw), (0.0, -hw), (hl + 0.5, 0.0), (0.0, -hw - 3), (hl, hw), (-hl - eps, 1.0)]
    for x, y in inside:
        r.w.ball[0] = (x, y, 0.0, 0.0)
        r.park()
        r.w.fi[0, TAKE_COUNT] = 0
        assert r.judge() == 0, (x, y)
    for x, y in outside:
        r.w.ball[0] = (x, y, 0.0, 0.0)
        r.park()
        assert r.judge() == REASON_OUT, (x, y)


def test_out_of_bounds_uses_length_for_x_and_width_for_y():
    r = Ref(TaskSpec(length=25.0, width=15.0))
    r.w.ball[0] = (10.0, 0.0, 0.0, 0.0)  # inside |x| < 12.5
    assert r.judge() == 0
    r.w.ball[0] = (0.0, 10.0, 0.0, 0.0)  # outside |y| < 7.5
    assert r.judge() == REASON_OUT


def test_out_of_bounds_uses_ball_centre():
    r = Ref()
    r.w.ball[0] = (10.0 - 0.05, 0.0, 0.0, 0.0)  # the ball's edge (0.085) is past the line, its centre is not
    assert r.judge() == 0


def test_take_count_rules():
    r = Ref()
    # taker only: counts
    r.near(taker=True)
    assert r.judge() == 0 and r.count == 1
    # keeper and taker both close: counts
    r.near(keeper=True, taker=True)
    assert r.judge() == 0 and r.count == 2
    # nobody close: unchanged
    r.near()
    assert r.judge() == 0 and r.count == 2
    # keeper only: reset to 0
    r.near(keeper=True)
    assert r.judge() == 0 and r.count == 0
    # keeper only on a zero count stays 0; nobody stays 0
    assert r.judge() == 0 and r.count == 0
    r.near()
    assert r.judge() == 0 and r.count == 0


def test_any_taker_and_any_keeper_count():
    r = Ref(TaskSpec(keepers=4, takers=3))
    r.park()
    r.w.players[0, r.n + 2, PX:PY + 1] = (0.3, -0.4)  # taker 3
    assert r.judge() == 0 and r.count == 1
    r.park()
    r.w.players[0, 3, PX:PY + 1] = (-0.7, 0.1)  # keeper 4 only
    assert r.judge() == 0 and r.count == 0


def test_taken_declared_on_the_call_after_the_fourth_count():
    r = Ref()
    pattern = ["t", "-", "kt", "-", "-", "t", "t"]  # 4 counted cycles, not consecutive
    for p in pattern:
        r.near(keeper="k" in p, taker="t" in p)
        assert r.judge() == 0
    assert r.count == 4
    # the next cycle ends the episode whoever is near the ball
    r.near(keeper=True)
    assert r.judge() == REASON_TAKEN
    r2 = Ref()
    for _ in range(4):
        r2.near(taker=True)
        assert r2.judge() == 0
    r2.near()
    assert r2.judge() == REASON_TAKEN


def test_keeper_only_cycle_restarts_the_count():
    r = Ref()
    for _ in range(3):
        r.near(taker=True)
        assert r.judge() == 0
    r.near(keeper=True)
    assert r.judge() == 0 and r.count == 0
    for _ in range(3):
        r.near(taker=True)
        assert r.judge() == 0
    r.near(taker=True)
    assert r.judge() == 0 and r.count == 4
    assert r.judge() == REASON_TAKEN


def test_out_takes_precedence_over_taken():
    r = Ref()
    for _ in range(4):
        r.near(taker=True)
        assert r.judge() == 0
    r.w.ball[0] = (10.0, 0.0, 0.0, 0.0)
    r.near(taker=True)
    assert r.judge() == REASON_OUT


def test_possession_is_strict_less_than():
    r = Ref()
    r.near(taker=True, dt=1.085)  # exactly on the radius: not near
    assert math.hypot(r.w.players[0, r.n, PX], r.w.players[0, r.n, PY]) == 1.085
    assert r.judge() == 0 and r.count == 0
    r.near(taker=True, dt=1.0849)
    assert r.judge() == 0 and r.count == 1
    # a keeper exactly on the radius does not reset the count
    r.near(keeper=True, dk=1.085)
    assert r.judge() == 0 and r.count == 1
    r.near(keeper=True, dk=1.0849)
    assert r.judge() == 0 and r.count == 0


def test_turnover_cycles_5():
    r = Ref(TaskSpec(turnover_cycles=5))
    for k in range(5):
        r.near(taker=True)
        assert r.judge() == 0
        assert r.count == k + 1
    r.near(taker=True)
    assert r.judge() == REASON_TAKEN


def test_possession_radius_parameter():
    r = Ref(TaskSpec(possession_radius=2.0))
    r.near(taker=True, dt=1.5)
    assert r.judge() == 0 and r.count == 1
    r.near(taker=True, dt=2.0)
    assert r.judge() == 0 and r.count == 1  # exactly on the radius: nobody near, unchanged
    r.near(keeper=True, dk=1.9)
    assert r.judge() == 0 and r.count == 0


# ------------------------------------------------------------------------------------------------
# ball-stuck referee (§6.2, `modern` only)
# ------------------------------------------------------------------------------------------------
def test_ball_stuck_referee_enabled_per_profile():
    assert not referee.ball_stuck_enabled(params.build(TaskSpec(profile="classic")))
    assert referee.ball_stuck_enabled(params.build(TaskSpec(profile="modern")))


def test_ball_stuck_drop_after_100_cycles_within_3m():
    task = TaskSpec(profile="modern")
    w = World(task, field_seeds(0, 1))
    engine.reset(w)
    w.ball[0] = (-6.0, -6.0, 0.01, 0.0)
    w.ff[0, STUCK_X], w.ff[0, STUCK_Y] = -6.0, -6.0
    w.fi[0, STUCK_COUNT] = 0
    w.fi[0, TAKE_COUNT] = 2
    for k in range(1, 100):
        w.ball[0, BX] = -6.0 + 2.9 * (k % 2)  # wanders, but stays within 3 m of the reference point
        referee.ball_stuck_referee(0, w.prm, w.players, w.ball, w.fi, w.ff)
        assert w.fi[0, STUCK_COUNT] == k
        assert w.ball[0, BVX] == 0.01
    w.ball[0, BX] = -4.0
    referee.ball_stuck_referee(0, w.prm, w.players, w.ball, w.fi, w.ff)  # the 100th count: drop ball in place
    assert w.ball[0, BVX] == 0.0 and w.ball[0, BVY] == 0.0
    assert w.ball[0, BX] == -4.0 and w.ball[0, BY] == -6.0
    assert w.fi[0, STUCK_COUNT] == 0
    assert (w.ff[0, STUCK_X], w.ff[0, STUCK_Y]) == (-4.0, -6.0)
    assert w.fi[0, TAKE_COUNT] == 2  # the take count is not changed


@pytest.mark.parametrize("version", [0, 1])
def test_drop_ball_clears_the_players_in_version_1(version):
    """Version 1: rcssserver's drop ball clears every player from the ball to 9.15 m + player_size, at
    rest, on the nearest point of that circle (Referee::clearPlayersFromBall); version 0 only stops the
    ball (§6.2)."""
    w = World(TaskSpec(profile="modern", version=version), field_seeds(0, 1))
    engine.reset(w)
    w.ball[0] = (0.0, 0.0, 0.0, 0.0)
    w.players[0, :, :4] = [(1.0, 0.0, 0.3, 0.0), (0.0, -2.0, 0.0, 0.1), (12.0, 0.0, 0.5, 0.0),
                           (-3.0, 4.0, 0.2, 0.2), (0.0, 9.5, 0.0, 0.0)]
    before = w.players[0].copy()
    w.ff[0, STUCK_X], w.ff[0, STUCK_Y] = 0.0, 0.0
    w.fi[0, STUCK_COUNT] = 99
    referee.ball_stuck_referee(0, w.prm, w.players, w.ball, w.fi, w.ff)
    assert w.fi[0, STUCK_COUNT] == 0
    if version == 0:
        np.testing.assert_array_equal(w.players[0], before)
        return
    r = 9.15 + 0.3 + 1e-5
    np.testing.assert_allclose(w.players[0, [0, 1, 3], :4], [(r, 0.0, 0.0, 0.0), (0.0, -r, 0.0, 0.0),
                                                             (-0.6 * r, 0.8 * r, 0.0, 0.0)], atol=1e-12)
    np.testing.assert_array_equal(w.players[0, [2, 4]], before[[2, 4]])  # beyond the circle: untouched
    np.testing.assert_array_equal(w.players[0, :, 4:], before[:, 4:])  # angles kept (Player::place)


@pytest.mark.parametrize("version", [0, 1])
def test_ball_stuck_count_carries_over_a_reset_in_version_1(version):
    """Version 1: KeepawayRef::resetField places the ball without a change of play mode, so BallStuckRef's
    counter and reference point carry over the reset; version 0 restarts them (§6.2). A field's first
    reset starts them in both."""
    w = World(TaskSpec(profile="modern", version=version), field_seeds(0, 1))
    engine.reset(w)
    assert w.fi[0, STUCK_COUNT] == 0 and (w.ff[0, STUCK_X], w.ff[0, STUCK_Y]) == (-6.0, -6.0)
    w.fi[0, CYCLE] = 500
    w.fi[0, STUCK_COUNT] = 40
    w.ff[0, STUCK_X], w.ff[0, STUCK_Y] = -5.0, -6.5
    referee.reset_field(0, w.prm, w.players, w.ball, w.fi, w.ff, w.kbook, w.mem, w.rng)
    kept = (w.fi[0, STUCK_COUNT], w.ff[0, STUCK_X], w.ff[0, STUCK_Y])
    assert kept == ((40, -5.0, -6.5) if version else (0, -6.0, -6.0))


def test_ball_stuck_moving_more_than_3m_restarts():
    task = TaskSpec(profile="modern")
    w = World(task, field_seeds(0, 1))
    engine.reset(w)
    w.ff[0, STUCK_X], w.ff[0, STUCK_Y] = 0.0, 0.0
    w.ball[0] = (0.0, 0.0, 0.5, 0.0)
    for _ in range(50):
        referee.ball_stuck_referee(0, w.prm, w.players, w.ball, w.fi, w.ff)
    assert w.fi[0, STUCK_COUNT] == 50
    w.ball[0, BX] = 3.0  # exactly 3 m: not more than the area, still counts
    referee.ball_stuck_referee(0, w.prm, w.players, w.ball, w.fi, w.ff)
    assert w.fi[0, STUCK_COUNT] == 51
    w.ball[0, BX] = 3.0001
    referee.ball_stuck_referee(0, w.prm, w.players, w.ball, w.fi, w.ff)
    assert w.fi[0, STUCK_COUNT] == 0
    assert w.ff[0, STUCK_X] == 3.0001
    assert w.ball[0, BVX] == 0.5


# ------------------------------------------------------------------------------------------------
# episodes through the engine (§3.2, §6.1)
# ------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("policy", [POLICY_HANDCODED, POLICY_RANDOM])
def test_episodes_tile_the_timeline(policy):
    task = TaskSpec()
    w = World(task, field_seeds(9, 2))
    engine.reset(w)
    prev_end = [0, 0]
    for e in range(1, 16):
        engine.advance(w, policy)
        for b in range(2):
            assert w.fi[b, EVENT] == EV_END
            assert w.fi[b, LAST_NUMBER] == e
            assert w.fi[b, LAST_START] == prev_end[b]
            assert w.fi[b, LAST_END] > w.fi[b, LAST_START]
            assert w.fi[b, LAST_END] == w.fi[b, CYCLE]
            assert w.fi[b, EP_START] == w.fi[b, CYCLE]
            assert w.fi[b, EP_NUMBER] == e + 1
            assert w.fi[b, LAST_REASON] in (REASON_OUT, REASON_TAKEN)
            prev_end[b] = int(w.fi[b, LAST_END])
            # the field was reset: the §6.3 layout
            np.testing.assert_array_equal(w.ball[b], [-6.0, -6.0, 0.0, 0.0])
            np.testing.assert_array_equal(w.players[b, :, PVX], 0.0)
            assert w.fi[b, TAKE_COUNT] == 0


def test_field_alone_equals_field_in_batch():
    task = TaskSpec()
    batch = World(task, field_seeds(21, 3))
    alone = World(task, field_seeds(21, 1, first=2))
    engine.reset(batch)
    engine.reset(alone)
    for _ in range(5):
        engine.advance(batch, POLICY_HANDCODED)
        engine.advance(alone, POLICY_HANDCODED)
        assert batch.fi[2, LAST_END] == alone.fi[0, LAST_END]
        assert batch.fi[2, LAST_REASON] == alone.fi[0, LAST_REASON]
        np.testing.assert_array_equal(batch.players[2], alone.players[0])
