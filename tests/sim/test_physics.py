"""Physics of one server step (spec §4.1, §5, §5.8, §8.5; checklist §18 items 1-5, 10, 11).

Every expected value is computed here from the spec's formulas, never from package helpers.
Objects that must not interact are placed tens of metres apart.
"""

import math

import numpy as np
import pytest

from keepaway_bench.sim import params, physics, skills
from keepaway_bench.sim.world import (
    BVX,
    BVY,
    BX,
    BY,
    PBODY,
    PVX,
    PVY,
    PX,
    PY,
    field_seeds,
    stream_states,
)
from keepaway_bench.task import TaskSpec

CMD_NONE, CMD_KICK, CMD_DASH, CMD_TURN = physics.CMD_NONE, physics.CMD_KICK, physics.CMD_DASH, physics.CMD_TURN
PROFILES = ("classic", "modern")


# ------------------------------------------------------------------------------------------------
# helpers
# ------------------------------------------------------------------------------------------------
class Field:
    """One field of a 3v2 task, players parked 40 m apart, the ball parked away from all of them."""

    def __init__(self, profile="classic", noise=False, seed=7):
        self.task = TaskSpec(profile=profile)
        self.prm = params.build(self.task, noise=noise)
        self.P = self.task.n_players
        self.rng = stream_states(field_seeds(seed, 1))
        self.players = np.zeros((self.P, 6))
        for p in range(self.P):
            self.players[p, PX] = -80.0 + 40.0 * p
            self.players[p, PY] = 60.0
        self.ball = np.array([0.0, -60.0, 0.0, 0.0])
        self.cmds = np.zeros((self.P, 3))
        self.scratch = np.zeros((self.P + 1, 5))

    def place(self, p, x, y, vx=0.0, vy=0.0, body=0.0):
        self.players[p, :5] = (x, y, vx, vy, body)

    def place_ball(self, x, y, vx=0.0, vy=0.0):
        self.ball[:] = (x, y, vx, vy)

    def step(self, cmds=None):
        """One cycle; cmds maps player index -> (type, a, b); everybody else sends nothing."""
        self.cmds[:] = 0.0
        for p, c in (cmds or {}).items():
            self.cmds[p] = c
        physics.step(self.rng, 0, self.prm, self.players, self.ball, self.cmds, self.scratch)


def polar(r, deg):
    return r * math.cos(math.radians(deg)), r * math.sin(math.radians(deg))


def spec_kick_eff(power, dir_diff, d):
    """§5.3: effective kick acceleration magnitude (signed by power)."""
    power = min(100.0, max(-100.0, power))
    return power * 0.027 * (1.0 - 0.25 * dir_diff / 180.0 - 0.25 * (d - 0.385) / 0.7)


# ------------------------------------------------------------------------------------------------
# dash (§5.4, §5.8, §18.1)
# ------------------------------------------------------------------------------------------------
DASH_TABLE = [0.6, 1.44, 2.376, 3.350, 4.340, 5.336, 6.334, 7.334]


@pytest.mark.parametrize("profile", PROFILES)
@pytest.mark.parametrize("body", [0.0, 135.0, -60.0])
def test_dash_distances_from_rest(profile, body):
    f = Field(profile)
    f.place(0, 1.0, 2.0, body=body)
    # independent noise-free recursion of §5.4/§5.6: v += 0.6; x += v; v *= 0.4
    v = 0.0
    x = 0.0
    for k in range(8):
        f.step({0: (CMD_DASH, 100.0, 0.0)})
        v += 100 * 0.006
        x += v
        v *= 0.4
        dx, dy = f.players[0, PX] - 1.0, f.players[0, PY] - 2.0
        dist = math.hypot(dx, dy)
        assert dist == pytest.approx(DASH_TABLE[k], abs=1e-3)
        assert dist == pytest.approx(x, abs=1e-9)
        # the displacement is along the body direction
        ex, ey = polar(1.0, body)
        assert dx * ey - dy * ex == pytest.approx(0.0, abs=1e-9)
        assert dx * ex + dy * ey > 0
        assert f.players[0, PBODY] == pytest.approx(body, abs=1e-12)


@pytest.mark.parametrize("profile", PROFILES)
def test_dash_steady_speed(profile):
    f = Field(profile)
    f.place(0, 0.0, 0.0, body=0.0)
    for _ in range(40):
        x_before = f.players[0, PX]
        f.step({0: (CMD_DASH, 100.0, 0.0)})
    # speed before decay = displacement of the last cycle = 1.0; after decay 0.4
    assert f.players[0, PX] - x_before == pytest.approx(1.0, abs=1e-9)
    assert f.players[0, PVX] == pytest.approx(0.4, abs=1e-9)
    assert f.players[0, PVY] == pytest.approx(0.0, abs=1e-12)
    # after 8 cycles "about 1 m per cycle": 9 dashes -> 7.334 + ~1.0
    g = Field(profile)
    g.place(0, 0.0, 0.0)
    for _ in range(9):
        g.step({0: (CMD_DASH, 100.0, 0.0)})
    assert g.players[0, PX] - 7.33377 == pytest.approx(1.0, abs=1e-3)


@pytest.mark.parametrize("profile,vmax", [("classic", 1.2), ("modern", 1.05)])
def test_player_speed_cap(profile, vmax):
    f = Field(profile)
    f.place(0, 0.0, 0.0, vx=1.0, vy=0.0, body=0.0)  # already fast: 1.0 + 0.6 = 1.6 > cap
    f.step({0: (CMD_DASH, 100.0, 0.0)})
    assert f.players[0, PX] == pytest.approx(vmax, abs=1e-12)
    assert f.players[0, PVX] == pytest.approx(vmax * 0.4, abs=1e-12)

    # diagonal: the cap scales the whole vector and keeps its direction
    f.place(1, 10.0, 10.0, vx=0.8, vy=0.8, body=0.0)
    f.step({1: (CMD_DASH, 100.0, 0.0)})
    vx, vy = 0.8 + 0.6, 0.8
    s = math.hypot(vx, vy)
    assert s > vmax
    assert f.players[1, PX] - 10.0 == pytest.approx(vx * vmax / s, abs=1e-12)
    assert f.players[1, PY] - 10.0 == pytest.approx(vy * vmax / s, abs=1e-12)
    assert math.hypot(f.players[1, PVX], f.players[1, PVY]) == pytest.approx(0.4 * vmax, abs=1e-12)


@pytest.mark.parametrize("profile,vmax", [("classic", 1.2), ("modern", 1.05)])
def test_noise_is_added_after_the_speed_cap(profile, vmax):
    f = Field(profile, noise=True, seed=29)
    r = 0.1 * vmax
    speeds = []
    for _ in range(3000):
        f.place(0, 0.0, 0.0, vx=1.0, body=0.0)
        f.step({0: (CMD_DASH, 100.0, 0.0)})
        speeds.append(math.hypot(f.players[0, PX], f.players[0, PY]))
    speeds = np.array(speeds)
    lim = r * (math.sqrt(2) if profile == "classic" else 1.0)
    assert speeds.max() <= vmax + lim + 1e-9
    assert speeds.max() > vmax + 0.9 * r  # |v| may exceed the cap
    assert speeds.min() < vmax - 0.9 * r


@pytest.mark.parametrize("profile", PROFILES)
def test_player_speed_cap_only_with_acceleration(profile):
    f = Field(profile)
    f.place(0, 0.0, 0.0, vx=1.5, vy=0.0)  # faster than both caps, but no command
    f.step()
    assert f.players[0, PX] == pytest.approx(1.5, abs=1e-12)
    assert f.players[0, PVX] == pytest.approx(0.6, abs=1e-12)


def test_negative_dash_classic_pushes_backward():
    f = Field("classic")
    f.place(0, 0.0, 0.0, body=30.0)
    f.step({0: (CMD_DASH, -100.0, 0.0)})
    ex, ey = polar(-0.6, 30.0)
    assert f.players[0, PX] == pytest.approx(ex, abs=1e-12)
    assert f.players[0, PY] == pytest.approx(ey, abs=1e-12)
    assert f.players[0, PVX] == pytest.approx(0.4 * ex, abs=1e-12)
    # braking: a backward dash on a moving player reduces its speed
    f.place(1, 0.0, 10.0, vx=0.4, body=0.0)
    f.step({1: (CMD_DASH, -50.0, 0.0)})
    assert f.players[1, PX] == pytest.approx(0.4 - 0.3, abs=1e-12)
    assert f.players[1, PVX] == pytest.approx(0.4 * 0.1, abs=1e-12)


def test_negative_dash_modern_does_nothing():
    f = Field("modern")
    f.place(0, 0.0, 0.0, body=30.0)
    f.step({0: (CMD_DASH, -100.0, 0.0)})
    assert f.players[0, PX] == 0.0 and f.players[0, PY] == 0.0
    assert f.players[0, PVX] == 0.0 and f.players[0, PVY] == 0.0
    # no braking either: the velocity only decays
    f.place(1, 0.0, 10.0, vx=0.4, body=0.0)
    f.step({1: (CMD_DASH, -100.0, 0.0)})
    assert f.players[1, PX] == pytest.approx(0.4, abs=1e-12)
    assert f.players[1, PVX] == pytest.approx(0.16, abs=1e-12)


@pytest.mark.parametrize("profile", PROFILES)
def test_dash_power_clipped_to_100(profile):
    f = Field(profile)
    f.place(0, 0.0, 0.0, body=0.0)
    f.step({0: (CMD_DASH, 250.0, 0.0)})
    assert f.players[0, PX] == pytest.approx(0.6, abs=1e-12)
    if profile == "classic":
        f.place(1, 0.0, 10.0, body=0.0)
        f.step({1: (CMD_DASH, -250.0, 0.0)})
        assert f.players[1, PX] == pytest.approx(-0.6, abs=1e-12)


@pytest.mark.parametrize("profile", PROFILES)
def test_effort_stays_one_over_long_dashing(profile):
    """§4.2 / §18.11 behaviourally: full-power dashing keeps the 1.0 m/cycle steady speed for 10^5 cycles."""
    f = Field(profile)
    f.place(0, 0.0, 0.0, body=0.0)
    cmd = {0: (CMD_DASH, 100.0, 0.0)}
    f.cmds[:] = 0.0
    f.cmds[0] = cmd[0]
    step, rng, prm, pl, bl, cmds, scr = physics.step, f.rng, f.prm, f.players, f.ball, f.cmds, f.scratch
    for k in range(100_000):
        step(rng, 0, prm, pl, bl, cmds, scr)
        if k >= 20 and k % 10_000 == 0:
            assert pl[0, PVX] == pytest.approx(0.4, abs=1e-12)
    x = f.players[0, PX]
    f.step(cmd)
    assert f.players[0, PX] - x == pytest.approx(1.0, abs=1e-7)
    assert f.players[0, PVX] == pytest.approx(0.4, abs=1e-12)


# ------------------------------------------------------------------------------------------------
# turn (§5.5, §18.2)
# ------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("profile", PROFILES)
@pytest.mark.parametrize("vel", [(0.4, 0.0), (0.0, -0.4), (-0.24, 0.32)])
def test_turn_180_at_speed_04_gives_60(profile, vel):
    f = Field(profile)
    f.place(0, 0.0, 0.0, vx=vel[0], vy=vel[1], body=10.0)
    f.step({0: (CMD_TURN, 180.0, 0.0)})
    assert f.players[0, PBODY] == pytest.approx(70.0, abs=1e-9)
    # the turn does not change the motion: the player coasts
    assert f.players[0, PX] == pytest.approx(vel[0], abs=1e-12)
    assert f.players[0, PY] == pytest.approx(vel[1], abs=1e-12)


@pytest.mark.parametrize(
    "body,speed,moment,expected",
    [
        (0.0, 0.0, 90.0, 90.0),
        (0.0, 0.0, 300.0, 180.0),  # moment clipped to 180
        (0.0, 0.0, -300.0, 180.0),  # clipped to -180 -> normalised to 180
        (170.0, 0.0, 20.0, -170.0),  # normalised to (-180, 180]
        (-170.0, 0.0, -20.0, 170.0),
        (0.0, 1.0, 180.0, 30.0),  # 180 / (1 + 5)
        (45.0, 0.2, -100.0, -5.0),  # 45 - 100 / 2
    ],
)
def test_turn_result_noise_free(body, speed, moment, expected):
    prm = params.build(TaskSpec(), noise=False)
    rng = stream_states(field_seeds(1, 1))
    got = physics.turn_result(rng, 0, prm, body, speed, moment)
    assert got == pytest.approx(expected, abs=1e-9)
    assert -180.0 < got <= 180.0


@pytest.mark.parametrize("profile", PROFILES)
def test_turn_noise_factor_uniform_on_09_11(profile):
    prm = params.build(TaskSpec(profile=profile), noise=True)
    rng = stream_states(field_seeds(3, 1))
    N = 20_000
    fac = np.array([physics.turn_result(rng, 0, prm, 0.0, 0.0, 100.0) / 100.0 for _ in range(N)])
    assert fac.min() >= 0.9 - 1e-12
    assert fac.max() <= 1.1 + 1e-12
    assert fac.min() < 0.9 + 5e-4
    assert fac.max() > 1.1 - 5e-4
    assert fac.mean() == pytest.approx(1.0, abs=2e-3)
    counts, _ = np.histogram(fac, bins=10, range=(0.9, 1.1))
    assert np.all(np.abs(counts - N / 10) < 0.15 * N / 10), counts
    # with speed 0.4 the same factor multiplies 180/3 = 60
    fac2 = np.array([physics.turn_result(rng, 0, prm, 0.0, 0.4, 180.0) for _ in range(2000)]) / 60.0
    assert fac2.min() >= 0.9 - 1e-12 and fac2.max() <= 1.1 + 1e-12
    assert fac2.min() < 0.905 and fac2.max() > 1.095


def test_turn_noise_applied_in_step():
    f = Field("classic", noise=True, seed=11)
    bodies = []
    for _ in range(2000):
        f.place(0, 0.0, 0.0, vx=0.4, body=0.0)
        f.step({0: (CMD_TURN, 180.0, 0.0)})
        bodies.append(f.players[0, PBODY])
    bodies = np.array(bodies)
    assert bodies.min() >= 54.0 - 1e-9 and bodies.max() <= 66.0 + 1e-9
    assert bodies.min() < 54.5 and bodies.max() > 65.5


# ------------------------------------------------------------------------------------------------
# free ball (§2.2, §5.6, §5.8, §18.3)
# ------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("profile", PROFILES)
@pytest.mark.parametrize("v0,heading", [(2.0, 30.0), (1.2, -135.0), (2.7, 90.0)])
def test_free_ball_travel(profile, v0, heading):
    f = Field(profile)
    vx, vy = polar(v0, heading)
    f.place_ball(0.0, 0.0, vx, vy)
    for k in range(1, 61):
        f.step()
        d = math.hypot(f.ball[BX], f.ball[BY])
        assert d == pytest.approx(v0 * (1 - 0.94**k) / 0.06, abs=1e-9)
        assert math.hypot(f.ball[BVX], f.ball[BVY]) == pytest.approx(v0 * 0.94**k, abs=1e-12)
        assert math.degrees(math.atan2(f.ball[BY], f.ball[BX])) == pytest.approx(heading, abs=1e-9)


def test_free_ball_total_distance():
    f = Field("modern")
    f.place_ball(0.0, 0.0, 3.0, 0.0)
    for _ in range(700):
        f.step()
    assert f.ball[BX] == pytest.approx(50.0, abs=1e-6)  # 16.67 * 3.0
    g = Field("classic")
    g.place_ball(0.0, 0.0, 0.0, -1.5)
    for _ in range(700):
        g.step()
    assert -g.ball[BY] == pytest.approx(1.5 / 0.06, abs=1e-6)
    assert -g.ball[BY] / 1.5 == pytest.approx(16.67, abs=5e-3)


def test_ball_speed_cap_only_with_acceleration():
    f = Field("classic")
    f.place_ball(0.0, 0.0, 3.5, 0.0)  # above both caps, no kick
    f.step()
    assert f.ball[BX] == pytest.approx(3.5, abs=1e-12)
    assert f.ball[BVX] == pytest.approx(3.5 * 0.94, abs=1e-12)


# ------------------------------------------------------------------------------------------------
# kick (§5.3, §18.4)
# ------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("profile", PROFILES)
def test_kick_front_edge_gives_27(profile):
    f = Field(profile)
    f.place(0, 0.0, 0.0, body=0.0)
    f.place_ball(0.385, 0.0)
    f.step({0: (CMD_KICK, 100.0, 0.0)})
    assert f.ball[BX] == pytest.approx(0.385 + 2.7, abs=1e-12)
    assert f.ball[BY] == pytest.approx(0.0, abs=1e-12)
    assert f.ball[BVX] == pytest.approx(2.7 * 0.94, abs=1e-12)
    ax, ay, ok = physics.kick_accel(0.0, 0.0, 0.0, 0.385, 0.0, 100.0, 0.0)
    assert ok and ax == pytest.approx(2.7, abs=1e-12) and ay == pytest.approx(0.0, abs=1e-12)


@pytest.mark.parametrize("profile", PROFILES)
def test_kick_far_edge_behind_gives_135(profile):
    f = Field(profile)
    f.place(0, 0.0, 0.0, body=0.0)
    f.place_ball(-1.085, 0.0)  # distance 1.085 (kickable, <=), angle 180 to the body
    f.step({0: (CMD_KICK, 100.0, 180.0)})  # kick away from the player
    assert f.ball[BX] == pytest.approx(-1.085 - 1.35, abs=1e-9)
    assert f.ball[BVX] == pytest.approx(-1.35 * 0.94, abs=1e-9)
    ax, ay, ok = physics.kick_accel(0.0, 0.0, 0.0, -1.085, 0.0, 100.0, 0.0)
    assert ok and ax == pytest.approx(1.35, abs=1e-9) and ay == pytest.approx(0.0, abs=1e-12)


@pytest.mark.parametrize("body", [0.0, 37.0, -120.0, 175.0])
@pytest.mark.parametrize("rel_angle", [0.0, 45.0, -60.0, 90.0, 135.0, 180.0])
@pytest.mark.parametrize("d", [0.385, 0.5, 0.8, 1.0, 1.085 - 1e-10])  # 1.085 minus rounding slack
def test_kick_accel_formula(body, rel_angle, d):
    px, py = 3.0, -2.0
    bx, by = polar(d, body + rel_angle)
    bx, by = bx + px, by + py
    for power, kdir in [(100.0, 0.0), (50.0, 30.0), (-40.0, -90.0), (150.0, 170.0), (-130.0, -45.0)]:
        ax, ay, ok = physics.kick_accel(px, py, body, bx, by, power, kdir)
        eff = spec_kick_eff(power, abs(rel_angle), d)
        ex, ey = polar(eff, body + kdir)
        assert ok
        assert ax == pytest.approx(ex, abs=1e-9)
        assert ay == pytest.approx(ey, abs=1e-9)


def test_kick_direction_is_clipped_not_normalised():
    # dir 200 is clipped to 180 (§5.3: dir = clip(dir, -180, 180)), so the ball goes along body + 180
    ax, ay, ok = physics.kick_accel(0.0, 0.0, 0.0, 0.385, 0.0, 100.0, 200.0)
    assert ok
    assert ax == pytest.approx(-2.7, abs=1e-9) and ay == pytest.approx(0.0, abs=1e-9)


@pytest.mark.parametrize("profile", PROFILES)
def test_kick_out_of_reach_does_nothing(profile):
    f = Field(profile, noise=True)
    f.place(0, 0.0, 0.0, body=0.0)
    f.place_ball(1.0851, 0.0)
    f.step({0: (CMD_KICK, 100.0, 0.0)})
    assert f.ball[BX] == 1.0851 and f.ball[BY] == 0.0
    assert f.ball[BVX] == 0.0 and f.ball[BVY] == 0.0
    assert not physics.kick_accel(0.0, 0.0, 0.0, 1.0851, 0.0, 100.0, 0.0)[2]
    # at exactly 1.085 the ball is kickable (<=)
    assert physics.kick_accel(0.0, 0.0, 0.0, 1.085, 0.0, 100.0, 0.0)[2]


@pytest.mark.parametrize("profile", PROFILES)
def test_ball_accel_cap_on_sum_of_kicks(profile):
    f = Field(profile)
    f.place(0, 0.0, 0.0, body=0.0)  # ball at its front edge: 2.7
    f.place(1, 0.77, 0.0, body=0.0)  # ball behind it at 0.385: 2.7 * 0.75 = 2.025, also along +x
    f.place_ball(0.385, 0.0)
    f.step({0: (CMD_KICK, 100.0, 0.0), 1: (CMD_KICK, 100.0, 0.0)})
    assert 2.7 + 2.025 > 2.7  # the sum is capped to 2.7
    assert f.ball[BX] == pytest.approx(0.385 + 2.7, abs=1e-9)
    assert f.ball[BVX] == pytest.approx(2.7 * 0.94, abs=1e-9)


def test_kicks_add_up_and_can_cancel():
    f = Field("classic")
    f.place(0, 0.0, 0.0, body=0.0)  # front edge, kicks +x with 2.7
    f.place(1, 0.77, 0.0, body=180.0)  # front edge too (ball at angle 180 = its body), kicks -x with 2.7
    f.place_ball(0.385, 0.0)
    f.step({0: (CMD_KICK, 100.0, 0.0), 1: (CMD_KICK, 100.0, 0.0)})
    assert f.ball[BX] == pytest.approx(0.385, abs=1e-9)
    assert abs(f.ball[BVX]) < 1e-9
    # two perpendicular kicks of 1.0 each add to a vector of length sqrt(2)
    g = Field("classic")
    g.place(0, 0.0, 0.0, body=0.0)
    g.place(1, 0.77, 0.0, body=180.0)
    g.place_ball(0.385, 0.0)
    g.step({0: (CMD_KICK, 100.0 / 2.7, 90.0), 1: (CMD_KICK, 100.0 / 2.7, 90.0)})  # both toward global +y / -y
    # player 0: body 0 + 90 -> +y; player 1: body 180 + 90 -> -y: they cancel as well
    assert abs(g.ball[BVY]) < 1e-9
    h = Field("classic")
    h.place(0, 0.0, 0.0, body=0.0)
    h.place(1, 0.77, 0.0, body=180.0)
    h.place_ball(0.385, 0.0)
    h.step({0: (CMD_KICK, 100.0 / 2.7, 90.0), 1: (CMD_KICK, 100.0 / 2.7, -90.0)})  # both toward +y
    assert h.ball[BVY] == pytest.approx(2.0 * 0.94, abs=1e-9)
    assert abs(h.ball[BVX]) < 1e-9


@pytest.mark.parametrize("profile,bmax", [("classic", 2.7), ("modern", 3.0)])
def test_ball_speed_cap(profile, bmax):
    f = Field(profile)
    f.place(0, 0.0, 0.0, body=0.0)
    f.place_ball(0.385, 0.0, 2.0, 0.0)
    f.step({0: (CMD_KICK, 100.0, 0.0)})  # 2.0 + 2.7 = 4.7 -> capped
    assert f.ball[BX] == pytest.approx(0.385 + bmax, abs=1e-9)
    assert f.ball[BVX] == pytest.approx(bmax * 0.94, abs=1e-9)


def test_modern_kick_noise_uniform_magnitude():
    prm = params.build(TaskSpec(profile="modern"), noise=True)
    rng = stream_states(field_seeds(5, 1))
    body = 20.0
    px, py = 1.0, 1.0
    bx, by = polar(0.7, body + 90.0)
    bx, by = bx + px, by + py
    bvx, bvy = 1.0, 0.5
    power = 80.0
    pos_rate = 0.5 + 0.25 * (90.0 / 180.0 + (0.7 - 0.385) / 0.7)
    speed_rate = 0.5 + 0.5 * math.hypot(bvx, bvy) / (3.0 * 0.94)
    max_rand = 0.1 * (power / 100.0) * (pos_rate + speed_rate)
    N = 20_000
    s = np.array([physics.kick_noise(rng, 0, prm, px, py, body, bx, by, bvx, bvy, power) for _ in range(N)])
    mag = np.hypot(s[:, 0], s[:, 1])
    assert mag.max() <= max_rand * (1 + 1e-12)
    assert mag.max() > 0.999 * max_rand
    assert mag.mean() == pytest.approx(max_rand / 2, rel=0.02)
    counts, _ = np.histogram(mag, bins=10, range=(0.0, max_rand))
    assert np.all(np.abs(counts - N / 10) < 0.15 * N / 10), counts
    ang = np.degrees(np.arctan2(s[:, 1], s[:, 0]))
    counts, _ = np.histogram(ang, bins=8, range=(-180.0, 180.0))
    assert np.all(np.abs(counts - N / 8) < 0.15 * N / 8), counts
    # noise switch off: no kick noise
    prm0 = params.build(TaskSpec(profile="modern"), noise=False)
    assert physics.kick_noise(rng, 0, prm0, px, py, body, bx, by, bvx, bvy, power) == (0.0, 0.0)


def test_classic_kick_noise_is_zero():
    prm = params.build(TaskSpec(profile="classic"), noise=True)
    rng = stream_states(field_seeds(5, 1))
    for _ in range(100):
        nx, ny = physics.kick_noise(rng, 0, prm, 0.0, 0.0, 0.0, 0.5, 0.3, 1.0, 0.0, 100.0)
        assert nx == 0.0 and ny == 0.0


# ------------------------------------------------------------------------------------------------
# motion noise (§5.6)
# ------------------------------------------------------------------------------------------------
def _motion_noise_samples(profile, n=20_000, vel=(0.3, 0.4)):
    f = Field(profile, noise=True, seed=13)
    out = np.empty((n, 2))
    for i in range(n):
        f.place(0, 0.0, 0.0, vx=vel[0], vy=vel[1])
        f.step()
        out[i] = (f.players[0, PX] - vel[0], f.players[0, PY] - vel[1])
    return out


def test_classic_motion_noise_is_square():
    r = 0.1 * 0.5
    s = _motion_noise_samples("classic")
    assert np.abs(s[:, 0]).max() <= r * (1 + 1e-9)
    assert np.abs(s[:, 1]).max() <= r * (1 + 1e-9)
    assert np.abs(s[:, 0]).max() > 0.99 * r
    assert np.abs(s[:, 1]).max() > 0.99 * r
    mag = np.hypot(s[:, 0], s[:, 1])
    assert mag.max() > 1.3 * r  # corners of the square exceed the radius
    frac_out = np.mean(mag > r)
    assert frac_out == pytest.approx(1 - math.pi / 4, abs=0.02)
    # each axis uniform on [-r, r]
    for ax in (0, 1):
        counts, _ = np.histogram(s[:, ax], bins=10, range=(-r, r))
        assert np.all(np.abs(counts - len(s) / 10) < 0.15 * len(s) / 10), counts


def test_modern_motion_noise_is_polar():
    r = 0.1 * 0.5
    s = _motion_noise_samples("modern")
    mag = np.hypot(s[:, 0], s[:, 1])
    assert mag.max() <= r * (1 + 1e-9)
    assert mag.max() > 0.99 * r
    assert mag.mean() == pytest.approx(r / 2, rel=0.03)  # magnitude U(0, r)
    ang = np.degrees(np.arctan2(s[:, 1], s[:, 0]))
    counts, _ = np.histogram(ang, bins=8, range=(-180.0, 180.0))
    assert np.all(np.abs(counts - len(s) / 8) < 0.15 * len(s) / 8), counts


@pytest.mark.parametrize("profile", PROFILES)
def test_motion_noise_scale_uses_speed_after_acceleration(profile):
    f = Field(profile, noise=True, seed=17)
    r = 0.1 * 0.6  # dash from rest: speed 0.6 after the acceleration, before decay
    dev = []
    for _ in range(5000):
        f.place(0, 0.0, 0.0, body=0.0)
        f.step({0: (CMD_DASH, 100.0, 0.0)})
        dev.append((f.players[0, PX] - 0.6, f.players[0, PY]))
    dev = np.array(dev)
    lim = r * (math.sqrt(2) if profile == "classic" else 1.0)
    mag = np.hypot(dev[:, 0], dev[:, 1])
    assert mag.max() <= lim * (1 + 1e-9)
    assert mag.max() > 0.98 * r
    if profile == "classic":
        assert np.abs(dev).max() <= r * (1 + 1e-9)
        assert np.abs(dev[:, 0]).max() > 0.98 * r


def test_ball_motion_noise_scale():
    f = Field("modern", noise=True, seed=19)
    r = 0.05 * 2.0
    mags = []
    for _ in range(5000):
        f.place_ball(0.0, 0.0, 2.0, 0.0)
        f.step()
        mags.append(math.hypot(f.ball[BX] - 2.0, f.ball[BY]))
    mags = np.array(mags)
    assert mags.max() <= r * (1 + 1e-9)
    assert mags.max() > 0.99 * r


# ------------------------------------------------------------------------------------------------
# collisions (§5.7, §18.10)
# ------------------------------------------------------------------------------------------------
def _collide(players, ball, seed=23):
    rng = stream_states(field_seeds(seed, 1))
    scratch = np.zeros((players.shape[0] + 1, 5))
    physics.resolve_collisions(rng, 0, players, ball, scratch)


def _parked(P=5):
    pl = np.zeros((P, 6))
    for p in range(P):
        pl[p, PX] = -80.0 + 40.0 * p
        pl[p, PY] = 60.0
        pl[p, PVX] = 0.05 * (p + 1)
        pl[p, PVY] = -0.03 * (p + 1)
    return pl


@pytest.mark.parametrize("heading", [0.0, 37.0, -150.0])
@pytest.mark.parametrize("gap", [0.5, 0.1, 0.59])
def test_two_players_pushed_to_06_about_midpoint(heading, gap):
    pl = _parked()
    ball = np.array([0.0, -60.0, 0.2, 0.1])
    ax, ay = 1.0, 2.0
    dx, dy = polar(gap, heading)
    pl[1, :4] = (ax, ay, 0.3, -0.2)
    pl[3, :4] = (ax + dx, ay + dy, -0.1, 0.25)
    others = pl[[0, 2, 4]].copy()
    _collide(pl, ball)
    d = math.hypot(pl[3, PX] - pl[1, PX], pl[3, PY] - pl[1, PY])
    assert d == pytest.approx(0.6, abs=1e-8)
    assert d >= 0.6
    mx, my = ax + dx / 2, ay + dy / 2
    assert (pl[1, PX] + pl[3, PX]) / 2 == pytest.approx(mx, abs=1e-12)
    assert (pl[1, PY] + pl[3, PY]) / 2 == pytest.approx(my, abs=1e-12)
    # pushed along the line joining them
    ux, uy = polar(1.0, heading)
    assert (pl[3, PX] - pl[1, PX]) * uy - (pl[3, PY] - pl[1, PY]) * ux == pytest.approx(0.0, abs=1e-9)
    assert pl[1, PVX] == pytest.approx(-0.03, abs=1e-12) and pl[1, PVY] == pytest.approx(0.02, abs=1e-12)
    assert pl[3, PVX] == pytest.approx(0.01, abs=1e-12) and pl[3, PVY] == pytest.approx(-0.025, abs=1e-12)
    # nobody else touched
    np.testing.assert_array_equal(pl[[0, 2, 4]], others)
    np.testing.assert_array_equal(ball, [0.0, -60.0, 0.2, 0.1])


@pytest.mark.parametrize("gap", [0.05, 0.2, 0.35, 0.384])
def test_ball_inside_player_pushed_to_0385(gap):
    pl = _parked()
    pl[2, :4] = (5.0, -3.0, 0.2, 0.0)
    bx, by = polar(gap, 110.0)
    ball = np.array([5.0 + bx, -3.0 + by, 1.0, -0.5])
    mx, my = 5.0 + bx / 2, -3.0 + by / 2
    _collide(pl, ball)
    d = math.hypot(ball[BX] - pl[2, PX], ball[BY] - pl[2, PY])
    assert d == pytest.approx(0.385, abs=1e-8)
    # masses are not used: both move by the same amount about the midpoint
    assert (ball[BX] + pl[2, PX]) / 2 == pytest.approx(mx, abs=1e-12)
    assert (ball[BY] + pl[2, PY]) / 2 == pytest.approx(my, abs=1e-12)
    assert ball[BVX] == pytest.approx(-0.1, abs=1e-12) and ball[BVY] == pytest.approx(0.05, abs=1e-12)
    assert pl[2, PVX] == pytest.approx(-0.02, abs=1e-12)


def test_collision_chain_mean_of_targets_and_ten_passes():
    """A player squeezed between two others: its target is the mean of both pair targets; at most 10 passes."""
    pl = _parked()
    pl[0, :4] = (0.0, 0.0, 0.2, 0.0)
    pl[1, :4] = (-0.5, 0.0, 0.1, 0.1)
    pl[2, :4] = (0.5, 0.0, -0.3, 0.0)
    ball = np.array([0.0, -60.0, 0.0, 0.0])
    _collide(pl, ball)
    # §5.7 by hand: the middle player stays at 0 (mean of +/- targets); the outer gap g follows
    # g' = (g + 0.6 + 2e-10) / 2 from g = 0.5, for 10 passes, since every pass still overlaps
    g = 0.5
    for _ in range(10):
        assert g < 0.6
        g = (g + 0.6 + 2e-10) / 2
    assert pl[0, PX] == pytest.approx(0.0, abs=1e-12)
    assert pl[1, PX] == pytest.approx(-g, abs=1e-9)
    assert pl[2, PX] == pytest.approx(g, abs=1e-9)
    assert g < 0.6  # still slightly overlapping after the 10th pass
    # velocities reversed and scaled once, not once per pass
    assert pl[0, PVX] == pytest.approx(-0.02, abs=1e-12)
    assert pl[1, PVX] == pytest.approx(-0.01, abs=1e-12) and pl[1, PVY] == pytest.approx(-0.01, abs=1e-12)
    assert pl[2, PVX] == pytest.approx(0.03, abs=1e-12)


def test_coincident_players_separated():
    pl = _parked()
    pl[0, :4] = (2.0, 2.0, 0.0, 0.0)
    pl[1, :4] = (2.0, 2.0, 0.0, 0.0)
    ball = np.array([0.0, -60.0, 0.0, 0.0])
    _collide(pl, ball)
    assert math.hypot(pl[0, PX] - pl[1, PX], pl[0, PY] - pl[1, PY]) == pytest.approx(0.6, abs=1e-8)
    assert (pl[0, PX] + pl[1, PX]) / 2 == pytest.approx(2.0, abs=1e-12)
    assert (pl[0, PY] + pl[1, PY]) / 2 == pytest.approx(2.0, abs=1e-12)


def test_no_collision_at_exact_contact_distance():
    pl = _parked()
    pl[0, :4] = (0.0, 0.0, 0.1, 0.0)
    pl[1, :4] = (0.6, 0.0, -0.1, 0.0)  # exactly 0.6: strict < means no overlap
    ball = np.array([0.0, 0.385 * 1.0000001, 0.3, 0.0])  # just outside 0.385 from player 0
    before_pl, before_b = pl.copy(), ball.copy()
    _collide(pl, ball)
    np.testing.assert_array_equal(pl, before_pl)
    np.testing.assert_array_equal(ball, before_b)


def test_collision_in_step_after_move():
    g = Field("classic")
    g.place(0, 0.0, 0.0, vx=0.3, vy=0.0)
    g.place(1, 1.0, 0.0, vx=-0.3, vy=0.0)
    g.step()
    # moved to 0.3 and 0.7 (0.4 apart), pushed to 0.2 and 0.8; velocities 0.3*0.4 = 0.12 then x -0.1
    assert g.players[0, PX] == pytest.approx(0.2, abs=1e-8)
    assert g.players[1, PX] == pytest.approx(0.8, abs=1e-8)
    assert g.players[0, PVX] == pytest.approx(-0.012, abs=1e-12)
    assert g.players[1, PVX] == pytest.approx(0.012, abs=1e-12)


# ------------------------------------------------------------------------------------------------
# pass speeds (§8.5, §18.5)
# ------------------------------------------------------------------------------------------------
PASS_TABLE = [(3, 2, 1.36), (5, 4, 1.54), (8, 6, 1.74), (10, 7, 1.85), (12, 8, 1.97), (15, 9, 2.09),
              (18, 11, 2.37), (20, 12, 2.52), (25, 14, 2.85)]


@pytest.mark.parametrize("d,n,v0", PASS_TABLE)
def test_kick_speed_to_travel_table(d, n, v0):
    got = skills.kick_speed_to_travel(float(d), 1.2)
    assert round(got, 2) == pytest.approx(v0, abs=1e-9)
    assert got == pytest.approx(1.2 * (1 / 0.94) ** n, abs=1e-9)


@pytest.mark.parametrize("x,expected", [(0.5, 0.0), (1.5, 2.0), (2.5, 2.0), (-0.5, -0.0), (-1.5, -2.0),
                                        (2.4999, 2.0), (2.5001, 3.0), (3.0, 3.0), (-2.7, -3.0)])
def test_rint_half_to_even(x, expected):
    assert skills.rint(x) == expected


@pytest.mark.parametrize("d,n,v0", [row for row in PASS_TABLE if row[0] <= 20])
def test_kick_to_reaches_table_speed(d, n, v0):
    """A pass with the ball at the kicker's front edge gets the table's first speed in one kick."""
    task = TaskSpec()
    prm = params.build(task, noise=False)
    P = task.n_players
    pl = np.zeros((P, 6))
    for p in range(P):
        pl[p, PX] = -80.0 + 40.0 * p
        pl[p, PY] = 60.0
    heading = 25.0
    pl[0, :5] = (0.0, 0.0, 0.0, 0.0, heading)
    bx, by = polar(0.385, heading)
    bl = np.array([bx, by, 0.0, 0.0])
    tx, ty = polar(d, heading)
    tx, ty = bx + tx, by + ty
    age = np.zeros((P + 1, 2), dtype=np.int64)
    cmd = skills.kick_to(prm, pl, bl, age, 0, tx, ty, 1.2)
    assert cmd[0] == CMD_KICK
    cmds = np.zeros((P, 3))
    cmds[0] = cmd
    rng = stream_states(field_seeds(1, 1))
    physics.step(rng, 0, prm, pl, bl, cmds, np.zeros((P + 1, 5)))
    speed = math.hypot(bl[BVX], bl[BVY]) / 0.94
    assert round(speed, 2) == pytest.approx(v0, abs=1e-9)
    assert speed == pytest.approx(1.2 * (1 / 0.94) ** n, abs=1e-9)
    assert math.degrees(math.atan2(bl[BVY], bl[BVX])) == pytest.approx(heading, abs=1e-6)


def _pass_setup(profile, d, taker_behind=None, heading=-40.0):
    task = TaskSpec(profile=profile)
    prm = params.build(task, noise=False)
    P = task.n_players
    pl = np.zeros((P, 6))
    for p in range(P):
        pl[p, PX] = -80.0 + 40.0 * p
        pl[p, PY] = 60.0
    pl[0, :5] = (0.0, 0.0, 0.0, 0.0, heading)
    bx, by = polar(0.385, heading)
    bl = np.array([bx, by, 0.0, 0.0])
    if taker_behind is not None:
        tx, ty = polar(-taker_behind, heading)
        pl[task.keepers, :5] = (tx, ty, 0.0, 0.0, 0.0)
    tx, ty = polar(d, heading)
    age = np.zeros((P + 1, 2), dtype=np.int64)
    cmd = skills.kick_to(prm, pl, bl, age, 0, bx + tx, by + ty, 1.2)
    cmds = np.zeros((P, 3))
    cmds[0] = cmd
    physics.step(stream_states(field_seeds(1, 1)), 0, prm, pl, bl, cmds, np.zeros((P + 1, 5)))
    return cmd, pl, bl


def test_kick_to_out_of_reach_classic_kicks_full_power():
    """25 m needs 2.85 > ball_speed_max 2.7 (classic); s_pred = 2.7 > 0.85 * 2.7, so kick anyway (§8.5)."""
    cmd, pl, bl = _pass_setup("classic", 25.0)
    assert cmd[0] == CMD_KICK and cmd[1] == pytest.approx(100.0)
    assert math.hypot(bl[BVX], bl[BVY]) / 0.94 == pytest.approx(2.7, abs=1e-9)
    assert math.degrees(math.atan2(bl[BVY], bl[BVX])) == pytest.approx(-40.0, abs=1e-6)


def test_kick_to_modern_25m_repositions_without_close_opponent():
    """modern: 2.85 <= 3.0 but power 2.85 / 0.027 = 105.6 > 105 and no opponent within 2 m:
    kick_ball_close_to_body(0, 0.16) puts the ball 0.3 + 0.085 + 0.7 * 0.16 = 0.497 m ahead (§8.3, §8.5)."""
    cmd, pl, bl = _pass_setup("modern", 25.0)
    assert 2.85 / 0.027 > 105.0
    assert cmd[0] == CMD_KICK
    assert cmd[1] == pytest.approx((0.497 - 0.385) / 0.027, abs=1e-6)
    bx, by = polar(0.497, -40.0)
    assert bl[BX] == pytest.approx(bx, abs=1e-9) and bl[BY] == pytest.approx(by, abs=1e-9)
    assert math.hypot(bl[BVX], bl[BVY]) == pytest.approx(0.112 * 0.94, abs=1e-9)


def test_kick_to_modern_25m_kicks_with_close_opponent():
    """modern, an opponent 1.885 m from the ball (< 2) and power 105.6 <= 130: kick now with power 100 (§8.5)."""
    cmd, pl, bl = _pass_setup("modern", 25.0, taker_behind=1.5)
    assert cmd[0] == CMD_KICK and cmd[1] == pytest.approx(100.0)
    assert math.hypot(bl[BVX], bl[BVY]) / 0.94 == pytest.approx(2.7, abs=1e-9)
    assert math.degrees(math.atan2(bl[BVY], bl[BVX])) == pytest.approx(-40.0, abs=1e-6)
