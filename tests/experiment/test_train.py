"""keepaway-bench train: run folder, budgets, checkpoints and resume, bad input (docs/training.md)."""

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from keepaway_bench.algorithms.sarsa.agent import weights_in
from keepaway_bench.cli import main
from keepaway_bench.experiment import train as train_mod
from keepaway_bench.experiment.agents import load_agents

TINY = ["task.perception=full", "algorithm=sarsa", "budget.sim_hours=null", "budget.episodes=120", "seed=3",
        "progress=false", "checkpoint_every_sim_hours=0.05", "eval_every_sim_hours=0.04", "eval_episodes=4"]


def test_train_writes_a_complete_run_folder(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["train", *TINY, "task.profile=classic", "task.version=0", f"out={out}"]) == 0  # the names below
    assert "sarsa on 3v2-20x20/classic/full" in capsys.readouterr().out
    meta = json.loads((out / "run.json").read_text())
    assert meta["status"] == "complete" and meta["command"] == "train" and meta["episodes"] == 120
    assert meta["task"] == "3v2-20x20/classic/full" and meta["algorithm"] == "sarsa" and meta["env_version"] == "v0"
    df = pd.read_parquet(out / "episodes.parquet")
    assert len(df) == 120 and df["duration"].sum() == meta["cycles"]
    assert np.allclose(df["sim_hours"].to_numpy(), df["duration"].cumsum().to_numpy() / 36000)
    assert (out / "curve.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    ev = pd.read_parquet(out / "evaluations.parquet")
    assert list(ev.columns) == ["sim_hours", "evaluation", "field", "episode", "duration", "reason"]
    counts = ev.groupby("evaluation").size()
    assert len(counts) >= 2 and (counts == 4).all()
    hours = ev.groupby("evaluation")["sim_hours"].first().to_numpy()
    assert np.all(hours >= 0.04 * np.arange(1, len(hours) + 1)) and np.all(np.diff(hours) > 0)
    assert meta["last_evaluation"]["episodes"] == 4
    assert sorted(p.name for p in (out / "checkpoint").iterdir()) == [
        "game.npz", "keeper_1.npz", "keeper_2.npz", "keeper_3.npz", "state.json"]
    kwy = (out / "episodes.kwy").read_text().splitlines()
    assert len([line for line in kwy if not line.startswith("#")]) == 120


def test_simulated_hours_budget_stops_at_the_first_episode_past_it(tmp_path):
    out = tmp_path / "run"
    args = [a for a in TINY if not a.startswith("budget.")] + ["budget.sim_hours=0.1", f"out={out}"]
    assert main(["train", *args]) == 0
    df = pd.read_parquet(out / "episodes.parquet")
    assert df["sim_hours"].iloc[-1] >= 0.1 > df["sim_hours"].iloc[-2]


def test_learning_changes_the_weights_and_is_deterministic(tmp_path):
    runs = []
    for name in ("a", "b"):
        assert main(["train", *TINY, f"out={tmp_path / name}"]) == 0
        runs.append(tmp_path / name)
    assert (runs[0] / "episodes.kwy").read_bytes() == (runs[1] / "episodes.kwy").read_bytes()
    assert np.count_nonzero(weights_in(runs[0] / "checkpoint" / "keeper_1.npz")) > 0


def test_a_run_killed_at_a_checkpoint_and_resumed_equals_the_uninterrupted_run(tmp_path, monkeypatch):
    whole = tmp_path / "whole"
    v0 = ["task.profile=classic", "task.version=0"]  # the dynamics of a package 0.1.0 run folder (below)
    assert main(["train", *TINY, *v0, f"out={whole}"]) == 0

    killed = tmp_path / "killed"
    original = train_mod.Trainer.checkpoint
    calls = {"n": 0}

    def checkpoint_then_die(self):
        original(self)
        calls["n"] += 1
        if calls["n"] == 2:
            raise KeyboardInterrupt  # the process dies right after its second checkpoint

    monkeypatch.setattr(train_mod.Trainer, "checkpoint", checkpoint_then_die)
    assert main(["train", *TINY, *v0, f"out={killed}"]) == 130
    monkeypatch.setattr(train_mod.Trainer, "checkpoint", original)
    started = json.loads((killed / "run.json").read_text())
    assert started["status"] == "interrupted" and started["env_version"] == "v0"
    # as a run folder started before run.json had env_version and the task its version (package 0.1.0, when
    # version 0 was the only one): the resume plays version 0 and adds env_version
    del started["env_version"]
    del started["config"]["task"]["version"]
    (killed / "run.json").write_text(json.dumps(started))
    state = json.loads((killed / "checkpoint" / "state.json").read_text())
    assert 0 < state["episodes"] < 120

    assert main(["train", f"resume={killed}", "progress=false"]) == 0
    assert (killed / "episodes.kwy").read_bytes() == (whole / "episodes.kwy").read_bytes()
    cols = ["episode", "start", "end", "duration", "reason", "sim_hours"]
    pd.testing.assert_frame_equal(pd.read_parquet(killed / "episodes.parquet")[cols],
                                  pd.read_parquet(whole / "episodes.parquet")[cols])
    for k in (1, 2, 3):
        assert np.array_equal(weights_in(killed / "checkpoint" / f"keeper_{k}.npz"),
                              weights_in(whole / "checkpoint" / f"keeper_{k}.npz"))
    meta = json.loads((killed / "run.json").read_text())
    assert meta["status"] == "complete" and len(meta["resumed_at"]) == 1 and meta["env_version"] == "v0"


@pytest.mark.parametrize("args,message", [
    (["algorithm=sarsaa"], "Could not find 'algorithm/sarsaa'; allowed: always_hold, dqn, dqn_tuned, handcoded, "
                           "handcoded_tuned, ippo, mappo, ppo, ppo_tuned, random, sarsa"),
    (["algorithm=handcoded"], "'handcoded' does not learn"),
    (["budget.sim_hours=-1"], "budget.sim_hours: -1.0 is not allowed"),
    (["budget.sim_hours=null", "budget.episodes=0"], "budget.episodes: 0 is not allowed"),
    (["budget.sim_hours=null"], "budget: give budget.sim_hours or budget.episodes"),
    (["algorithm.alpha=-0.1"], "algorithm.alpha: -0.1 is out of range; allowed: a number > 0"),
    (["algorithm.tile_widths=cubic"], "algorithm.tile_widths: 'cubic' is unknown; allowed: keepaway06, linear"),
    (["algorithm.learning_rate=0.1"], "Could not override 'algorithm.learning_rate'"),
    (["checkpoint_every_sim_hours=0"], "checkpoint_every_sim_hours: 0.0 is not allowed"),
])
def test_bad_train_input_is_one_line_and_writes_nothing(tmp_path, capsys, args, message):
    out = tmp_path / "run"
    assert main(["train", "progress=false", f"out={out}", *args]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1
    assert not out.exists()


def test_eval_refuses_a_learner(tmp_path, capsys):
    assert main(["eval", "algorithm=sarsa", f"out={tmp_path / 'e'}", "progress=false"]) == 2
    assert "'sarsa' learns; train it with keepaway-bench train" in capsys.readouterr().err


def test_resume_refuses_bad_folders_and_changed_settings_and_overwrites_nothing(tmp_path, capsys):
    assert main(["train", "resume=" + str(tmp_path / "nothing"), "progress=false"]) == 2
    assert "is not a train run folder" in capsys.readouterr().err
    run = tmp_path / "run"
    assert main(["train", *TINY, f"out={run}"]) == 0
    assert main(["train", f"resume={run}", "task=4v3"]) == 2
    assert "a resumed run keeps its own configuration; remove 'task=4v3'" in capsys.readouterr().err
    _as_interrupted(run)
    before = {p.name: p.read_bytes() for p in run.iterdir() if p.is_file()}
    (run / "checkpoint" / "game.npz").write_bytes(b"not an npz file")
    assert main(["train", f"resume={run}", "progress=false"]) == 2
    err = capsys.readouterr().err
    assert "resume: the checkpoint in" in err and "is missing or corrupt" in err and err.count("\n") == 1
    assert {p.name: p.read_bytes() for p in run.iterdir() if p.is_file()} == before


@pytest.mark.parametrize("mode, state_vars", [("full", "all"), ("unrestricted", "all"), ("full", "all+rand2"),
                                               ("unrestricted", "drop:lane_dist")])
def test_fused_path_equals_the_generic_path(tmp_path, mode, state_vars):
    """§13: the fused simulator+Sarsa loop makes the same decisions, rewards and updates as the Python
    interface: identical episodes and identical learner state (weights, hash table, traces, streams),
    also with a subset of the state variables or irrelevant random ones (§15.2 S4)."""
    runs = {}
    for fused in ("true", "false"):
        out = tmp_path / fused
        args = [a for a in TINY if not a.startswith("task.")] + [f"task.perception={mode}", f"fused={fused}", f"out={out}",
                                                                 f"algorithm.state_vars={state_vars}"]
        assert main(["train", *args]) == 0
        runs[fused] = out
    assert (runs["true"] / "episodes.kwy").read_bytes() == (runs["false"] / "episodes.kwy").read_bytes()
    for k in (1, 2, 3):
        with np.load(runs["true"] / "checkpoint" / f"keeper_{k}.npz") as a, \
                np.load(runs["false"] / "checkpoint" / f"keeper_{k}.npz") as b:
            assert a.files == b.files and all(np.array_equal(a[f], b[f]) for f in a.files)
    with np.load(runs["true"] / "checkpoint" / "game.npz") as a, np.load(runs["false"] / "checkpoint" / "game.npz") as b:
        for f in a.files:
            if f.startswith("world_"):
                assert np.array_equal(a[f], b[f]), f


def test_frozen_evaluation_leaves_training_unchanged(tmp_path):
    """Evaluation mode (§12.2: greedy, no updates) on fixed evaluation fields: training with evaluations gives
    the same training episodes and weights as training without; every evaluation plays the same start states."""
    runs = {}
    for name, every in (("with", "0.04"), ("without", "null")):
        out = tmp_path / name
        args = [a for a in TINY if not a.startswith("eval_every")] + [f"eval_every_sim_hours={every}", f"out={out}"]
        assert main(["train", *args]) == 0
        runs[name] = out
    assert (runs["with"] / "episodes.kwy").read_bytes() == (runs["without"] / "episodes.kwy").read_bytes()
    assert not (runs["without"] / "evaluations.parquet").exists()
    with np.load(runs["with"] / "checkpoint" / "keeper_1.npz") as a, np.load(runs["without"] / "checkpoint" / "keeper_1.npz") as b:
        assert np.array_equal(a["weights"], b["weights"]) and np.array_equal(a["slots"], b["slots"])
        assert np.array_equal(a["rng"], b["rng"])


def test_evaluations_replay_the_same_evaluation_fields(tmp_path):
    """Two evaluations of unchanged learners give the same episodes: the evaluation fields are fixed."""
    from keepaway_bench.experiment.config import compose_config, to_container

    cfg = to_container(compose_config("train", [a for a in TINY if not a.startswith("progress")] + ["progress=false"]))
    trainer = train_mod.Trainer(cfg, tmp_path / "unused")
    trainer.evaluate()
    trainer.evaluate()
    ev = train_mod.evaluations_frame(trainer.eval_rows)
    first, second = (ev[ev["evaluation"] == k][["duration", "reason"]].to_numpy().tolist() for k in (1, 2))
    assert len(first) == 4 and first == second


def test_shared_agents_train_fused_equals_generic(tmp_path):
    """agents=shared: every keeper's checkpoint holds the same weights, and the fused path still equals
    the Python path (the same decisions too)."""
    runs = {}
    for fused in ("true", "false"):
        out = tmp_path / fused
        assert main(["train", *TINY, "agents=shared", f"fused={fused}", f"out={out}"]) == 0
        runs[fused] = out
    assert (runs["true"] / "episodes.kwy").read_bytes() == (runs["false"] / "episodes.kwy").read_bytes()
    decisions = [json.loads((runs[f] / "run.json").read_text())["decisions"] for f in ("true", "false")]
    assert decisions[0] == decisions[1] > 120
    thetas = []
    for k in (1, 2, 3):
        with np.load(runs["true"] / "checkpoint" / f"keeper_{k}.npz") as a, \
                np.load(runs["false"] / "checkpoint" / f"keeper_{k}.npz") as b:
            assert all(np.array_equal(a[f], b[f]) for f in a.files)
        thetas.append(weights_in(runs["true"] / "checkpoint" / f"keeper_{k}.npz"))
    assert np.count_nonzero(thetas[0]) > 0 and all(np.array_equal(thetas[0], t) for t in thetas[1:])


def _as_interrupted(run: Path) -> None:
    """run.json of a run cut off (a complete run has nothing to resume)."""
    meta = json.loads((run / "run.json").read_text())
    (run / "run.json").write_text(json.dumps({**meta, "status": "interrupted"}))


def test_resume_refuses_a_truncated_learner_file(tmp_path, capsys):
    run = tmp_path / "run"
    assert main(["train", *TINY, f"out={run}"]) == 0
    _as_interrupted(run)
    path = run / "checkpoint" / "keeper_2.npz"
    path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])
    meta_before = (run / "run.json").read_bytes()
    assert main(["train", f"resume={run}", "progress=false"]) == 2
    assert "is missing or corrupt (BadZipFile" in capsys.readouterr().err
    assert (run / "run.json").read_bytes() == meta_before


# -- fixed teammates (spec §15.2 S6) --------------------------------------------------------------
PT = ["task.perception=full", "algorithm=sarsa", "budget.sim_hours=0.02", "seed=2", "progress=false"]


def test_one_learner_beside_pretrained_frozen_teammates(tmp_path):
    """teammates=pretrained:<h>: the teammates' run (every keeper learning, same config and seed) is
    trained first into teammates/, the same run as a standalone one; then keeper 1 learns from scratch
    beside its frozen keepers 2 and 3, in the fused path as in the generic one."""
    runs = {}
    for fused in ("true", "false"):
        runs[fused] = tmp_path / fused
        assert main(["train", *PT, "teammates=pretrained:0.02", f"fused={fused}", f"out={runs[fused]}"]) == 0
    alone = tmp_path / "alone"
    assert main(["train", *PT, f"out={alone}"]) == 0
    out = runs["true"]
    assert (out / "teammates" / "episodes.kwy").read_bytes() == (alone / "episodes.kwy").read_bytes()
    assert (out / "episodes.kwy").read_bytes() == (runs["false"] / "episodes.kwy").read_bytes()
    assert (out / "episodes.kwy").read_bytes() != (alone / "episodes.kwy").read_bytes()
    meta = json.loads((out / "run.json").read_text())
    assert meta["status"] == "complete" and meta["teammates"].startswith("frozen sarsa after 0.02")
    assert sorted(p.name for p in (out / "checkpoint").iterdir()) == ["game.npz", "keeper_1.npz", "state.json"]
    assert not np.array_equal(weights_in(out / "checkpoint" / "keeper_1.npz"),
                              weights_in(alone / "checkpoint" / "keeper_1.npz"))
    task, _, agents, _ = load_agents(out)  # keeper 1 from the run, keepers 2-3 from teammates/
    _, _, pre, _ = load_agents(out / "teammates")
    for k in (1, 2):
        assert np.array_equal(agents[k].theta, pre[k].theta) and agents[k].st[5] == 0.0  # frozen: learning off


def test_one_learner_beside_handcoded_teammates_and_its_frozen_eval(tmp_path):
    out = tmp_path / "run"
    assert main(["train", *PT, "teammates=handcoded", f"out={out}"]) == 0
    meta = json.loads((out / "run.json").read_text())
    assert meta["teammates"] == "handcoded" and meta["config"]["teammates"] == "handcoded"
    _, _, agents, _ = load_agents(out)
    assert type(agents[0]).__name__ == "SarsaAgent" and [type(a).__name__ for a in agents[1:]] == ["HandCodedAgent"] * 2
    ev = tmp_path / "eval"
    assert main(["eval", f"run={out}", "episodes=5", "progress=false", f"out={ev}"]) == 0
    assert len(pd.read_parquet(ev / "episodes.parquet")) == 5


@pytest.mark.parametrize("extra, message", [
    (["teammates=sarsa"], "teammates: 'sarsa' learns; allowed: null, a benchmark policy (always_hold, handcoded"),
    (["teammates=pretrained:x"], "teammates: 'pretrained:x' is not allowed; allowed: pretrained:<hours> with hours > 0"),
    (["teammates=no/such/run"], "teammates: 'no/such/run' is not allowed; allowed: null, a benchmark policy"),
    (["teammates=handcoded", "agents=shared"], "agents: shared weights and fixed teammates exclude each other"),
    (["teammates=handcoded", "algorithm=dqn"], "teammates: 'dqn' trains inside its framework"),
])
def test_bad_teammates_are_one_line_and_no_folder(tmp_path, capsys, extra, message):
    _assert_refused(tmp_path, capsys, PT, extra, message)


def _assert_refused(tmp_path, capsys, base, extra, message):
    """train with ``base`` (its algorithm replaced by one in ``extra``) and ``extra``: exit 2, one line
    starting with ``message``, no run folder."""
    out = tmp_path / "run"
    args = [a for a in base if not (a.startswith("algorithm=") and any(e.startswith("algorithm=") for e in extra))]
    assert main(["train", *args, *extra, f"out={out}"]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"error: {message}") and err.count("\n") == 1 and not out.exists()


def test_teammates_of_another_task_are_refused(tmp_path, capsys):
    source = tmp_path / "src"
    v0 = ["task.profile=classic", "task.version=0"]  # the names below
    assert main(["train", *PT, *v0, "budget.sim_hours=0.005", f"out={source}"]) == 0
    capsys.readouterr()
    assert main(["train", *PT, *v0, "task.perception=narrow", f"teammates={source}", f"out={tmp_path / 'run'}"]) == 2
    assert capsys.readouterr().err == (f"error: teammates: '{source}' was trained on 3v2-20x20/classic/full; this run "
                                       "is 3v2-20x20/classic/narrow\n")


# -- transfer from another task (spec §15.2 S7) ---------------------------------------------------
TR = ["task=4v3", "task.perception=full", "algorithm=sarsa", "budget.sim_hours=0.02", "seed=1", "progress=false"]


def test_init_from_a_3v2_source_trained_first(tmp_path):
    """init_from=3v2:<h>: the source (this config on 3v2 20x20) is trained into source/, the same run as a
    standalone one; the 4v3 learners start from its weights, and the run's saved agents load for eval."""
    out = tmp_path / "run"
    assert main(["train", *TR, "init_from=3v2:0.02", f"out={out}"]) == 0
    alone = tmp_path / "alone"
    assert main(["train", "task.perception=full", "budget.sim_hours=0.02", "seed=1", "progress=false", f"out={alone}"]) == 0
    assert (out / "source" / "episodes.kwy").read_bytes() == (alone / "episodes.kwy").read_bytes()
    meta = json.loads((out / "run.json").read_text())
    assert meta["status"] == "complete" and meta["init"].startswith("3v2-20x20 sarsa after 0.02")
    scratch = tmp_path / "scratch"
    assert main(["train", *TR, f"out={scratch}"]) == 0
    assert (out / "episodes.kwy").read_bytes() != (scratch / "episodes.kwy").read_bytes()
    _, _, agents, _ = load_agents(out)
    assert np.array_equal(agents[3].theta, weights_in(out / "checkpoint" / "keeper_4.npz"))
    with np.load(out / "checkpoint" / "keeper_4.npz") as f:
        assert f["widths"].tolist() == agents[3].widths.tolist()
    assert agents[3].widths.tolist() == [2, 2, 3, 3, 2, 3, 3, 2, 3, 3, 3, 3, 3, 4, 4, 4, 10, 10, 10]
    ev = tmp_path / "eval"
    assert main(["eval", f"run={out}", "episodes=4", "progress=false", f"out={ev}"]) == 0


@pytest.mark.parametrize("extra, message", [
    (["init_from=9v9:4"], "init_from: '9v9:4' is not allowed; allowed: <task>:<hours> (e.g. 3v2:40) or a train run folder"),
    (["init_from=3v2:0"], "init_from: '3v2:0' is not allowed; allowed: <task>:<hours> (e.g. 3v2:40) or a train run "
                          "folder with hours > 0"),
    (["init_from=3v2:40", "teammates=handcoded"], "init_from: a transferred team and fixed teammates exclude each other"),
    (["init_from=3v2:40", "algorithm=dqn"], "init_from: 'dqn' has no mapping between tasks; allowed with sarsa"),
])
def test_bad_init_from_is_one_line_and_no_folder(tmp_path, capsys, extra, message):
    _assert_refused(tmp_path, capsys, TR, extra, message)


@pytest.mark.parametrize("name", ["dqn", "ppo", "torchrl_dqn", "torchrl_ppo", "ippo", "mappo"])
def test_a_longer_budget_continues_a_shorter_run_exactly(train_tiny, tmp_path, name):
    """Issue 19: a framework learner's schedules (exploration, learning rate) come from its config, never
    from the budget, so a 0.04-hour run begins with the 0.02-hour run, episode for episode (both learn
    several times within 0.02 hours: conftest's tiny settings)."""
    short = pd.read_parquet(train_tiny(tmp_path / "short", name, hours=0.02) / "episodes.parquet")
    long = pd.read_parquet(train_tiny(tmp_path / "long", name, hours=0.04) / "episodes.parquet")
    cols = ["start", "end", "duration", "reason"]
    assert len(long) > len(short) > 5
    pd.testing.assert_frame_equal(short[cols], long[cols].iloc[:len(short)])
