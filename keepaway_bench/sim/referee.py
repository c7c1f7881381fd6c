"""The keepaway referee: reset layout, out-of-bounds and taker-possession ends (spec §6)."""


from .geom import norm
from .kernel import kernel
from .params import (
    BALL_STUCK,
    BALL_STUCK_AREA,
    DROP_BALL_TIME,
    LENGTH,
    MAX_EPISODE_CYCLES,
    N_KEEPERS,
    N_TAKERS,
    PLAYER_SIZE,
    POSSESSION_RADIUS,
    TURNOVER_CYCLES,
    VERSION,
    WIDTH,
)
from .world import (
    BVX,
    BVY,
    BX,
    BY,
    CYCLE,
    EP_NUMBER,
    EP_START,
    LAST_END,
    LAST_NUMBER,
    LAST_REASON,
    LAST_START,
    M_POLD_VALID,
    M_SEARCH_CALL,
    M_SEARCH_CYCLE,
    PASS_TARGET,
    LAST_EXEC_ACTION,
    LAST_EXEC_CYCLE,
    PBODY,
    PENDING,
    PNECK,
    PVX,
    PVY,
    PX,
    PY,
    REASON_OUT,
    REASON_TAKEN,
    REASON_TRUNCATED,
    RNG_REFEREE,
    STUCK_COUNT,
    STUCK_X,
    STUCK_Y,
    TAKE_COUNT,
    randint,
    uniform,
)

NEVER = -(10**9)
DROP_BALL_CLEAR_DIST = 9.15  # rcssserver ServerParam::KICK_OFF_CLEAR_DISTANCE, the drop ball's clear distance


@kernel
def reset_field(b, prm, players, ball, fi, ff, kbook, mem, rng):
    """RESET_FIELD of §6.3 for field b: keepers rotated over three corners, takers in the fourth."""
    n = int(prm[N_KEEPERS])
    m = int(prm[N_TAKERS])
    hl = prm[LENGTH] / 2.0
    hw = prm[WIDTH] / 2.0
    k0 = randint(rng, b, RNG_REFEREE, n)
    for i in range(n):
        slot = (k0 + i) % n
        if slot == 0:
            x = -hl + uniform(rng, b, RNG_REFEREE, 0.0, 3.0)
            y = -hw + uniform(rng, b, RNG_REFEREE, 0.0, 3.0)
        elif slot == 1:
            x = hl - uniform(rng, b, RNG_REFEREE, 0.0, 3.0)
            y = -hw + uniform(rng, b, RNG_REFEREE, 0.0, 3.0)
        elif slot == 2:
            x = hl - uniform(rng, b, RNG_REFEREE, 0.0, 3.0)
            y = hw - uniform(rng, b, RNG_REFEREE, 0.0, 3.0)
        else:
            x = uniform(rng, b, RNG_REFEREE, -1.0, 1.0)
            y = uniform(rng, b, RNG_REFEREE, -1.0, 1.0)
        players[b, i, PX] = x
        players[b, i, PY] = y
    for j in range(m):
        players[b, n + j, PX] = -hl + uniform(rng, b, RNG_REFEREE, 0.0, 3.0)
        players[b, n + j, PY] = hw - uniform(rng, b, RNG_REFEREE, 0.0, 3.0)
    for p in range(n + m):
        players[b, p, PVX] = 0.0
        players[b, p, PVY] = 0.0
        if prm[VERSION] < 1.0:  # version 0: drawn (§17, Q14)
            players[b, p, PBODY] = uniform(rng, b, RNG_REFEREE, -180.0, 180.0)
            players[b, p, PNECK] = 0.0
        # version 1: body and neck carry over, as rcssserver's KeepawayRef::resetField -> Player::place
        # (docs/fidelity.md 1; the physics probe measures it); the first layout's angles are 0 (World)
        mem[b, p, M_SEARCH_CALL] = NEVER
        mem[b, p, M_POLD_VALID] = 0.0
        mem[b, p, M_SEARCH_CYCLE] = NEVER
    ball[b, BX] = -hl + 4.0
    ball[b, BY] = -hw + 4.0
    ball[b, BVX] = 0.0
    ball[b, BVY] = 0.0
    fi[b, TAKE_COUNT] = 0
    fi[b, PENDING] = 0
    # version 1: KeepawayRef::resetField places the ball without a change of play mode (referee.cpp:
    # 3081-3083), so BallStuckRef's counter and reference point carry over (referee.cpp:919-953); only a
    # field's first reset starts them (docs/fidelity.md 5.9)
    if prm[VERSION] < 1.0 or fi[b, CYCLE] == 0:
        fi[b, STUCK_COUNT] = 0
        ff[b, STUCK_X] = ball[b, BX]
        ff[b, STUCK_Y] = ball[b, BY]
    for k in range(n):
        kbook[b, k, LAST_EXEC_CYCLE] = NEVER
        kbook[b, k, LAST_EXEC_ACTION] = 0
        kbook[b, k, PASS_TARGET] = -1


@kernel
def ball_stuck_referee(b, prm, players, ball, fi, ff):
    """BALL_STUCK_REFEREE of §6.2 (`modern` only): stop a ball that stayed within 3 m for 100 cycles.
    Version 1: the drop ball also clears the players from the ball, as rcssserver's drop_ball play mode
    does (Referee::awardDropBall -> FreeKickRef::playModeChange -> clearPlayersFromBall(NEUTRAL),
    referee.cpp:245-259, 668-790, 1917-1920): each player within 9.15 m + player_size is placed at rest
    on the nearest point of that circle (docs/fidelity.md 5.9)."""
    if norm(ball[b, BX] - ff[b, STUCK_X], ball[b, BY] - ff[b, STUCK_Y]) > BALL_STUCK_AREA:
        ff[b, STUCK_X] = ball[b, BX]
        ff[b, STUCK_Y] = ball[b, BY]
        fi[b, STUCK_COUNT] = 0
    else:
        fi[b, STUCK_COUNT] += 1
    if fi[b, STUCK_COUNT] >= DROP_BALL_TIME:
        ball[b, BVX] = 0.0
        ball[b, BVY] = 0.0
        if prm[VERSION] >= 1.0:
            _clear_players_from_ball(b, players, ball)
        ff[b, STUCK_X] = ball[b, BX]
        ff[b, STUCK_Y] = ball[b, BY]
        fi[b, STUCK_COUNT] = 0


@kernel
def _clear_players_from_ball(b, players, ball):
    """Referee::clearPlayersFromBall of a drop ball in a keepaway region (far from the pitch edges)."""
    r = DROP_BALL_CLEAR_DIST + PLAYER_SIZE
    for p in range(players.shape[1]):
        dx = players[b, p, PX] - ball[b, BX]
        dy = players[b, p, PY] - ball[b, BY]
        d = norm(dx, dy)
        if d < r:
            if d == 0.0:
                dx, dy, d = 1.0, 0.0, 1.0
            players[b, p, PX] = ball[b, BX] + dx / d * (r + 1e-5)  # just outside, as rcssserver's 1.0e-5
            players[b, p, PY] = ball[b, BY] + dy / d * (r + 1e-5)
            players[b, p, PVX] = 0.0
            players[b, p, PVY] = 0.0


@kernel
def judge(b, prm, players, ball, fi):
    """KEEPAWAY_REFEREE of §6.1 on the state after the step; returns the end reason or 0.

    Runs with the cycle counter already incremented. Updates the take count when play goes on.
    """
    n = int(prm[N_KEEPERS])
    m = int(prm[N_TAKERS])
    bx = ball[b, BX]
    by = ball[b, BY]
    if not (abs(bx) < prm[LENGTH] / 2.0 and abs(by) < prm[WIDTH] / 2.0):
        return REASON_OUT
    if fi[b, TAKE_COUNT] >= int(prm[TURNOVER_CYCLES]):
        return REASON_TAKEN
    r = prm[POSSESSION_RADIUS]
    taker_near = False
    for j in range(m):
        if norm(players[b, n + j, PX] - bx, players[b, n + j, PY] - by) < r:
            taker_near = True
    keeper_near = False
    for k in range(n):
        if norm(players[b, k, PX] - bx, players[b, k, PY] - by) < r:
            keeper_near = True
    if taker_near:
        fi[b, TAKE_COUNT] += 1
    elif keeper_near:
        fi[b, TAKE_COUNT] = 0
    max_cycles = int(prm[MAX_EPISODE_CYCLES])
    if max_cycles > 0 and fi[b, CYCLE] - fi[b, EP_START] >= max_cycles:
        return REASON_TRUNCATED
    return 0


@kernel
def end_episode(b, prm, players, ball, fi, ff, kbook, mem, rng, reason):
    """END_EPISODE of §6.1: record the ended episode in fi's LAST_* columns and reset the field."""
    t = fi[b, CYCLE]
    fi[b, LAST_START] = fi[b, EP_START]
    fi[b, LAST_END] = t
    fi[b, LAST_REASON] = reason
    fi[b, LAST_NUMBER] = fi[b, EP_NUMBER]
    fi[b, EP_NUMBER] += 1
    fi[b, EP_START] = t
    reset_field(b, prm, players, ball, fi, ff, kbook, mem, rng)


@kernel
def ball_stuck_enabled(prm):
    return prm[BALL_STUCK] > 0.5
