"""The learner registry (algorithms/base.py): capability flags, framework learners (SB3 DQN / PPO) trained by
the same runner into the same run folder, and `keepaway-bench eval run=<folder>` of saved agents."""

import json
import shutil
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

from keepaway_bench.algorithms import registry
from keepaway_bench.cli import main
from keepaway_bench.experiment.agents import load_agents
from keepaway_bench.experiment.evaluate import EVAL_FIELD
from keepaway_bench.task import ConfigError, TaskSpec

FULL = ["task.perception=full", "progress=false"]


def _train(train_tiny, out, name, *extra):
    train_tiny(out, name, *extra, hours=0.03, seed=5)
    return json.loads((out / "run.json").read_text())


@pytest.fixture(scope="module")
def sb3_runs(tmp_path_factory, train_tiny):
    root = tmp_path_factory.mktemp("sb3")
    return {name: (root / name, _train(train_tiny, root / name, name)) for name in ("dqn", "ppo")}


def test_the_registry_lists_every_learner_with_its_flags():
    reg = registry.load_all()
    assert {"random", "always_hold", "handcoded", "sarsa", "dqn", "ppo"} <= set(reg)
    assert [n for n, e in sorted(reg.items()) if not e.learner][:4] == ["always_hold", "handcoded", "handcoded_tuned", "random"]
    assert reg["sarsa"].independent and reg["sarsa"].shared and not reg["sarsa"].needs_torch
    for name in ("dqn", "ppo"):
        e = reg[name]
        assert e.learner and e.needs_torch and e.shared and not e.independent and e.owns_loop
    assert reg["ppo"].on_policy and not reg["dqn"].on_policy
    assert reg["sarsa"].sharing(None) == "independent" and reg["dqn"].sharing(None) == "shared"


def test_an_unknown_algorithm_lists_the_registered_ones():
    with pytest.raises(KeyError, match="'nope' is unknown; registered: always_hold, dqn, handcoded, handcoded_tuned, ippo, mappo, ppo, "
                                       "random, sarsa, torchrl_dqn, torchrl_ppo"):
        registry.get("nope")


@pytest.mark.parametrize("args, message", [
    (["algorithm=dqn", "agents=independent"], "agents: 'dqn' does not support 'independent' keepers; allowed: shared"),
    (["algorithm=ppo", "agents=independent"], "agents: 'ppo' does not support 'independent' keepers; allowed: shared"),
    (["algorithm=sarsa", "agents=team"], "agents: 'team' is unknown; allowed: independent, shared"),
    (["algorithm=dqn", "algorithm.learning_rate=-1"], "algorithm.learning_rate: -1 is out of range; allowed: finite numbers > 0"),
    (["algorithm=ppo", "algorithm.net_arch=[]"], "algorithm.net_arch: [] is not allowed"),
    (["algorithm=ppo", "algorithm.gamma=1.5"], "algorithm.gamma: 1.5 is out of range; allowed: a number in [0, 1]"),
])
def test_impossible_pairings_and_bad_learner_settings_are_refused_before_training(tmp_path, capsys, args, message):
    out = tmp_path / "run"
    assert main(["train", *FULL, "budget.sim_hours=0.01", f"out={out}", *args]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1
    assert not out.exists()  # refused before a run folder is made


def test_registering_a_name_twice_or_a_learner_without_keepers_is_an_error():
    with pytest.raises(ValueError, match="already registered"):
        registry.register("sarsa", object, object)
    with pytest.raises(ValueError, match="neither independent nor shared"):
        registry.register("nobody", object, object, independent=False, shared=False)
    with pytest.raises(ValueError, match="config class object is not allowed; allowed: a dataclass derived from "
                                         "keepaway_bench.algorithms.base.AlgorithmConfig"):
        registry.register("nobody", object, object)
    assert "nobody" not in registry.REGISTRY


def test_listing_the_algorithms_imports_no_implementation():
    code = ("import sys; from keepaway_bench.algorithms import registry; "
            "print(registry.benchmark_policies(), 'keepaway_bench.algorithms.sb3' in sys.modules, "
            "'keepaway_bench.algorithms.sarsa' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "['always_hold', 'handcoded', 'handcoded_tuned', 'random'] False False"


@pytest.mark.parametrize("name", ["dqn", "ppo"])
def test_sb3_learner_leaves_a_complete_run_folder(sb3_runs, name):
    out, meta = sb3_runs[name]
    assert meta["status"] == "complete" and meta["algorithm"] == name and meta["command"] == "train"
    df = pd.read_parquet(out / "episodes.parquet")
    assert df["duration"].sum() == meta["cycles"] >= 0.03 * 36000
    assert df["sim_hours"].iloc[-2] < 0.03 <= df["sim_hours"].iloc[-1]  # stops at the first episode past the budget
    assert df["episode"].tolist() == list(range(1, len(df) + 1))
    assert (df["start"].to_numpy()[1:] == df["end"].to_numpy()[:-1]).all()  # the run's own clock
    kwy = [line for line in (out / "episodes.kwy").read_text().splitlines() if not line.startswith("#")]
    assert len(kwy) == len(df) and kwy[-1].split("\t")[4] == df["reason"].iloc[-1]
    assert meta["decisions"] > len(df) and meta["decisions_per_s"] > 0
    assert sorted(p.name for p in (out / "checkpoint").iterdir()) == ["policy.json", "policy.pt", "state.json"]
    assert json.loads((out / "checkpoint" / "state.json").read_text())["episodes"] == len(df)
    assert (out / "curve.png").read_bytes()[:4] == b"\x89PNG"


def test_dqn_with_the_same_seed_plays_the_same_episodes(sb3_runs, tmp_path, train_tiny):
    out, _ = sb3_runs["dqn"]
    _train(train_tiny, tmp_path / "again", "dqn")
    cols = ["duration", "reason"]
    assert pd.read_parquet(out / "episodes.parquet")[cols].equals(pd.read_parquet(tmp_path / "again" / "episodes.parquet")[cols])


def test_an_episode_budget_is_met_exactly_with_many_fields(tmp_path, tiny_learner_settings):
    out = tmp_path / "run"
    assert main(["train", "algorithm=ppo", *FULL, "budget.sim_hours=null", "budget.episodes=25", *tiny_learner_settings["ppo"],
                 "algorithm.n_envs=8", f"out={out}"]) == 0
    assert len(pd.read_parquet(out / "episodes.parquet")) == 25


@pytest.mark.parametrize("name", ["dqn", "ppo"])
def test_eval_run_evaluates_the_saved_agent_on_the_evaluation_fields(sb3_runs, tmp_path, name):
    run, _ = sb3_runs[name]
    ev = [tmp_path / "a", tmp_path / "b"]
    for out in ev:
        assert main(["eval", f"run={run}", "episodes=15", "progress=false", f"out={out}"]) == 0
    meta = json.loads((ev[0] / "run.json").read_text())
    assert meta["status"] == "complete" and meta["algorithm"] == name and meta["first_field"] == EVAL_FIELD
    assert meta["trained"]["run"] == str(run) and meta["config"]["task"]["perception"] == "full"
    a, b = (pd.read_parquet(p / "episodes.parquet").drop(columns="wall_s") for p in ev)
    assert len(a) == 15 and a.equals(b)  # greedy and fixed evaluation fields: the same episodes


def test_eval_run_of_sarsa_agents_is_greedy_and_repeatable(tmp_path):
    run = tmp_path / "sarsa"
    assert main(["train", "algorithm=sarsa", *FULL, "budget.sim_hours=0.05", f"out={run}"]) == 0
    task, entry, agents, trained = load_agents(run)
    assert entry.name == "sarsa" and len(agents) == 3 and all(a.st[5] == 0.0 for a in agents)  # learning off
    from keepaway_bench.algorithms.sarsa.agent import weights_in

    theta = weights_in(run / "checkpoint" / "keeper_2.npz")
    assert np.array_equal(agents[1].theta, theta) and np.count_nonzero(theta) > 0
    outs = [tmp_path / "e1", tmp_path / "e2"]
    for out in outs:
        assert main(["eval", f"run={run}", "episodes=10", "progress=false", f"out={out}"]) == 0
    assert (outs[0] / "episodes.kwy").read_bytes() == (outs[1] / "episodes.kwy").read_bytes()


def test_eval_run_refuses_other_settings_missing_runs_and_checkpoints_of_another_task(sb3_runs, tmp_path, capsys):
    run, _ = sb3_runs["dqn"]
    assert main(["eval", f"run={run}", "algorithm=random", f"out={tmp_path / 'x'}"]) == 2
    assert "remove 'algorithm=random'" in capsys.readouterr().err
    assert main(["eval", f"run={tmp_path / 'missing'}", f"out={tmp_path / 'x'}"]) == 2
    assert "is not a train run folder" in capsys.readouterr().err
    # a 4v3 model copied into the 3v2 run: refused by the checkpoint's task, then by the model's own shapes
    other = tmp_path / "4v3"
    assert main(["train", "algorithm=dqn", "task=4v3", *FULL, "budget.sim_hours=0.005", f"out={other}"]) == 0
    mixed = tmp_path / "mixed"
    shutil.copytree(run, mixed)
    for name in ("policy.pt", "policy.json"):
        shutil.copy(other / "checkpoint" / name, mixed / "checkpoint" / name)
    shutil.copy(other / "checkpoint" / "state.json", mixed / "checkpoint" / "state.json")
    assert main(["eval", f"run={mixed}", f"out={tmp_path / 'y'}"]) == 2
    assert "was written for task '4v3-30x30/modern/full/v1', the run is '3v2-20x20/modern/full/v1'" in capsys.readouterr().err
    shutil.copy(run / "checkpoint" / "state.json", mixed / "checkpoint" / "state.json")
    with pytest.raises(ConfigError, match=r"trained for another task \(observations \(19,\), 4 actions\)"):
        load_agents(mixed)
    shutil.copy(run / "checkpoint" / "policy.json", mixed / "checkpoint" / "policy.json")
    (mixed / "checkpoint" / "policy.pt").write_bytes(b"not a zip")
    assert main(["eval", f"run={mixed}", f"out={tmp_path / 'z'}"]) == 2
    assert "policy.pt is missing or not a dqn network" in capsys.readouterr().err
    assert not (tmp_path / "y").exists() and not (tmp_path / "z").exists()


def test_resume_of_a_complete_framework_run_is_refused(sb3_runs, capsys):
    run, _ = sb3_runs["ppo"]
    before = (run / "episodes.kwy").read_bytes()
    assert main(["train", f"resume={run}"]) == 2
    assert "is complete; nothing to resume" in capsys.readouterr().err
    assert (run / "episodes.kwy").read_bytes() == before


def test_frozen_evaluations_of_a_framework_learner(tmp_path, train_tiny):
    out = tmp_path / "run"
    _train(train_tiny, out, "dqn", "eval_every_sim_hours=0.01", "eval_episodes=3")
    ev = pd.read_parquet(out / "evaluations.parquet")
    assert ev.groupby("evaluation").size().tolist() == [3, 3, 3]  # at 0.01, 0.02 h and at the end (0.03 h)
    assert TaskSpec(perception="full").name == json.loads((out / "run.json").read_text())["task"]


@pytest.mark.parametrize("name", sorted(n for n, e in registry.load_all().items() if e.learner))
def test_every_registered_learner_trains_and_its_saved_agent_evaluates(tmp_path, train_tiny, name):
    """Smoke test over the whole registry (a learner registered later is covered without a new test)."""
    run = tmp_path / "run"
    train_tiny(run, name)
    meta = json.loads((run / "run.json").read_text())
    assert meta["status"] == "complete" and meta["decisions"] > 0 and (run / "checkpoint" / "state.json").exists()
    assert pd.read_parquet(run / "episodes.parquet")["duration"].sum() == meta["cycles"] >= 360
    assert main(["eval", f"run={run}", "episodes=3", "progress=false", f"out={tmp_path / 'eval'}"]) == 0
    assert len(pd.read_parquet(tmp_path / "eval" / "episodes.parquet")) == 3
