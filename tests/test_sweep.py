"""Sweeps (`keepaway-bench train -m` / `eval -m`, keepaway_bench/experiment/sweep.py) and the study
configs of configs/study/ at tiny budgets, with the leaderboard built from their folders."""

import json
from pathlib import Path

import pandas as pd
import pytest

from keepaway_bench.cli import main

STUDIES = sorted(p.stem for p in (Path(__file__).parent.parent / "configs" / "study").glob("*.yaml"))
TINY = {  # one seed and a few minutes of simulated time per job (benchmarks is an eval study)
    "benchmarks": ["episodes=5"],
    "learners": ["budget.sim_hours=0.003", "seed=0"],
}


def _jobs(sweep: Path) -> list[dict]:
    return [json.loads((d / "run.json").read_text()) for d in sorted(sweep.iterdir(), key=lambda p: p.name) if d.is_dir()]


def test_a_sweep_job_is_the_same_run_as_a_single_run(tmp_path, capsys):
    sweep = tmp_path / "sweep"
    args = ["task.perception=full", "budget.sim_hours=0.01", "hydra/launcher=basic"]
    assert main(["train", "-m", "seed=0,1", *args, f"hydra.sweep.dir={sweep}"]) == 0
    assert "(2 complete)" in capsys.readouterr().out
    jobs = _jobs(sweep)
    assert [j["seed"] for j in jobs] == [0, 1] and all(j["status"] == "complete" for j in jobs)
    assert (sweep / "multirun.yaml").exists() and sorted(p.name for p in (sweep / "0").iterdir()) == [
        "checkpoint", "curve.png", "episodes.kwy", "episodes.parquet", "run.json"]  # no .hydra/ or log file
    single = tmp_path / "single"
    assert main(["train", "seed=1", "task.perception=full", "budget.sim_hours=0.01", "progress=false", f"out={single}"]) == 0
    assert (single / "episodes.kwy").read_bytes() == (sweep / "1" / "episodes.kwy").read_bytes()


def test_a_bad_override_is_refused_before_anything_runs(tmp_path, capsys):
    sweep = tmp_path / "sweep"
    assert main(["train", "-m", "seed=0,1", "task.perceptio=full", f"hydra.sweep.dir={sweep}"]) == 2
    err = capsys.readouterr().err
    assert "Key 'perceptio' not in 'TaskConfig'" in err and err.count("\n") == 1 and not sweep.exists()
    assert main(["train", "-m", "algorithm=dqn", "agents=independent", f"hydra.sweep.dir={sweep}"]) == 2
    assert "agents: 'dqn' does not support 'independent' keepers" in capsys.readouterr().err and not sweep.exists()
    assert main(["train", "-m", "seed=0,1", f"out={tmp_path / 'x'}"]) == 2
    assert "remove out= / resume=" in capsys.readouterr().err


def test_a_failing_job_is_reported_and_the_others_complete(tmp_path, capsys):
    sweep = tmp_path / "sweep"
    assert main(["train", "-m", "algorithm=sarsa,dqn", "agents=independent", "task.perception=full",
                 "budget.sim_hours=0.005", "hydra/launcher=basic", f"hydra.sweep.dir={sweep}"]) == 2
    captured = capsys.readouterr()
    assert "(1 complete, 1 not complete)" in captured.out
    assert "error: job 1 (algorithm=dqn" in captured.err and f"{sweep / '1'}: no run.json" in captured.err
    assert json.loads((sweep / "0" / "run.json").read_text())["status"] == "complete"


@pytest.mark.parametrize("study", STUDIES)
def test_every_study_runs_end_to_end_at_a_tiny_budget_and_the_leaderboard_builds(tmp_path, capsys, study):
    sweep = tmp_path / study
    command = "eval" if study == "benchmarks" else "train"
    extra = TINY.get(study, ["budget.sim_hours=0.003", "seed=0"])
    assert main([command, "-m", f"+study={study}", *extra, f"hydra.sweep.dir={sweep}"]) == 0
    jobs = _jobs(sweep)
    assert jobs and all(j["status"] == "complete" and j["command"] == command for j in jobs)
    expected = {"vision": 3, "field_size": 3, "scaling": 6, "learners": 5, "benchmarks": 9}[study]
    assert len(jobs) == expected
    capsys.readouterr()
    assert main(["leaderboard", str(sweep), f"out={tmp_path / 'lb'}"]) == 0
    board = pd.read_csv(tmp_path / "lb.csv")
    assert board["seeds"].sum() == expected
    if study == "vision":
        assert sorted(board["task"]) == ["3v2-20x20/classic/full", "3v2-20x20/classic/narrow",
                                         "3v2-20x20/classic/unrestricted"]
    if study == "field_size":
        assert sorted(board["task"].str.split("/").str[0]) == ["3v2-15x15", "3v2-20x20", "3v2-25x25"]
    if study == "learners":
        assert sorted(board["algorithm"]) == ["dqn", "ppo", "sarsa", "torchrl_dqn", "torchrl_ppo"]
