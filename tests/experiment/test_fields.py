"""Evaluations over many fields (docs/evaluation.md, spec §7.2): every evaluation is an estimate over many
see-phase draws, each field playing exactly the episodes it plays alone, with a t interval over the
field means."""

import json
import math

import numpy as np
import pandas as pd
import pytest

from keepaway_bench.algorithms.baselines import RandomAgent
from keepaway_bench.sim.native_policy import POLICY_ALWAYS_HOLD, POLICY_EXTERNAL, POLICY_HANDCODED
from keepaway_bench.algorithms.sarsa.agent import SarsaAgent, SarsaConfig
from keepaway_bench.stats import t95
from keepaway_bench.analysis.leaderboard import collect, leaderboard
from keepaway_bench.cli import main
from keepaway_bench.experiment.evaluate import field_quotas, play_fields
from keepaway_bench.experiment.records import Summary
from keepaway_bench.experiment.records import read_kwy
from keepaway_bench.game import Game
from keepaway_bench.sim.world import field_seeds
from keepaway_bench.task import TaskSpec


def alone(task, seed, field, quota, policy=POLICY_HANDCODED, team=None):
    """Field ``field`` of ``seed`` played by itself: a one-field Game started at that field."""
    game = Game(task, seed, batch=1, first_field=field)
    eps = []
    agents = None if team is None else [[a.for_field(field) for a in team]]
    game.run(agents, policy, lambda ep: (eps.append(ep), len(eps) < quota)[1])
    return [(e.start, e.end, e.reason) for e in eps]


def as_tuples(per_field):
    return [[(e.start, e.end, e.reason) for e in eps] for eps in per_field]


def trained_sarsa_team(task, episodes=40):
    """Sarsa keepers after a few learning episodes (weights that are not all zero), then frozen."""
    team = [SarsaAgent(task.keepers, task.takers, SarsaConfig(), seed=k) for k in range(task.keepers)]
    game = Game(task, 5)
    count = [0]
    game.run([team], POLICY_EXTERNAL, lambda ep: (count.__setitem__(0, count[0] + 1), count[0] < episodes)[1])
    assert max(a.tiles_used for a in team) > 0
    return team


def test_field_quotas_split_evenly():
    assert field_quotas(10, 4) == [3, 3, 2, 2]
    assert field_quotas(1000, 20) == [50] * 20
    assert sum(field_quotas(10007, 16)) == 10007


@pytest.mark.parametrize("mode", ["unrestricted", "narrow"])
def test_native_fields_equal_single_fields_in_any_grouping(mode):
    task = TaskSpec(perception=mode)
    quotas = field_quotas(14, 5)
    expected = [alone(task, 3, f, q) for f, q in enumerate(quotas)]
    for batch, parallel in ((None, True), (None, False), (1, False), (2, True), (3, False)):
        got = play_fields(task, 3, 14, 5, policy=POLICY_HANDCODED, batch=batch, parallel=parallel)
        assert as_tuples(got) == expected, (batch, parallel)
        assert [e.field for eps in got for e in eps] == [f for f, q in enumerate(quotas) for _ in range(q)]


def test_frozen_sarsa_fields_equal_single_fields_in_any_grouping():
    task = TaskSpec(perception="unrestricted")
    team = trained_sarsa_team(task)
    used = [a.tiles_used for a in team]
    tables = [a.table.copy() for a in team]
    quotas = field_quotas(9, 3)
    first = 2**30  # the evaluation fields of train and eval run=
    expected = [alone(task, 1, first + f, q, POLICY_EXTERNAL, team) for f, q in enumerate(quotas)]
    for batch, parallel in ((None, True), (1, False), (2, False)):
        got = play_fields(task, 1, 9, 3, first_field=first, team=team, batch=batch, parallel=parallel)
        assert as_tuples(got) == expected, (batch, parallel)
    # the copies only read: the learners' tile tables are unchanged, and a copy cannot learn
    assert [a.tiles_used for a in team] == used
    assert all(np.array_equal(a.table, t) for a, t in zip(team, tables))
    with pytest.raises(RuntimeError, match="frozen"):
        team[0].for_field(0).set_learning(True)


def test_frozen_sarsa_copies_give_the_greedy_actions_of_the_learner():
    """A field copy decides as the frozen learner itself wherever Q has a single best action."""
    task = TaskSpec(perception="full")
    learner = trained_sarsa_team(task)[0]
    learner.set_learning(False)
    copy = learner.for_field(7)
    rng = np.random.default_rng(0)
    agree = 0
    for _ in range(200):
        obs = rng.uniform(0, 20, task.n_features)
        a = learner.start_episode(obs)
        q = learner.q.copy()
        b = copy.start_episode(obs)
        assert np.array_equal(copy.q, q)
        if (q == q.max()).sum() == 1:
            assert a == b
            agree += 1
    assert agree > 0


def test_python_random_agents_fields_equal_single_fields():
    task = TaskSpec(perception="full")
    team = [RandomAgent(3, 2, seed=k) for k in range(3)]
    expected = [alone(task, 2, f, q, POLICY_EXTERNAL, team) for f, q in enumerate(field_quotas(8, 4))]
    assert as_tuples(play_fields(task, 2, 8, 4, team=team)) == expected
    assert as_tuples(play_fields(task, 2, 8, 4, team=team, batch=1, parallel=False)) == expected


def test_agents_without_for_field_play_field_after_field():
    class Cycler:  # no for_field, and state across decisions: one team plays the fields one after another
        def __init__(self):
            self.calls = 0

        def start_episode(self, obs):
            return self.step(0.0, obs)

        def step(self, reward, obs):
            self.calls += 1
            return self.calls % 3

        def end_episode(self, reward):
            return None

    task = TaskSpec(perception="full")
    team = [Cycler() for _ in range(3)]
    expected = []
    for f, q in enumerate(field_quotas(6, 3)):  # the same objects, field after field
        game = Game(task, 0, first_field=f)
        eps = []
        game.run([team], POLICY_EXTERNAL, lambda ep: (eps.append(ep), len(eps) < q)[1])
        expected.append([(e.start, e.end, e.reason) for e in eps])
    assert as_tuples(play_fields(task, 0, 6, 3, team=[Cycler() for _ in range(3)])) == expected


def test_summary_interval_is_a_t_interval_over_field_means():
    d = np.array([10, 20, 30, 40, 50, 70], dtype=np.int64)  # cycles
    f = np.array([0, 0, 1, 1, 2, 2])
    s = Summary.of("x", d, np.array(list("otoooo")), f)
    means = np.array([1.5, 3.5, 6.0])
    assert s.fields == 3 and s.interval == "fields"
    assert s.mean_s == pytest.approx(d.mean() / 10)
    assert s.field_sd_s == pytest.approx(means.std(ddof=1))
    assert s.ci95_s == pytest.approx(t95(2) * means.std(ddof=1) / math.sqrt(3))
    one = Summary.of("x", d, np.array(list("otoooo")))
    assert one.fields == 1 and one.interval == "episodes"
    assert one.ci95_s == pytest.approx(1.96 * (d / 10).std(ddof=1) / math.sqrt(6))
    assert "t over 3 field means" in s.line() and "see-phase draw is not counted" in one.line()


def test_interval_over_fields_covers_the_pooled_mean_about_95_percent():
    """Always-hold keepers, 3v2 unrestricted: 100 seeds, each an evaluation of 200 episodes. With 20
    fields the interval covers the pooled mean of all 100 x 200 episodes in about 95% of the seeds
    (tolerance: 88%-99%, about 3 binomial sd; 94% measured); the per-episode interval of a one-field
    evaluation (the protocol before) covers it far less often (< 80%; 66% measured), since each field
    keeps its see phases (spec §7.2). Measured under profile classic, version 0 (the default then)."""
    task = TaskSpec(profile="classic", version=0, perception="unrestricted")
    seeds = range(100)

    def summaries(fields):
        out = []
        for seed in seeds:
            per_field = play_fields(task, seed, 200, fields, policy=POLICY_ALWAYS_HOLD)
            d = np.array([e.duration for eps in per_field for e in eps])
            f = np.array([e.field for eps in per_field for e in eps])
            out.append((Summary.of(task.name, d, np.array(["t"] * len(d)), f), d))
        return out

    many, one = summaries(20), summaries(1)
    pooled = np.concatenate([d for _, d in many]).mean() / 10.0
    cover_many = np.mean([abs(s.mean_s - pooled) <= s.ci95_s for s, _ in many])
    pooled_one = np.concatenate([d for _, d in one]).mean() / 10.0
    cover_one = np.mean([abs(s.mean_s - pooled_one) <= s.ci95_s for s, _ in one])
    assert 0.88 <= cover_many <= 0.99, cover_many
    assert cover_one < 0.80, cover_one


def test_eval_cli_writes_fields(tmp_path, capsys):
    out = tmp_path / "ev"
    assert main(["eval", "task.perception=narrow", "algorithm=handcoded", "episodes=10", "fields=4", "seed=3",
                 f"out={out}", "progress=false"]) == 0
    meta = json.loads((out / "run.json").read_text())
    seeds = field_seeds(3, 4)
    assert [f["seed"] for f in meta["fields"]] == [int(s) for s in seeds]
    assert [f["episodes"] for f in meta["fields"]] == [3, 3, 2, 2]
    df = pd.read_parquet(out / "episodes.parquet")
    assert list(df["field"]) == [0, 0, 0, 1, 1, 1, 2, 2, 3, 3]
    assert list(df["field_episode"]) == [1, 2, 3, 1, 2, 3, 1, 2, 1, 2]
    for f in meta["fields"]:
        assert f["mean_s"] == pytest.approx(df[df.field == f["field"]].duration.mean() / 10)
    # each field re-run alone from its seed gives its episodes
    task = TaskSpec(perception="narrow")
    for f, q in enumerate([3, 3, 2, 2]):
        assert [end - start for start, end, _ in alone(task, 3, f, q)] == list(df[df.field == f].duration)
    # one merged .kwy log: numbered 1.., each episode starts where the previous one ended
    log = read_kwy(out / "episodes.kwy").episodes
    assert list(log["episode"]) == list(range(1, 11))
    assert list(log["duration"]) == list(df["duration"])
    assert list(log["start"][1:]) == list(log["end"][:-1]) and log["start"][0] == 0
    assert meta["summary"]["fields"] == 4 and meta["summary"]["interval"] == "fields"
    assert "10 episodes on 4 fields" in capsys.readouterr().out


@pytest.mark.parametrize("value, why", [("0", "fields: 0 is not allowed; allowed: integers 1..10"),
                                        ("11", "fields: 11 is not allowed; allowed: integers 1..10"),
                                        ("2.5", "fields"), ("many", "fields")])
def test_eval_refuses_bad_fields(tmp_path, capsys, value, why):
    out = tmp_path / "ev"
    assert main(["eval", "episodes=10", f"fields={value}", f"out={out}", "progress=false"]) == 2
    err = capsys.readouterr().err.strip()
    assert why in err and len(err.splitlines()) == 1
    assert not out.exists()


def test_train_and_tune_refuse_bad_field_counts(tmp_path, capsys):
    out = tmp_path / "tr"
    assert main(["train", "budget.episodes=5", "eval_episodes=4", "eval_fields=5", f"out={out}", "progress=false"]) == 2
    assert "eval_fields: 5 is not allowed; allowed: integers 1..4" in capsys.readouterr().err
    assert not out.exists()
    assert main(["tune", "screen_episodes=10", "fields=0", f"out={out}", "progress=false"]) == 2
    assert "fields: 0 is not allowed" in capsys.readouterr().err
    assert not out.exists()


def test_train_frozen_evaluations_play_the_evaluation_fields(tmp_path):
    out = tmp_path / "tr"
    assert main(["train", "task.perception=full", "budget.episodes=30", "eval_every_sim_hours=0.01",
                 "eval_episodes=6", "eval_fields=3", f"out={out}", "progress=false"]) == 0
    ev = pd.read_parquet(out / "evaluations.parquet")
    first = ev[ev.evaluation == 1]
    assert list(first["field"]) == [0, 0, 1, 1, 2, 2]
    meta = json.loads((out / "run.json").read_text())
    assert meta["last_evaluation"]["fields"] == 3 and meta["last_evaluation"]["episodes"] == 6


def test_leaderboard_eval_row_of_one_run_has_the_field_interval(tmp_path):
    out = tmp_path / "ev"
    assert main(["eval", "algorithm=always_hold", "episodes=40", "fields=8", f"out={out}", "progress=false"]) == 0
    runs, _, _ = collect([str(out)])
    row = leaderboard(runs, bootstrap=100).iloc[0]
    s = json.loads((out / "run.json").read_text())["summary"]
    assert row["fields"] == 8
    assert row["ci_low"] == pytest.approx(s["mean_s"] - s["ci95_s"])
    assert row["ci_high"] == pytest.approx(s["mean_s"] + s["ci95_s"])


def test_field_spread_table_of_committed_benchmarks(capsys):
    """docs/evaluation.md's spread table: from results/study/benchmarks (handcoded, 20 fields x 500 episodes)."""
    from pathlib import Path

    from keepaway_bench.analysis.field_spread import main as spread_main, spread

    root = Path(__file__).resolve().parents[2] / "results" / "study" / "benchmarks"
    rows = [spread(root / str(k)) for k in (6, 7, 8)]
    assert [r["task"].split("/")[-1] for r in rows] == ["full", "unrestricted", "narrow"]
    for k, r in zip((6, 7, 8), rows):
        df = pd.read_parquet(root / str(k) / "episodes.parquet")
        means = df.groupby("field")["duration"].mean() / 10
        assert r["fields"] == 20 and r["field_sd_s"] == pytest.approx(means.std(ddof=1))
        assert r["min_s"] == pytest.approx(means.min()) and r["max_s"] == pytest.approx(means.max())
    # the see phases (§7.2): the noisy modes' fields differ by more than their episodes explain
    assert rows[2]["field_sd_s"] > 3 * rows[2]["expected_sd_s"] and rows[1]["field_sd_s"] > 1.5 * rows[1]["expected_sd_s"]
    assert spread_main([str(root / "6")]) == 0 and "| 3v2-20x20/classic/full | handcoded |" in capsys.readouterr().out
    assert spread_main([str(root)]) == 2 and "not a run folder" in capsys.readouterr().err
