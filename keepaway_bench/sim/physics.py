"""One server step of one field: commands -> accelerations, noise, integration, collisions (spec §5).

Commands are rows ``cmds[p] = (type, a, b[, neck])``: CMD_KICK (power, direction relative to the body),
CMD_DASH (power, unused), CMD_TURN (moment, unused), CMD_NONE; an optional fourth column is the
player's turn_neck moment of the same cycle (0 = none).
"""

import math

from .geom import DEG, clip, direction, norm, normalize
from .kernel import kernel
from .params import (
    BALL_ACCEL_MAX,
    BALL_DECAY,
    BALL_RAND,
    BALL_SPEED_MAX,
    COLLISION_BALL,
    COLLISION_PLAYER,
    COLLISION_VEL_FACTOR,
    DASH_POWER_MIN,
    DASH_POWER_RATE,
    EFFORT,
    INERTIA_MOMENT,
    KICK_POWER_RATE,
    KICK_RAND,
    KICKABLE_R,
    MODERN,
    NOISE,
    MOMENT_MAX,
    NECK_MAX,
    PLAYER_ACCEL_MAX,
    PLAYER_DECAY,
    PLAYER_RAND,
    PLAYER_SIZE,
    BALL_SIZE,
    PLAYER_SPEED_MAX,
    POWER_MAX,
)
from .world import BVX, BVY, BX, BY, PBODY, PNECK, PVX, PVY, PX, PY, RNG_PHYSICS, uniform

CMD_NONE, CMD_KICK, CMD_DASH, CMD_TURN = 0, 1, 2, 3


@kernel
def kick_accel(px, py, body, bx, by, power, kdir):
    """Noise-free kick acceleration (§5.3); (0, 0, False) if the ball is not kickable."""
    power = clip(power, -POWER_MAX, POWER_MAX)
    kdir = clip(kdir, -180.0, 180.0)
    rx, ry = bx - px, by - py
    d = norm(rx, ry)
    if d > KICKABLE_R:
        return 0.0, 0.0, False
    dir_diff = abs(normalize(direction(rx, ry) - body))
    dist_ball = d - PLAYER_SIZE - BALL_SIZE
    eff = power * KICK_POWER_RATE * (1.0 - 0.25 * dir_diff / 180.0 - 0.25 * dist_ball / 0.7)
    a = (body + kdir) * DEG
    return eff * math.cos(a), eff * math.sin(a), True


@kernel
def kick_noise(rng, b, prm, px, py, body, bx, by, bvx, bvy, power):
    """Kick noise added to the acceleration (§5.3): polar in `modern`, square in `classic`."""
    power = abs(clip(power, -POWER_MAX, POWER_MAX))
    if prm[MODERN] > 0.5:
        rx, ry = bx - px, by - py
        d = norm(rx, ry)
        dir_diff = abs(normalize(direction(rx, ry) - body))
        dist_ball = d - PLAYER_SIZE - BALL_SIZE
        pos_rate = 0.5 + 0.25 * (dir_diff / 180.0 + dist_ball / 0.7)
        speed_rate = 0.5 + 0.5 * norm(bvx, bvy) / (prm[BALL_SPEED_MAX] * BALL_DECAY)
        max_rand = prm[NOISE] * prm[KICK_RAND] * (power / 100.0) * (pos_rate + speed_rate)
        r = uniform(rng, b, RNG_PHYSICS, 0.0, max_rand)
        a = uniform(rng, b, RNG_PHYSICS, -180.0, 180.0) * DEG
        return r * math.cos(a), r * math.sin(a)
    r = prm[NOISE] * prm[KICK_RAND] * power / 100.0
    if r == 0.0:  # classic: kick_rand = 0, the square noise is exactly zero
        return 0.0, 0.0
    return uniform(rng, b, RNG_PHYSICS, -r, r), uniform(rng, b, RNG_PHYSICS, -r, r)


@kernel
def clip_dash_power(prm, power):
    """Dash power range per profile (§4.1): [-100, 100] classic, [0, 100] modern."""
    return clip(power, prm[DASH_POWER_MIN], POWER_MAX)


@kernel
def turn_result(rng, b, prm, body, speed, moment):
    """New body angle after a turn with noise (§5.5)."""
    m = clip(moment, -MOMENT_MAX, MOMENT_MAX)
    f = 1.0 + prm[NOISE] * uniform(rng, b, RNG_PHYSICS, -PLAYER_RAND, PLAYER_RAND)
    return normalize(body + f * m / (1.0 + INERTIA_MOMENT * speed))


@kernel
def accelerate_object(rng, b, prm, state, ax, ay, accel_max, speed_max, rand):
    """The first half of MOVE (§5.6) on state = [x, y, vx, vy, ...] in place: the acceleration (given
    separately, clipped to accel_max), the speed cap and the velocity noise. The velocity left is the one
    the object moves with this cycle."""
    if ax != 0.0 or ay != 0.0:
        a = norm(ax, ay)
        if a > accel_max:
            ax *= accel_max / a
            ay *= accel_max / a
        state[2] += ax
        state[3] += ay
        v = norm(state[2], state[3])
        if v > speed_max:
            state[2] *= speed_max / v
            state[3] *= speed_max / v
    r = prm[NOISE] * rand * norm(state[2], state[3])
    if prm[MODERN] > 0.5:
        nr = uniform(rng, b, RNG_PHYSICS, 0.0, r)
        na = uniform(rng, b, RNG_PHYSICS, -180.0, 180.0) * DEG
        state[2] += nr * math.cos(na)
        state[3] += nr * math.sin(na)
    else:
        state[2] += uniform(rng, b, RNG_PHYSICS, -r, r)
        state[3] += uniform(rng, b, RNG_PHYSICS, -r, r)


@kernel
def decay_velocities(players, ball):
    """The decay that ends MOVE (§5.6): every velocity times its decay, once per cycle."""
    ball[BVX] *= BALL_DECAY
    ball[BVY] *= BALL_DECAY
    for p in range(players.shape[0]):
        players[p, PVX] *= PLAYER_DECAY
        players[p, PVY] *= PLAYER_DECAY


@kernel
def accelerate(rng, b, prm, players, ball, cmds, scratch):
    """The commands of one cycle (§5.2, kicks -> turns -> dashes): the accelerations, turns and neck
    moments, and with them, speed caps and noise, each object's velocity of this cycle (accelerate_object).
    The objects have not moved yet: move_and_collide (or another physics backend) moves them.

    players: (P, 6) of field b; ball: (4,); cmds: (P, 3) or (P, 4); scratch: (P + 1, 5) work space.
    """
    P = players.shape[0]
    bax = 0.0
    bay = 0.0
    for p in range(P):
        if cmds[p, 0] == CMD_KICK:
            ax, ay, ok = kick_accel(players[p, PX], players[p, PY], players[p, PBODY], ball[BX], ball[BY],
                                    cmds[p, 1], cmds[p, 2])
            if ok:
                nx, ny = kick_noise(rng, b, prm, players[p, PX], players[p, PY], players[p, PBODY],
                                    ball[BX], ball[BY], ball[BVX], ball[BVY], cmds[p, 1])
                bax += ax + nx
                bay += ay + ny
    # pending bodies (scratch[:, 0] flag, scratch[:, 1] angle), dash accelerations (scratch[:, 2:4])
    for p in range(P):
        scratch[p, 0] = 0.0
        scratch[p, 2] = 0.0
        scratch[p, 3] = 0.0
        if cmds[p, 0] == CMD_TURN:
            scratch[p, 0] = 1.0
            scratch[p, 1] = turn_result(rng, b, prm, players[p, PBODY],
                                        norm(players[p, PVX], players[p, PVY]), cmds[p, 1])
    for p in range(P):
        if cmds[p, 0] == CMD_DASH:
            power = clip_dash_power(prm, cmds[p, 1])
            a = players[p, PBODY] * DEG
            scratch[p, 2] = EFFORT * power * DASH_POWER_RATE * math.cos(a)
            scratch[p, 3] = EFFORT * power * DASH_POWER_RATE * math.sin(a)
    if cmds.shape[1] > 3:  # turn_neck moments in column 3 (§5.5): no noise, neck within [-90, 90]
        for p in range(P):
            players[p, PNECK] = clip(players[p, PNECK] + clip(cmds[p, 3], -MOMENT_MAX, MOMENT_MAX),
                                     -NECK_MAX, NECK_MAX)
    accelerate_object(rng, b, prm, ball, bax, bay, BALL_ACCEL_MAX, prm[BALL_SPEED_MAX], BALL_RAND)
    for p in range(P):
        if scratch[p, 0] > 0.5:  # the turn is committed during the step (§5.6)
            players[p, PBODY] = scratch[p, 1]
        accelerate_object(rng, b, prm, players[p], scratch[p, 2], scratch[p, 3], PLAYER_ACCEL_MAX,
                          prm[PLAYER_SPEED_MAX], PLAYER_RAND)


@kernel
def move_and_collide(rng, b, players, ball, scratch):
    """The second half of the server's step (§5.6, §5.7): every object moves by its velocity, the
    velocities decay, then overlapping objects are pushed apart."""
    ball[BX] += ball[BVX]
    ball[BY] += ball[BVY]
    for p in range(players.shape[0]):
        players[p, PX] += players[p, PVX]
        players[p, PY] += players[p, PVY]
    decay_velocities(players, ball)
    resolve_collisions(rng, b, players, ball, scratch)


@kernel
def step(rng, b, prm, players, ball, cmds, scratch):
    """Apply one cycle of commands and move everything (§5.2, kicks -> turns -> dashes -> move).

    players: (P, 6) of field b; ball: (4,); cmds: (P, 3); scratch: (P + 1, 5) work space.
    """
    accelerate(rng, b, prm, players, ball, cmds, scratch)
    move_and_collide(rng, b, players, ball, scratch)


@kernel
def _push_apart(rng, b, ax, ay, bx, by, s):
    """Target positions of two overlapping objects with radius sum s (§5.7)."""
    mx = 0.5 * (ax + bx)
    my = 0.5 * (ay + by)
    ux, uy = ax - mx, ay - my
    d = norm(ux, uy)
    if d == 0.0:
        t = uniform(rng, b, RNG_PHYSICS, -180.0, 180.0) * DEG
        ux, uy = math.cos(t), math.sin(t)
    else:
        ux /= d
        uy /= d
    h = s / 2.0 + 1e-10
    pax, pay = mx + ux * h, my + uy * h
    pbx, pby = mx - ux * h, my - uy * h
    k = 0
    while k < 10 and norm(pax - pbx, pay - pby) < s:
        pax = mx + (pax - mx) * 1.0001
        pay = my + (pay - my) * 1.0001
        pbx = mx + (pbx - mx) * 1.0001
        pby = my + (pby - my) * 1.0001
        k += 1
    return pax, pay, pbx, pby


@kernel
def resolve_collisions(rng, b, players, ball, scratch):
    """Collisions after all objects moved (§5.7). Object 0 is the ball, 1..P the players.

    scratch[:, 0:2] target sums, scratch[:, 2] target count, scratch[:, 4] collided flag.
    """
    P = players.shape[0]
    for o in range(P + 1):
        scratch[o, 4] = 0.0
    for _ in range(10):
        for o in range(P + 1):
            scratch[o, 0] = 0.0
            scratch[o, 1] = 0.0
            scratch[o, 2] = 0.0
        overlap = False
        for p in range(P):  # ball pairs first
            if norm(ball[BX] - players[p, PX], ball[BY] - players[p, PY]) < COLLISION_BALL:
                overlap = True
                pax, pay, pbx, pby = _push_apart(rng, b, ball[BX], ball[BY], players[p, PX], players[p, PY],
                                                 COLLISION_BALL)
                scratch[0, 0] += pax
                scratch[0, 1] += pay
                scratch[0, 2] += 1.0
                scratch[p + 1, 0] += pbx
                scratch[p + 1, 1] += pby
                scratch[p + 1, 2] += 1.0
        for i in range(P):
            for j in range(i + 1, P):
                if norm(players[i, PX] - players[j, PX], players[i, PY] - players[j, PY]) < COLLISION_PLAYER:
                    overlap = True
                    pax, pay, pbx, pby = _push_apart(rng, b, players[i, PX], players[i, PY], players[j, PX],
                                                     players[j, PY], COLLISION_PLAYER)
                    scratch[i + 1, 0] += pax
                    scratch[i + 1, 1] += pay
                    scratch[i + 1, 2] += 1.0
                    scratch[j + 1, 0] += pbx
                    scratch[j + 1, 1] += pby
                    scratch[j + 1, 2] += 1.0
        if not overlap:
            break
        if scratch[0, 2] > 0:
            ball[BX] = scratch[0, 0] / scratch[0, 2]
            ball[BY] = scratch[0, 1] / scratch[0, 2]
            scratch[0, 4] = 1.0
        for p in range(P):
            c = scratch[p + 1, 2]
            if c > 0:
                players[p, PX] = scratch[p + 1, 0] / c
                players[p, PY] = scratch[p + 1, 1] / c
                scratch[p + 1, 4] = 1.0
    if scratch[0, 4] > 0:
        ball[BVX] *= COLLISION_VEL_FACTOR
        ball[BVY] *= COLLISION_VEL_FACTOR
    for p in range(P):
        if scratch[p + 1, 4] > 0:
            players[p, PVX] *= COLLISION_VEL_FACTOR
            players[p, PVY] *= COLLISION_VEL_FACTOR

