"""Keeper and taker behaviour of one cycle (spec §9), on the acting player's beliefs.

Each behaviour returns its primary command and its turn_neck moment (§7.7; 0 = no neck command).
The neck is simulated in every mode and only changes what a player sees in `narrow` perception.
"""


from .geom import clip, direction, norm, normalize
from .kernel import kernel
from .params import (
    HOLD_RATIO_KEEPER,
    HOLD_RATIO_TAKER,
    KICKABLE_R,
    N_KEEPERS,
    N_TAKERS,
    NECK_MAX,
    PASS_END_SPEED,
    PERCEPTION,
    PERCEPTION_FULL,
    VERSION,
)
from .skills import (
    BALL_USABLE_AGE,
    ball_after,
    ball_kickable,
    closest_to,
    fastest,
    fill_open_grid,
    get_open,
    hold_ball,
    intercept,
    kick_to,
    mark_most_open,
    predict,
    search_ball,
    state_of,
    turn_body_to_point,
    usable,
)
from .state_vector import sort_by_distance
from .world import DECIDE_CLUELESS, DECIDE_POLICY, LAST_EXEC_ACTION, LAST_EXEC_CYCLE, PASS_TARGET


@kernel
def follows_through(kb, k, t):
    """Keeper k passed last cycle and repeats the pass without a new decision (§8.5, §9.2)."""
    return kb[k, LAST_EXEC_ACTION] > 0 and kb[k, LAST_EXEC_CYCLE] == t - 1


@kernel
def neck_to_point(prm, st, neck, cmd, px, py):
    """turn_neck_to_point (§7.7): the moment that points the head at (px, py) after cmd (noise-free)."""
    x, y, _, _, body = predict(prm, st, cmd)
    return clip(normalize(direction(px - x, py - y) - body), -NECK_MAX, NECK_MAX) - neck


@kernel
def neck_to_ball(prm, st, neck, cmd, bl):
    """turn_neck toward the ball's predicted position next cycle (§7.7)."""
    bx, by = ball_after(bl, 1)
    return neck_to_point(prm, st, neck, cmd, bx, by)


@kernel
def _receiver(prm, pl, k, a, order):
    """The teammate of pass action a > 0: the a-th nearest to keeper k (§9.2; order is work space)."""
    sort_by_distance(pl, k, 0, int(prm[N_KEEPERS]), k, order)
    return order[a - 1]


@kernel
def keeper_command(prm, pl, bl, age, mem, kb, k, t, decision, action, memo, order, grid):
    """keeper_cycle of §9.1 with keeper_with_ball of §9.2: (command, neck moment). kb: (n, 3) bookkeeping
    of this field; decision: world.DECIDE_* of keeper k this cycle, with ``action`` the policy's. grid
    (P + 3, 25) is skills.fill_open_grid's: in `full` perception filled by the caller from the shared
    beliefs, in the noisy modes filled here from the keeper's own when it gets open."""
    P = pl.shape[0]
    st = state_of(pl, k)
    neck = pl[k, 5]
    if age[P, 0] > BALL_USABLE_AGE:
        return search_ball(st, bl, mem, k, t), -neck  # neck aligned with the body
    if ball_kickable(pl, bl, k):
        if decision == DECIDE_POLICY:
            a = action
            kb[k, PASS_TARGET] = _receiver(prm, pl, k, a, order) if a > 0 else -1
        elif follows_through(kb, k, t) and decision != DECIDE_CLUELESS:
            a = kb[k, LAST_EXEC_ACTION]
            # version 0 keeps the receiver chosen at the decision (§17 Q9 fixed); keepaway-0.6 sorts the
            # teammates again on every kick of the pass
            if prm[VERSION] >= 1.0:
                kb[k, PASS_TARGET] = _receiver(prm, pl, k, a, order)
        else:  # no state vector: hold without consulting the policy
            a = 0
        kb[k, LAST_EXEC_CYCLE] = t
        kb[k, LAST_EXEC_ACTION] = a
        if a == 0:
            return hold_ball(prm, pl, bl, age, k, HOLD_RATIO_KEEPER), 0.0
        r = kb[k, PASS_TARGET]
        return kick_to(prm, pl, bl, age, k, pl[r, 0], pl[r, 1], PASS_END_SPEED), 0.0
    f, _ = fastest(prm, pl, bl, age, k, True, memo)
    if f == k:
        c = intercept(prm, pl, bl, age, mem, k, t)
        return c, neck_to_ball(prm, st, neck, c, bl)
    if prm[PERCEPTION] != PERCEPTION_FULL:
        fill_open_grid(prm, pl, grid)
    c = get_open(prm, pl, bl, age, k, f, memo, grid)
    return c, neck_to_point(prm, st, neck, c, 0.0, 0.0)  # toward the region centre C


@kernel
def taker_command(prm, pl, bl, age, mem, x, t, memo):
    """taker_cycle of §9.3: (command, neck moment)."""
    n = int(prm[N_KEEPERS])
    m = int(prm[N_TAKERS])
    P = pl.shape[0]
    st = state_of(pl, x)
    neck = pl[x, 5]
    if age[P, 0] > BALL_USABLE_AGE:
        return search_ball(st, bl, mem, x, t), -neck
    dx = norm(bl[0] - st[0], bl[1] - st[1])
    rank = 0  # position of x among the takers sorted by distance to the ball (stable)
    for q in range(n, n + m):
        if q != x and usable(age, q):
            dq = norm(bl[0] - pl[q, 0], bl[1] - pl[q, 1])
            if dq < dx or (dq == dx and q < x):
                rank += 1
    if dx < KICKABLE_R and rank == 0:
        return hold_ball(prm, pl, bl, age, x, HOLD_RATIO_TAKER), 0.0
    if m > 2 and rank >= 2:
        w, _ = fastest(prm, pl, bl, age, x, True, memo)
        if w >= 0:
            c = mark_most_open(prm, pl, bl, age, x, w)
            return c, neck_to_ball(prm, st, neck, c, bl)
    q, dq = closest_to(pl, age, 0, P, bl[0], bl[1], -1)
    if q >= n and q != x and dq < KICKABLE_R:  # another taker has the ball: face it
        b1x, b1y = ball_after(bl, 1)
        return turn_body_to_point(st, b1x, b1y, 1), -neck
    c = intercept(prm, pl, bl, age, mem, x, t)
    return c, neck_to_ball(prm, st, neck, c, bl)
