"""The noisy perception modes: see schedule, sensor model, world models, communication (spec §7).

In `unrestricted` and `narrow` perception every player acts on its own world model (§7.4), kept
in the World's belief arrays: ``bpl[b, q]`` (P, 6) player q's belief of every player (its own row
exact, §17 Q16), ``bball[b, q]`` its ball, ``bage[b, q]`` (P + 1, 2) the ages of the position and
velocity information (row P: the ball). Each cycle :func:`update_world_models` runs §7.5 for every
player of a field: predict from the previous cycle, hear one teammate's message of the previous
cycle (§7.6), and, on the player's see cycles (§7.2), what the server's see reports (§7.3). After
the player's behaviour, :func:`after_command` records the ball prediction of its own kick and the
message it says. `full` perception does not use this module (§7.8).
"""

import math

import numpy as np

from .geom import DEG, clip, direction, norm, normalize, rint
from .kernel import kernel
from .params import (
    BALL_DECAY,
    BALL_RAND,
    COLLISION_BALL,
    COLLISION_VEL_FACTOR,
    COMMUNICATION,
    KICKABLE_R,
    N_KEEPERS,
    PERCEPTION,
    PERCEPTION_NARROW,
    PLAYER_DECAY,
    PLAYER_SPEED_MAX,
    SEE_ALIGNED,
    SOCCER_ARTIFACTS,
    VERSION,
    VISIBLE_ANGLE_NARROW,
    VISIBLE_DISTANCE,
)
from .physics import CMD_KICK
from .skills import MEMO_EMPTY, ball_after_kick, ball_kickable, fastest, predict, state_of, usable
from .world import (
    AGE_UNKNOWN,
    KP_ME_VALID,
    KP_ME_VX,
    KP_ME_VY,
    KP_ME_X,
    KP_ME_Y,
    KP_VALID,
    KP_VX,
    KP_VY,
    KP_X,
    KP_Y,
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
    RNG_PERCEPTION,
    SEEN_BALL_DQ,
    SEEN_BALL_VEL_DQ,
    randint,
    uniform,
)

QUANTIZE_STEP = 0.1  # §4.1: quantize_step for moving objects
DIST_CHG_STEP = 0.02  # relative
DIR_CHG_STEP = 0.1  # degrees
UNUM_FAR, UNUM_TOO_FAR = 20.0, 40.0  # identity loss ramps (§7.3)
TEAM_FAR, TEAM_TOO_FAR = 40.0, 60.0
SAY_BALL_SEEN_DIST = 20.0  # §7.6: a ball seen with velocity nearer than this goes into the message
PASS_MARGIN = 0.2  # §7.6: a kick sending the ball beyond kickable + this margin is announced as a pass
MAP_AGE_MAX = 11  # version 1: confidence > 0.88 (PlayerSettings.cc, player_conf_thr), for mapUnknownPlayers
MAP_DIST_TOLERANCE = 7.5  # version 1: player_dist_tolerance (PlayerSettings.cc:63)
SAY_CHARS = 73  # version 1: the characters of keepaway-0.6's message code (SayMsgDataTypes.h:42, NUMCHARS)
SENSE_SPEED_STEP = 0.01  # sense_body's speed amount is quantised to 0.01 (rcssserver bodysender.cpp:218)
SENSE_EPSILON = 0.0001  # UvA Trilearn's EPSILON (Geometry.h:63)
COLLISION_BALL_OFFSET = 0.2  # updateBallForCollision puts the ball this far from the player
OPP_SHIFT_LIMIT = 41.0  # §7.5: unseen opponents beyond |x_own| = 41 are not shifted (soccer artefact)

# one see report of one object, rep[o, :] (§7.3); o = P is the ball
REP_KIND, REP_X, REP_Y, REP_VEL, REP_VX, REP_VY, REP_BODY, REP_NECK, REP_ID, REP_DQ = range(10)
N_REP = 10
KIND_NONE, KIND_VIEW, KIND_CLOSE = 0, 1, 2
ID_NONE, ID_TEAM, ID_FULL = 0, 1, 2  # what identity a player report carries


@kernel
def quantize(v, q):
    """Q(v, q) = rint(v / q) * q (§2.2)."""
    return rint(v / q) * q


def _reported_distances(k_min: int, count: int) -> np.ndarray:
    """Q(exp(k 0.1), 0.1) for k = k_min, ..., k_min + count - 1: the operations of quantize_distance after
    its logarithm, done here once (math.exp is the C library's exp, which the compiled code calls too;
    tests/sim/test_perception_sensor.py compares the two)."""
    e = np.array([math.exp(float(k) * QUANTIZE_STEP) for k in range(k_min, k_min + count)])
    return np.rint(e / 0.1) * 0.1  # geom.rint is numpy's rint


_DQ_K_MIN = -231  # rint(ln(1e-10) / 0.1) = -230, the k of d = 0
_DQ_COUNT = 300  # up to k = 68: d below exp(6.85) = 944 m
REPORTED_DISTANCE = _reported_distances(_DQ_K_MIN, _DQ_COUNT)


@kernel
def quantize_distance(d):
    """Reported distance d_q = Q(exp(Q(ln(d + 1e-10), 0.1)), 0.1) (§7.3). The inner Q gives k 0.1 for an
    integer k, so the rest is looked up (REPORTED_DISTANCE), the same numbers."""
    k = rint(math.log(d + 1e-10) / QUANTIZE_STEP)
    if _DQ_K_MIN <= k < _DQ_K_MIN + _DQ_COUNT:  # else (a distance beyond 944 m) the formula
        return REPORTED_DISTANCE[int(k) - _DQ_K_MIN]
    return quantize(math.exp(k * QUANTIZE_STEP), 0.1)


@kernel
def sees(t, phase):
    """Player with see phase in {0, 1, 2} gets a see at global cycle t: 2 of every 3 cycles (§7.2)."""
    return (t + phase) % 3 != 2


@kernel
def ramp(d, near, far):
    """Probability of losing an item at reported distance d: clip((d - near) / (far - near), 0, 1)."""
    return clip((d - near) / (far - near), 0.0, 1.0)


@kernel
def observe_position(ox, oy, head, x, y):
    """Observer at (ox, oy) with head angle ``head`` sees an object at (x, y): the estimated position
    ox + polar(d_q, head + a_q) from the quantised distance and the whole-degree direction (§7.3, §7.5c).
    Also returns d_q and a_q."""
    ex, ey, dq, aq, _, _ = _observe_polar(ox, oy, head, norm(x - ox, y - oy), direction(x - ox, y - oy))
    return ex, ey, dq, aq


@kernel
def _observe_polar(ox, oy, head, d, a_to):
    """observe_position from the true distance d and global direction a_to (degrees) of the object: also
    (cos, sin) of the reported global direction head + a_q, which the velocity estimate reuses."""
    dq = quantize_distance(d)
    aq = rint(normalize(a_to - head))
    a = (head + aq) * DEG
    ca, sa = math.cos(a), math.sin(a)
    return ox + dq * ca, oy + dq * sa, dq, aq, ca, sa


@kernel
def observe_velocity(ox, oy, ovx, ovy, head, x, y, vx, vy, dq, aq):
    """Estimated velocity of a seen object from the quantised dist_chg and dir_chg (§7.3, §7.5c).

    (x, y, vx, vy) is the true object, (ovx, ovy) the observer's velocity; dq and aq come from
    observe_position.
    """
    th = (head + aq) * DEG
    return _observe_velocity(ox, oy, ovx, ovy, x, y, vx, vy, norm(x - ox, y - oy), dq, math.cos(th), math.sin(th))


@kernel
def _observe_velocity(ox, oy, ovx, ovy, x, y, vx, vy, d, dq, ca, sa):
    """observe_velocity with the true distance d and (cos, sin) of the reported direction given."""
    ex, ey = (x - ox) / d, (y - oy) / d
    wx, wy = vx - ovx, vy - ovy
    dist_chg = dq * quantize((wx * ex + wy * ey) / d, DIST_CHG_STEP)
    dir_chg = quantize((wy * ex - wx * ey) / d / DEG, DIR_CHG_STEP)
    return (ovx + dist_chg * ca - dir_chg * DEG * dq * sa,
            ovy + dist_chg * sa + dir_chg * DEG * dq * ca)


# ----------------------------------------------------------------------------------------------
# schedule and reset (§7.2, §7.5)
# ----------------------------------------------------------------------------------------------
@kernel
def draw_phases(b, prm, rng, phase):
    """Each player's see phase, uniform on {0, 1, 2} (all 0 with see_phase = aligned) (§7.2)."""
    for p in range(phase.shape[1]):
        phase[b, p] = 0 if prm[SEE_ALIGNED] > 0.5 else randint(rng, b, RNG_PERCEPTION, 3)


@kernel
def clear_beliefs(b, bpl, bball, bage, kpred, msg, seen, keep_messages):
    """Forget everything at an episode reset (§7.5: all ages infinite), the messages said in the last
    cycle too unless ``keep_messages``.

    keep_messages (version 1 at the referee's reset): keepaway-0.6's WorldModel::resetEpisode
    (WorldModelKeepaway.cc:77-95) only marks every object unseen; the teammate message stored in the
    episode's last cycle is still processed in the next update (WorldModel::updateAll,
    WorldModelUpdate.cc:729-736), so it is heard on the new episode's first cycle (docs/fidelity.md 5.10)."""
    bpl[b] = 0.0
    bball[b] = 0.0
    bage[b] = AGE_UNKNOWN
    kpred[b] = 0.0
    if not keep_messages:
        msg[b] = 0.0
    seen[b] = math.inf


# ----------------------------------------------------------------------------------------------
# the see of one player (§7.3)
# ----------------------------------------------------------------------------------------------
@kernel
def _report(rep, o, ox, oy, ovx, ovy, head, x, y, vx, vy, d, a_to, kind, with_vel):
    """Fill rep[o] with the observed position (and velocity when ``with_vel``) of one object at true
    distance d and global direction a_to from the observer."""
    ex, ey, dq, aq, ca, sa = _observe_polar(ox, oy, head, d, a_to)
    rep[o, REP_KIND] = kind
    rep[o, REP_X] = ex
    rep[o, REP_Y] = ey
    rep[o, REP_DQ] = dq
    rep[o, REP_VEL] = 0.0
    if with_vel:
        rep[o, REP_VEL] = 1.0
        rep[o, REP_VX], rep[o, REP_VY] = _observe_velocity(ox, oy, ovx, ovy, x, y, vx, vy, d, dq, ca, sa)
    return dq


@kernel
def see(b, prm, players, ball, p, rng, rep):
    """What player p's see shows of the state right after the last step (§7.3), into rep (P + 1, N_REP).

    Identity loss draws come from the field's perception stream, one per object and item at risk.
    """
    P = players.shape[0]
    narrow = prm[PERCEPTION] == PERCEPTION_NARROW
    ox, oy, ovx, ovy = players[p, 0], players[p, 1], players[p, 2], players[p, 3]
    head = players[p, 4] + players[p, 5]
    for o in range(P + 1):
        rep[o, REP_KIND] = KIND_NONE
        if o == p:
            continue
        if o < P:
            x, y, vx, vy = players[o, 0], players[o, 1], players[o, 2], players[o, 3]
        else:
            x, y, vx, vy = ball[0], ball[1], ball[2], ball[3]
        dx, dy = x - ox, y - oy
        d = norm(dx, dy)
        a_to = direction(dx, dy)
        in_view = not narrow or abs(normalize(a_to - head)) < VISIBLE_ANGLE_NARROW / 2.0
        if in_view:
            kind = KIND_VIEW
        elif d <= VISIBLE_DISTANCE:
            kind = KIND_CLOSE
        else:
            continue
        with_vel = kind == KIND_VIEW and d > 0.0
        dq = _report(rep, o, ox, oy, ovx, ovy, head, x, y, vx, vy, d, a_to, kind, with_vel)
        if o == P:  # the ball loses its velocity part with the number ramp
            if with_vel and dq > UNUM_FAR and uniform(rng, b, RNG_PERCEPTION, 0.0, 1.0) < ramp(dq, UNUM_FAR,
                                                                                               UNUM_TOO_FAR):
                rep[o, REP_VEL] = 0.0
            continue
        if kind == KIND_CLOSE:
            rep[o, REP_ID] = ID_NONE
            continue
        ident = ID_FULL
        if dq > UNUM_FAR and uniform(rng, b, RNG_PERCEPTION, 0.0, 1.0) < ramp(dq, UNUM_FAR, UNUM_TOO_FAR):
            ident = ID_TEAM
            rep[o, REP_VEL] = 0.0
            if dq > TEAM_FAR and uniform(rng, b, RNG_PERCEPTION, 0.0, 1.0) < ramp(dq, TEAM_FAR, TEAM_TOO_FAR):
                ident = ID_NONE
        rep[o, REP_ID] = ident
        if rep[o, REP_VEL] > 0.5:
            rep[o, REP_BODY] = normalize(head + rint(normalize(players[o, 4] - head)))
            rep[o, REP_NECK] = normalize(rint(normalize(players[o, 4] + players[o, 5] - head))
                                         - rint(normalize(players[o, 4] - head)))


@kernel
def _apply_see(p, n, rep, pl, bl, age, matched, speed_max):
    """Write a see report into player p's beliefs (§7.5 (c)): numbered players and the ball first,
    then each player without a number to the unmatched belief nearest to where it was seen.
    speed_max > 0 (version 1): keepaway-0.6's gates for the players without a number
    (WorldModel::mapUnknownPlayers, WorldModelUpdate.cc:2412-2591; docs/fidelity.md 5.7): a candidate
    belief has confidence > 0.88 (age <= 11), the nearest must lie within 7.5 m
    (player_dist_tolerance) and within speed_max x its age + 2 m; otherwise a player of known team
    takes that team's first belief of age >= 12, and one of unknown team within 3 m the observer's
    first such opponent, or nothing."""
    P = pl.shape[0]
    if rep[P, REP_KIND] != KIND_NONE:
        bl[0] = rep[P, REP_X]
        bl[1] = rep[P, REP_Y]
        age[P, 0] = 0
        if rep[P, REP_VEL] > 0.5:
            bl[2] = rep[P, REP_VX]
            bl[3] = rep[P, REP_VY]
            age[P, 1] = 0
    for o in range(P):
        matched[o] = o == p
        if rep[o, REP_KIND] != KIND_NONE and rep[o, REP_ID] == ID_FULL:
            matched[o] = True
            pl[o, 0] = rep[o, REP_X]
            pl[o, 1] = rep[o, REP_Y]
            age[o, 0] = 0
            if rep[o, REP_VEL] > 0.5:
                pl[o, 2] = rep[o, REP_VX]
                pl[o, 3] = rep[o, REP_VY]
                pl[o, 4] = rep[o, REP_BODY]
                pl[o, 5] = rep[o, REP_NECK]
                age[o, 1] = 0
    for o in range(P):
        if rep[o, REP_KIND] == KIND_NONE or rep[o, REP_ID] == ID_FULL:
            continue
        lo, hi = 0, P
        if rep[o, REP_ID] == ID_TEAM:
            lo, hi = (0, n) if o < n else (n, P)
        best = -1
        bd = math.inf
        for j in range(lo, hi):
            if not matched[j] and (speed_max <= 0.0 or age[j, 0] <= MAP_AGE_MAX):
                d = norm(pl[j, 0] - rep[o, REP_X], pl[j, 1] - rep[o, REP_Y])
                if d < bd:
                    best = j
                    bd = d
        if speed_max > 0.0 and best >= 0 and not (bd < MAP_DIST_TOLERANCE and bd < speed_max * age[best, 0] + 2.0):
            best = -1
        if speed_max > 0.0 and best < 0:
            if rep[o, REP_ID] == ID_TEAM:
                best = _first_lost(p, lo, hi, age, matched)
            elif rep[o, REP_DQ] < VISIBLE_DISTANCE:
                best = _first_lost(p, n if p < n else 0, P if p < n else n, age, matched)
        if best >= 0:
            matched[best] = True
            pl[best, 0] = rep[o, REP_X]
            pl[best, 1] = rep[o, REP_Y]
            age[best, 0] = 0


@kernel
def _first_lost(p, lo, hi, age, matched):
    """keepaway-0.6's getFirstEmptySpotInSet: the first belief in lo..hi of confidence <= 0.88 (age >= 12),
    not the observer's own; -1 if none."""
    for j in range(lo, hi):
        if j != p and not matched[j] and age[j, 0] > MAP_AGE_MAX:
            return j
    return -1


@kernel
def _seen_ball_held_by_opponent(p, n, rep, pl, age):
    """Version 1: keepaway-0.6 takes a seen ball for stopped when an opponent it believes in is within
    kickable distance of it and the ball is not kickable for the player itself
    (WorldModel::calculateStateBall, WorldModelUpdate.cc:2226-2229; docs/fidelity.md 5.2). The
    opponents are the beliefs after this see: WorldModel::updateAfterSeeMessage updates the players
    before the ball (WorldModelUpdate.cc:980-996)."""
    P = pl.shape[0]
    if rep[P, REP_KIND] == KIND_NONE or rep[P, REP_DQ] <= KICKABLE_R:
        return False
    o_lo, o_hi = (n, P) if p < n else (0, n)
    for j in range(o_lo, o_hi):
        if usable(age, j) and norm(pl[j, 0] - rep[P, REP_X], pl[j, 1] - rep[P, REP_Y]) < KICKABLE_R:
            return True
    return False


@kernel
def _average_seen_ball_velocity(bl, pvx, pvy):
    """Version 1: keepaway-0.6 averages a seen ball velocity with the predicted one when neither
    component differs by more than 2 ball_rand |predicted velocity| (no kick, dash or turn in between;
    WorldModel::calculateStateBall, WorldModelUpdate.cc:2121-2136; docs/fidelity.md 5.3)."""
    tol = 2.0 * BALL_RAND * norm(pvx, pvy)
    if abs(bl[2] - pvx) <= tol and abs(bl[3] - pvy) <= tol:
        bl[2] = 0.5 * (bl[2] + pvx)
        bl[3] = 0.5 * (bl[3] + pvy)


@kernel
def _sign(v):
    """UvA Trilearn's sign (Geometry.cc:62): 1 for v > 0, else -1."""
    return 1.0 if v > 0.0 else -1.0


@kernel
def _sensed_ball_collision(p, pl, bl, age, kp, ox, oy, vx, vy):
    """Version 1: keepaway-0.6 reads a collision from its sense_body and moves its believed ball
    (WorldModel::updateAgentAndBallAfterSense, WorldModelUpdate.cc:1215-1312; docs/fidelity.md 5.13).

    kp holds the player's own state predicted after last cycle's command, (vx, vy) its velocity now
    (the sense_body's speed, amount quantised to 0.01), (ox, oy) its position last cycle, bl the ball
    already carried to this cycle. A collision is read when the sensed speed is zero against a predicted
    one with the ball within 0.8 m, or zero with the ball within 0.385 m, or when, with the ball within
    kickable distance + 0.5 m, both components changed sign (or were below 0.08) and the speed fell
    under a quarter of the prediction. If the ball is nearer than every believed player of confidence
    >= 0.88, updateBallForCollision (WorldModelUpdate.cc:1517-1531) puts it 0.2 m from the predicted
    position, on its side, with -0.1 times its velocity. The ages stay: no information is new."""
    if kp[KP_ME_VALID] < 0.5:
        return
    px, py, pvx, pvy = kp[KP_ME_X], kp[KP_ME_Y], kp[KP_ME_VX], kp[KP_ME_VY]
    speed = norm(vx, vy)
    sensed = rint(speed / SENSE_SPEED_STEP) * SENSE_SPEED_STEP
    svx, svy = (vx * sensed / speed, vy * sensed / speed) if speed > 0.0 else (0.0, 0.0)
    predicted = norm(pvx, pvy)
    d_ball = norm(bl[0] - px, bl[1] - py)
    still = sensed < SENSE_EPSILON
    if not ((still and predicted > 0.01 and d_ball < 0.8)
            or (d_ball < COLLISION_BALL and still)
            or (d_ball < KICKABLE_R + 0.5 and not still
                and (_sign(pvx) != _sign(svx) or abs(pvx) < 0.08)
                and (_sign(pvy) != _sign(svy) or abs(pvy) < 0.08)
                and sensed < 0.25 * predicted)):
        return
    d_player = 1000.0  # getClosestInSetTo's start value (WorldModelHighLevel.cc:234)
    for j in range(pl.shape[0]):
        if j != p and usable(age, j):
            d_player = min(d_player, norm(pl[j, 0] - ox, pl[j, 1] - oy))
    if d_ball < d_player:
        a = direction(bl[0] - px, bl[1] - py) * DEG
        bl[0] = px + COLLISION_BALL_OFFSET * math.cos(a)
        bl[1] = py + COLLISION_BALL_OFFSET * math.sin(a)
        bl[2] *= COLLISION_VEL_FACTOR
        bl[3] *= COLLISION_VEL_FACTOR


# ----------------------------------------------------------------------------------------------
# the world-model update of one player (§7.5)
# ----------------------------------------------------------------------------------------------
@kernel
def _opponent_shift(vx_own):
    """UvA Trilearn's drift of an unseen opponent along the own-frame x axis (§7.5, §17 Q13)."""
    if vx_own > 1.0:
        return 0.5
    if vx_own > 0.0:
        return 0.25
    if vx_own >= -1.0:
        return -0.25
    return -0.5


@kernel
def _predict(prm, p, n, pl, bl, age, kp, need_fastest, memo):
    """Step (a) of §7.5: carry player p's beliefs from t-1 to t (ages already advanced)."""
    P = pl.shape[0]
    if kp[KP_VALID] > 0.5:  # own kick last cycle: its noise-free result
        bl[0], bl[1], bl[2], bl[3] = kp[1], kp[2], kp[3], kp[4]
        kp[KP_VALID] = 0.0
    else:
        bl[0] += bl[2]
        bl[1] += bl[3]
        bl[2] *= BALL_DECAY
        bl[3] *= BALL_DECAY
    keeper = p < n
    o_lo, o_hi = (n, P) if keeper else (0, n)
    for j in range(o_lo, o_hi):
        if usable(age, j) and norm(pl[j, 0] - bl[0], pl[j, 1] - bl[1]) < KICKABLE_R:
            bl[2] = 0.0
            bl[3] = 0.0
            break
    t_lo, t_hi = (0, n) if keeper else (n, P)
    # every teammate coasts (§17, Q6); version 1 as keepaway-0.6 runs: all but number 1, the soccer goalie's
    # slot (WorldModel::updateDynamicObjectForNextCycle, WorldModelUpdate.cc:1463-1464)
    first = t_lo + 1 if prm[VERSION] >= 1.0 else t_lo
    for j in range(first, t_hi):
        if j != p:
            pl[j, 0] += pl[j, 2]
            pl[j, 1] += pl[j, 3]
            pl[j, 2] *= PLAYER_DECAY
            pl[j, 3] *= PLAYER_DECAY
    f = -1
    if need_fastest:
        memo[:] = MEMO_EMPTY
        f, _ = fastest(prm, pl, bl, age, p, not keeper, memo)
    sign = 1.0 if keeper else -1.0
    shift = sign * _opponent_shift(sign * bl[2])
    for j in range(o_lo, o_hi):
        if j == f:
            a = direction(bl[0] - pl[j, 0], bl[1] - pl[j, 1]) * DEG
            pl[j, 0] += 0.3 * math.cos(a)
            pl[j, 1] += 0.3 * math.sin(a)
        elif prm[SOCCER_ARTIFACTS] > 0.5 and abs(pl[j, 0]) <= OPP_SHIFT_LIMIT:
            pl[j, 0] += shift
        pl[j, 2] *= PLAYER_DECAY
        pl[j, 3] *= PLAYER_DECAY


@kernel
def _hear(b, prm, p, n, rng, msg, pl, bl, age):
    """Step (b) of §7.5 / §7.6: the message of one teammate that spoke last cycle, drawn uniformly."""
    P = pl.shape[0]
    lo, hi = (0, n) if p < n else (n, P)
    spoke = 0
    for j in range(lo, hi):
        if j != p and msg[b, j, MSG_SAID] > 0.5:
            spoke += 1
    if spoke == 0:
        return
    r = randint(rng, b, RNG_PERCEPTION, spoke)
    s = -1
    for j in range(lo, hi):
        if j != p and msg[b, j, MSG_SAID] > 0.5:
            if r == 0:
                s = j
                break
            r -= 1
    mg = msg[b, s]
    if prm[VERSION] >= 1.0:
        _hear_keepaway06(p, mg, pl, bl, age)
        return
    if mg[MSG_BALL] > 0.5 and age[P, 0] > 1:  # projected one cycle forward
        bl[0] = mg[MSG_BX] + mg[MSG_BVX]
        bl[1] = mg[MSG_BY] + mg[MSG_BVY]
        bl[2] = mg[MSG_BVX] * BALL_DECAY
        bl[3] = mg[MSG_BVY] * BALL_DECAY
        age[P, 0] = 1
        age[P, 1] = 1
    j = int(mg[MSG_OPP])
    if j >= 0 and age[j, 0] > 1:
        pl[j, 0] = mg[MSG_OX]
        pl[j, 1] = mg[MSG_OY]
        age[j, 0] = 1
    if age[s, 0] > 1:
        pl[s, 0] = mg[MSG_SX]
        pl[s, 1] = mg[MSG_SY]
        age[s, 0] = 1


@kernel
def _hear_keepaway06(p, mg, pl, bl, age):
    """Version 1: a heard message as keepaway-0.6 takes it (docs/fidelity.md 5.4).

    - The speaker's own position is never used: WorldModel::processPlayerMessage decodes every message
      with the listener's own number (WorldModelUpdate.cc:330, SayMsgDecoder.h:142), so WMOurPos updates
      the listener itself, which processPerfectHearInfo ignores (WorldModelUpdate.cc:445). Teammates are
      known from sight only.
    - The opponent (WMOppPos, WorldModelSayMsgTypes.cc:137-146): confidence 0.98 (a belief of age a has
      1 - a/100, Objects.cc:88-99), so it replaces a belief older than 2 cycles, at rest.
    - The ball (WMBallInfo::process, WorldModelSayMsgTypes.cc:52-77): carried forward the cycles it was
      said for (a pass: 0), taken if never seen, or if farther than 3 m and either without change
      information for 3 cycles (and then of lower confidence or another velocity) or with a velocity
      that differs by more than 0.3 (processPerfectHearInfoBall, WorldModelUpdate.cc:410-420).
    """
    P = pl.shape[0]
    if mg[MSG_BALL] > 0.5:
        cycles = int(mg[MSG_BCYCLES])
        x, y, vx, vy = mg[MSG_BX], mg[MSG_BY], mg[MSG_BVX], mg[MSG_BVY]
        for _ in range(cycles):
            x += vx
            y += vy
            vx *= 0.94  # upstream's literal, not the server's ball_decay (WorldModelSayMsgTypes.cc:61)
            vy *= 0.94
        far = norm(bl[0] - pl[p, 0], bl[1] - pl[p, 1]) > 3.0
        changed = norm(vx - bl[2], vy - bl[3]) > 0.3
        if age[P, 0] >= AGE_UNKNOWN or (far and age[P, 1] > 3 and (age[P, 0] > cycles + 1 or changed)) \
                or (far and age[P, 1] > cycles and changed):
            bl[0], bl[1], bl[2], bl[3] = x, y, vx, vy
            age[P, 0] = cycles + 1  # the velocity's age stays: only a see gives change information
    j = int(mg[MSG_OPP])
    if j >= 0 and age[j, 0] > 2:
        pl[j, 0], pl[j, 1], pl[j, 2], pl[j, 3] = mg[MSG_OX], mg[MSG_OY], 0.0, 0.0
        age[j, 0] = 2


@kernel
def _said(v, lo, span, sign):
    """Version 1: a coordinate as keepaway-0.6 says it, on its 73-character code over [lo, lo + span),
    rounded down in the speaker's own frame (sign -1 for the takers, whose frame is turned by 180 degrees;
    SayMsgDataTypes.h:92-110, 130-200)."""
    i = min(max(int((sign * v - lo) / span * SAY_CHARS), 0), SAY_CHARS - 1)
    return sign * (i / SAY_CHARS * span + lo)


@kernel
def update_world_models(b, prm, players, ball, t, rng, bpl, bball, bage, kpred, msg, seen, phase, rep,
                        matched, memo):
    """UPDATE_WORLD_MODEL(p, t) of §7.5 for every player p of field b, at the start of cycle t.

    rep (P + 1, N_REP), matched (P,) bool and memo (P, horizon + 1) are work space.
    """
    P = players.shape[1]
    n = int(prm[N_KEEPERS])
    comm = prm[COMMUNICATION] > 0.5
    for p in range(P):
        pl = bpl[b, p]
        bl = bball[b, p]
        age = bage[b, p]
        for o in range(P + 1):
            for c in range(2):
                if age[o, c] < AGE_UNKNOWN:
                    age[o, c] += 1
        ox, oy = pl[p, 0], pl[p, 1]  # the own position of last cycle
        for c in range(pl.shape[1]):  # own state exact (§17, Q16)
            pl[p, c] = players[b, p, c]
        age[p, 0] = 0
        age[p, 1] = 0
        seen[b, p, SEEN_BALL_VEL_DQ] = math.inf
        seen[b, p, SEEN_BALL_DQ] = math.inf
        sees_now = sees(t, phase[b, p])
        if sees_now:
            see(b, prm, players[b], ball[b], p, rng, rep)
        # the fastest opponent's predicted step matters only if some opponent is not seen by number now
        o_lo, o_hi = (n, P) if p < n else (0, n)
        need_fastest = not sees_now
        if sees_now:
            for j in range(o_lo, o_hi):
                if rep[j, REP_KIND] == KIND_NONE or rep[j, REP_ID] != ID_FULL:
                    need_fastest = True
        _predict(prm, p, n, pl, bl, age, kpred[b, p], need_fastest, memo)
        if prm[VERSION] >= 1.0:
            _sensed_ball_collision(p, pl, bl, age, kpred[b, p], ox, oy, players[b, p, 2], players[b, p, 3])
        if comm:
            _hear(b, prm, p, n, rng, msg, pl, bl, age)
        if sees_now:
            v1 = prm[VERSION] >= 1.0
            pvx, pvy = bl[2], bl[3]
            _apply_see(p, n, rep, pl, bl, age, matched, prm[PLAYER_SPEED_MAX] if v1 else 0.0)
            held = v1 and _seen_ball_held_by_opponent(p, n, rep, pl, age)
            if v1 and rep[P, REP_KIND] != KIND_NONE and rep[P, REP_VEL] > 0.5:
                _average_seen_ball_velocity(bl, pvx, pvy)
            if held:
                bl[2] = 0.0
                bl[3] = 0.0
            if rep[P, REP_KIND] != KIND_NONE:
                seen[b, p, SEEN_BALL_DQ] = rep[P, REP_DQ]
                if rep[P, REP_VEL] > 0.5:
                    seen[b, p, SEEN_BALL_VEL_DQ] = rep[P, REP_DQ]


# ----------------------------------------------------------------------------------------------
# after the behaviour: own-kick prediction and the message said (§7.5 (a), §7.6)
# ----------------------------------------------------------------------------------------------
@kernel
def after_command(b, prm, q, cmd, bpl, bball, bage, kpred, msg, seen):
    """Record player q's predicted ball after its own kick and the message it says this cycle."""
    P = bpl.shape[1]
    n = int(prm[N_KEEPERS])
    pl = bpl[b, q]
    bl = bball[b, q]
    age = bage[b, q]
    st = state_of(pl, q)
    kickable = ball_kickable(pl, bl, q)
    kicking = kickable and cmd[0] == CMD_KICK
    kp = kpred[b, q]
    kp[KP_VALID] = 0.0
    nbx, nby = 0.0, 0.0
    if kicking:
        nb = ball_after_kick(prm, st, bl, cmd)
        nbx, nby = nb[0], nb[1]
        kp[KP_VALID] = 1.0
        kp[1], kp[2], kp[3], kp[4] = nb[0], nb[1], nb[2], nb[3]
    v1 = prm[VERSION] >= 1.0
    comm = prm[COMMUNICATION] > 0.5
    if not (v1 or comm):
        return
    nx, ny, nvx, nvy, _ = predict(prm, st, cmd)
    if v1:  # for the collision test of the next sense_body (_sensed_ball_collision)
        kp[KP_ME_VALID] = 1.0
        kp[KP_ME_X], kp[KP_ME_Y], kp[KP_ME_VX], kp[KP_ME_VY] = nx, ny, nvx, nvy
    if not comm:
        return
    mg = msg[b, q]
    mg[MSG_SAID] = 1.0
    mg[MSG_SX] = nx
    mg[MSG_SY] = ny
    d_next = norm(nbx - nx, nby - ny) if kicking else 0.0
    mg[MSG_BALL] = 0.0
    mg[MSG_BCYCLES] = 1.0
    if seen[b, q, SEEN_BALL_VEL_DQ] < SAY_BALL_SEEN_DIST or seen[b, q, SEEN_BALL_DQ] < VISIBLE_DISTANCE \
            or d_next > KICKABLE_R:
        mg[MSG_BALL] = 1.0
        mg[MSG_BX] = bl[0]
        mg[MSG_BY] = bl[1]
        if kicking and d_next > KICKABLE_R + PASS_MARGIN:  # a pass
            if v1:  # the ball after the kick, heard as is (keepaway-0.6's BallInfo, cycleno 0)
                mg[MSG_BX], mg[MSG_BY], mg[MSG_BVX], mg[MSG_BVY] = kp[KP_X], kp[KP_Y], kp[KP_VX], kp[KP_VY]
                mg[MSG_BCYCLES] = 0.0
            else:  # the velocity right after the kick
                mg[MSG_BVX] = nbx - bl[0]
                mg[MSG_BVY] = nby - bl[1]
        elif kickable:
            mg[MSG_BVX] = 0.0
            mg[MSG_BVY] = 0.0
        else:
            mg[MSG_BVX] = bl[2]
            mg[MSG_BVY] = bl[3]
    o_lo, o_hi = (n, P) if q < n else (0, n)
    best = -1
    bd = VISIBLE_DISTANCE
    for j in range(o_lo, o_hi):
        if age[j, 0] == 0:  # seen this cycle
            d = norm(pl[j, 0] - pl[q, 0], pl[j, 1] - pl[q, 1])
            if d < bd:
                best = j
                bd = d
    mg[MSG_OPP] = best
    if best >= 0:
        mg[MSG_OX] = pl[best, 0]
        mg[MSG_OY] = pl[best, 1]
    if v1:
        # the items a listener uses, on keepaway-0.6's code (its own position no listener uses, 5.4)
        sign = 1.0 if q < n else -1.0
        for i, lo, span in ((MSG_BX, -53.0, 106.0), (MSG_BY, -34.0, 68.0), (MSG_BVX, -2.7, 5.4),
                            (MSG_BVY, -2.7, 5.4), (MSG_OX, -53.0, 106.0), (MSG_OY, -34.0, 68.0)):
            mg[i] = _said(mg[i], lo, span, sign)
