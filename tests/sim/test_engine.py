"""The engine: determinism, a field alone or in any batch, serial and parallel batches, the Python agent
path against the native one, the committed fidelity episodes replayed, truncation (spec §14.1, §18.18)."""

from pathlib import Path

import numpy as np
import pytest

from keepaway_bench.algorithms.baselines import AlwaysHoldAgent, HandCodedAgent
from keepaway_bench.cli import main
from keepaway_bench.game import Game
from keepaway_bench.sim import engine
from keepaway_bench.sim.native_policy import POLICY_ALWAYS_HOLD, POLICY_EXTERNAL, POLICY_HANDCODED
from keepaway_bench.sim.world import EV_DECISION, EVENT, PENDING, World, field_seeds
from keepaway_bench.task import TaskSpec

ROOT = Path(__file__).resolve().parents[2]


def episodes(task, seed, n_eps, policy=POLICY_HANDCODED, agents=None, batch=1, first_field=0):
    game = Game(task, seed, batch=batch, first_field=first_field)
    out = {b: [] for b in range(batch)}

    def on_episode(ep):
        if len(out[ep.field]) < n_eps:
            out[ep.field].append((ep.number, ep.start, ep.end, ep.reason))
        return any(len(v) < n_eps for v in out.values())

    game.run(agents, policy, on_episode)
    return out


MODES = ("full", "unrestricted", "narrow")


@pytest.mark.parametrize("mode", MODES)
def test_same_seed_same_episodes_different_seed_differs(mode):
    task = TaskSpec(perception=mode)
    a = episodes(task, 7, 30)[0]
    b = episodes(task, 7, 30)[0]
    c = episodes(task, 8, 30)[0]
    assert a == b
    assert a != c


@pytest.mark.parametrize("mode", MODES)
def test_batch_field_equals_field_run_alone(mode):
    task = TaskSpec(perception=mode)
    batch = episodes(task, 3, 4, batch=64)
    for i in (0, 17, 63):
        alone = episodes(task, 3, 4, batch=1, first_field=i)[0]
        assert batch[i] == alone


@pytest.mark.parametrize("mode", MODES)
def test_parallel_batch_equals_serial_batch(mode):
    task = TaskSpec(perception=mode)
    w1 = World(task, field_seeds(5, 8))
    w2 = World(task, field_seeds(5, 8))
    engine.reset(w1)
    engine.reset(w2)
    for _ in range(5):
        engine.advance(w1, POLICY_HANDCODED, parallel=False)
        engine.advance(w2, POLICY_HANDCODED, parallel=True)
    for name in ("players", "ball", "fi", "bpl", "bball", "bage", "msg", "phase"):
        np.testing.assert_array_equal(getattr(w1, name), getattr(w2, name), err_msg=name)


def test_a_world_lists_its_own_state_arrays_for_checkpoints():
    w = World(TaskSpec(), field_seeds(0, 2))
    assert sorted(w.state_arrays()) == ["actions", "bage", "ball", "bball", "bpl", "decide", "ff", "fi", "kbook",
                                        "kpred", "mem", "msg", "obs", "phase", "players", "rng", "seen"]
    assert w.state_arrays()["rng"] is w.rng  # the arrays themselves: a restore writes into them
    w.extra = np.zeros(3)  # an array added later is saved and restored without a change to the checkpoints
    assert "extra" in w.state_arrays()


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("cls,policy", [(HandCodedAgent, POLICY_HANDCODED), (AlwaysHoldAgent, POLICY_ALWAYS_HOLD)])
def test_python_agents_match_native_policy(cls, policy, mode):
    task = TaskSpec(perception=mode)
    agents = [[cls(3, 2) for _ in range(3)]]
    assert episodes(task, 11, 25, POLICY_EXTERNAL, agents)[0] == episodes(task, 11, 25, policy)[0]


@pytest.mark.parametrize("folder,dynamics", [("fidelity", ["task.profile=classic", "task.version=0"]),
                                             ("v1/fidelity", [])])
@pytest.mark.parametrize("policy", ["random", "always_hold", "handcoded"])
def test_full_perception_reproduces_the_committed_fidelity_episodes(policy, folder, dynamics, tmp_path):
    """`full` stays exact and unchanged by the noisy modes: the first 300 episodes of a committed
    fidelity run (results/<folder>/full, seed 0, 2000 episodes on 20 fields: 100 a field, in field
    order on one merged clock) are its first 3 fields, which come out byte for byte: results/fidelity is
    profile classic, version 0 (the default when it was made), results/v1/fidelity the default."""
    out = tmp_path / policy
    assert main(["eval", "task.perception=full", *dynamics, f"algorithm={policy}", "episodes=300", "fields=3",
                 "seed=0", f"out={out}", "progress=false"]) == 0
    committed = (ROOT / "results" / folder / "full" / policy / "episodes.kwy").read_text().splitlines()
    header = sum(1 for line in committed if line.startswith("#"))
    assert (out / "episodes.kwy").read_text().splitlines() == committed[:header + 300]


def test_set_actions_rejects_bad_actions_and_changes_nothing():
    task = TaskSpec()
    w = World(task, field_seeds(0, 2))
    engine.reset(w)
    engine.advance(w, POLICY_EXTERNAL)
    assert (w.fi[:, EVENT] == EV_DECISION).all() and (w.fi[:, PENDING] == 1).all()
    before = w.actions.copy()
    bad = np.zeros((2, 3), dtype=np.int64)
    b, k = np.argwhere(w.decide == 1)[0]
    bad[b, k] = 3
    with pytest.raises(ValueError, match="out of range; allowed: 0..2"):
        engine.set_actions(w, bad)
    with pytest.raises(ValueError, match="shape"):
        engine.set_actions(w, np.zeros((3,), dtype=np.int64))
    with pytest.raises(ValueError, match="dtype"):
        engine.set_actions(w, np.zeros((2, 3)))
    np.testing.assert_array_equal(w.actions, before)


def test_until_steps_cycle_by_cycle_to_the_same_episode_end():
    task = TaskSpec()
    a = World(task, field_seeds(9, 1))
    b = World(task, field_seeds(9, 1))
    engine.reset(a)
    engine.reset(b)
    engine.advance(b, POLICY_HANDCODED)  # straight to the end of episode 1
    assert b.fi[0, EVENT] == 2
    t = 0
    while True:
        t += 1
        engine.advance(a, POLICY_HANDCODED, until=t)
        if a.fi[0, EVENT] == 2:
            break
        assert a.fi[0, EVENT] == 0 and a.fi[0, 0] == t  # stopped exactly at cycle t
    assert t == b.fi[0, 8]  # LAST_END: the episode ended on the cycle we stepped to
    from keepaway_bench.sim.world import ELAPSED

    np.testing.assert_array_equal(np.delete(a.fi, ELAPSED, axis=1), np.delete(b.fi, ELAPSED, axis=1))
    np.testing.assert_array_equal(a.players, b.players)
    np.testing.assert_array_equal(a.rng, b.rng)


def test_ball_view_rule_full_perception():
    """Project rule (docs/fidelity.md 5.11): a non-holder sees a ball an opponent controls as stopped."""
    from keepaway_bench.sim.engine import ball_view

    pl = np.zeros((5, 6))
    pl[:, 0] = [0.0, 5.0, -5.0, 3.0, 0.5]  # keeper 0 at the origin, taker 4 next to it
    bl = np.array([0.8, 0.0, 0.3, 0.0])
    # keeper 0 and taker 4 have the ball kickable: both act on the true ball
    assert ball_view(pl, bl, 0, 3, True, True) == 0
    assert ball_view(pl, bl, 4, 3, True, True) == 0
    # taker 3 (2.2 m away) sees a keeper-controlled ball as stopped; keepers 1, 2 see a taker-controlled one so
    assert ball_view(pl, bl, 3, 3, True, False) == 1
    assert ball_view(pl, bl, 1, 3, True, False) == 0
    assert ball_view(pl, bl, 1, 3, False, True) == 1
    assert ball_view(pl, bl, 3, 3, False, False) == 0


@pytest.mark.parametrize("spec", [dict(profile="modern"), dict(keepers=4, takers=3, length=30, width=30),
                                  dict(keepers=5, takers=4, length=35, width=35), dict(soccer_artifacts=False)])
def test_other_configurations_are_deterministic_and_end(spec):
    task = TaskSpec(**spec)
    a = episodes(task, 1, 15)[0]
    assert a == episodes(task, 1, 15)[0]
    assert all(e[3] in ("o", "t") and e[2] > e[1] for e in a)


def test_truncation_reason_x():
    task = TaskSpec(max_episode_cycles=30)
    eps = episodes(task, 0, 20)[0]
    assert all(e[2] - e[1] <= 30 for e in eps)
    assert any(e[3] == "x" and e[2] - e[1] == 30 for e in eps)


def test_controlled_ball_stops_switch_changes_the_takers_and_is_validated():
    # classic, version 0: the configuration these numbers were measured on (the rule on by default there)
    on = episodes(TaskSpec(profile="classic", version=0, perception="full"), 0, 10, POLICY_ALWAYS_HOLD)[0]
    off = episodes(TaskSpec(profile="classic", version=0, perception="full", controlled_ball_stops=False,
                            max_episode_cycles=600), 0, 10, POLICY_ALWAYS_HOLD)[0]
    # with the rule the takers win the ball within seconds; without it the always-hold episodes stall
    assert max(e[2] - e[1] for e in on) < 100
    assert sum(e[3] == "x" for e in off) >= 5
    from keepaway_bench.task import ConfigError

    with pytest.raises(ConfigError, match="task.controlled_ball_stops: 'yes' is not allowed; allowed: true, false, null"):
        TaskSpec(controlled_ball_stops="yes")


def test_elapsed_cycles_per_call_add_up_to_the_clock():
    from keepaway_bench.sim.world import CYCLE, ELAPSED

    w = World(TaskSpec(), field_seeds(1, 4))
    engine.reset(w)
    total = np.zeros(4, dtype=np.int64)
    acts = np.zeros((4, 3), dtype=np.int64)
    for _ in range(200):
        engine.advance(w, POLICY_EXTERNAL)
        total += w.fi[:, ELAPSED]
        engine.set_actions(w, acts)
    np.testing.assert_array_equal(total, w.fi[:, CYCLE])
    assert (total > 0).all()
