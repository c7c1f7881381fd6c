"""Engine determinism, batch vs single field, the Python agent path, .kwy output and the CLI (spec §14.1, §18.17-18)."""

import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from keepaway_bench.algorithms.baselines import AlwaysHoldAgent, HandCodedAgent
from keepaway_bench.sim.native_policy import POLICY_ALWAYS_HOLD, POLICY_EXTERNAL, POLICY_HANDCODED
from keepaway_bench.cli import main
from keepaway_bench.experiment.records import read_kwy
from keepaway_bench.game import Game
from keepaway_bench.sim import engine
from keepaway_bench.sim.world import EV_DECISION, EVENT, PENDING, World, field_seeds
from keepaway_bench.task import TaskSpec

KWY_HEADER = (
    "# Keepers: 3\n# Takers:  2\n# Region:  20 x 20\n#\n# Description of Fields:\n# 1) Episode number\n"
    "# 2) Start time in simulator steps (100ms)\n# 3) End time in simulator steps (100ms)\n"
    "# 4) Duration in simulator steps (100ms)\n# 5) (o)ut of bounds / (t)aken away\n#\n"
)

ROOT = Path(__file__).resolve().parents[1]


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


class Recorder:
    """Agent that records its calls and holds."""

    def __init__(self, log, k):
        self.log, self.k = log, k

    def start_episode(self, obs):
        self.log.append(("start", self.k, None, obs.shape))
        return 0

    def step(self, reward, obs):
        self.log.append(("step", self.k, reward, obs.shape))
        return 0

    def end_episode(self, reward):
        self.log.append(("end", self.k, reward, None))


def test_agent_protocol_rewards_are_cycles_since_own_decision():
    task = TaskSpec()
    log = []
    agents = [[Recorder(log, k) for k in range(3)]]
    game = Game(task, 2)
    eps = []
    game.run(agents, POLICY_EXTERNAL, lambda ep: (eps.append(ep), len(eps) < 3)[1])
    assert all(e[3] == (13,) for e in log if e[0] != "end")
    # every keeper that started an episode ends it exactly once per episode; rewards are positive cycles
    for k in range(3):
        seq = [e[0] for e in log if e[1] == k]
        starts, ends = seq.count("start"), seq.count("end")
        assert starts == ends
        assert all(e[2] >= 1 for e in log if e[1] == k and e[0] in ("step", "end"))
    # the sum of one keeper's rewards in an episode = end cycle - its first decision cycle <= duration
    total = {}
    for e in log:
        if e[0] in ("step", "end"):
            total[e[1]] = total.get(e[1], 0) + e[2]
    assert sum(ep.duration for ep in eps) >= max(total.values())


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


def test_cli_eval_writes_run_folder_and_is_deterministic(tmp_path, capsys):
    out1, out2 = tmp_path / "a", tmp_path / "b"
    for out in (out1, out2):
        rc = main(["eval", "task=3v2", "task.profile=classic", "task.version=0", "algorithm=handcoded", "episodes=40",
                   "seed=4", f"out={out}", "progress=false"])
        assert rc == 0
    assert (out1 / "episodes.kwy").read_bytes() == (out2 / "episodes.kwy").read_bytes()
    text = (out1 / "episodes.kwy").read_text()
    assert text.startswith(KWY_HEADER)
    log = read_kwy(out1 / "episodes.kwy")
    assert len(log.episodes) == 40 and (log.keepers, log.takers, log.region) == (3, 2, (20.0, 20.0))
    assert log.episodes["duration"].sum() == log.episodes["end"].iloc[-1]
    assert (log.episodes["start"].iloc[1:].to_numpy() == log.episodes["end"].iloc[:-1].to_numpy()).all()
    df = pd.read_parquet(out1 / "episodes.parquet")
    assert df["duration"].tolist() == log.episodes["duration"].tolist()
    run = json.loads((out1 / "run.json").read_text())
    assert run["status"] == "complete" and run["task"] == "3v2-20x20/classic/unrestricted"
    assert run["env_version"] == "v0"  # the dynamics' gymnasium id suffix (task.version 0)
    assert run["summary"]["episodes"] == 40
    mean = df["duration"].mean() / 10
    assert abs(run["summary"]["mean_s"] - mean) < 1e-9
    assert f"mean {mean:.2f} s" in capsys.readouterr().out


def test_cli_eval_records_the_env_version_of_its_dynamics(tmp_path):
    """run.json's env_version is the gymnasium id suffix of the task's dynamics: v1 for task.version=1, with
    the task name's /v1; the package version beside it."""
    import keepaway_bench

    out = tmp_path / "v1"
    assert main(["eval", "task.profile=modern", "task.version=1", "algorithm=always_hold", "episodes=6", "fields=2",
                 f"out={out}", "progress=false"]) == 0
    run = json.loads((out / "run.json").read_text())
    assert run["status"] == "complete" and run["env_version"] == "v1"
    assert run["task"] == "3v2-20x20/modern/unrestricted/v1" and run["config"]["task"]["version"] == 1
    assert run["versions"]["keepaway_bench"] == keepaway_bench.__version__ == "0.2.0"


@pytest.mark.parametrize(
    "override,message",
    [
        ("task.keepers=2", "task.keepers: 2 is out of range"),
        ("task.length=-5", "task.length: -5.0 is not allowed"),
        ("task.profile=ancient", "task.profile: 'ancient' is unknown; allowed: classic, modern"),
        ("algorithm=nosuch", "Could not find 'algorithm/nosuch'; allowed: always_hold, dqn, handcoded, handcoded_tuned, ppo, random"),
        ("task=9v9", "allowed: 3v2, 4v3, 5v4"),
        ("algorithm.hold_margin=3", "Key 'hold_margin' is not in struct"),
        ("episodes=0", "episodes: 0 is not allowed"),
        ("task.keepers=abc", "'abc' of type 'str' could not be converted to Integer"),
        ("nosuchkey=1", "Key 'nosuchkey' not in 'EvalConfig'"),
    ],
)
def test_cli_bad_input_one_line_error_no_run_folder(tmp_path, override, message):
    out = tmp_path / "run"
    proc = subprocess.run([sys.executable, "-m", "keepaway_bench.cli", "eval", override, f"out={out}",
                           "episodes=5" if not override.startswith("episodes") else "seed=0"],
                          capture_output=True, text=True)
    assert proc.returncode == 2
    err = proc.stderr.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: ") and message in err[0], proc.stderr
    assert not out.exists()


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
    """Project rule (README, Fidelity): a non-holder sees a ball an opponent controls as stopped."""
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


def test_bench_rejects_unknown_option(capsys):
    assert main(["bench", "speed=fast"]) == 2
    assert "bench: 'speed=fast' is not allowed" in capsys.readouterr().err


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


def test_custom_handcoded_parameters_reach_the_native_path(tmp_path):
    base = ["eval", "episodes=30", "seed=2", "progress=false"]
    custom = ["algorithm.hold_distance=7", "algorithm.hold_score=60"]
    assert main(base + custom + [f"out={tmp_path / 'native'}"]) == 0
    assert main(base + custom + ["native=false", f"out={tmp_path / 'python'}"]) == 0
    assert main(base + [f"out={tmp_path / 'default'}"]) == 0
    kwy = {k: (tmp_path / k / "episodes.kwy").read_bytes() for k in ("native", "python", "default")}
    assert kwy["native"] == kwy["python"]
    assert kwy["native"] != kwy["default"]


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


def test_game_refuses_missing_or_wrong_number_of_agents():
    game = Game(TaskSpec(), 0)
    with pytest.raises(ValueError, match="agents: expected 1 sequence"):
        game.run(None, POLICY_EXTERNAL, lambda ep: False)
    with pytest.raises(ValueError, match="of 3 agents"):
        game.run([[HandCodedAgent(3, 2)] * 2], POLICY_EXTERNAL, lambda ep: False)


def test_agent_returning_a_bad_action_is_named():
    class Bad(HandCodedAgent):
        def start_episode(self, obs):
            return 7

    with pytest.raises(ValueError, match="action: 7 from the agent of keeper"):
        Game(TaskSpec(), 0).run([[Bad(3, 2) for _ in range(3)]], POLICY_EXTERNAL, lambda ep: True)


def test_bench_prints_single_and_batch_figures_per_perception_mode(capsys):
    assert main(["bench", "cycles=3000", "batch=4", "compile=false"]) == 0
    out = capsys.readouterr().out
    lines = [line for line in out.splitlines() if "cycles/s" in line]
    assert [line.split(":")[0] for line in lines] == [f"3v2-20x20/modern/{m}/v1" for m in ("full", "unrestricted", "narrow")]
    for line in lines:
        figures = re.findall(r"([\d,]+) cycles/s", line)
        assert len(figures) == 2 and all(float(f.replace(",", "")) > 0 for f in figures)
    assert "the cost of a full-perception cycle" in lines[1] and "the cost" in lines[2]
    assert main(["bench", "perception=blurry"]) == 2
    assert "perception='blurry' is unknown" in capsys.readouterr().err


def test_pass_times_are_counted_per_receiver_rank():
    from keepaway_bench.experiment.fidelity import pass_times

    near, n_near, far, n_far = pass_times(TaskSpec(), 30, 0)
    assert n_near > 0 and n_far > 0
    assert 1 <= near < 40 and 1 <= far < 40
