"""World models of the noisy perception modes: see schedule through the engine, sensor cone, ages and
usability, prediction, own-kick prediction, communication, anonymous matching, neck control and
determinism (spec §5.5, §7.2-§7.7, §9.1, §13; checklist §18 item 7)."""

import math

import numpy as np
import pytest

from keepaway_bench import features
from keepaway_bench.sim.native_policy import POLICY_ALWAYS_HOLD, POLICY_EXTERNAL, POLICY_HANDCODED, handcoded_action
from keepaway_bench.sim import engine, params, physics, skills, state_vector
from keepaway_bench.sim import perception as pc
from keepaway_bench.sim.behaviours import keeper_command, neck_to_point, taker_command
from keepaway_bench.sim.world import (
    AGE_UNKNOWN,
    CYCLE,
    DECIDE_CLUELESS,
    DECIDE_NONE,
    EV_DECISION,
    EV_END,
    EVENT,
    KP_ME_VALID,
    KP_ME_VX,
    KP_ME_VY,
    KP_ME_X,
    KP_ME_Y,
    KP_VALID,
    LAST_EXEC_ACTION,
    LAST_EXEC_CYCLE,
    M_SEARCH_CYCLE,
    MSG_BALL,
    MSG_BCYCLES,
    MSG_BVX,
    MSG_BVY,
    MSG_BX,
    MSG_BY,
    MSG_OPP,
    MSG_OX,
    MSG_OY,
    MSG_SAID,
    MSG_SX,
    MSG_SY,
    N_KB,
    N_KPRED,
    N_MEM,
    N_MSG,
    N_SEEN,
    PASS_TARGET,
    PNECK,
    SEEN_BALL_VEL_DQ,
    World,
    field_seeds,
    stream_states,
)
from keepaway_bench.task import TaskSpec

N, M = 3, 2  # 3v2: keepers 0..2, takers 3..4
P = N + M
BALL = P  # the ball's row in ages and see reports
MEMO_W = params.INTERCEPT_HORIZON + 1


# ------------------------------------------------------------------------------------------------
# helpers
# ------------------------------------------------------------------------------------------------
def sees_at(t, phase):
    """§7.2: a see at global cycle t iff (t + phase) mod 3 in {0, 1}."""
    return (t + phase) % 3 in (0, 1)


def see_phase_for(t, see):
    """A phase that gives a see at cycle t (see=True) or none (see=False)."""
    return (-t) % 3 if see else (2 - t) % 3


class HandField:
    """One field (B = 1) of hand-made true state and belief arrays for direct calls into perception.

    Players start far apart on a circle of radius 8, at rest, body and neck 0; the ball rests at the
    centre. Every belief is unknown until set.
    """

    def __init__(self, task, seed=0):
        self.prm = params.build(task, noise=False)
        self.players = np.zeros((1, P, 6))
        for p in range(P):
            a = 2 * math.pi * p / P
            self.players[0, p, :2] = 8 * math.cos(a), 8 * math.sin(a)
        self.ball = np.zeros((1, 4))
        self.rng = stream_states(field_seeds(seed, 1))
        self.bpl = np.zeros((1, P, P, 6))
        self.bball = np.zeros((1, P, 4))
        self.bage = np.full((1, P, P + 1, 2), AGE_UNKNOWN, dtype=np.int64)
        self.kpred = np.zeros((1, P, N_KPRED))
        self.msg = np.zeros((1, P, N_MSG))
        self.seen = np.full((1, P, N_SEEN), np.inf)
        self.phase = np.zeros((1, P), dtype=np.int64)
        self.rep = np.zeros((P + 1, pc.N_REP))
        self.matched = np.zeros(P, dtype=np.bool_)
        self.memo = np.full((P, MEMO_W), skills.MEMO_EMPTY, dtype=np.int64)
        self.sync_own_rows()

    def place(self, p, x, y, vx=0.0, vy=0.0, body=0.0, neck=0.0):
        self.players[0, p] = x, y, vx, vy, body, neck
        self.sync_own_rows()

    def sync_own_rows(self):
        """Own state exact (§17 Q16), as the update would set it."""
        for q in range(P):
            self.bpl[0, q, q] = self.players[0, q]
            self.bage[0, q, q] = 0

    def believe(self, q, o, x, y, vx=0.0, vy=0.0, age=0):
        """Observer q believes player o at (x, y) moving (vx, vy), both ages `age`."""
        self.bpl[0, q, o, :4] = x, y, vx, vy
        self.bage[0, q, o] = age

    def believe_ball(self, q, x, y, vx=0.0, vy=0.0, age=0):
        self.bball[0, q] = x, y, vx, vy
        self.bage[0, q, BALL] = age

    def update(self, t, see):
        """UPDATE_WORLD_MODEL of every player at cycle t; every player sees at t iff `see`."""
        self.phase[:] = see_phase_for(t, see)
        pc.update_world_models(0, self.prm, self.players, self.ball, t, self.rng, self.bpl, self.bball, self.bage,
                               self.kpred, self.msg, self.seen, self.phase, self.rep, self.matched, self.memo)

    def say(self, q, cmd):
        pc.after_command(0, self.prm, q, cmd, self.bpl, self.bball, self.bage, self.kpred, self.msg, self.seen)

    def age(self, q, o):
        return int(self.bage[0, q, o, 0])


def new_world(task, seed=0, B=1):
    w = World(task, field_seeds(seed, B))
    engine.reset(w)
    return w


def cycle_by_cycle(w, policy, cycles):
    """Run field 0 one cycle at a time. Yields (t, players_t, ball_t): the beliefs in w are then those of
    the world-model update of cycle t, made from the true state S_t = (players_t, ball_t).

    advance(until=t + 1) runs cycle t (update, behaviours, step) and stops before the update of t + 1.
    Cycles whose step ends an episode are skipped: the reset has cleared the beliefs.
    """
    for _ in range(cycles):
        t = int(w.fi[0, CYCLE])
        players_t, ball_t = w.players[0].copy(), w.ball[0].copy()
        engine.advance(w, policy, until=t + 1)
        assert w.fi[0, CYCLE] == t + 1
        if w.fi[0, EVENT] != EV_END:
            yield t, players_t, ball_t


def run_until(w, policy, t_end):
    while w.fi[0, CYCLE] < t_end:
        engine.advance(w, policy, until=t_end)


def observer_report(mode, others, observer=(0.0, 0.0, 0.0, 0.0)):
    """pc.see of player 0 at (x, y) with body and neck `observer`; `others` maps object index
    (1..P-1 players, BALL) to a true state tuple (x, y[, vx, vy, body, neck]). Unlisted players and the ball
    are put 40 m away on the diagonals (outside the narrow cone of a head at 0)."""
    prm = params.build(TaskSpec(perception=mode), noise=False)
    players = np.zeros((P, 6))
    players[:, :2] = -40.0, -40.0
    players[0, :2] = observer[:2]
    players[0, 4:] = observer[2:]
    ball = np.array([-40.0, 40.0, 0.0, 0.0])
    for o, state in others.items():
        (ball if o == BALL else players[o])[:len(state)] = state
    rep = np.zeros((P + 1, pc.N_REP))
    pc.see(0, prm, players, ball, 0, stream_states(field_seeds(1, 1)), rep)
    return rep


def kind(rep, o):
    return int(rep[o, pc.REP_KIND])


def distance_to_observer(players, ball, q, o):
    target = ball[:2] if o == BALL else players[o, :2]
    return float(np.hypot(*(target - players[q, :2])))


def see_error_bound(d):
    """§7.3: |d_q - d| <= d (e^0.05 - 1) + 0.05 and a direction error <= 0.5 degree."""
    return 0.052 * d + 0.06 + d * math.sin(math.radians(0.5))


# ------------------------------------------------------------------------------------------------
# §7.2 see schedule through the engine (§18 item 7)
# ------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("see_phase", ["random", "aligned"])
def test_engine_gives_each_player_two_sees_in_every_three_cycles(see_phase):
    """§7.2, §18 item 7: a player's beliefs are all fresh (age 0) exactly on its see cycles."""
    w = new_world(TaskSpec(perception="unrestricted", see_phase=see_phase), seed=2)
    phase = w.phase[0].copy()
    if see_phase == "aligned":
        assert np.all(phase == 0)
    else:
        assert len(set(phase.tolist())) == 3  # this seed draws every phase
    flags = {}
    for t, _, _ in cycle_by_cycle(w, POLICY_ALWAYS_HOLD, 60):
        fresh = np.array([np.all(np.delete(w.bage[0, p, :, 0], p) == 0) for p in range(P)])
        stale = np.array([np.all(np.delete(w.bage[0, p, :, 0], p) >= 1) for p in range(P)])
        assert np.all(fresh | stale), f"cycle {t}: a see updates every object in unrestricted"
        np.testing.assert_array_equal(fresh, [sees_at(t, ph) for ph in phase], err_msg=f"cycle {t}")
        flags[t] = fresh
    windows = [t for t in flags if t + 1 in flags and t + 2 in flags]
    assert len(windows) >= 40
    for t in windows:
        np.testing.assert_array_equal(flags[t].astype(int) + flags[t + 1] + flags[t + 2], 2)


# ------------------------------------------------------------------------------------------------
# §7.3 sensor: view cone and close sensing
# ------------------------------------------------------------------------------------------------
def test_narrow_cone_and_close_sensing():
    """§7.3: in the 90-degree cone a full report with velocity; behind within 3 m an anonymous
    position; elsewhere nothing."""
    rep = observer_report("narrow", {1: (-10.0, 0.0), 2: (-2.0, 0.5, 0.3, 0.1), 3: (10.0, 2.0, 0.2, -0.1),
                                     4: (0.0, 10.0), BALL: (5.0, -3.0, 0.5, 0.2)})
    assert kind(rep, 0) == pc.KIND_NONE  # never oneself
    assert kind(rep, 1) == pc.KIND_NONE  # behind, beyond 3 m
    assert kind(rep, 4) == pc.KIND_NONE  # 90 degrees off the head, beyond 3 m
    assert kind(rep, 2) == pc.KIND_CLOSE
    assert rep[2, pc.REP_ID] == pc.ID_NONE and rep[2, pc.REP_VEL] == 0.0
    assert kind(rep, 3) == pc.KIND_VIEW
    assert rep[3, pc.REP_ID] == pc.ID_FULL and rep[3, pc.REP_VEL] == 1.0
    assert kind(rep, BALL) == pc.KIND_VIEW and rep[BALL, pc.REP_VEL] == 1.0
    # the close report is the quantised position all the same
    ex, ey, dq, _ = pc.observe_position(0.0, 0.0, 0.0, -2.0, 0.5)
    assert (rep[2, pc.REP_X], rep[2, pc.REP_Y], rep[2, pc.REP_DQ]) == (ex, ey, dq)


def test_close_sensing_reaches_exactly_three_metres():
    """§7.3: close sensing iff d <= visible_distance (3.0)."""
    rep = observer_report("narrow", {1: (-3.0, 0.0), 2: (-3.001, 0.0), BALL: (0.0, -2.9, 1.0, 0.0)})
    assert kind(rep, 1) == pc.KIND_CLOSE
    assert kind(rep, 2) == pc.KIND_NONE
    assert kind(rep, BALL) == pc.KIND_CLOSE and rep[BALL, pc.REP_VEL] == 0.0  # no velocity when close


@pytest.mark.parametrize("body,neck", [(0.0, 90.0), (60.0, 30.0), (90.0, 0.0)])
def test_cone_is_about_body_plus_neck(body, neck):
    """§7.3: the cone is centred on h = body + neck."""
    rep = observer_report("narrow", {3: (10.0, 2.0), 4: (0.0, 10.0)}, observer=(0.0, 0.0, body, neck))
    assert kind(rep, 4) == pc.KIND_VIEW
    assert kind(rep, 3) == pc.KIND_NONE


def test_cone_half_angle_is_strict():
    """§7.3: in_view iff abs(ang) < 45, strictly."""
    rep = observer_report("narrow", {1: (10.0, 0.0), 2: (10.0, 0.01)}, observer=(0.0, 0.0, 45.0, 0.0))
    assert kind(rep, 1) == pc.KIND_NONE  # exactly -45 degrees off the head
    assert kind(rep, 2) == pc.KIND_VIEW  # -44.94 degrees


def test_unrestricted_sees_everything_with_velocity():
    """§7.1, §7.3: a 360-degree view; below 20 m every player comes with number and velocity."""
    rep = observer_report("unrestricted", {1: (-10.0, 0.0), 2: (-2.0, 0.5), 3: (10.0, 2.0), 4: (0.0, -10.0),
                                           BALL: (-15.0, -5.0)}, observer=(0.0, 0.0, 30.0, -60.0))
    assert kind(rep, 0) == pc.KIND_NONE
    for o in range(1, P + 1):
        assert kind(rep, o) == pc.KIND_VIEW and rep[o, pc.REP_VEL] == 1.0
    assert np.all(rep[1:P, pc.REP_ID] == pc.ID_FULL)


def test_seen_body_and_neck_are_whole_degrees_relative_to_the_head():
    """§7.3: body_q = rint(body - h), head_q = rint(body + neck - h); belief body h + body_q, neck
    head_q - body_q."""
    rep = observer_report("unrestricted", {3: (6.0, 1.0, 0.0, 0.0, 30.4, 20.3)}, observer=(0.0, 0.0, 10.0, 5.0))
    # h = 15: body_q = rint(15.4) = 15, head_q = rint(35.7) = 36
    assert rep[3, pc.REP_BODY] == 30.0
    assert rep[3, pc.REP_NECK] == 21.0


def test_identity_loss_frequencies_follow_the_ramps():
    """§7.3: beyond 20 m the number (with velocity and body) is lost with prob (d_q - 20)/20; the ball's
    velocity part likewise; beyond 40 m the team with prob (d_q - 40)/20."""
    prm = params.build(TaskSpec(perception="unrestricted"))
    players = np.zeros((P, 6))
    players[1, :2] = 30.0, 0.0  # d_q = 30.0: ramp 0.5
    players[3, :2] = 0.0, 50.0  # d_q = 49.9 (ln 50 = 3.912 -> 3.9): number always lost, team with 0.495
    players[2, :2] = players[4, :2] = -5.0, 0.0
    ball = np.array([0.0, -30.0, 0.0, 0.0])
    rng = stream_states(field_seeds(3, 1))
    rep = np.zeros((P + 1, pc.N_REP))
    trials = 4000
    counts = dict(num_lost_30=0, ball_vel_lost=0, team_lost_50=0)
    for _ in range(trials):
        pc.see(0, prm, players, ball, 0, rng, rep)
        if rep[1, pc.REP_ID] == pc.ID_TEAM:
            assert rep[1, pc.REP_VEL] == 0.0
            counts["num_lost_30"] += 1
        else:
            assert rep[1, pc.REP_ID] == pc.ID_FULL and rep[1, pc.REP_VEL] == 1.0
        counts["ball_vel_lost"] += rep[BALL, pc.REP_VEL] == 0.0
        assert rep[3, pc.REP_ID] != pc.ID_FULL and rep[3, pc.REP_VEL] == 0.0
        counts["team_lost_50"] += rep[3, pc.REP_ID] == pc.ID_NONE
    sd = math.sqrt(trials * 0.25)
    for name, p in (("num_lost_30", 0.5), ("ball_vel_lost", 0.5), ("team_lost_50", pc.ramp(49.9, 40.0, 60.0))):
        assert abs(counts[name] - p * trials) < 5 * sd, (name, counts[name])


# ------------------------------------------------------------------------------------------------
# §7.4, §7.5 ages: unseen objects are not updated and lose confidence 0.01 per cycle
# ------------------------------------------------------------------------------------------------
def narrow_field_observer_at_origin():
    """Narrow, no communication; keeper 0 at the origin looking along +x (body 0, neck 0)."""
    f = HandField(TaskSpec(perception="narrow", communication=False))
    f.place(0, 0.0, 0.0)
    return f


def test_object_out_of_view_is_not_updated_by_a_see():
    """§7.3, §7.5 (c): a teammate behind beyond 3 m keeps its (coasted) belief; its age grows by one,
    while the ball in the cone is seen."""
    f = narrow_field_observer_at_origin()
    f.place(1, -10.0, 0.0)
    f.ball[0, :2] = 6.0, 1.0
    f.believe(0, 1, -9.0, 1.5, age=4)
    f.update(t=7, see=True)
    assert f.age(0, BALL) == 0  # the see took place
    np.testing.assert_array_equal(f.bpl[0, 0, 1, :4], [-9.0, 1.5, 0.0, 0.0])
    assert f.age(0, 1) == 5 and f.bage[0, 0, 1, 1] == 5


def test_confidence_falls_by_one_age_per_cycle_until_unusable():
    """§7.4: age = cycles since the last position information; players usable iff age <= 12, the ball
    iff age <= 10; a never-seen object stays unknown."""
    assert (skills.PLAYER_USABLE_AGE, skills.BALL_USABLE_AGE) == (12, 10)
    f = narrow_field_observer_at_origin()
    f.place(1, 10.0, 0.0)
    f.place(2, -10.0, 5.0)
    f.place(3, -10.0, -5.0)
    f.place(4, 5.0, -8.0)  # 58 degrees off the head: never seen
    f.ball[0, :2] = 5.0, 0.5
    f.update(t=0, see=True)
    assert f.age(0, 1) == 0 and f.age(0, BALL) == 0
    f.place(1, -10.0, 0.0)  # keeper 1 and the ball leave the cone
    f.ball[0, :2] = -8.0, 2.0
    for k in range(1, 16):
        f.update(t=k, see=sees_at(k, 0))  # the real schedule of phase 0
        age = f.bage[0, 0]
        assert f.age(0, 1) == k and f.age(0, BALL) == k
        assert skills.usable(age, 1) == (k <= 12)
        assert (age[BALL, 0] <= skills.BALL_USABLE_AGE) == (k <= 10)
        for o in (2, 3, 4):
            assert f.age(0, o) == AGE_UNKNOWN and not skills.usable(age, o)


# ------------------------------------------------------------------------------------------------
# §7.4, §9.1, §9.3: an unusable ball makes keepers and takers search
# ------------------------------------------------------------------------------------------------
def searching_setup(me, body, neck, vel=(0.0, 0.0), ball_at=(-5.0, 5.0), ball_age=11):
    """Player `me` at the origin believes the ball at `ball_at` with position age `ball_age`; no other
    player is known."""
    prm = params.build(TaskSpec(perception="narrow"), noise=False)
    pl = np.zeros((P, 6))
    pl[me] = 0.0, 0.0, vel[0], vel[1], body, neck
    bl = np.array([ball_at[0], ball_at[1], 0.0, 0.0])
    age = np.full((P + 1, 2), AGE_UNKNOWN, dtype=np.int64)
    age[me] = 0
    age[BALL] = ball_age
    mem = np.zeros((P, N_MEM))
    return prm, pl, bl, age, mem


def run_behaviour(me, prm, pl, bl, age, mem, t, grid):
    memo = np.full((P, MEMO_W), skills.MEMO_EMPTY, dtype=np.int64)
    if me < N:
        kb = np.zeros((N, N_KB), dtype=np.int64)
        return keeper_command(prm, pl, bl, age, mem, kb, me, t, DECIDE_NONE, 0, memo, np.zeros(P, dtype=np.int64),
                              grid)
    return taker_command(prm, pl, bl, age, mem, me, t, memo)


def expected_search_moment(body, vel, side):
    """§8.2 search_ball: turn_body_to_point(pos + polar(1, body + 60 side)) from the coasted position."""
    a = math.radians(body + 60 * side)
    qx, qy = vel[0], vel[1]  # coast(me, 1) from the origin: pos + vel
    rel = math.degrees(math.atan2(math.sin(a) - qy, math.cos(a) - qx)) - body
    rel = (rel + 180) % 360 - 180
    return float(np.clip(rel * (1 + 5 * math.hypot(*vel)), -180, 180))


@pytest.mark.parametrize("me", [0, 3])
@pytest.mark.parametrize("ball_at,side,vel", [((-5.0, 5.0), 1, (0.0, 0.0)), ((3.0, -4.0), -1, (0.0, 0.0)),
                                              ((-5.0, 5.0), 1, (0.2, 0.0))])
def test_unusable_ball_means_search_with_neck_aligned(me, ball_at, side, vel, open_grid):
    """§7.4, §9.1, §9.3: ball age 11 (conf 0.89 < 0.90) -> search_ball, a 60-degree turn toward the side
    of the believed ball, and the neck aligned with the body."""
    body, neck, t = 20.0, 30.0, 100
    prm, pl, bl, age, mem = searching_setup(me, body, neck, vel, ball_at, ball_age=11)
    (ctype, moment, _), neck_moment = run_behaviour(me, prm, pl, bl, age, mem, t, open_grid(prm, pl))
    assert ctype == physics.CMD_TURN
    assert moment == pytest.approx(expected_search_moment(body, vel, side), abs=1e-9)
    if vel == (0.0, 0.0):
        assert moment == pytest.approx(60.0 * side)
    assert neck_moment == -neck
    assert mem[me, M_SEARCH_CYCLE] == t


@pytest.mark.parametrize("me", [0, 3])
def test_ball_of_age_ten_is_still_usable(me, open_grid):
    """§7.4: age 10 (conf 0.90) is usable: no search."""
    t = 100
    prm, pl, bl, age, mem = searching_setup(me, 20.0, 30.0, ball_at=(5.0, 2.0), ball_age=10)
    mem[me, M_SEARCH_CYCLE] = -50.0
    searching = searching_setup(me, 20.0, 30.0, ball_at=(5.0, 2.0), ball_age=11)
    search_cmd, _ = run_behaviour(me, *searching, t=t, grid=open_grid(prm, searching[1]))
    cmd, _ = run_behaviour(me, prm, pl, bl, age, mem, t, open_grid(prm, pl))
    assert mem[me, M_SEARCH_CYCLE] == -50.0  # search_ball was not called
    assert cmd != search_cmd


def test_keeper_with_unusable_ball_is_not_a_decision_point():
    """§9.1, §9.2, §13: a keeper whose ball age is > 10 searches, so it is not at a decision point even if
    its stale belief puts the ball within kickable distance; with age 10 it is."""
    results = {}
    for ball_age in (10, 11):
        w = new_world(TaskSpec(perception="narrow", communication=False), seed=4)
        me = w.players[0, 0]
        w.phase[0, 0] = see_phase_for(0, see=False)
        w.bpl[0, 0] = w.players[0]
        w.bage[0, 0, :P] = 0
        w.bball[0, 0] = me[0] + 0.5, me[1], 0.0, 0.0  # believed kickable
        w.bage[0, 0, BALL] = ball_age - 1  # the update of cycle 0 adds one
        engine.advance(w, POLICY_EXTERNAL, until=1)
        assert w.bage[0, 0, BALL, 0] == ball_age
        results[ball_age] = (int(w.fi[0, EVENT]), int(w.decide[0, 0]))
    assert results[10] == (EV_DECISION, 1)
    assert results[11][1] == 0, "keeper 0 searches (ball age 11) but was put at a decision point"


# ------------------------------------------------------------------------------------------------
# §7.8 / §10 observations: full mode is the truth, noisy modes are the decider's beliefs
# ------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("mode", ["full", "unrestricted", "narrow"])
def test_observation_is_computed_from_the_deciders_beliefs(mode):
    """§7.8, §10, §13: obs = state vector of the true positions in `full`; of the decider's own beliefs
    (float32) in noisy modes, which then differs from the true-state vector."""
    w = new_world(TaskSpec(perception=mode), seed=11, B=2)
    out = np.zeros(w.task.n_features)
    order = np.zeros(P, dtype=np.int64)
    checked = 0
    for _ in range(400):
        engine.advance(w, POLICY_EXTERNAL)
        for b, k in np.argwhere(w.decide == 1):
            if w.fi[b, EVENT] != EV_DECISION:
                continue
            truth = features.state_of_positions(w.players[b, :N, :2], w.players[b, N:, :2], k)
            if mode == "full":
                np.testing.assert_allclose(w.obs[b, k], truth, rtol=1e-6, atol=1e-6)
            else:
                assert state_vector.state_vector(w.bpl[b, k], w.bage[b, k], k, N, M, out, order)
                np.testing.assert_array_equal(w.obs[b, k], out.astype(np.float32))
                assert np.abs(w.obs[b, k] - truth).max() > 1e-3
            checked += 1
        actions = np.array([[handcoded_action(w.obs[b, k], N, M, 5.0, 4.0, 90.0) for k in range(N)]
                            for b in range(w.B)], dtype=np.int64)
        engine.set_actions(w, actions)
        if checked >= 30:
            break
    assert checked >= 30


# ------------------------------------------------------------------------------------------------
# §7.3 / §7.5 (c): accuracy of a see through the engine
# ------------------------------------------------------------------------------------------------
def test_seen_positions_are_within_the_quantisation_bound():
    """§7.3, §7.5 (c): a fresh belief (age 0) is within |d_q - d| + 0.5-degree chord of the truth of its
    cycle; nearer than 20 m it is the object itself, beyond that some object of its team."""
    w = new_world(TaskSpec(perception="unrestricted"), seed=6)
    errors = []
    for _, players_t, ball_t in cycle_by_cycle(w, POLICY_HANDCODED, 50):
        for q in range(P):
            np.testing.assert_array_equal(w.bpl[0, q, q], players_t[q])  # own state exact (§17 Q16)
            for o in range(P + 1):
                if o == q or w.bage[0, q, o, 0] != 0:
                    continue
                belief = w.bball[0, q, :2] if o == BALL else w.bpl[0, q, o, :2]
                truth = ball_t[:2] if o == BALL else players_t[o, :2]
                d = distance_to_observer(players_t, ball_t, q, o)
                err = float(np.hypot(*(belief - truth)))
                if o == BALL or pc.quantize_distance(d) <= pc.UNUM_FAR:
                    assert err <= see_error_bound(d), (q, o, d, err)
                    errors.append(err)
                else:  # possibly an anonymous report matched to another belief of the same team
                    team = range(N) if o < N else range(N, P)
                    assert min(np.hypot(*(belief - players_t[j, :2])) - see_error_bound(
                        distance_to_observer(players_t, ball_t, q, j)) for j in team) <= 0
    assert len(errors) > 500
    assert max(errors) > 0.05  # there is noise


# ------------------------------------------------------------------------------------------------
# §7.5 (a): prediction between sees
# ------------------------------------------------------------------------------------------------
def prediction_field():
    """No communication; keeper 0 at the origin; its ball belief moving; takers believed far away."""
    f = HandField(TaskSpec(perception="unrestricted", communication=False))
    f.place(0, 0.0, 0.0)
    f.believe_ball(0, 2.0, 3.0, 0.5, -0.2, age=2)
    f.believe(0, 3, 9.0, 9.0, age=0)
    f.believe(0, 4, -9.0, 9.0, age=0)
    return f


def test_ball_belief_moves_once_between_sees():
    """§7.5 (a): without a see, ball.pos += ball.vel; ball.vel *= 0.94; ages grow by one."""
    f = prediction_field()
    f.update(t=4, see=False)
    np.testing.assert_allclose(f.bball[0, 0], [2.5, 2.8, 0.5 * 0.94, -0.2 * 0.94], rtol=0, atol=1e-15)
    assert tuple(f.bage[0, 0, BALL]) == (3, 3)


@pytest.mark.parametrize("opp_age,stopped", [(11, True), (12, False)])
def test_ball_stops_near_a_usable_opponent(opp_age, stopped):
    """§7.5 (a): a usable opponent (age <= 12 after the update) within 1.085 of the predicted ball sets
    ball.vel = 0; the position still moves."""
    f = prediction_field()
    f.believe(0, 4, 3.0, 2.8, age=opp_age)  # 0.5 from the predicted ball (2.5, 2.8)
    f.update(t=4, see=False)
    np.testing.assert_allclose(f.bball[0, 0, :2], [2.5, 2.8], atol=1e-15)
    want = [0.0, 0.0] if stopped else [0.47, -0.188]
    np.testing.assert_allclose(f.bball[0, 0, 2:], want, atol=1e-15)


def test_teammates_coast_between_sees():
    """§7.5 (a), §17 Q6: every teammate j != p: pos += vel, vel *= 0.4."""
    f = prediction_field()
    f.believe(0, 1, 1.0, 1.0, 0.2, 0.1, age=3)
    f.believe(0, 2, -4.0, 2.0, -0.5, 0.0, age=3)
    f.update(t=4, see=False)
    np.testing.assert_allclose(f.bpl[0, 0, 1, :4], [1.2, 1.1, 0.08, 0.04], atol=1e-15)
    np.testing.assert_allclose(f.bpl[0, 0, 2, :4], [-4.5, 2.0, -0.2, 0.0], atol=1e-15)
    assert f.age(0, 1) == 4


@pytest.mark.parametrize("artifacts", [True, False])
def test_opponents_drift_between_sees(artifacts):
    """§7.5 (a): the fastest opponent steps 0.3 toward the ball; the others shift along own-frame x
    (+0.25 for 0 < ball vx_own <= 1) with soccer artefacts, else keep their place; velocities * 0.4."""
    f = HandField(TaskSpec(perception="unrestricted", communication=False, soccer_artifacts=artifacts))
    f.place(0, 0.0, 0.0)
    f.believe_ball(0, 2.0, 3.0, 0.5, 0.0, age=2)  # predicted (2.5, 3.0), vx 0.47
    f.believe(0, 3, 2.5, 5.0, 0.1, 0.0, age=0)  # 2 m from the predicted ball: the fastest
    f.believe(0, 4, -9.0, -9.0, 0.0, 0.2, age=0)
    f.update(t=4, see=False)
    np.testing.assert_allclose(f.bpl[0, 0, 3, :4], [2.5, 4.7, 0.04, 0.0], atol=1e-12)
    shift = 0.25 if artifacts else 0.0
    np.testing.assert_allclose(f.bpl[0, 0, 4, :4], [-9.0 + shift, -9.0, 0.0, 0.08], atol=1e-12)


# ------------------------------------------------------------------------------------------------
# §7.5 (a): own-kick prediction
# ------------------------------------------------------------------------------------------------
def kicking_field():
    f = HandField(TaskSpec(perception="unrestricted", communication=False))
    f.place(0, 0.0, 0.0, 0.1, 0.0, body=10.0)
    f.ball[0] = 0.7, 0.1, 0.2, 0.0
    f.believe_ball(0, 0.7, 0.1, 0.2, 0.0, age=0)
    return f


def test_own_kick_prediction_replaces_the_ball_belief():
    """§7.5 (a): a kick by a player that believes the ball kickable stores the noise-free result
    (ball_after_kick), which the next update puts into the ball belief instead of pos += vel."""
    f = kicking_field()
    cmd = (physics.CMD_KICK, 60.0, 25.0)
    f.say(0, cmd)
    want = skills.ball_after_kick(f.prm, skills.state_of(f.bpl[0, 0], 0), f.bball[0, 0], cmd)
    assert f.kpred[0, 0, KP_VALID] == 1.0
    np.testing.assert_array_equal(f.kpred[0, 0, KP_VALID + 1:KP_ME_VALID], want)
    assert want[2] > 1.0  # the kick really changes the ball
    f.update(t=1, see=False)
    np.testing.assert_array_equal(f.bball[0, 0], want)
    assert f.kpred[0, 0, KP_VALID] == 0.0  # used once


def test_kick_without_a_kickable_belief_predicts_nothing():
    """§7.5 (a): the kick prediction needs a ball believed kickable (< 1.085)."""
    f = kicking_field()
    f.believe_ball(0, 1.1, 0.0, 0.2, 0.0, age=0)
    f.say(0, (physics.CMD_KICK, 60.0, 25.0))
    assert f.kpred[0, 0, KP_VALID] == 0.0
    f.update(t=1, see=False)
    np.testing.assert_allclose(f.bball[0, 0], [1.3, 0.0, 0.188, 0.0], atol=1e-15)


# ------------------------------------------------------------------------------------------------
# §7.6 communication
# ------------------------------------------------------------------------------------------------
def message(ball=None, opp=None, speaker_at=(0.0, 0.0)):
    """A said message: ball (x, y, vx, vy) or None, closest opponent (index, x, y) or None, own position."""
    mg = np.zeros(N_MSG)
    mg[MSG_SAID] = 1.0
    if ball is not None:
        mg[MSG_BALL] = 1.0
        mg[[MSG_BX, MSG_BY, MSG_BVX, MSG_BVY]] = ball
    mg[MSG_OPP] = -1.0
    if opp is not None:
        mg[[MSG_OPP, MSG_OX, MSG_OY]] = opp
    mg[[MSG_SX, MSG_SY]] = speaker_at
    return mg


def talking_field(seed=0):
    # the spec's messages (§7.6): version 0 (version 1 codes and hears them as keepaway-0.6 does, below)
    f = HandField(TaskSpec(perception="unrestricted", communication=True, profile="classic", version=0), seed=seed)
    for q in range(P):
        for o in range(P):
            if o != q:
                f.believe(q, o, *f.players[0, o, :2], age=5)
    return f


KEEPER_BALL = (3.0, 4.0, 0.5, 0.25)
TAKER_BALL = (-6.0, 1.0, -0.2, 0.4)
SPEAKER_AT = {1: (5.0, 5.0), 2: (-5.0, 5.0), 3: (1.0, -6.0), 4: (2.0, -7.0)}


def projected(ball):
    x, y, vx, vy = ball
    return [x + vx, y + vy, vx * 0.94, vy * 0.94]


@pytest.mark.parametrize("old_age,hears", [(1, True), (0, False)])
def test_heard_ball_replaces_only_an_old_belief(old_age, hears):
    """§7.6: a heard ball item, projected one cycle, replaces the belief iff its age is > 1 (then age 1);
    the listener's own ball otherwise."""
    f = talking_field()
    f.believe_ball(0, 1.0, 1.0, 0.1, 0.0, age=old_age)
    for s in (1, 2):
        f.msg[0, s] = message(ball=KEEPER_BALL, speaker_at=SPEAKER_AT[s])
    f.update(t=4, see=False)
    if hears:
        np.testing.assert_allclose(f.bball[0, 0], projected(KEEPER_BALL), atol=1e-15)
        assert tuple(f.bage[0, 0, BALL]) == (1, 1)
    else:
        np.testing.assert_allclose(f.bball[0, 0], [1.1, 1.0, 0.094, 0.0], atol=1e-15)
        assert tuple(f.bage[0, 0, BALL]) == (1, 1)


def test_heard_speaker_and_opponent_positions_get_age_one():
    """§7.6: the speaker's own position and its closest opponent replace old beliefs with age 1; the
    velocities are not changed; the other teammate only coasts."""
    f = talking_field()
    f.believe(0, 3, 0.0, 0.0, 0.1, 0.0, age=5)
    for s in (1, 2):
        f.msg[0, s] = message(opp=(3, 2.0, 2.0), speaker_at=SPEAKER_AT[s])
    f.update(t=4, see=False)
    speakers = [s for s in (1, 2) if f.age(0, s) == 1]
    assert len(speakers) == 1
    s, other = speakers[0], 3 - speakers[0]
    np.testing.assert_array_equal(f.bpl[0, 0, s, :2], SPEAKER_AT[s])
    assert f.age(0, other) == 6
    np.testing.assert_array_equal(f.bpl[0, 0, 3, :2], [2.0, 2.0])
    assert f.age(0, 3) == 1 and f.bage[0, 0, 3, 1] == 6
    assert f.bpl[0, 0, 3, 2] == pytest.approx(0.04)  # velocity only decayed by the prediction


def test_opponents_messages_are_never_heard():
    """§7.6: keepers hear only keepers and takers only takers."""
    f = talking_field()
    for q in range(P):
        f.believe_ball(q, 0.0, 0.0, age=5)
        f.msg[0, q] = message(ball=KEEPER_BALL if q < N else TAKER_BALL, speaker_at=SPEAKER_AT.get(q, (0, 0)))
    f.update(t=4, see=False)
    for q in range(P):
        want = projected(KEEPER_BALL if q < N else TAKER_BALL)
        np.testing.assert_allclose(f.bball[0, q], want, atol=1e-15, err_msg=f"listener {q}")
    # a taker's only teammate is the other taker
    np.testing.assert_array_equal(f.bpl[0, 3, 4, :2], SPEAKER_AT[4])
    np.testing.assert_array_equal(f.bpl[0, 4, 3, :2], SPEAKER_AT[3])


def test_keepers_ignore_takers_messages_when_no_teammate_spoke():
    """§7.6: opponents' messages are ignored, also when no teammate said anything."""
    f = talking_field()
    f.believe_ball(0, 0.0, 0.0, age=5)
    for q in (3, 4):
        f.msg[0, q] = message(ball=TAKER_BALL, speaker_at=SPEAKER_AT[q])
    f.update(t=4, see=False)
    np.testing.assert_array_equal(f.bball[0, 0], [0.0, 0.0, 0.0, 0.0])
    assert f.age(0, BALL) == 6


def test_speaker_is_drawn_uniformly_among_teammates():
    """§7.6: each listener hears one teammate, chosen uniformly among those that spoke."""
    f = talking_field(seed=5)
    for s in (1, 2):
        f.msg[0, s] = message(speaker_at=SPEAKER_AT[s])
    heard = {1: 0, 2: 0}
    trials = 400
    for _ in range(trials):
        f.bage[0, 0, 1:N] = 5
        f.update(t=4, see=False)
        for s in (1, 2):
            heard[s] += f.age(0, s) == 1
    assert heard[1] + heard[2] == trials
    assert abs(heard[1] - trials / 2) < 5 * math.sqrt(trials / 4)


def test_the_only_teammate_that_spoke_is_always_heard():
    """§7.6: the listener's message is drawn among the teammates that spoke; if one spoke, it is heard."""
    f = talking_field(seed=5)
    f.msg[0, 1] = message(speaker_at=SPEAKER_AT[1])  # keeper 2 said nothing
    missed = 0
    for _ in range(100):
        f.bage[0, 0, 1] = 5
        f.update(t=4, see=False)
        missed += f.age(0, 1) != 1
    assert missed == 0, f"keeper 1's message was not heard in {missed} of 100 cycles"


def test_pass_message_gives_listeners_the_kick_prediction():
    """§7.6: a speaker passing (kick result > 1.085 + 0.2 from its next position) says the ball after the
    kick; a listener's heard item, projected one cycle, equals the speaker's own prediction (§7.5 a)."""
    f = talking_field()
    f.place(1, 0.0, 0.0, body=0.0)
    f.believe_ball(1, 0.5, 0.0, 0.0, 0.0, age=0)
    cmd = (physics.CMD_KICK, 100.0, 0.0)
    f.say(1, cmd)
    mg = f.msg[0, 1]
    assert mg[MSG_SAID] == 1.0 and mg[MSG_BALL] == 1.0
    nx, ny, _, _, _ = skills.predict(f.prm, skills.state_of(f.bpl[0, 1], 1), cmd)
    assert (mg[MSG_SX], mg[MSG_SY]) == (nx, ny)  # own position after the command
    f.msg[0, 2] = mg  # both teammates of keeper 0 say the same
    f.believe_ball(0, -3.0, -3.0, age=5)
    f.update(t=1, see=False)
    np.testing.assert_allclose(f.bball[0, 0], f.kpred[0, 1, KP_VALID + 1:KP_ME_VALID], atol=1e-12)


def test_message_ball_item_needs_a_seen_ball():
    """§7.6: a speaker without a fresh ball report and without a kick says no ball item; one that saw
    the ball with velocity at d_q < 20 says its believed ball."""
    f = talking_field()
    f.believe_ball(1, 3.0, 3.0, 0.1, 0.0, age=0)
    f.say(1, (physics.CMD_NONE, 0.0, 0.0))
    assert f.msg[0, 1, MSG_SAID] == 1.0 and f.msg[0, 1, MSG_BALL] == 0.0
    f.seen[0, 1, SEEN_BALL_VEL_DQ] = 4.2
    f.say(1, (physics.CMD_NONE, 0.0, 0.0))
    np.testing.assert_array_equal(f.msg[0, 1, [MSG_BALL, MSG_BX, MSG_BY, MSG_BVX, MSG_BVY]], [1.0, 3.0, 3.0, 0.1, 0.0])


def test_message_names_the_closest_opponent_seen_within_three_metres():
    """§7.6: item 2 is the opponent closest to the speaker among those seen this cycle within 3 m."""
    f = talking_field()
    x, y = f.players[0, 1, :2]
    f.believe(1, 3, x + 2.0, y, age=0)
    f.believe(1, 4, x + 1.5, y, age=1)  # nearer, but not seen this cycle
    f.say(1, (physics.CMD_NONE, 0.0, 0.0))
    np.testing.assert_array_equal(f.msg[0, 1, [MSG_OPP, MSG_OX, MSG_OY]], [3.0, x + 2.0, y])
    f.believe(1, 3, x + 3.2, y, age=0)
    f.say(1, (physics.CMD_NONE, 0.0, 0.0))
    assert f.msg[0, 1, MSG_OPP] == -1.0


# ------------------------------------------------------------------------------------------------
# §7.5 (c): anonymous reports
# ------------------------------------------------------------------------------------------------
def report(entries):
    """See report with `entries` {object: (kind, id, x, y)}; velocity parts absent."""
    rep = np.zeros((P + 1, pc.N_REP))
    for o, (k, ident, x, y) in entries.items():
        rep[o, [pc.REP_KIND, pc.REP_ID, pc.REP_X, pc.REP_Y]] = k, ident, x, y
    return rep


def matching_beliefs():
    """Observer keeper 0 at the origin; believed takers 3 at (5, 0) and 4 at (-5, 0), keepers 1 (3, 3) and
    2 (-3, -3); every belief moving (0.1, 0.1) with ages 4."""
    pl = np.zeros((P, 6))
    pl[1:, :2] = [(3.0, 3.0), (-3.0, -3.0), (5.0, 0.0), (-5.0, 0.0)]
    pl[1:, 2:4] = 0.1
    age = np.full((P + 1, 2), 4, dtype=np.int64)
    age[0] = 0
    return pl, np.zeros(4), age


def apply_see(rep):
    pl, bl, age = matching_beliefs()
    pc._apply_see(0, N, rep, pl, bl, age, np.zeros(P, dtype=np.bool_), 0.0)
    return pl, bl, age


def test_anonymous_report_updates_the_nearest_belief_of_its_team_only():
    """§7.5 (c): a player without number goes to the nearest unmatched belief of its team; position only."""
    pl0, _, age0 = matching_beliefs()
    pl, _, age = apply_see(report({3: (pc.KIND_VIEW, pc.ID_TEAM, -4.8, 0.3)}))
    np.testing.assert_array_equal(pl[4, :2], [-4.8, 0.3])
    assert age[4, 0] == 0 and age[4, 1] == 4
    np.testing.assert_array_equal(pl[4, 2:], pl0[4, 2:])
    mask = np.ones(P, dtype=bool)
    mask[4] = False
    np.testing.assert_array_equal(pl[mask], pl0[mask])
    np.testing.assert_array_equal(age[:P][mask], age0[:P][mask])


def test_anonymous_report_keeps_to_its_team():
    """§7.5 (c): with the team known, a nearer belief of the other team is not a candidate."""
    pl, _, age = apply_see(report({3: (pc.KIND_VIEW, pc.ID_TEAM, 3.2, 2.5)}))  # next to keeper 1's belief
    np.testing.assert_array_equal(pl[3, :2], [3.2, 2.5])
    assert age[3, 0] == 0 and age[1, 0] == 4


def test_numbered_reports_are_matched_first():
    """§7.5 (c): numbered reports are applied first; their players are then not candidates."""
    rep = report({3: (pc.KIND_VIEW, pc.ID_TEAM, -4.9, 0.1),  # nearest to belief 4 ...
                  4: (pc.KIND_VIEW, pc.ID_FULL, 0.0, 8.0)})  # ... which is reported by number
    pl, _, age = apply_see(rep)
    np.testing.assert_array_equal(pl[4, :2], [0.0, 8.0])
    np.testing.assert_array_equal(pl[3, :2], [-4.9, 0.1])
    assert age[3, 0] == 0 and age[4, 0] == 0


def test_report_without_team_goes_to_any_team_but_never_to_oneself():
    """§7.5 (c): without the team, the nearest unmatched belief of either team; the observer's own row is
    exact and not a candidate."""
    pl, _, age = apply_see(report({1: (pc.KIND_CLOSE, pc.ID_NONE, 0.1, 0.0),  # at the observer itself
                                   3: (pc.KIND_VIEW, pc.ID_NONE, -3.0, -2.5)}))  # next to keeper 2's belief
    np.testing.assert_array_equal(pl[0], np.zeros(6))
    np.testing.assert_array_equal(pl[2, :2], [-3.0, -2.5])
    np.testing.assert_array_equal(pl[1, :2], [0.1, 0.0])  # the nearest remaining belief (3, 3)
    assert age[1, 0] == 0 and age[2, 0] == 0 and age[3, 0] == 4


def test_close_ball_updates_position_only():
    """§7.5 (c): narrow close sensing of the ball updates its position, not its velocity."""
    pl, bl, age = matching_beliefs()
    bl[:] = 1.0, 1.0, 0.3, 0.3
    rep = report({BALL: (pc.KIND_CLOSE, 0, 0.5, -0.5)})
    pc._apply_see(0, N, rep, pl, bl, age, np.zeros(P, dtype=np.bool_), 0.0)
    np.testing.assert_array_equal(bl, [0.5, -0.5, 0.3, 0.3])
    assert tuple(age[BALL]) == (0, 4)


# ------------------------------------------------------------------------------------------------
# §5.5, §7.7 neck
# ------------------------------------------------------------------------------------------------
def test_turn_neck_adds_the_moment_and_clips_to_ninety():
    """§5.5: neck = clip(neck + clip(moment, -180, 180), -90, 90), without noise; a 3-column cmds array
    leaves necks alone."""
    prm = params.build(TaskSpec(perception="narrow"))  # physics noise on: the neck has none
    players = np.zeros((P, 6))
    players[:, 0] = np.arange(P) * 3.0
    players[:, PNECK] = [80.0, -80.0, 10.0, 0.0, -90.0]
    moments = [30.0, -30.0, -30.0, 45.5, 500.0]
    ball = np.array([0.0, 9.0, 0.0, 0.0])
    rng = stream_states(field_seeds(0, 1))
    cmds = np.zeros((P, 4))
    cmds[:, 3] = moments
    physics.step(rng, 0, prm, players, ball, cmds, np.zeros((P + 1, 5)))
    np.testing.assert_array_equal(players[:, PNECK], [90.0, -90.0, -20.0, 45.5, 90.0])
    physics.step(rng, 0, prm, players, ball, np.zeros((P, 3)), np.zeros((P + 1, 5)))
    np.testing.assert_array_equal(players[:, PNECK], [90.0, -90.0, -20.0, 45.5, 90.0])


@pytest.mark.parametrize("target,want", [((1.2, 12.0), 60.0 - 15.0), ((-10.0, 2.0), 90.0 - 15.0),
                                         ((11.2, -8.0), -75.0 - 15.0), ((1.2 - 10.0, 2.0 - 10.0 * math.sqrt(3)),
                                                                        -90.0 - 15.0)])
def test_neck_to_point_aims_from_the_predicted_position_and_body(target, want):
    """§7.7: moment = clip(normalize(dir(P - pos') - body'), -90, 90) - neck, pos' and body' after cmd."""
    prm = params.build(TaskSpec(perception="narrow"), noise=False)
    st = (1.0, 2.0, 0.2, 0.0, 10.0)  # turning 40 at speed 0.2 gives body' = 10 + 40 / 2 = 30; pos' = (1.2, 2)
    assert neck_to_point(prm, st, 15.0, (physics.CMD_TURN, 40.0, 0.0), *target) == pytest.approx(want, abs=1e-9)


def test_necks_stay_within_ninety_in_narrow_play():
    """§5.5, §7.7: in narrow play the necks move and stay within [-90, 90]."""
    w = new_world(TaskSpec(perception="narrow"), seed=8)
    necks = []
    for _ in cycle_by_cycle(w, POLICY_HANDCODED, 100):
        necks.append(w.players[0, :, PNECK].copy())
    necks = np.array(necks)
    assert np.all(np.abs(necks) <= 90.0)
    assert np.count_nonzero(necks) > 50
    assert np.any(np.abs(necks) == 90.0)


# ------------------------------------------------------------------------------------------------
# determinism
# ------------------------------------------------------------------------------------------------
def snapshot(w):
    return [a.copy() for a in (w.players, w.ball, w.bpl, w.bball, w.bage, w.phase)]


@pytest.mark.parametrize("mode", ["unrestricted", "narrow"])
def test_same_seed_same_beliefs(mode):
    """§2.3, §18 item 18: same seed and configuration -> identical states and beliefs; another seed
    differs."""
    runs = []
    for seed in (21, 21, 22):
        w = new_world(TaskSpec(perception=mode), seed=seed)
        run_until(w, POLICY_HANDCODED, 500)
        runs.append(snapshot(w))
    for a, b in zip(runs[0], runs[1]):
        np.testing.assert_array_equal(a, b)
    assert not np.array_equal(runs[0][0], runs[2][0])
    assert not np.array_equal(runs[0][2], runs[2][2])


# ------------------------------------------------------------------------------------------------
# version 1: keepaway-0.6's world model where it differs from the spec (docs/fidelity.md 5)
# ------------------------------------------------------------------------------------------------
V1 = dict(profile="modern", version=1)


@pytest.mark.parametrize("version,keeper_age,stopped", [(1, 1, True), (1, 13, True), (0, 1, False)])
def test_v1_seen_ball_at_an_opponents_feet_is_stopped(version, keeper_age, stopped):
    """Version 1 (WorldModel::calculateStateBall): a taker that sees the ball within 1.085 of a keeper it
    believes in takes it for stopped. The belief is the one after this see (updateAfterSeeMessage updates
    the players before the ball), so a keeper seen now counts even if its earlier belief was stale. The
    keeper itself, for which the ball is kickable, keeps the seen velocity. Version 0 keeps the seen
    velocity for everyone (§7.5 (c))."""
    f = HandField(TaskSpec(perception="unrestricted", profile="modern", version=version))
    kx, ky = f.players[0, 0, :2]
    f.place(3, kx - 4.0, ky)  # near enough for the seen keeper and ball to stay within 1.085 of each other
    f.ball[0] = kx + 0.5, ky, 0.3, 0.1
    f.believe(3, 0, kx, ky, age=keeper_age)
    f.update(t=3, see=True)
    assert f.age(3, BALL) == 0
    taker_v = f.bball[0, 3, 2:]
    keeper_v = f.bball[0, 0, 2:]
    assert (np.all(taker_v == 0.0)) == stopped
    assert np.hypot(*keeper_v) > 0.25


def test_v1_seen_ball_velocity_is_averaged_with_the_prediction():
    """Version 1 (calculateStateBall, WorldModelUpdate.cc:2121-2136): the mean of the seen and the predicted
    velocity when neither component differs by more than 2 ball_rand |predicted velocity|."""
    bl = np.array([0.0, 0.0, 1.0, 0.5])
    pc._average_seen_ball_velocity(bl, 1.05, 0.52)  # tolerance 0.1 * 1.172
    np.testing.assert_allclose(bl[2:], [1.025, 0.51], atol=1e-15)
    bl = np.array([0.0, 0.0, 1.0, 0.5])
    pc._average_seen_ball_velocity(bl, 1.2, 0.5)  # 0.2 > 0.13: a kick in between, the seen velocity
    np.testing.assert_array_equal(bl[2:], [1.0, 0.5])


def test_v1_said_coordinates_lie_on_keepaway06s_grid():
    """Version 1 (SayMsgDataTypes.h): 73 characters over [-53, 53) in x, rounded down in the speaker's
    frame (turned by 180 degrees for the takers) and clipped to the range."""
    step = 106.0 / 73.0
    assert pc._said(0.0, -53.0, 106.0, 1.0) == pytest.approx(36 * step - 53.0)  # 36.5 rounds down
    assert pc._said(0.0, -53.0, 106.0, -1.0) == pytest.approx(53.0 - 36 * step)
    assert pc._said(60.0, -53.0, 106.0, 1.0) == pytest.approx(72 * step - 53.0)
    assert pc._said(-60.0, -53.0, 106.0, 1.0) == -53.0
    assert pc._said(0.0, -2.7, 5.4, 1.0) == pytest.approx(36 * 5.4 / 73 - 2.7)  # a stopped ball: -0.037


def test_v1_message_is_quantised_and_the_speakers_position_is_not_heard():
    """Version 1 (KeepawayPlayer::makeSayMessage, SayMsgDataTypes.h): the ball and the opponent are said
    on the 73-character grid. A listener never takes the speaker's own position (processPlayerMessage
    decodes with the listener's number); version 0 does (§7.6)."""
    for version in (0, 1):
        f = HandField(TaskSpec(perception="unrestricted", communication=True, profile="modern", version=version))
        x, y = f.players[0, 1, :2]
        f.believe_ball(1, 3.0, 3.0, 0.1, 0.0, age=0)
        f.seen[0, 1, SEEN_BALL_VEL_DQ] = 4.2
        f.believe(1, 3, x + 2.0, y - 0.5, age=0)
        f.say(1, (physics.CMD_NONE, 0.0, 0.0))
        mg = f.msg[0, 1]
        said = [mg[MSG_BX], mg[MSG_BY], mg[MSG_OX], mg[MSG_OY]]
        exact = [3.0, 3.0, x + 2.0, y - 0.5]
        if version:
            grid = [pc._said(3.0, -53.0, 106.0, 1.0), pc._said(3.0, -34.0, 68.0, 1.0),
                    pc._said(x + 2.0, -53.0, 106.0, 1.0), pc._said(y - 0.5, -34.0, 68.0, 1.0)]
            np.testing.assert_allclose(said, grid, atol=1e-12)
            assert all(0.0 < e - q < 106.0 / 73.0 for e, q in zip(exact, said))
        else:
            assert said == exact
        f.msg[0, 2] = mg  # keeper 0 hears keeper 1's message from either speaker slot
        f.believe(0, 1, -1.0, -1.0, age=5)
        f.update(t=4, see=False)
        assert (f.age(0, 1) == 1) == (version == 0)


@pytest.mark.parametrize("ball_age,vel_age,far,heard_vel,hears", [
    (AGE_UNKNOWN - 1, AGE_UNKNOWN - 1, True, 0.5, True),  # never seen
    (3, 4, True, 0.5, True),  # no change information for 3 cycles, farther than 3 m, older than the item
    (1, 4, True, 0.5, False),  # ... but fresher than the item (age 2) and the same velocity
    (1, 4, True, 1.0, True),  # ... a velocity 0.5 off
    (3, 4, False, 1.0, False),  # within 3 m: never
    (1, 2, True, 1.0, True),  # change information 2 cycles old (older than the item's cycle), 0.5 off
    (1, 1, True, 1.0, False),  # change information 1 cycle old
    (1, 2, True, 0.5, False),
])
def test_v1_heard_ball_rule(ball_age, vel_age, far, heard_vel, hears):
    """Version 1 (WMBallInfo::process, processPerfectHearInfoBall): which heard ball replaces the belief.
    The listener's ball moves (0.5, 0) at (x, 0) with x = 6 or 2 m from it; the heard item (said one
    cycle ago) gives the ball at the same place with velocity (heard_vel, 0) after its projection."""
    f = talking_field()
    f.prm[params.VERSION] = 1.0
    f.place(0, 0.0, 0.0)
    bx = 6.0 if far else 2.0
    f.believe_ball(0, bx - 0.5 / 0.94, 0.0, 0.5 / 0.94, 0.0, age=0)
    f.bage[0, 0, BALL] = ball_age - 1, vel_age - 1  # the update ages them by one
    item = [bx - heard_vel / 0.94, 0.0, heard_vel / 0.94, 0.0]
    for s in (1, 2):
        f.msg[0, s] = message(ball=item, speaker_at=SPEAKER_AT[s])
        f.msg[0, s, MSG_BCYCLES] = 1.0
    f.update(t=4, see=False)
    assert f.age(0, BALL) == (2 if hears else ball_age)
    assert f.bball[0, 0, 2] == pytest.approx(heard_vel if hears else 0.5)
    assert f.bage[0, 0, BALL, 1] == vel_age


@pytest.mark.parametrize("old_age,hears", [(2, False), (3, True)])
def test_v1_heard_opponent_replaces_a_belief_older_than_two_with_velocity_zero(old_age, hears):
    """Version 1 (WMOppPos::process, processPerfectHearInfo): a heard opponent carries confidence 0.98 (age
    2) and replaces a belief of lower confidence, at rest."""
    f = talking_field()
    f.prm[params.VERSION] = 1.0
    f.believe(0, 3, 0.0, 0.0, 0.1, 0.0, age=old_age - 1)  # the update ages it by one
    for s in (1, 2):
        f.msg[0, s] = message(opp=(3, 2.0, 2.0), speaker_at=SPEAKER_AT[s])
    f.update(t=4, see=False)
    if hears:
        np.testing.assert_array_equal(f.bpl[0, 0, 3, :4], [2.0, 2.0, 0.0, 0.0])
        assert f.age(0, 3) == 2
    else:
        assert f.age(0, 3) == old_age and f.bpl[0, 0, 3, 0] != 2.0


def test_v1_pass_is_followed_through_only_with_a_state_vector(open_grid):
    """Version 1 (KeepawayPlayer::keeperWithBall): a keeper in the middle of a pass whose beliefs give no
    state vector (DECIDE_CLUELESS, set by the engine) holds; otherwise it kicks on toward the receiver."""
    prm = params.build(TaskSpec(**V1), noise=False)
    pl = np.zeros((P, 6))
    pl[:, :2] = [(0.0, 0.0), (8.0, 0.0), (0.0, 8.0), (-5.0, -5.0), (-6.0, 5.0)]
    bl = np.array([0.6, 0.0, 0.0, 0.0])
    age = np.zeros((P + 1, 2), dtype=np.int64)
    mem = np.zeros((P, N_MEM))
    commands = {}
    for decision in (DECIDE_NONE, DECIDE_CLUELESS):
        kb = np.zeros((N, N_KB), dtype=np.int64)
        kb[0, LAST_EXEC_ACTION], kb[0, LAST_EXEC_CYCLE], kb[0, PASS_TARGET] = 1, 9, 1
        memo = np.full((P, MEMO_W), skills.MEMO_EMPTY, dtype=np.int64)
        cmd, _ = keeper_command(prm, pl, bl, age, mem, kb, 0, 10, decision, 0, memo, np.zeros(P, dtype=np.int64),
                                open_grid(prm, pl))
        commands[decision] = (tuple(cmd), int(kb[0, LAST_EXEC_ACTION]))
    hold = skills.hold_ball(prm, pl, bl, age, 0, params.HOLD_RATIO_KEEPER)
    assert commands[DECIDE_CLUELESS] == (tuple(hold), 0)
    assert commands[DECIDE_NONE][1] == 1 and commands[DECIDE_NONE][0] != tuple(hold)
    assert commands[DECIDE_NONE][0][0] == physics.CMD_KICK


def test_v1_changes_the_narrow_episodes_and_keeps_them_deterministic():
    """The version-1 world model plays other episodes than version 0 under narrow vision, and the same
    ones for the same seed."""
    def durations(version):
        from keepaway_bench.experiment.evaluate import play_fields
        task = TaskSpec(perception="narrow", profile="modern", version=version)
        return [e.duration for f in play_fields(task, 3, 20, 2, policy=POLICY_ALWAYS_HOLD) for e in f]
    v1 = durations(1)
    assert v1 == durations(1)
    assert v1 != durations(0)


def test_v1_teammate_number_one_does_not_coast():
    """Version 1 (§17 Q6 as keepaway-0.6 runs): updateDynamicObjectForNextCycle leaves teammate number 1
    (the soccer goalie's slot) where it was; the other teammates coast as in version 0."""
    f = HandField(TaskSpec(perception="unrestricted", communication=False, **V1))
    f.place(1, 0.0, 0.0)
    f.believe(1, 0, 1.0, 1.0, 0.2, 0.1, age=3)
    f.believe(1, 2, -4.0, 2.0, -0.5, 0.0, age=3)
    f.update(t=4, see=False)
    np.testing.assert_array_equal(f.bpl[0, 1, 0, :4], [1.0, 1.0, 0.2, 0.1])
    np.testing.assert_allclose(f.bpl[0, 1, 2, :4], [-4.5, 2.0, -0.2, 0.0], atol=1e-15)


@pytest.mark.parametrize("version", [0, 1])
def test_hold_skill_in_place_test(version):
    """§8.4 hold_ball's "ball already in place" test. Version 0 fixes §17 Q1 (the intended hold point
    me + polar(0.875, body + rel)); version 1 runs keepaway-0.6's test, me + polar(0.7, rel) with rel read
    as a global angle. A ball resting at the intended point with the body at 90 degrees: version 0 turns,
    version 1 kicks; a ball at polar(0.7, 0) from the keeper: version 1 turns, version 0 kicks."""
    prm = params.build(TaskSpec(profile="modern", version=version), noise=False)
    pl = np.zeros((P, 6))
    pl[:, :2] = [(0.0, 0.0), (8.0, 0.0), (0.0, 8.0), (-9.0, -9.0), (9.0, -9.0)]  # takers beyond 5 m: rel 0
    pl[0, 4] = 90.0
    age = np.zeros((P + 1, 2), dtype=np.int64)
    kinds = []
    for ball in ((0.0, 0.875), (0.7, 0.0)):
        bl = np.array([*ball, 0.0, 0.0])
        kinds.append(int(skills.hold_ball(prm, pl, bl, age, 0, params.HOLD_RATIO_KEEPER)[0]))
    want = [physics.CMD_TURN, physics.CMD_KICK] if version == 0 else [physics.CMD_KICK, physics.CMD_TURN]
    assert kinds == want


@pytest.mark.parametrize("version,receiver", [(0, 1), (1, 2)])
def test_pass_receiver_during_a_follow_through(version, receiver, open_grid):
    """§9.2 / §17 Q9: version 0 keeps the receiver chosen at the decision; version 1, as keepaway-0.6's
    interpretKeeperAction, sorts the teammates by distance again on each kick of the pass."""
    prm = params.build(TaskSpec(profile="modern", version=version), noise=False)
    pl = np.zeros((P, 6))
    pl[:, :2] = [(0.0, 0.0), (9.0, 0.0), (0.0, 6.0), (-5.0, -5.0), (-6.0, 5.0)]  # keeper 2 is now nearest
    bl = np.array([0.6, 0.0, 0.0, 0.0])
    age = np.zeros((P + 1, 2), dtype=np.int64)
    kb = np.zeros((N, N_KB), dtype=np.int64)
    kb[0, LAST_EXEC_ACTION], kb[0, LAST_EXEC_CYCLE], kb[0, PASS_TARGET] = 1, 9, 1  # action 1 chose keeper 1
    memo = np.full((P, MEMO_W), skills.MEMO_EMPTY, dtype=np.int64)
    keeper_command(prm, pl, bl, age, np.zeros((P, N_MEM)), kb, 0, 10, DECIDE_NONE, 0, memo, np.zeros(P, dtype=np.int64),
                   open_grid(prm, pl))
    assert kb[0, PASS_TARGET] == receiver


def test_v1_anonymous_report_mapping_is_gated_as_keepaway06():
    """Version 1 (mapUnknownPlayers): a player seen without number or team maps to the nearest belief of
    confidence > 0.88 (age <= 11) within 7.5 m and within speed_max x age + 2 m; otherwise, within 3 m, to
    the observer's first opponent belief of age >= 12. Version 0 maps it to the nearest unmatched belief."""
    rep = report({4: (pc.KIND_CLOSE, pc.ID_NONE, -1.0, 1.0)})  # close behind, 1.41 m away
    rep[4, pc.REP_DQ] = 1.4
    pl, bl, age = matching_beliefs()  # taker 4 believed at (-5, 0), age 4: 4.12 m off, within 1.05 * 4 + 2
    pc._apply_see(0, N, rep, pl, bl, age, np.zeros(P, dtype=np.bool_), 1.05)
    assert age[4, 0] == 0 and tuple(pl[4, :2]) == (-1.0, 1.0)
    pl, bl, age = matching_beliefs()
    age[4, 0] = 1  # too far for one cycle's travel: 4.12 > 1.05 + 2
    age[3, 0] = 12  # taker 3 lost: the first free opponent slot
    pc._apply_see(0, N, rep, pl, bl, age, np.zeros(P, dtype=np.bool_), 1.05)
    assert tuple(pl[3, :2]) == (-1.0, 1.0) and age[3, 0] == 0 and age[4, 0] == 1
    pl, bl, age = matching_beliefs()
    age[4, 0] = 1
    age[3, 0] = 12
    pc._apply_see(0, N, rep, pl, bl, age, np.zeros(P, dtype=np.bool_), 0.0)  # version 0: the nearest belief
    assert tuple(pl[4, :2]) == (-1.0, 1.0) and age[4, 0] == 0 and age[3, 0] == 12


@pytest.mark.parametrize("version,turns", [(0, False), (1, True)])
def test_turn_guard_of_move_command(version, turns):
    """§8.6 / §17 Q2: a target 6.6 degrees off the body line, 9.6 m away and 1.1 m from the line (more
    than 0.9 x 1.085). Version 0 applies the 7-degree guard to the real angle and dashes; version 1, as
    keepaway-0.6's predictCommandTurnTowards (the guard always true), turns."""
    prm = params.build(TaskSpec(profile="modern", version=version), noise=False)
    cmd = skills.move_command(prm, (0.0, 0.0, 0.0, 0.0, 0.0), 9.5, 1.1, 10, 1.0, 0.0)
    assert (int(cmd[0]) == physics.CMD_TURN) == turns
    assert int(cmd[0]) in (physics.CMD_TURN, physics.CMD_DASH)


def sensed_collision_field(version, sensed_v, teammate_at=None):
    """Keeper 0 predicted itself at (0.5, 0) moving (0.2, 0) after last cycle's command; its sense_body now
    shows velocity sensed_v. Its ball, (1.2, 0.3) moving (-0.3, 0) last cycle, is carried to (0.9, 0.3)."""
    f = HandField(TaskSpec(perception="unrestricted", communication=False, profile="modern", version=version))
    f.place(0, 0.5, 0.0, *sensed_v)
    f.kpred[0, 0, [KP_ME_VALID, KP_ME_X, KP_ME_Y, KP_ME_VX, KP_ME_VY]] = 1.0, 0.5, 0.0, 0.2, 0.0
    f.believe_ball(0, 1.2, 0.3, -0.3, 0.0, age=3)
    if teammate_at is not None:
        f.believe(0, 1, *teammate_at, age=0)
    f.update(t=4, see=False)
    return f


@pytest.mark.parametrize("version,sensed_v,teammate_at,moved", [
    (1, (-0.02, 0.0), None, True),  # both signs changed (y: below 0.08), a tenth of the speed: a collision
    (1, (0.0, 0.0), None, True),  # sensed at rest against a predicted 0.2, ball within 0.8 m
    (1, (0.2, 0.0), None, False),  # moving as predicted
    (1, (-0.02, 0.0), (0.7, 0.0), False),  # a believed player nearer than the ball: a collision with it
    (0, (-0.02, 0.0), None, False),  # §7.5: the world model detects no collision
])
def test_v1_collision_read_from_the_sense_body_moves_the_believed_ball(version, sensed_v, teammate_at, moved):
    """Version 1 (updateAgentAndBallAfterSense, updateBallForCollision; docs/fidelity.md 5.13): a collision
    that the sensed velocity shows puts the believed ball 0.2 m from the predicted position on its side,
    with -0.1 times its velocity, when the ball is nearer than every believed player. Ages stay."""
    f = sensed_collision_field(version, sensed_v, teammate_at)
    if moved:
        np.testing.assert_allclose(f.bball[0, 0], [0.66, 0.12, 0.0282, 0.0], atol=1e-12)
    else:
        np.testing.assert_allclose(f.bball[0, 0], [0.9, 0.3, -0.282, 0.0], atol=1e-12)
    assert f.age(0, BALL) == 4


def test_v1_after_command_records_the_own_prediction_for_the_next_sense_body():
    """Version 1: after_command keeps the player's own noise-free state after its command (a dash of 50
    from rest along the body: 0.3 m, then decayed), for the collision test of the next cycle."""
    f = HandField(TaskSpec(perception="unrestricted", profile="modern", version=1))
    f.place(0, 1.0, 2.0, body=90.0)
    f.say(0, (physics.CMD_DASH, 50.0, 0.0))
    np.testing.assert_allclose(f.kpred[0, 0, [KP_ME_VALID, KP_ME_X, KP_ME_Y, KP_ME_VX, KP_ME_VY]],
                               [1.0, 1.0, 2.3, 0.0, 0.12], atol=1e-12)


@pytest.mark.parametrize("version", [0, 1])
def test_v1_last_cycles_messages_are_heard_after_the_reset(version):
    """Version 1 (WorldModel::resetEpisode only marks the objects unseen; the stored message is processed in
    the next update; docs/fidelity.md 5.10): the messages said in an episode's last cycle survive the
    referee's reset, so on the first cycle of the next episode a player without a see believes a heard ball.
    Version 0 clears them with the beliefs (§7.5), and such a player knows no ball."""
    w = new_world(TaskSpec(perception="unrestricted", profile="modern", version=version), seed=3)
    engine.advance(w, POLICY_ALWAYS_HOLD)
    assert w.fi[0, EVENT] == EV_END
    said = w.msg[0, :, MSG_SAID]
    assert np.all(said == (1.0 if version else 0.0))
    t = int(w.fi[0, CYCLE])
    blind = [q for q in range(P) if not sees_at(t, int(w.phase[0, q]))]
    assert blind  # this seed has players without a see on the new episode's first cycle
    engine.advance(w, POLICY_ALWAYS_HOLD, until=t + 1)
    for q in blind:  # each heard a teammate whose message had a ball item: carried one cycle, confidence 0.98
        assert w.bage[0, q, BALL, 0] == (2 if version == 1 else AGE_UNKNOWN)
