"""keepaway-0.6 player skills on one player's beliefs (spec §8).

Conventions of every function here:

* ``pl`` (P, 6) believed player rows (x, y, vx, vy, body, neck); the caller's own row is exact.
* ``bl`` (4,) believed ball (x, y, vx, vy); ``age`` (P + 1, 2) int ages (position, velocity) of
  the players and, in row P, of the ball (all 0 in `full` perception, §7.8).
* ``st`` a noise-free prediction state (x, y, vx, vy, body) of one player.
* A command is (type, a, b) as in physics.py; (CMD_NONE, 0, 0) also means "no command".
* ``memo`` (P, 31) caches cycles_to_point(q, ball_after(t)) for one set of beliefs, for a player q
  judged by someone else (the §8.7 approximation, the same for every observer in `full` mode).
"""

import math

import numpy as np

from .geom import DEG, clip, direction, norm, normalize, rint, sqrt_over, sqrt_vs, unit_vector
from .kernel import inline_kernel, kernel
from .params import (
    BALL_ACCEL_MAX,
    BALL_DECAY,
    BALL_SPEED_MAX,
    COLLISION_BALL,
    DASH_POWER_RATE,
    EFFORT,
    INERTIA_MOMENT,
    INTERCEPT_HORIZON,
    KICK_POWER_RATE,
    KICKABLE_R,
    LENGTH,
    MOMENT_MAX,
    N_KEEPERS,
    N_TAKERS,
    PITCH_HALF_LENGTH,
    PITCH_HALF_WIDTH,
    PLAYER_DECAY,
    PLAYER_SPEED_MAX,
    POWER_MAX,
    REPOSITION_RATIO,
    SOCCER_ARTIFACTS,
    VERSION,
    WHEN_TO_KICK,
    WHEN_TO_TURN_ANGLE,
    WIDTH,
)
from .physics import CMD_DASH, CMD_KICK, CMD_NONE, CMD_TURN, clip_dash_power, kick_accel
from .world import M_POLD_VALID, M_POLD_X, M_POLD_Y, M_SEARCH_CALL, M_SEARCH_CYCLE, M_SEARCH_SIDE

BALL_USABLE_AGE = 10  # §7.4: confidence >= 0.90
PLAYER_USABLE_AGE = 12  # §7.4: confidence >= 0.88
MEMO_EMPTY = -(10**6)
NO_CMD = (CMD_NONE, 0.0, 0.0)
# powers of the decays, looked up in the hot loops instead of computed (index = exponent)
_POW_N = 128
COS_TURN_ANGLE = math.cos(math.radians(WHEN_TO_TURN_ANGLE))
PLAYER_DECAY_POW = np.array([PLAYER_DECAY**k for k in range(_POW_N)])
BALL_DECAY_POW = np.array([BALL_DECAY**k for k in range(_POW_N)])
# the travel factors (1 - decay^k) / (1 - decay) of coast and ball_after, the same IEEE operations done
# once here (numpy's float64 subtraction and division round as the compiled code's do)
PLAYER_TRAVEL = (1.0 - PLAYER_DECAY_POW) / (1.0 - PLAYER_DECAY)
BALL_TRAVEL = (1.0 - BALL_DECAY_POW) / (1.0 - BALL_DECAY)


# ----------------------------------------------------------------------------------------------
# prediction primitives (§8.1)
# ----------------------------------------------------------------------------------------------
@kernel
def state_of(pl, p):
    return (pl[p, 0], pl[p, 1], pl[p, 2], pl[p, 3], pl[p, 4])


@kernel
def speed_of(st):
    return norm(st[2], st[3])


@kernel
def coast(st, k):
    """Position after k < 128 cycles with no command: pos + vel (1 - 0.4^k) / 0.6 (§2.2)."""
    f = PLAYER_TRAVEL[k]
    return st[0] + st[2] * f, st[1] + st[3] * f


@kernel
def final_pos(st):
    return st[0] + st[2] / (1.0 - PLAYER_DECAY), st[1] + st[3] / (1.0 - PLAYER_DECAY)


@kernel
def ball_after(bl, t):
    """Ball position after t cycles without kicks (§2.2)."""
    f = BALL_TRAVEL[t] if t < _POW_N else (1.0 - BALL_DECAY**t) / (1.0 - BALL_DECAY)
    return bl[0] + bl[2] * f, bl[1] + bl[3] * f


@kernel
def moment_for(angle, speed):
    return clip(angle * (1.0 + INERTIA_MOMENT * speed), -MOMENT_MAX, MOMENT_MAX)


@kernel
def after_dash(prm, st, power, ux, uy):
    """Noise-free state one cycle after a dash along the unit body vector (ux, uy) (§8.1, Q17).

    Version 1 predicts as keepaway-0.6 does: with its minpower -100 (ServerSettings.cc:181; rcssserver 19
    sends `minpower -100` in server_param, serverparam.cpp:692), whatever the profile's dash clip, so a
    backward dash is planned as moving backward although rcssserver 19 clips it to 0 (min_dash_power,
    serverparam.cpp:358; docs/fidelity.md 5.12)."""
    x, y, vx, vy, body = st
    p = clip(power, -POWER_MAX, POWER_MAX) if prm[VERSION] >= 1.0 else clip_dash_power(prm, power)
    vx += EFFORT * DASH_POWER_RATE * p * ux
    vy += EFFORT * DASH_POWER_RATE * p * uy
    v2 = vx * vx + vy * vy
    smax = prm[PLAYER_SPEED_MAX]
    if sqrt_vs(v2, smax)[1]:  # norm(vx, vy) > smax, the square root taken only then
        v = math.sqrt(v2)
        vx *= smax / v
        vy *= smax / v
    return (x + vx, y + vy, vx * PLAYER_DECAY, vy * PLAYER_DECAY, body)


@kernel
def predict(prm, st, cmd):
    """Noise-free state of a player one cycle after cmd (§8.1), with the profile's dash clip (Q17)."""
    if cmd[0] == CMD_DASH:
        return after_dash(prm, st, cmd[1], *unit_vector(st[4]))
    x, y, vx, vy, body = st
    if cmd[0] == CMD_TURN:
        body = normalize(body + clip(cmd[1], -MOMENT_MAX, MOMENT_MAX) / (1.0 + INERTIA_MOMENT * norm(vx, vy)))
    return (x + vx, y + vy, vx * PLAYER_DECAY, vy * PLAYER_DECAY, body)


@kernel
def predict_along(prm, st, cmd, ux, uy):
    """predict with (ux, uy) the unit vector of st's body direction given, for a caller that has it (the
    same numbers: a dash is the only command that needs it)."""
    if cmd[0] == CMD_DASH:
        return after_dash(prm, st, cmd[1], ux, uy)
    return predict(prm, st, cmd)


@kernel
def ball_after_kick(prm, st, bl, cmd):
    """Noise-free ball (x, y, vx, vy) one cycle after cmd by the player in st (§8.1)."""
    vx, vy = bl[2], bl[3]
    if cmd[0] == CMD_KICK:
        ax, ay, ok = kick_accel(st[0], st[1], st[4], bl[0], bl[1], cmd[1], cmd[2])
        if ok:
            a = norm(ax, ay)
            if a > BALL_ACCEL_MAX:
                ax *= BALL_ACCEL_MAX / a
                ay *= BALL_ACCEL_MAX / a
            vx += ax
            vy += ay
            v = norm(vx, vy)
            smax = prm[BALL_SPEED_MAX]
            if v > smax:
                vx *= smax / v
                vy *= smax / v
    return bl[0] + vx, bl[1] + vy, vx * BALL_DECAY, vy * BALL_DECAY


@kernel
def k_eff(st, bl):
    """Kick power rate for the ball's current place relative to the player (§8.1)."""
    rx, ry = bl[0] - st[0], bl[1] - st[1]
    ang = abs(normalize(direction(rx, ry) - st[4]))
    d = norm(rx, ry)
    return max(1e-9, KICK_POWER_RATE * (1.0 - 0.25 * ang / 180.0 - 0.25 * (d - 0.385) / 0.7))


@kernel
def _sq(x, y):
    """x^2 + y^2: norm(x, y) squared, for the comparisons of geom.sqrt_vs and sqrt_over."""
    return x * x + y * y


@kernel
def _dist_below(x, y, r):
    """norm(x, y) < r, exactly (geom.sqrt_over)."""
    return sqrt_over(_sq(x, y), 1.0, r)[0]


# ----------------------------------------------------------------------------------------------
# beliefs: usability, teams, closest (§7.4, §8)
# ----------------------------------------------------------------------------------------------
@kernel
def usable(age, q):
    return age[q, 0] <= PLAYER_USABLE_AGE


@kernel
def ball_kickable(pl, bl, p):
    """The player believes the ball kickable: distance < 1.085 (§9)."""
    return _dist_below(bl[0] - pl[p, 0], bl[1] - pl[p, 1], KICKABLE_R)


@kernel
def team_range(prm, keepers):
    """(first, count) of the keepers (True) or the takers (False)."""
    n = int(prm[N_KEEPERS])
    return (0, n) if keepers else (n, int(prm[N_TAKERS]))


@kernel
def is_keeper(prm, p):
    return p < int(prm[N_KEEPERS])


@kernel
def closest_to(pl, age, first, count, x, y, exclude):
    """Usable member of [first, first+count) closest to (x, y), ties to the higher number; (-1, inf) if none."""
    best = -1
    bd = math.inf
    for q in range(first + count - 1, first - 1, -1):
        if q == exclude or not usable(age, q):
            continue
        d = norm(pl[q, 0] - x, pl[q, 1] - y)
        if d < bd:
            best = q
            bd = d
    return best, bd


# ----------------------------------------------------------------------------------------------
# movement and orientation (§8.2)
# ----------------------------------------------------------------------------------------------
@kernel
def turn_body_to_point(st, px, py, k):
    qx, qy = coast(st, k)
    return (CMD_TURN, moment_for(normalize(direction(px - qx, py - qy) - st[4]), speed_of(st)), 0.0)


@kernel
def dash_power_along(prm, relx, rely, vx, vy, ux, uy, n):
    """getPowerForDash (§8.2) with the unit body vector (ux, uy) given."""
    d_fwd = relx * ux + rely * uy
    n = max(n, 1)
    p_n = PLAYER_DECAY_POW[n] if n < _POW_N else PLAYER_DECAY**n
    v = min(d_fwd * (1.0 - PLAYER_DECAY) / (1.0 - p_n), prm[PLAYER_SPEED_MAX])  # first_speed(d_fwd, n, 0.4)
    v -= vx * ux + vy * uy
    return clip(v / (DASH_POWER_RATE * EFFORT), -POWER_MAX, POWER_MAX)


@kernel
def dash_to_point_along(prm, st, px, py, n, ux, uy):
    """A dash toward (px, py) in n cycles (getPowerForDash, §8.2); (ux, uy) is st's body unit vector."""
    return (CMD_DASH, dash_power_along(prm, px - st[0], py - st[1], st[2], st[3], ux, uy, n), 0.0)


@kernel
def dash_to_point(prm, st, px, py, n):
    return dash_to_point_along(prm, st, px, py, n, *unit_vector(st[4]))


@kernel
def direct_towards(prm, st, px, py, thr):
    fx, fy = final_pos(st)
    a_to = direction(px - fx, py - fy)
    sim = st
    k = 0
    while k < 5 and abs(normalize(a_to - sim[4])) > thr:
        sim = predict(prm, sim, (CMD_TURN, moment_for(normalize(a_to - sim[4]), speed_of(sim)), 0.0))
        k += 1
    if k == 0:
        return dash_to_point(prm, st, px, py, 1)
    if k <= 2:
        return turn_body_to_point(st, px, py, 2)
    return dash_to_point(prm, st, st[0], st[1], 1)  # a braking dash first


@kernel
def move_to_pos(prm, st, px, py, thr, back_dist):
    fx, fy = final_pos(st)
    a = normalize(direction(px - fx, py - fy) - st[4])
    if abs(a) < thr or (abs(normalize(a + 180.0)) < thr and norm(px - st[0], py - st[1]) < back_dist):
        return dash_to_point(prm, st, px, py, 1)
    return direct_towards(prm, st, px, py, thr)


@kernel
def search_ball(st, bl, mem, me, t):
    """Turn in 60-degree steps toward the side where the ball was (§8.2)."""
    if t - mem[me, M_SEARCH_CYCLE] > 3:
        a = normalize(direction(bl[0] - st[0], bl[1] - st[1]) - st[4])
        mem[me, M_SEARCH_SIDE] = 1.0 if a >= 0.0 else -1.0
    mem[me, M_SEARCH_CYCLE] = t
    a = st[4] + 60.0 * mem[me, M_SEARCH_SIDE]
    return turn_body_to_point(st, st[0] + math.cos(a * DEG), st[1] + math.sin(a * DEG), 1)


# ----------------------------------------------------------------------------------------------
# kick skills (§8.3)
# ----------------------------------------------------------------------------------------------
@kernel
def _perp_component(bl, a_v):
    """Component of the ball velocity perpendicular to direction a_v (degrees)."""
    r = a_v * DEG
    return -math.sin(r) * bl[2] + math.cos(r) * bl[3]


@kernel
def accelerate_ball_to_velocity(st, bl, vdx, vdy):
    ke = k_eff(st, bl)
    dx, dy = vdx - bl[2], vdy - bl[3]
    d = norm(dx, dy)
    if d < BALL_ACCEL_MAX and d / ke <= POWER_MAX:
        return (CMD_KICK, d / ke, normalize(direction(dx, dy) - st[4]))
    s = POWER_MAX * ke
    a_v = direction(vdx, vdy)
    y_perp = _perp_component(bl, a_v)
    return (CMD_KICK, POWER_MAX, normalize(a_v - math.asin(clip(y_perp / s, -1.0, 1.0)) / DEG - st[4]))


@kernel
def freeze_ball(prm, st, bl):
    m1x, m1y = coast(st, 1)
    ke = k_eff(st, bl)
    c = (CMD_KICK, min(POWER_MAX, norm(bl[2], bl[3]) / ke), normalize(direction(bl[2], bl[3]) + 180.0 - st[4]))
    nb = ball_after_kick(prm, st, bl, c)
    if norm(nb[0] - m1x, nb[1] - m1y) < 0.8 * KICKABLE_R:
        return c
    r = min(0.7 * KICKABLE_R, norm(bl[0] - m1x, bl[1] - m1y) - 0.1)
    a = direction(bl[0] - m1x, bl[1] - m1y) * DEG
    tx, ty = m1x + r * math.cos(a), m1y + r * math.sin(a)
    return accelerate_ball_to_velocity(st, bl, tx - bl[0], ty - bl[1])


@kernel
def kick_ball_close_to_body(prm, st, bl, rel, ratio):
    m1x, m1y = coast(st, 1)
    a = (st[4] + rel) * DEG
    r = 0.3 + 0.085 + 0.7 * ratio
    dx = (m1x + r * math.cos(a) - bl[0]) - bl[2]
    dy = (m1y + r * math.sin(a) - bl[1]) - bl[3]
    power = norm(dx, dy) / k_eff(st, bl)
    if power > POWER_MAX and norm(bl[2], bl[3]) > 0.1:
        return freeze_ball(prm, st, bl)
    return (CMD_KICK, min(power, POWER_MAX), normalize(direction(dx, dy) - st[4]))


@kernel
def hold_ball(prm, pl, bl, age, me, ratio):
    """Keep the ball close, away from the nearest opponent (§8.4; version 0 with the §17 Q1 fix)."""
    st = state_of(pl, me)
    keeper = is_keeper(prm, me)
    of, oc = team_range(prm, not keeper)
    opp, d = closest_to(pl, age, of, oc, bl[0], bl[1], -1)
    rel = 0.0
    if opp >= 0 and d < 5.0:
        a = direction(st[0] - pl[opp, 0], st[1] - pl[opp, 1])
        side = -1.0 if normalize(pl[opp, 4] - a) > 0.0 else 1.0
        rel = normalize(a + 45.0 * side - st[4])
    if prm[VERSION] >= 1.0:  # keepaway-0.6 as it runs: the ratio as radius, rel as a global angle (§17 Q1)
        hx, hy = st[0] + ratio * math.cos(rel * DEG), st[1] + ratio * math.sin(rel * DEG)
    else:  # version 0: the intended hold point (Q1 fixed)
        r = 0.3 + 0.085 + 0.7 * ratio
        ha = (st[4] + rel) * DEG
        hx, hy = st[0] + r * math.cos(ha), st[1] + r * math.sin(ha)
    if norm(bl[0] - hx, bl[1] - hy) < 0.3:
        if prm[SOCCER_ARTIFACTS] > 0.5:
            gx = PITCH_HALF_LENGTH if keeper else -PITCH_HALF_LENGTH
        else:
            gx = 0.0
        c = turn_body_to_point(st, gx, 0.0, 1)
        s1 = predict(prm, st, c)
        b1x, b1y = ball_after(bl, 1)
        if norm(b1x - s1[0], b1y - s1[1]) < 0.85 * KICKABLE_R:
            return c
    return kick_ball_close_to_body(prm, st, bl, rel, ratio)


@kernel
def kick_speed_to_travel(d, e):
    """First speed of a pass over d metres that ends at about e (§8.5, Q11 reproduced)."""
    n = math.log(1.0 + d * (1.0 / BALL_DECAY - 1.0) / e) / math.log(1.0 / BALL_DECAY)
    return e * (1.0 / BALL_DECAY) ** rint(n)


@kernel
def kick_to(prm, pl, bl, age, me, tx, ty, e):
    """directPass: kick the ball to (tx, ty) so that it arrives at about speed e (§8.5)."""
    st = state_of(pl, me)
    v0 = kick_speed_to_travel(norm(tx - bl[0], ty - bl[1]), e)
    a_v = direction(tx - bl[0], ty - bl[1])
    ux, uy = unit_vector(a_v)
    vdx, vdy = v0 * ux, v0 * uy
    m1x, m1y = coast(st, 1)
    if norm(m1x - (bl[0] + vdx), m1y - (bl[1] + vdy)) < 0.385:  # the kicked ball would hit me
        dp = abs((st[0] - bl[0]) * ux + (st[1] - bl[1]) * uy)
        sp = dp - 0.385 if v0 < dp else dp + 0.385
        vdx, vdy = sp * ux, sp * uy
    of, oc = team_range(prm, not is_keeper(prm, me))
    _, opp_d = closest_to(pl, age, of, oc, bl[0], bl[1], -1)
    if norm(vdx, vdy) > prm[BALL_SPEED_MAX]:  # target out of reach
        ke = k_eff(st, bl)
        s = POWER_MAX * ke
        a_k = (a_v - math.asin(clip(_perp_component(bl, a_v) / s, -1.0, 1.0)) / DEG) * DEG
        s_pred = norm(bl[2] + s * math.cos(a_k), bl[3] + s * math.sin(a_k))
        if s_pred > WHEN_TO_KICK * BALL_ACCEL_MAX:
            return accelerate_ball_to_velocity(st, bl, vdx, vdy)
        if ke > WHEN_TO_KICK * KICK_POWER_RATE:
            return freeze_ball(prm, st, bl)
        return kick_ball_close_to_body(prm, st, bl, 0.0, REPOSITION_RATIO)
    power = norm(vdx - bl[2], vdy - bl[3]) / k_eff(st, bl)
    if power <= 105.0 or (opp_d < 2.0 and power <= 130.0):
        return accelerate_ball_to_velocity(st, bl, vdx, vdy)
    return kick_ball_close_to_body(prm, st, bl, 0.0, REPOSITION_RATIO)  # reposition; pass next cycle


# ----------------------------------------------------------------------------------------------
# moving toward a point inside predictions (§8.6)
# ----------------------------------------------------------------------------------------------
@kernel
def _perp(px, py, qx, qy, body):
    a = body * DEG
    return abs((px - qx) * math.sin(a) - (py - qy) * math.cos(a))


@inline_kernel
def turn_towards(prm, st, px, py, n, back, ux, uy):
    """predictCommandTurnTowards; (ux, uy) is the unit vector of st's body direction."""
    qx, qy = coast(st, min(n, 4))
    dx, dy = px - st[0], py - st[1]
    dp2 = dx * dx + dy * dy  # the distance to P, squared: norm(dx, dy) = sqrt(dp2)
    # version 1 runs keepaway-0.6 as it is (§17 Q2, Q3): no "> 30 m: 4" branch, and the 7-degree guard
    # always true; version 0 has both fixed
    upstream = prm[VERSION] >= 1.0
    ratio = (0.9 if sqrt_vs(dp2, 10.0)[0] else
             (2.0 if sqrt_vs(dp2, 20.0)[0] else (3.0 if upstream or sqrt_vs(dp2, 30.0)[0] else 4.0)))
    rx, ry = px - qx, py - qy
    # the loop's first test without trigonometry: perp distance, |a| > 90 <=> dot < 0, |a| > 7 <=> dot < |r| cos 7;
    # |r| > back from the squared distance (sqrt_vs), the square root only where the turns need it
    dot = rx * ux + ry * uy
    dq2 = rx * rx + ry * ry
    if not ((abs(rx * uy - ry * ux) > ratio * KICKABLE_R or (dot < 0.0 and sqrt_vs(dq2, back)[1]))
            and (upstream or dot < math.sqrt(dq2) * COS_TURN_ANGLE)):
        return NO_CMD
    dqp = math.sqrt(dq2)  # norm(rx, ry)
    a_to = direction(rx, ry)
    sim = st
    first = NO_CMD
    k = 0
    a = normalize(a_to - sim[4])
    perp = abs(rx * uy - ry * ux)  # _perp(px, py, qx, qy, st[4]), the same operations
    count_turns = n < 4 and dqp < back  # the turns after the first only matter to the backward turn below
    while ((perp > ratio * KICKABLE_R or (dqp > back and abs(a) > 90.0))
           and k < 5 and (upstream or abs(a) > WHEN_TO_TURN_ANGLE)):  # version 0: Q2 fixed, the real angle
        c = (CMD_TURN, moment_for(a, speed_of(sim)), 0.0)
        if first[0] == CMD_NONE:
            first = c
            if not count_turns:
                break
        sim = predict(prm, sim, c)
        a = normalize(a_to - sim[4])
        perp = _perp(px, py, qx, qy, sim[4])
        k += 1
    if k > 1 and n < 4 and dqp < back:  # close, but much turning: consider going backwards
        c = (CMD_TURN, moment_for(normalize(a_to + 180.0 - st[4]), speed_of(st)), 0.0)
        if _perp(px, py, qx, qy, predict(prm, st, c)[4]) < 0.9 * KICKABLE_R:
            return c
    return first


@kernel
def move_command(prm, st, px, py, n, ux, uy):
    """predictCommandToMoveToPos with back distance 2.5 (§8.6); (ux, uy) is the unit vector of st's body
    direction."""
    c = turn_towards(prm, st, px, py, n, 2.5, ux, uy)
    if c[0] != CMD_NONE:
        return c
    return (CMD_DASH, dash_power_along(prm, px - st[0], py - st[1], st[2], st[3], ux, uy, n), 0.0)


@inline_kernel
def move_step(prm, st, px, py, n, ux, uy):
    """predict(st, move_command(st, P, n)) with (ux, uy) the unit vector of st's body direction, shared
    between the dash and its prediction. A caller that steps a player repeatedly keeps (ux, uy) while the
    body direction stays the same (a dash does not turn it): the same numbers as recomputing them."""
    c = turn_towards(prm, st, px, py, n, 2.5, ux, uy)
    if c[0] != CMD_NONE:
        return predict(prm, st, c)
    return after_dash(prm, st, dash_power_along(prm, px - st[0], py - st[1], st[2], st[3], ux, uy, n), ux, uy)


@kernel
def body_unit(body, last, ux, uy):
    """(cos, sin) of ``body`` degrees, reusing (ux, uy) when ``body`` equals ``last``, the direction they
    were computed for (NaN: none yet)."""
    if body == last:
        return ux, uy
    return unit_vector(body)


_DASH_ACCEL_MAX = EFFORT * DASH_POWER_RATE * POWER_MAX  # the largest velocity change of one dash (§4.2)
_TRAVEL_SLACK = 1e-6  # room for rounding in a travel bound (metres; positions are far below 1e3)


@kernel
def first_travel_bound(v, smax):
    """m_1: the most a player with speed v (after decay) moves in its next cycle (§4.2): a turn by v, a
    dash by at most v + a, clipped to smax."""
    return max(v, min(smax, v + _DASH_ACCEL_MAX))


@kernel
def next_travel_bound(m):
    """m_{k+1} = decay m_k + a: the most the cycle after one of at most m_k moves a player (its speed is
    then at most decay m_k; without the speed clip, so larger)."""
    return PLAYER_DECAY * m + _DASH_ACCEL_MAX


@kernel
def travel_bound(v, r, smax):
    """Upper bound on the distance a player with speed v (after decay) covers in r cycles of turns and
    dashes: m_1 + ... + m_r (first_travel_bound, next_travel_bound), in closed form. A caller that
    steps the player subtracts each m_k as it goes, which keeps a bound on the cycles left."""
    m1 = first_travel_bound(v, smax)
    f = _DASH_ACCEL_MAX / (1.0 - PLAYER_DECAY)
    p_r = PLAYER_DECAY_POW[r] if r < _POW_N else PLAYER_DECAY**r
    return r * f + (m1 - f) * (1.0 - p_r) / (1.0 - PLAYER_DECAY)


# ----------------------------------------------------------------------------------------------
# cycles to a point / distance / object (§8.7), fastest player (§8.8)
# ----------------------------------------------------------------------------------------------
@kernel
def cycles_for_distance(prm, d, s):
    c = 0
    s_prev = -1.0
    smax = prm[PLAYER_SPEED_MAX]
    while d > KICKABLE_R and (abs(s - s_prev) > 1e-4 or s < 0.3) and c < 40:
        s_prev = s
        s = min(s + POWER_MAX * DASH_POWER_RATE, smax)
        d = max(0.0, d - s)
        s = PLAYER_DECAY * s
        c += 1
    s = s / PLAYER_DECAY
    if d > KICKABLE_R and s > 0.0:
        c += int(math.ceil((d - KICKABLE_R) / s))
    return max(0, c)


@kernel
def cycles_to_point(prm, pl, age, me, o, px, py, cap=100):
    """Cycles player o needs to reach (px, py), as judged by player me (§8.7).

    For o == me the simulation stops at ``cap`` cycles (upstream: 100); callers that only need
    to know whether the answer is below some bound pass a smaller cap (the result is exact below it).
    """
    x, y = pl[o, 0], pl[o, 1]
    if _dist_below(px - x, py - y, KICKABLE_R):
        return 0
    if age[o, 1] > 3 and o != me:
        a_p = direction(px - x, py - y)
        ux, uy = unit_vector(a_p)
        st = (x, y, 0.3 * ux, 0.3 * uy, a_p)
        c = -2 if is_keeper(prm, o) != is_keeper(prm, me) else 0
    else:
        st = state_of(pl, o)
        ux, uy = unit_vector(st[4])
        c = 0
        if o != me:
            c = -int(age[o, 1])
            if age[o, 0] < age[o, 1]:
                c = max(c, -int(age[o, 0]))
    last = st[4]  # (ux, uy) is the unit vector of direction ``last`` (body_unit)
    cmd = move_command(prm, st, px, py, 1, ux, uy)
    it = 0
    while it < 100 and (cmd[0] == CMD_TURN or (cmd[0] == CMD_DASH and cmd[1] < 0.0
                                               and abs(normalize(st[4] - direction(px - x, py - y))) > 20.0)):
        c += 1
        it += 1
        st = predict_along(prm, st, cmd, ux, uy)
        if _dist_below(px - st[0], py - st[1], KICKABLE_R):
            return c
        ux, uy = body_unit(st[4], last, ux, uy)
        last = st[4]
        cmd = move_command(prm, st, px, py, 1, ux, uy)
    if o != me:
        return c + cycles_for_distance(prm, norm(px - st[0], py - st[1]), st[2] * ux + st[3] * uy)
    if c >= cap:
        return c
    v, smax = norm(st[2], st[3]), prm[PLAYER_SPEED_MAX]
    m = first_travel_bound(v, smax)
    rest = travel_bound(v, cap - c, smax)  # bound on the distance the cycles from c to the cap can cover
    while c < cap:
        dx, dy = px - st[0], py - st[1]
        d2 = dx * dx + dy * dy
        if not sqrt_vs(d2, KICKABLE_R)[1]:  # the loop's own test, norm(dx, dy) > KICKABLE_R
            break
        if d2 >= (KICKABLE_R + _TRAVEL_SLACK + rest) ** 2:
            return cap  # no cycle before the cap gets within KICKABLE_R: the loop would end at the cap
        ux, uy = body_unit(st[4], last, ux, uy)
        last = st[4]
        st = move_step(prm, st, px, py, 1, ux, uy)
        c += 1
        rest -= m
        m = next_travel_bound(m)
    return c


@kernel
def cycles_to_ball_after(prm, pl, bl, age, me, q, t, memo):
    """cycles_to_point(q, ball_after(t)) for q != me, through the memo."""
    v = memo[q, t]
    if v == MEMO_EMPTY:
        bx, by = ball_after(bl, t)
        v = cycles_to_point(prm, pl, age, me, q, bx, by)
        memo[q, t] = v
    return v


@kernel
def cycles_to_object(prm, pl, bl, age, me, f, memo):
    """predictNrCyclesToObject: cycles player f (not me) needs to reach the ball (§8.7)."""
    if sqrt_vs(_sq(pl[f, 0] - bl[0], pl[f, 1] - bl[1]), 40.0)[1]:  # farther than 40 m
        return 101
    if _dist_below(bl[2], bl[3], 0.01):
        return cycles_to_ball_after(prm, pl, bl, age, me, f, 0, memo)
    t = 0
    c = 100
    px, py = math.nan, math.nan
    bx, by = math.nan, math.nan
    smax = prm[PLAYER_SPEED_MAX]
    while t <= c and t < INTERCEPT_HORIZON and (t <= 1 or sqrt_vs(_sq(bx - px, by - py), 1e-4)[1]):
        t += 1
        px, py = bx, by
        bx, by = ball_after(bl, t)
        if sqrt_over(_sq(pl[f, 0] - bx, pl[f, 1] - by), smax, t + 1)[0]:  # norm / smax < t + 1
            c = cycles_to_ball_after(prm, pl, bl, age, me, f, t, memo)
    return c


@kernel
def fastest(prm, pl, bl, age, me, keepers, memo):
    """Fastest usable member of a team to the ball, as judged by me: (player, cycles) (§8.8)."""
    first, count = team_range(prm, keepers)
    smax = prm[PLAYER_SPEED_MAX]
    best = -1
    for t in range(INTERCEPT_HORIZON + 1):
        bx, by = ball_after(bl, t)
        best = -1
        c_best = 10**9
        for q in range(first + count - 1, first - 1, -1):
            if not usable(age, q):
                continue
            if sqrt_over(_sq(pl[q, 0] - bx, pl[q, 1] - by), smax, t + 1)[0]:  # norm / smax < t + 1
                if q == me:  # only "c <= t" matters before the horizon: stop simulating after t + 1
                    c = cycles_to_point(prm, pl, age, me, q, bx, by, t + 1 if t < INTERCEPT_HORIZON else 100)
                else:
                    c = cycles_to_ball_after(prm, pl, bl, age, me, q, t, memo)
                if c < c_best:
                    best = q
                    c_best = c
        if best >= 0 and c_best <= t:
            return best, t
    if best >= 0:
        return best, INTERCEPT_HORIZON
    bx, by = ball_after(bl, INTERCEPT_HORIZON)
    q, _ = closest_to(pl, age, first, count, bx, by, -1)
    return q, INTERCEPT_HORIZON


# ----------------------------------------------------------------------------------------------
# intercept (§8.9)
# ----------------------------------------------------------------------------------------------
@kernel
def desired_heading(prm, st, keeper):
    """H: own-frame 0 degrees (a soccer artefact), or toward the centre without artefacts (§17, Q13)."""
    if prm[SOCCER_ARTIFACTS] > 0.5:
        return 0.0 if keeper else 180.0
    return direction(-st[0], -st[1])


@kernel
def collide_with_ball(prm, st, bl, h, ux, uy):
    """Version 1: keepaway-0.6's collideWithBall (BasicPlayer.cc:625-653), which interceptClose takes when
    no turn leaves the ball kickable and the body is more than 25 degrees off the heading H
    (BasicPlayer.cc:894-898): a turn toward H, else a dash to the ball's next position, if after it the
    player overlaps the ball (distance < player_size + ball_size), which stops both (§5.7); NO_CMD
    otherwise, or when the ball is farther than its speed + player_speed_max. (ux, uy): st's body unit vector."""
    if norm(bl[0] - st[0], bl[1] - st[1]) > norm(bl[2], bl[3]) + prm[PLAYER_SPEED_MAX]:
        return NO_CMD
    b1x, b1y = ball_after(bl, 1)
    c = turn_body_to_point(st, st[0] + math.cos(h * DEG), st[1] + math.sin(h * DEG), 1)
    s = predict(prm, st, c)
    if norm(s[0] - b1x, s[1] - b1y) < COLLISION_BALL:
        return c
    c = dash_to_point_along(prm, st, b1x, b1y, 1, ux, uy)
    s = predict_along(prm, st, c, ux, uy)
    if norm(s[0] - b1x, s[1] - b1y) < COLLISION_BALL:
        return c
    return NO_CMD


@kernel
def close_intercept(prm, pl, bl, age, me, ux, uy):
    """interceptClose (§8.9); (ux, uy) is the unit vector of me's body direction."""
    st = state_of(pl, me)
    keeper = is_keeper(prm, me)
    if (norm(bl[0] - st[0], bl[1] - st[1])
            > 3.0 * prm[PLAYER_SPEED_MAX] + (1.0 + BALL_DECAY) * prm[BALL_SPEED_MAX] + KICKABLE_R):
        return NO_CMD
    p1x, p1y = coast(st, 1)
    b1x, b1y = ball_after(bl, 1)
    b2x, b2y = ball_after(bl, 2)
    of, oc = team_range(prm, not keeper)
    _, od = closest_to(pl, age, of, oc, st[0], st[1], -1)
    opp_close = od < 3.0
    dash1 = NO_CMD
    wx, wy = p1x - b1x, p1y - b1y
    r = 0.3 + 0.085 + 0.7 / 6.0
    bq = wx * ux + wy * uy
    disc = bq * bq - (wx * wx + wy * wy - r * r)
    if disc >= 0.0:
        sq = math.sqrt(disc)
        s_a, s_b = -bq + sq, -bq - sq
        if prm[SOCCER_ARTIFACTS] > 0.5:
            own = 1.0 if keeper else -1.0  # own-frame x: larger first ("as far forward as possible")
            if own * (s_b * ux) > own * (s_a * ux):
                s_a, s_b = s_b, s_a
        elif abs(s_b) < abs(s_a):
            s_a, s_b = s_b, s_a
        for s in (s_a, s_b):
            c = dash_to_point_along(prm, st, p1x + s * ux, p1y + s * uy, 1, ux, uy)
            n1 = predict_along(prm, st, c, ux, uy)
            if norm(n1[0] - b1x, n1[1] - b1y) < 0.95 * KICKABLE_R:
                dash1 = c
                break
    if dash1[0] == CMD_NONE:
        c = dash_to_point_along(prm, st, b1x, b1y, 1, ux, uy)
        n1 = predict_along(prm, st, c, ux, uy)
        if norm(n1[0] - b1x, n1[1] - b1y) < 0.95 * KICKABLE_R:
            dash1 = c
    if opp_close and dash1[0] != CMD_NONE:
        return dash1
    h = desired_heading(prm, st, keeper)
    turn_ok = NO_CMD
    c = turn_body_to_point(st, p1x + math.cos(h * DEG), p1y + math.sin(h * DEG), 1)
    s1 = predict(prm, st, c)
    if norm(s1[0] - b1x, s1[1] - b1y) < 0.8 * KICKABLE_R:
        turn_ok = c
        if abs(normalize(h - s1[4])) < 25.0:
            return c
    s2 = predict(prm, s1, (CMD_TURN, moment_for(normalize(h - s1[4]), speed_of(s1)), 0.0))
    if norm(s2[0] - b2x, s2[1] - b2y) < 0.8 * KICKABLE_R:
        turn_ok = c
        if abs(normalize(h - s2[4])) < 25.0:
            return c
    if abs(normalize(h - st[4])) > 25.0:
        if prm[VERSION] >= 1.0:  # keepaway-0.6 collides with the ball on purpose first (docs/fidelity.md 5.14)
            c = collide_with_ball(prm, st, bl, h, ux, uy)
            if c[0] != CMD_NONE:
                return c
        c = dash_to_point_along(prm, st, st[0], st[1], 1, ux, uy)  # braking dash
        n1 = predict_along(prm, st, c, ux, uy)
        if norm(n1[0] - b2x, n1[1] - b2y) < 0.8 * KICKABLE_R:
            return c
    return turn_ok if turn_ok[0] != CMD_NONE else dash1


@kernel
def _reach_error(prm, st, bx, by, t, ux, uy):
    """Distance to (bx, by) after t cycles of move_command toward it (§8.9); math.inf as soon as the
    remaining cycles cannot bring the player within KICKABLE_R any more (travel_bound), the only
    question callers ask of a distance that large. (ux, uy): st's body unit vector."""
    s = st
    last = st[4]
    v, smax = norm(s[2], s[3]), prm[PLAYER_SPEED_MAX]
    m = first_travel_bound(v, smax)
    rest = travel_bound(v, t, smax)  # bound on the distance the cycles not simulated yet can cover
    for i in range(t):
        dx, dy = s[0] - bx, s[1] - by
        if dx * dx + dy * dy >= (KICKABLE_R + _TRAVEL_SLACK + rest) ** 2:
            return math.inf
        ux, uy = body_unit(s[4], last, ux, uy)
        last = s[4]
        s = move_step(prm, s, bx, by, t - i, ux, uy)
        rest -= m
        m = next_travel_bound(m)
    return norm(s[0] - bx, s[1] - by)


@kernel
def _old_point_ahead(bl, pox, poy, t0, t1):
    """Some t in (t0, t1] has the ball within 1 m of the old point and faster than 0.6 (§8.9)."""
    for t in range(t0 + 1, t1 + 1):
        bx, by = ball_after(bl, t)
        qx, qy = ball_after(bl, t - 1)
        if sqrt_vs(_sq(bx - qx, by - qy), 0.6)[0]:
            return False  # the ball only slows down from here
        if _dist_below(bx - pox, by - poy, 1.0):
            return True
    return False


@kernel
def _safer_candidate(t, t_min, t_old, d_int):
    """Cycle t may still become the "safer" interception cycle of §8.9."""
    return d_int > 0.5 * KICKABLE_R and (t <= t_min + 3 or (t_old >= 0 and t <= t_old + 3))


@kernel
def intercept_search(prm, pl, bl, mem, me, t_now, close, ux, uy):
    """predictCommandToInterceptBall, horizon 30 cycles (§8.9; Q4 kept); (ux, uy) is the unit vector of
    me's body direction.

    Reach errors are only simulated for cycles whose outcome can change the result.
    """
    st = state_of(pl, me)
    if t_now - mem[me, M_SEARCH_CALL] > 2:
        mem[me, M_POLD_VALID] = 0.0
    mem[me, M_SEARCH_CALL] = t_now
    has_old = mem[me, M_POLD_VALID] > 0.5
    pox, poy = mem[me, M_POLD_X], mem[me, M_POLD_Y]
    smax = prm[PLAYER_SPEED_MAX]
    t_first = -1
    t_min = 100
    t_old = -1
    d_int = 10.0
    best_old = 100.0
    s_k = min(smax, norm(st[2], st[3]) + POWER_MAX * DASH_POWER_RATE)  # speed bound of cycle k
    reach = 0.0  # bound on the distance moved in t cycles
    t = 0
    while t <= INTERCEPT_HORIZON and (t_first < 0 or t <= t_first + 20):
        bx, by = ball_after(bl, t)
        if t == 0:
            vbx, vby = bl[2], bl[3]
        else:
            qx, qy = ball_after(bl, t - 1)
            vbx, vby = bx - qx, by - qy
        if abs(bx) > PITCH_HALF_LENGTH or abs(by) > PITCH_HALF_WIDTH:
            break
        if t == 1:
            reach = s_k
        elif t > 1:
            s_k = min(smax, PLAYER_DECAY * s_k + POWER_MAX * DASH_POWER_RATE)
            reach += s_k
        cx, cy = coast(st, min(t, 4))
        # upstream's "too far" test, then: no command sequence gets within 1.085 of B in t cycles
        if (sqrt_over(_sq(cx - bx, cy - by), smax, t + KICKABLE_R)[1]  # norm / smax > t + KICKABLE_R
                or norm(st[0] - bx, st[1] - by) - reach >= KICKABLE_R + 1e-9):
            t += 1
            continue
        ball_slow, ball_fast = sqrt_vs(_sq(vbx, vby), 0.6)  # the ball's move this cycle against 0.6
        d_old = norm(bx - pox, by - poy) if has_old else math.inf
        cond_old = has_old and d_old < min(1.0, best_old) and ball_fast
        if t_first < 0 or cond_old or _safer_candidate(t, t_min, t_old, d_int):
            e = _reach_error(prm, st, bx, by, t, ux, uy)
            if e < KICKABLE_R:
                if t_first < 0:
                    t_first = t
                    t_min = t
                if cond_old and e < 0.7 * KICKABLE_R:
                    t_old = t
                    d_int = e
                    best_old = d_old
                elif e < d_int and _safer_candidate(t, t_min, t_old, d_int):
                    t_min = t
                    d_int = e
                    if t_old == t_min - 1:
                        t_old = t_min
        if t_first == t and has_old:  # can a later cycle still take the old point (its first condition)?
            has_old = _old_point_ahead(bl, pox, poy, t, min(INTERCEPT_HORIZON, t_first + 20))
        if t_first >= 0 and t_old < 0 and (not has_old or ball_slow):
            break  # no old point can be taken any more, so t_first is the answer
        t += 1
    if t_old >= 0 and t_min <= t_old + 2:
        t_star = t_old
    elif t_first >= 0:
        t_star = t_first
    else:
        t_star = 100
    px, py = ball_after(bl, t_star)
    mem[me, M_POLD_X] = px
    mem[me, M_POLD_Y] = py
    mem[me, M_POLD_VALID] = 1.0
    if t_star < 3 and close[0] != CMD_NONE:
        return close
    cx, cy = coast(st, min(t_star, 4))
    if norm(cx - px, cy - py) < 0.5:
        return NO_CMD
    return move_command(prm, st, px, py, t_star, ux, uy)


@kernel
def intercept(prm, pl, bl, age, mem, me, t_now):
    """Go to the ball: close intercept, else the predicted interception point (§8.9)."""
    ux, uy = unit_vector(pl[me, 4])
    close = close_intercept(prm, pl, bl, age, me, ux, uy)
    cmd = intercept_search(prm, pl, bl, mem, me, t_now, close, ux, uy)
    if cmd[0] == CMD_NONE:
        st = state_of(pl, me)
        h = desired_heading(prm, st, is_keeper(prm, me)) * DEG
        return turn_body_to_point(st, st[0] + math.cos(h), st[1] + math.sin(h), 1)
    return cmd


# ----------------------------------------------------------------------------------------------
# get open (§8.10) and marking (§8.11)
# ----------------------------------------------------------------------------------------------
@kernel
def in_cone(ox, oy, ax, ay, bx, by, w):
    """getNrInSetInCone's test: o inside the cone from a toward b with half-slope w (§8.10). The projection's
    range is tested first: the three tests are pure, so their order does not change the answer."""
    abx, aby = bx - ax, by - ay
    l2 = abx * abx + aby * aby
    if l2 == 0.0:
        return False
    u = ((ox - ax) * abx + (oy - ay) * aby) / l2
    fx, fy = ax + u * abx, ay + u * aby
    return (0.0 <= u <= 1.0 and norm(ox - fx, oy - fy) < w * norm(fx - ax, fy - ay)
            and norm(ox - ax, oy - ay) < math.sqrt(l2))


OPEN_GRID = 5  # §8.10: the get-open grid has 5 x 5 points


@kernel
def fill_open_grid(prm, pl, grid):
    """The get-open grid of §8.10 for beliefs pl, into grid (P + 3, 25): rows P and P + 1 the x and y of
    point 5 i + j, row q the inverse distance 1 / |p_q - point| of player q (0 where the distance is 0);
    row P + 2 is get_open_point's. A loop without branches over the points, which numba vectorises; in
    `full` perception every keeper reads the same grid."""
    L = prm[LENGTH]
    W = prm[WIDTH]
    P = pl.shape[0]
    for i in range(OPEN_GRID):
        for j in range(OPEN_GRID):
            grid[P, OPEN_GRID * i + j] = -L / 2.0 + 0.15 * L + i * 0.7 * L / 4.0
            grid[P + 1, OPEN_GRID * i + j] = -W / 2.0 + 0.15 * W + j * 0.7 * W / 4.0
    for q in range(P):
        x, y = pl[q, 0], pl[q, 1]
        for g in range(OPEN_GRID * OPEN_GRID):
            d = norm(x - grid[P, g], y - grid[P + 1, g])
            grid[q, g] = 1.0 / d if d > 0.0 else 0.0


@kernel
def get_open_point(prm, pl, bl, age, me, f, memo, grid):
    """Least congested grid point open for a pass from where f will receive the ball (§8.10); grid is
    fill_open_grid of the same beliefs.

    A point's congestion is the sum of 1 / d over the usable players but me, added in player order, so
    each point's sum is the same whether the points are summed one after another or, as here, side by
    side in row P + 2 (vectorised; a zero term, d = 0, adds nothing)."""
    c = cycles_to_object(prm, pl, bl, age, me, f, memo)
    fx, fy = ball_after(bl, c)
    P = pl.shape[0]
    G = OPEN_GRID * OPEN_GRID
    for g in range(G):
        grid[P + 2, g] = 0.0
    for q in range(P):
        if q != me and usable(age, q):
            for g in range(G):
                grid[P + 2, g] += grid[q, g]
    of, oc = team_range(prm, not is_keeper(prm, me))
    best_x, best_y = 0.0, 0.0
    found = False
    best_cong = 1000.0
    for g in range(G):  # point 5 i + j: i outer, j inner, as upstream
        gx, gy = grid[P, g], grid[P + 1, g]
        cong = grid[P + 2, g]
        if cong < best_cong:
            blocked = False
            for q in range(of, of + oc):
                if usable(age, q) and in_cone(pl[q, 0], pl[q, 1], fx, fy, gx, gy, 0.3):
                    blocked = True
                    break
            if not blocked:
                best_x, best_y = gx, gy
                best_cong = cong
                found = True
    if not found:
        return 0.0, 0.0
    return best_x, best_y


@kernel
def get_open(prm, pl, bl, age, me, f, memo, grid):
    st = state_of(pl, me)
    gx, gy = get_open_point(prm, pl, bl, age, me, f, memo, grid)
    if norm(st[0] - gx, st[1] - gy) < 1.5:
        return turn_body_to_point(st, bl[0], bl[1], 1)  # stand still, face the ball
    return move_to_pos(prm, st, gx, gy, WHEN_TO_TURN_ANGLE, 0.0)


@kernel
def mark_most_open(prm, pl, bl, age, me, w):
    """Block the pass to the most open keeper other than w (§8.11, Q5 fixed)."""
    st = state_of(pl, me)
    n = int(prm[N_KEEPERS])
    m = int(prm[N_TAKERS])
    best = w
    best_n = 11
    for k in range(n - 1, -1, -1):
        if k == w or not usable(age, k):
            continue
        nk = 0
        for q in range(n, n + m):
            if usable(age, q) and in_cone(pl[q, 0], pl[q, 1], pl[w, 0], pl[w, 1], pl[k, 0], pl[k, 1], 0.3):
                nk += 1
        if nk < best_n:
            best = k
            best_n = nk
    px, py = pl[best, 0], pl[best, 1]
    if prm[SOCCER_ARTIFACTS] > 0.5 and px < 48.5:
        px += 1.0
    a = direction(bl[0] - px, bl[1] - py) * DEG
    mx = clip(px + 4.0 * math.cos(a), -50.5, 50.5)
    my = py + 4.0 * math.sin(a)
    if norm(st[0] - mx, st[1] - my) < 2.0:
        a2 = direction(pl[best, 0] - st[0], pl[best, 1] - st[1])
        if normalize(direction(bl[0] - st[0], bl[1] - st[1]) - a2) >= 0.0:
            a2 += 80.0
        else:
            a2 -= 80.0
        return turn_body_to_point(st, st[0] + math.cos(a2 * DEG), st[1] + math.sin(a2 * DEG), 1)
    return move_to_pos(prm, st, mx, my, 25.0, 3.0)
