"""Version 1 of the skills: keepaway-0.6's planning where it differs from the spec (docs/fidelity.md 5.12, 5.14)."""

import numpy as np
import pytest

from keepaway_bench.sim import params, physics, skills
from keepaway_bench.sim.geom import unit_vector
from keepaway_bench.task import TaskSpec

P = 5


def prm(version, profile="modern"):
    return params.build(TaskSpec(profile=profile, version=version), noise=False)


@pytest.mark.parametrize("version,profile,x", [(1, "modern", -0.6), (0, "modern", 0.0), (0, "classic", -0.6)])
def test_backward_dash_is_planned_with_keepaway06s_minpower(version, profile, x):
    """Version 1 predicts a dash of -100 as keepaway-0.6 does (minpower -100): 0.6 m backward. Version 0
    predicts with the profile's clip (modern: min_dash_power 0), the clip the server applies."""
    st = (0.0, 0.0, 0.0, 0.0, 0.0)
    nx, ny, nvx, nvy, body = skills.predict(prm(version, profile), st, (physics.CMD_DASH, -100.0, 0.0))
    assert (nx, ny, body) == (pytest.approx(x), 0.0, 0.0)
    assert nvx == pytest.approx(x * params.PLAYER_DECAY)


def test_server_still_clips_the_backward_dash_in_the_modern_profile():
    """The plan of version 1 is not the outcome: rcssserver 19 clips the dash power to [0, 100]."""
    assert physics.clip_dash_power(prm(1), -100.0) == 0.0
    assert physics.clip_dash_power(prm(1, "classic"), -100.0) == -100.0


def test_collide_with_ball_turns_dashes_or_gives_up():
    """collideWithBall (BasicPlayer.cc:625-653): a turn when coasting overlaps the ball's next position, else
    a dash to it when that overlaps, else nothing; nothing when the ball is farther than its speed + 1.05."""
    p1 = prm(1)
    turn = skills.collide_with_ball(p1, (0.0, 0.0, 0.5, 0.0, 180.0), np.array([1.2, 0.0, -0.6, 0.0]), 0.0,
                                   *unit_vector(180.0))
    assert turn == (physics.CMD_TURN, 180.0, 0.0)  # coasts to (0.5, 0), the ball comes to (0.6, 0)
    dash = skills.collide_with_ball(p1, (0.0, 0.0, 0.0, 0.0, 90.0), np.array([0.0, 1.0, 0.0, -0.3]), 0.0, 0.0, 1.0)
    assert dash == (physics.CMD_DASH, 100.0, 0.0)  # 0.6 m along the body to (0, 0.6); the ball at (0, 0.7)
    far = skills.collide_with_ball(p1, (0.0, 0.0, 0.0, 0.0, 90.0), np.array([0.0, 1.5, 0.0, -0.3]), 0.0, 0.0, 1.0)
    assert far[0] == physics.CMD_NONE  # 1.5 > 0.3 + 1.05


def test_close_intercept_collides_on_purpose_in_version_1():
    """interceptClose (BasicPlayer.cc:894-898): with no turn that leaves the ball kickable and ends within
    25 degrees of the heading, keepaway-0.6 collides with the ball before it tries the braking dash that
    version 0 (spec §8.9) takes. Keeper 0 moves (0.5, 0) facing 180 degrees; the ball comes toward it."""
    pl = np.zeros((P, 6))
    pl[:, :2] = [(0.0, 0.0), (8.0, 0.0), (0.0, 8.0), (-8.0, -8.0), (-8.0, 8.0)]
    pl[0] = 0.0, 0.0, 0.5, 0.0, 180.0, 0.0
    bl = np.array([1.2, 0.0, -0.6, 0.0])
    age = np.zeros((P + 1, 2), dtype=np.int64)
    v0 = skills.close_intercept(prm(0), pl, bl, age, 0, *unit_vector(180.0))
    v1 = skills.close_intercept(prm(1), pl, bl, age, 0, *unit_vector(180.0))
    assert v0[0] == physics.CMD_DASH  # the braking dash
    assert v1 == skills.collide_with_ball(prm(1), (0.0, 0.0, 0.5, 0.0, 180.0), bl, 0.0, *unit_vector(180.0)) == (
        physics.CMD_TURN, 180.0, 0.0)
