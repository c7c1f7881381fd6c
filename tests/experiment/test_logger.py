"""Live curves (train logger=tensorboard, experiment/logger.py): the event file read back holds the run's
episodes, its frozen evaluations and the framework learners' own training scalars; logger=none writes none."""

import json

import numpy as np
import pandas as pd
import pytest

pytest.importorskip("tensorboard")
from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

from keepaway_bench.cli import main


def _scalars(run):
    acc = EventAccumulator(str(run / "tensorboard"), size_guidance={"scalars": 0})
    acc.Reload()
    return {tag: acc.Scalars(tag) for tag in acc.Tags()["scalars"]}


def test_sarsa_run_logs_its_episodes_and_evaluations(tmp_path, train_tiny):
    out = train_tiny(tmp_path / "sarsa", "sarsa", "logger=tensorboard", "eval_every_sim_hours=0.01", "eval_episodes=4",
                     hours=0.03)
    s = _scalars(out)
    rows = pd.read_parquet(out / "episodes.parquet")
    durations = [e.value for e in s["episode/duration_s"]]
    assert [e.step for e in s["episode/duration_s"]] == rows["episode"].tolist()
    np.testing.assert_allclose(durations, rows["duration"] / 10, rtol=1e-6)
    window = [e.value for e in s["episode/window_mean_s"]]
    np.testing.assert_allclose(window, (rows["duration"].cumsum() / np.arange(1, len(rows) + 1)) / 10, rtol=1e-6)
    np.testing.assert_allclose([e.value for e in s["time/sim_hours"]], rows["sim_hours"], rtol=1e-6)
    ev = pd.read_parquet(out / "evaluations.parquet")
    means = ev.groupby("evaluation")["duration"].mean().to_numpy() / 10
    np.testing.assert_allclose([e.value for e in s["eval/mean_s"]], means, rtol=1e-6)
    assert len(means) == 3


@pytest.mark.parametrize("name, tag", [("ppo", "train/loss"), ("torchrl_ppo", "train/loss_objective"),
                                       ("torchrl_dqn", "train/loss"), ("ippo", "train/loss_critic")])
def test_framework_learners_log_their_own_training_scalars(tmp_path, train_tiny, name, tag):
    out = train_tiny(tmp_path / name, name, "logger=tensorboard", hours=0.02)
    s = _scalars(out)
    assert tag in s and len(s[tag]) >= 1 and all(np.isfinite(e.value) for e in s[tag])
    decisions = json.loads((out / "run.json").read_text())["decisions"]
    assert all(0 < e.step <= decisions for e in s[tag])  # at the decisions so far
    assert len(s["episode/duration_s"]) == len(pd.read_parquet(out / "episodes.parquet"))


def test_logger_none_writes_nothing_and_a_bad_logger_is_refused(tmp_path, train_tiny, capsys):
    out = train_tiny(tmp_path / "none", "sarsa")
    assert not (out / "tensorboard").exists()
    assert json.loads((out / "run.json").read_text())["config"]["logger"] == "none"
    assert main(["train", "logger=wandb", "budget.sim_hours=0.01", "progress=false", f"out={tmp_path / 'x'}"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "logger: 'wandb' is unknown; allowed: none, tensorboard" in err[0]
    assert not (tmp_path / "x").exists()


@pytest.mark.parametrize("name", ["sarsa", "ppo", "torchrl_ppo"])
def test_logging_changes_nothing_of_the_training(tmp_path, train_tiny, name):
    runs = [train_tiny(tmp_path / logger, name, f"logger={logger}", hours=0.02) for logger in ("none", "tensorboard")]
    a, b = (pd.read_parquet(r / "episodes.parquet")[["duration", "reason"]] for r in runs)
    pd.testing.assert_frame_equal(a, b)
    assert len(a) > 3
