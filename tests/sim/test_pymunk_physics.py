"""The pymunk backend (task.physics=pymunk, sim/pymunk_physics.py, docs/physics.md): its coupling to the
server's step, its contacts, determinism and the bad input it refuses."""

import dataclasses
import subprocess
import sys

import numpy as np
import pytest

pytest.importorskip("pymunk")

from keepaway_bench.game import Game
from keepaway_bench.sim import engine, params, physics
from keepaway_bench.sim.native_policy import POLICY_HANDCODED
from keepaway_bench.sim.params import COLLISION_BALL, COLLISION_PLAYER
from keepaway_bench.sim.pymunk_physics import COLLISION_SLOP, PymunkFields
from keepaway_bench.sim.world import LAST_END, LAST_START, World, field_seeds, stream_states
from keepaway_bench.task import ConfigError, TaskSpec

# the float tolerance of the coupling: SUBSTEPS sums of v / SUBSTEPS instead of one addition of v
COUPLING_TOL = 1e-9


def _cycles(backend, players, ball, commands, collisions=True, elasticity=0.1, friction=0.5, noise=True):
    """Positions and velocities after each cycle of ``commands`` (a list of (P, 4) arrays) under the
    server's step or the pymunk backend, from the same state and the same random stream."""
    prm = params.build(TaskSpec(physics=backend), noise=noise)
    pl, bl = players.copy(), ball.copy()
    rng = stream_states(field_seeds(7, 1))
    scratch = np.zeros((len(pl) + 1, 5))
    fields = PymunkFields(1, len(pl), elasticity, friction, collisions=collisions) if backend == "pymunk" else None
    out = []
    for cmds in commands:
        if fields is None:
            physics.step(rng, 0, prm, pl, bl, cmds, scratch)
        else:
            physics.accelerate(rng, 0, prm, pl, bl, cmds, scratch)
            fields.step(0, pl, bl)
            physics.decay_velocities(pl, bl)
        out.append((pl.copy(), bl.copy()))
    return out


def _dash(P, power, turns=()):
    c = np.zeros((P, 4))
    c[:, 0] = physics.CMD_DASH
    c[:, 1] = power
    for p, moment in turns:
        c[p] = (physics.CMD_TURN, moment, 0.0, 0.0)
    return c


def test_ball_roll_out_matches_the_server_cycle_by_cycle():
    """Without contacts and with the same decay, a kicked ball rolls as the server rolls it (noise on)."""
    players = np.zeros((1, 6))
    players[0, :2] = (-10.0, -10.0)
    ball = np.array([0.0, 0.0, 2.4, -1.1])
    commands = [np.zeros((1, 4)) for _ in range(60)]
    rc = _cycles("rcss", players, ball, commands)
    pm = _cycles("pymunk", players, ball, commands, collisions=False)
    for (pa, ba), (pb, bb) in zip(rc, pm):
        np.testing.assert_allclose(bb, ba, rtol=0, atol=COUPLING_TOL)
        np.testing.assert_allclose(pb, pa, rtol=0, atol=COUPLING_TOL)
    assert np.hypot(*(rc[-1][1][:2] - ball[:2])) > 30.0  # it did roll


def test_dash_sequence_matches_the_server_cycle_by_cycle():
    """Dashes, turns and a kick: the same positions, velocities and bodies every cycle, noise on."""
    players = np.zeros((3, 6))
    players[:, :2] = [(-5.0, 0.0), (5.0, 3.0), (0.0, -6.0)]
    players[:, 4] = [0.0, 120.0, -60.0]
    ball = np.array([-4.5, 0.2, 0.0, 0.0])
    commands = []
    for c in range(40):
        cmd = _dash(3, 100.0 if c % 7 else -40.0, turns=[(1, 30.0)] if c % 5 == 0 else [])
        if c == 0:
            cmd[0] = (physics.CMD_KICK, 80.0, 10.0, 0.0)
        commands.append(cmd)
    rc = _cycles("rcss", players, ball, commands)
    pm = _cycles("pymunk", players, ball, commands, collisions=False)
    for (pa, ba), (pb, bb) in zip(rc, pm):
        np.testing.assert_allclose(pb, pa, rtol=0, atol=COUPLING_TOL)
        np.testing.assert_allclose(bb, ba, rtol=0, atol=COUPLING_TOL)
    assert np.hypot(*(rc[-1][0][0, :2] - players[0, :2])) > 10.0


def test_players_driven_into_each_other_never_overlap_and_part():
    """Head on, dashing at full power for 25 cycles: rigid contacts keep them apart (the server would push
    the overlap apart after the fact, §5.7); once they stop dashing they part."""
    players = np.zeros((2, 6))
    players[:, :2] = [(-2.0, 0.0), (2.0, 0.0)]
    players[1, 4] = 180.0
    ball = np.array([20.0, 20.0, 0.0, 0.0])
    commands = [_dash(2, 100.0) for _ in range(25)] + [np.zeros((2, 4)) for _ in range(10)]
    out = _cycles("pymunk", players, ball, commands, noise=False)
    d = np.array([np.hypot(*(pl[0, :2] - pl[1, :2])) for pl, _ in out])
    assert d.min() >= COLLISION_PLAYER - COLLISION_SLOP
    assert d[5:25].max() < 0.75  # they do press against each other
    assert d[-1] > d[24]  # and part once the dashes stop
    free = _cycles("pymunk", players, ball, commands, collisions=False, noise=False)
    assert free[-1][0][0, 0] > free[-1][0][1, 0] + 10.0  # without contacts they pass through each other
    assert out[-1][0][0, 0] < out[-1][0][1, 0]


@pytest.mark.parametrize("elasticity", [0.1, 0.9])
def test_ball_bounces_off_a_player_with_the_elasticity(elasticity):
    """A ball rolled at a standing player comes back with the restitution's share of the closing speed
    (masses in proportion to the areas: the player barely moves)."""
    players = np.zeros((1, 6))
    ball = np.array([-2.0, 0.0, 1.5, 0.0])
    out = _cycles("pymunk", players, ball, [np.zeros((1, 4)) for _ in range(6)], elasticity=elasticity,
                  friction=0.0, noise=False)
    pl, bl = out[-1]
    assert np.hypot(bl[0] - pl[0, 0], bl[1] - pl[0, 1]) >= COLLISION_BALL - COLLISION_SLOP
    assert bl[2] < 0.0  # it came back
    free = _cycles("pymunk", players, ball, [np.zeros((1, 4)) for _ in range(6)], collisions=False, noise=False)
    ratio = -bl[2] / free[-1][1][2]  # its speed after the bounce over the speed it would have had
    m = (0.085 / 0.3) ** 2
    assert ratio == pytest.approx((elasticity - m) / (1.0 + m), abs=0.05)


def _episodes(task, seed=0, batch=1, first=0, count=30):
    w = World(task, field_seeds(seed, batch, first=first))
    engine.reset(w)
    out = []
    for _ in range(count):
        engine.advance(w, POLICY_HANDCODED)
        out.append(tuple(int(x) for x in (w.fi[:, LAST_END] - w.fi[:, LAST_START])))
    return out, w


@pytest.mark.parametrize("perception", ["full", "unrestricted"])
def test_same_seed_same_episodes_and_a_field_alone_equals_it_in_a_batch(perception):
    task = TaskSpec(perception=perception, physics="pymunk")
    a, wa = _episodes(task)
    b, wb = _episodes(task)
    assert a == b
    np.testing.assert_array_equal(wa.players, wb.players)
    batch, _ = _episodes(task, batch=3)
    alone, _ = _episodes(task, first=1)
    assert [e[1] for e in batch] == [e[0] for e in alone]
    rcss, _ = _episodes(dataclasses.replace(task, physics="rcss"))
    assert rcss != a  # the backend does change the episodes


def test_the_fused_sarsa_loop_refuses_pymunk():
    from keepaway_bench.algorithms.sarsa.fused import train_fused

    g = Game(TaskSpec(perception="full", physics="pymunk"), 0)
    with pytest.raises(RuntimeError, match="task.physics=rcss"):
        train_fused(g, [], {}, 0, 1.0, 1)


@pytest.mark.parametrize("kwargs, match", [
    ({"physics": "box2d"}, r"task.physics: 'box2d' is unknown; allowed: rcss, pymunk"),
    ({"contact_elasticity": 0.3}, r"task.contact_elasticity: 0.3 acts only with task.physics=pymunk"),
    ({"contact_friction": 0.3}, r"task.contact_friction: 0.3 acts only with task.physics=pymunk"),
    ({"physics": "pymunk", "contact_elasticity": 1.5}, r"task.contact_elasticity: 1.5 is not allowed; allowed: a number in \[0, 1\]"),
    ({"physics": "pymunk", "contact_friction": -1.0}, r"task.contact_friction: -1.0 is not allowed"),
])
def test_bad_physics_options_are_refused(kwargs, match):
    with pytest.raises(ConfigError, match=match):
        TaskSpec(**kwargs)


def test_pymunk_names_the_configuration():
    assert TaskSpec(physics="pymunk").name == "3v2-20x20/modern/unrestricted/v1/pymunk"
    assert TaskSpec().name == "3v2-20x20/modern/unrestricted/v1"
    assert TaskSpec(physics="pymunk").contact("contact_friction") == 0.5
    assert TaskSpec(physics="pymunk", contact_friction=0.2).contact("contact_friction") == 0.2


@pytest.mark.parametrize("override, match", [
    ("task.physics=box2d", "task.physics: 'box2d' is unknown; allowed: rcss, pymunk"),
    ("task.contact_friction=0.2", "task.contact_friction: 0.2 acts only with task.physics=pymunk"),
])
def test_cli_refuses_bad_physics_in_one_line(tmp_path, override, match):
    r = subprocess.run([sys.executable, "-m", "keepaway_bench.cli", "eval", override, "episodes=2",
                        f"out={tmp_path / 'run'}"], capture_output=True, text=True)
    assert r.returncode == 2
    assert match in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "run").exists()
