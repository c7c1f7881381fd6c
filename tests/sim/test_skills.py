"""The skills' travel bound and the simulations it cuts short (issue 18): the bound holds for any turns and
dashes, is exact for straight dashes from rest, and the cut-short reach error and cycles-to-point give the
results of the full simulations."""

import math

import numpy as np
import pytest

from keepaway_bench.sim import params, physics, skills
from keepaway_bench.sim.geom import unit_vector
from keepaway_bench.task import TaskSpec


def prm(profile="modern"):
    return params.build(TaskSpec(profile=profile), noise=False)


@pytest.mark.parametrize("profile", ["modern", "classic"])
def test_travel_bound_is_the_distance_of_straight_full_dashes_from_rest(profile):
    p = prm(profile)
    st = (0.0, 0.0, 0.0, 0.0, 0.0)
    for r in range(1, 31):
        st = skills.predict(p, st, (physics.CMD_DASH, 100.0, 0.0))
        assert skills.travel_bound(0.0, r, p[params.PLAYER_SPEED_MAX]) == pytest.approx(st[0], abs=1e-12)


def random_state(rng, smax):
    v = rng.uniform(0.0, params.PLAYER_DECAY * smax)
    a = rng.uniform(-math.pi, math.pi)
    return (rng.uniform(-10, 10), rng.uniform(-10, 10), v * math.cos(a), v * math.sin(a), rng.uniform(-180, 180))


@pytest.mark.parametrize("profile", ["modern", "classic"])
def test_travel_bound_holds_for_any_turns_and_dashes_and_for_the_cycles_left(profile):
    """For random commands from random states: the distance covered from cycle i to cycle r is at most
    travel_bound(v, r) minus m_1 + ... + m_i, the running bound the simulations keep."""
    p = prm(profile)
    smax = p[params.PLAYER_SPEED_MAX]
    rng = np.random.default_rng(1)
    for _ in range(500):
        st = random_state(rng, smax)
        r = int(rng.integers(1, 31))
        path = [st]
        for _ in range(r):
            if rng.random() < 0.3:
                cmd = (physics.CMD_TURN, rng.uniform(-180, 180), 0.0)
            else:
                cmd = (physics.CMD_DASH, rng.uniform(-100, 100), 0.0)
            path.append(skills.predict(p, path[-1], cmd))
        v = math.hypot(st[2], st[3])
        rest, m = skills.travel_bound(v, r, smax), skills.first_travel_bound(v, smax)
        for i in range(r):
            assert math.hypot(path[r][0] - path[i][0], path[r][1] - path[i][1]) <= rest + 1e-9
            rest -= m
            m = skills.next_travel_bound(m)


def full_reach_error(p, st, bx, by, t):
    """The reach error simulated to its end (spec §8.9), without the travel bound."""
    s = st
    for i in range(t):
        s = skills.move_step(p, s, bx, by, t - i, math.cos(s[4] * skills.DEG), math.sin(s[4] * skills.DEG))
    return math.hypot(s[0] - bx, s[1] - by)


def test_the_cut_short_reach_error_is_exact_below_kickable_and_cut_only_above_it():
    p = prm()
    rng = np.random.default_rng(2)
    cut = 0
    for _ in range(3000):
        st = random_state(rng, p[params.PLAYER_SPEED_MAX])
        t = int(rng.integers(1, 31))
        bx, by = st[0] + rng.uniform(-t - 2, t + 2), st[1] + rng.uniform(-t - 2, t + 2)
        e = skills._reach_error(p, st, bx, by, t, *unit_vector(st[4]))
        full = full_reach_error(p, st, bx, by, t)
        if e == math.inf:
            cut += 1
            assert full >= params.KICKABLE_R
        else:
            assert e == pytest.approx(full, abs=1e-12)
    assert cut > 300  # the cut is exercised


def full_cycles_to_point(p, st, px, py, cap):
    """A player's own cycles to (px, py) (spec §8.7): the turns first, then the steps simulated up to the
    cap, without the travel bound."""
    def dist(s):
        return math.sqrt((px - s[0]) ** 2 + (py - s[1]) ** 2)
    if dist(st) < params.KICKABLE_R:
        return 0
    a_p = skills.direction(px - st[0], py - st[1])
    c = 0
    cmd = skills.move_command(p, st, px, py, 1, *unit_vector(st[4]))
    while c < 100 and (cmd[0] == physics.CMD_TURN or (cmd[0] == physics.CMD_DASH and cmd[1] < 0.0
                                                       and abs(skills.normalize(st[4] - a_p)) > 20.0)):
        c += 1
        st = skills.predict(p, st, cmd)
        if dist(st) < params.KICKABLE_R:
            return c
        cmd = skills.move_command(p, st, px, py, 1, *unit_vector(st[4]))
    while dist(st) > params.KICKABLE_R and c < cap:
        st = skills.move_step(p, st, px, py, 1, math.cos(st[4] * skills.DEG), math.sin(st[4] * skills.DEG))
        c += 1
    return c


def test_own_cycles_to_point_cut_short_give_the_full_simulations_count():
    p = prm()
    rng = np.random.default_rng(3)
    age = np.zeros((6, 2), dtype=np.int64)
    capped = 0
    for _ in range(3000):
        st = random_state(rng, p[params.PLAYER_SPEED_MAX])
        pl = np.zeros((5, 6))
        pl[0, :5] = st
        px, py = st[0] + rng.uniform(-15, 15), st[1] + rng.uniform(-15, 15)
        if rng.random() < 0.3:  # at rest, facing the point: the bound is exact, so the cut is at its edge
            st = (st[0], st[1], 0.0, 0.0, skills.direction(px - st[0], py - st[1]))
            pl[0, :5] = st
        cap = max(1, full_cycles_to_point(p, st, px, py, 100) + int(rng.integers(-1, 2)))  # where the cut decides
        got = skills.cycles_to_point(p, pl, age, 0, 0, px, py, cap)
        assert got == full_cycles_to_point(p, st, px, py, cap)
        capped += got == cap
    assert capped > 300  # the cut at the cap is exercised
