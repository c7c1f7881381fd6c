"""Sweeps (`keepaway-bench train -m` / `eval -m`, keepaway_bench/experiment/sweep.py) and the study
configs of configs/study/ at tiny budgets, with the leaderboard built from their folders."""

import json
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

from keepaway_bench.cli import main
from keepaway_bench.experiment import sweep as sweep_module
from keepaway_bench.experiment.sweep import run_multirun

STUDIES = sorted(p.stem for p in (Path(__file__).parents[2] / "configs" / "study").glob("*.yaml"))
TINY = {  # one seed and a few minutes of simulated time per job (benchmarks is an eval study, handcoded_tuning tune)
    "benchmarks": ["episodes=5"],
    "handcoded_tuning": ["grid.hold_distance=[4,5]", "grid.dist_weight=[4]", "grid.hold_score=[90]",
                         "screen_episodes=5", "top=1", "select_episodes=5", "final_episodes=6"],
}
TINY["transfer"] = ["budget.sim_hours=0.003", "seed=0", "init_from=null,3v2:0.003"]  # the study's source: 40 h
TINY["compare"] = ["budget.sim_hours=0.003", "seed=0", "eval_every_sim_hours=0.003", "eval_episodes=4"]
TINY["learners_tuned"] = TINY["compare"]
# the frozen half of physics_transfer on two of its committed trials (sarsa under rcss, torchrl_ppo under pymunk)
_TRAINED = Path(__file__).parents[2] / "results" / "v1" / "study" / "physics_transfer" / "train"
TINY["physics_transfer_eval"] = [f"run={_TRAINED / '0'},{_TRAINED / '15'}", "episodes=2"]
COMMAND = {"benchmarks": "eval", "handcoded_tuning": "tune", "physics_transfer_eval": "eval"}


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


def _runner(cfg: dict) -> None:
    """A stand-in for run_train: job folder complete, except seed 1 (marks run.json failed and raises, as
    run_train does) and seed 2 (raises before it writes anything)."""
    if cfg["seed"] == 2:
        raise RuntimeError("died before its run folder")
    failed = cfg["seed"] == 1
    meta = {"status": "failed", "error": "RuntimeError: the learner diverged"} if failed else {"status": "complete"}
    (Path(cfg["out"]) / "run.json").write_text(json.dumps({**meta, "seed": cfg["seed"]}))
    if failed:
        raise RuntimeError("the learner diverged\n(more lines)")


def _fake_sweep(sweep: Path, seeds: str) -> int:
    return run_multirun("train", "train", [f"seed={seeds}", "hydra/launcher=basic", f"hydra.sweep.dir={sweep}"],
                        _runner, lambda cfg: None)


def test_a_job_raising_any_exception_is_listed_and_the_other_jobs_go_on(tmp_path, capsys):
    sweep = tmp_path / "sweep"
    assert _fake_sweep(sweep, "0,1,2,3") == 2
    out, err = capsys.readouterr()
    assert "(2 complete, 2 not complete)" in out
    assert f"error: job 1 (seed=1): {sweep / '1'}: RuntimeError: the learner diverged\n" in err
    assert f"error: job 2 (seed=2): {sweep / '2'}: RuntimeError: died before its run folder\n" in err
    assert err.endswith(f"error: {sweep / '1'}: failed: RuntimeError: the learner diverged\n"
                        f"error: {sweep / '2'}: no run.json\n")  # the failed jobs, listed at the end
    assert [json.loads((sweep / str(k) / "run.json").read_text())["status"] for k in (0, 3)] == ["complete"] * 2


def test_a_sweep_into_a_folder_that_is_not_empty_is_refused_before_anything_runs(tmp_path, capsys):
    sweep = tmp_path / "sweep"
    assert _fake_sweep(sweep, "0,3") == 0
    before = {p: (p.stat().st_mtime_ns, p.is_file() and p.read_bytes()) for p in sweep.rglob("*")}
    capsys.readouterr()
    assert main(["train", "-m", "seed=0,1", "budget.sim_hours=0.001", "hydra/launcher=basic",
                 f"hydra.sweep.dir={sweep}"]) == 2
    captured = capsys.readouterr()
    assert captured.out == "" and captured.err == (
        f"error: hydra.sweep.dir: {str(sweep)!r} already exists and is not empty; choose another folder "
        "(the same command resumes the sweep that made it)\n")
    assert {p: (p.stat().st_mtime_ns, p.is_file() and p.read_bytes()) for p in sweep.rglob("*")} == before


def test_the_same_sweep_again_keeps_its_complete_jobs_and_reruns_the_others(tmp_path, capsys):
    """A stopped sweep goes on where it was: the same command keeps the complete jobs (same config) and
    runs the failed, stopped and missing ones again from the start; the episodes equal an uninterrupted sweep."""
    sweep, whole = tmp_path / "sweep", tmp_path / "whole"
    args = ["train", "-m", "seed=0,1,2", "task.perception=full", "budget.sim_hours=0.005", "hydra/launcher=basic"]
    assert main([*args, f"hydra.sweep.dir={whole}"]) == 0
    assert main([*args, f"hydra.sweep.dir={sweep}"]) == 0
    kept = (sweep / "0" / "run.json").stat().st_mtime_ns
    meta = json.loads((sweep / "1" / "run.json").read_text())
    (sweep / "1" / "run.json").write_text(json.dumps({**meta, "status": "interrupted"}))  # stopped mid-run
    for f in (sweep / "2").iterdir():  # never started
        f.unlink() if f.is_file() else None
    capsys.readouterr()
    assert main([*args, f"hydra.sweep.dir={sweep}"]) == 0
    out = capsys.readouterr().out
    assert f"job 0 (seed=0 task.perception=full budget.sim_hours=0.005): {sweep / '0'} (kept: complete)" in out
    assert "(3 complete)" in out and out.count("(kept: complete)") == 1
    assert (sweep / "0" / "run.json").stat().st_mtime_ns == kept
    for k in ("0", "1", "2"):
        assert (sweep / k / "episodes.kwy").read_bytes() == (whole / k / "episodes.kwy").read_bytes()
        assert json.loads((sweep / k / "run.json").read_text())["status"] == "complete"
    before = {p: p.stat().st_mtime_ns for p in sweep.rglob("*") if p.name != "multirun.yaml"}
    assert main([*args[:-1], "hydra/launcher=local", f"hydra.sweep.dir={sweep}"]) == 0  # another launcher: same sweep
    assert "(3 complete)" in capsys.readouterr().out  # (the local launcher's jobs print in their own processes)
    assert {p: p.stat().st_mtime_ns for p in sweep.rglob("*") if p.name != "multirun.yaml"} == before
    assert main([*args[:3], "budget.sim_hours=0.004", f"hydra.sweep.dir={sweep}"]) == 2  # another sweep: refused
    assert "already exists and is not empty" in capsys.readouterr().err


def test_the_ray_launcher_without_a_cluster_is_one_line_and_leaves_no_folder(tmp_path, capsys, monkeypatch):
    monkeypatch.delenv("RAY_ADDRESS", raising=False)
    sweep = tmp_path / "ray"
    for address in ("auto", f"127.0.0.1:{_free_port()}"):
        t0 = time.perf_counter()
        assert main(["train", "-m", "hydra/launcher=ray_cluster", f"hydra.launcher.ray.init.address={address}",
                     "seed=0,1", "budget.sim_hours=0.001", f"hydra.sweep.dir={sweep}"]) == 2
        assert time.perf_counter() - t0 < 20
        err = capsys.readouterr().err
        assert err.startswith(f"error: no Ray cluster at {address}: start one with `ray start --head`")
        assert err.count("\n") == 1 and not sweep.exists()


def test_a_launcher_that_fails_leaves_no_folder_with_only_multirun_yaml(tmp_path, capsys, monkeypatch):
    """Past the cluster check (skipped here), the Ray launcher's own ray.init fails after Hydra wrote
    multirun.yaml: the folder the sweep created goes again."""
    monkeypatch.delenv("RAY_ADDRESS", raising=False)
    monkeypatch.setattr(sweep_module, "_join_ray", lambda init: None)
    sweep = tmp_path / "ray"
    assert main(["train", "-m", "hydra/launcher=ray_cluster", "seed=0,1", "budget.sim_hours=0.001",
                 f"hydra.sweep.dir={sweep}"]) == 2
    assert capsys.readouterr().err.endswith("error: the sweep ran no job\n") and not sweep.exists()


@pytest.mark.parametrize("study", STUDIES)
def test_every_study_runs_end_to_end_at_a_tiny_budget_and_the_leaderboard_builds(tmp_path, capsys, study):
    sweep = tmp_path / study
    command = COMMAND.get(study, "train")
    extra = TINY.get(study, ["budget.sim_hours=0.003", "seed=0"])
    assert main([command, "-m", f"+study={study}", *extra, f"hydra.sweep.dir={sweep}"]) == 0
    jobs = _jobs(sweep)
    assert jobs and all(j["status"] == "complete" and j["command"] == command for j in jobs)
    expected = {"vision": 3, "field_size": 3, "scaling": 6, "learners": 7, "compare": 7, "benchmarks": 9, "state_vars": 11,
                "handcoded_tuning": 3, "pretrained_teammates": 2, "transfer": 2, "physics_transfer": 4,
                "physics_transfer_eval": 4, "learners_tuned": 4}[study]
    assert len(jobs) == expected
    capsys.readouterr()
    assert main(["leaderboard", str(sweep), f"out={tmp_path / 'lb'}"]) == 0
    board = pd.read_csv(tmp_path / "lb.csv")
    nested = 1 if study in ("pretrained_teammates", "transfer") else 0  # a job's teammates/ or source/ run
    final_evals = expected if study in ("compare", "learners_tuned") else 0  # each trial's last frozen evaluation: a row of its own
    assert board["seeds"].sum() == expected + nested + final_evals
    assert main(["plot", str(sweep), f"out={tmp_path / 'fig'}"]) == 0  # the figures build from it too
    assert (tmp_path / "fig" / "summary.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    if study == "vision":  # a study runs the default task: modern, version 1
        assert sorted(board["task"]) == ["3v2-20x20/modern/full/v1", "3v2-20x20/modern/narrow/v1",
                                         "3v2-20x20/modern/unrestricted/v1"]
    if study == "field_size":
        assert sorted(board["task"].str.split("/").str[0]) == ["3v2-15x15", "3v2-20x20", "3v2-25x25"]
    if study == "learners_tuned":  # the tuned settings are variants of dqn and ppo (their differing settings named)
        train = sorted(board.loc[board["kind"] == "train", "algorithm"])
        assert train[0] == "dqn" and train[1].startswith("dqn (") and train[2] == "ppo" and train[3].startswith("ppo (")
    if study == "learners":
        assert sorted(board["algorithm"]) == ["dqn", "ippo", "mappo", "ppo", "sarsa", "torchrl_dqn", "torchrl_ppo"]
    if study == "compare":
        learners = ["dqn", "ippo", "mappo", "ppo", "sarsa", "torchrl_dqn", "torchrl_ppo"]
        assert sorted(board["algorithm"]) == sorted(learners + [f"{x} (frozen eval)" for x in learners])
        assert (board.loc[board["kind"] == "eval", "fields"] == 4).all()
    if study == "state_vars":  # one row per input set, named by it
        assert len(board) == 11 and "sarsa (state_vars=drop:lane_angle)" in set(board["algorithm"])
    if study == "pretrained_teammates":
        assert sorted(board["algorithm"].str.split(" after").str[0]) == [
            "sarsa", "sarsa (teammates=frozen sarsa", "sarsa (teammates=handcoded)"]
    if study == "transfer":
        rows = sorted(board["task"].str[:3] + " " + board["algorithm"].str.split(" after").str[0])
        assert rows == ["3v2 sarsa", "4v3 sarsa", "4v3 sarsa (init=3v2-20x20 sarsa"]
    if study == "physics_transfer":  # each learner under each backend
        assert sorted(board["algorithm"] + " " + board["task"].str.split("/").str[-1]) == [
            "sarsa pymunk", "sarsa v1", "torchrl_ppo pymunk", "torchrl_ppo v1"]
    if study == "physics_transfer_eval":  # each trained run frozen under both backends
        assert sorted(board["algorithm"] + " " + board["task"].str.split("/").str[-1]) == [
            "sarsa (frozen eval) v1", "sarsa (trained under rcss) (frozen eval) pymunk",
            "torchrl_ppo (frozen eval) pymunk", "torchrl_ppo (trained under pymunk) (frozen eval) v1"]
    if study == "handcoded_tuning":
        assert len(board) == 3 and board["algorithm"].str.startswith("handcoded_tuned (hold_distance=").all()
        assert all(len(pd.read_parquet(sweep / str(k) / "episodes.parquet")) == 6 for k in range(3))


def _free_port() -> int:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_the_ray_launcher_runs_a_sweep_on_a_local_ray_cluster(tmp_path, monkeypatch, capsys):
    """A Ray head started here (`ray start --head`, with a token as Ray >= 2.52 wants), the sweep joins it."""
    import secrets
    import shutil
    import subprocess

    beside = Path(sys.executable).parent / "ray"  # the venv's own, also when the venv is not activated
    ray = str(beside) if beside.exists() else shutil.which("ray")
    assert ray is not None, "the ray command (keepaway-bench[cluster]) is not installed"
    port = _free_port()
    monkeypatch.setenv("RAY_AUTH_TOKEN", secrets.token_hex(16))
    subprocess.run([ray, "start", "--head", f"--port={port}", "--num-cpus=2", "--include-dashboard=false",
                    "--disable-usage-stats"], check=True, capture_output=True)
    try:
        sweep = tmp_path / "ray"
        assert main(["train", "-m", "hydra/launcher=ray_cluster", f"hydra.launcher.ray.init.address=127.0.0.1:{port}",
                     "seed=0,1", "task.perception=full", "budget.sim_hours=0.005", f"hydra.sweep.dir={sweep}"]) == 0
    finally:
        subprocess.run([ray, "stop", "--force"], capture_output=True)
    assert "(2 complete)" in capsys.readouterr().out
    jobs = _jobs(sweep)
    assert [j["seed"] for j in jobs] == [0, 1] and all(j["status"] == "complete" for j in jobs)
    single = tmp_path / "single"
    assert main(["train", "seed=1", "task.perception=full", "budget.sim_hours=0.005", "progress=false", f"out={single}"]) == 0
    assert (single / "episodes.kwy").read_bytes() == (sweep / "1" / "episodes.kwy").read_bytes()


def test_the_slurm_launcher_config_composes_for_submitit():
    from hydra import compose, initialize_config_module

    from keepaway_bench.experiment.config import store_schemas

    store_schemas()
    with initialize_config_module(config_module="keepaway_bench.configs", version_base="1.3"):
        cfg = compose(config_name="train", overrides=["hydra/launcher=slurm", "hydra.launcher.partition=cpu"],
                      return_hydra_config=True)
    launcher = cfg.hydra.launcher
    assert launcher._target_ == "hydra_plugins.hydra_submitit_launcher.submitit_launcher.SlurmLauncher"
    assert (launcher.cpus_per_task, launcher.tasks_per_node, launcher.partition) == (1, 1, "cpu")
