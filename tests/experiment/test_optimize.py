"""keepaway-bench optimize: the Optuna search over a learner's settings (experiment/optimize.py)."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import optuna
import pandas as pd
import pytest

from keepaway_bench.cli import main
from keepaway_bench.experiment import optimize
from keepaway_bench.experiment.config import compose_config, to_container
from keepaway_bench.experiment.train import run_train
from keepaway_bench.task import ConfigError

# a small sarsa search: 4 trials of 0.04 simulated hours, evaluated every 0.02 h on 4 episodes
SMALL = ["algorithm=sarsa", "task.perception=full", "trials=4", "budget.sim_hours=0.04", "eval_every_sim_hours=0.02",
         "eval_episodes=4", "sampler.startup_trials=2", "pruner.startup_trials=1", "pruner.warmup_evals=0",
         "progress=false"]
ROOT = Path(__file__).parents[2]


def trials(out: Path) -> pd.DataFrame:
    """The finished trials of a search folder, by their index k (Optuna's numbers differ after a kill)."""
    df = pd.read_csv(out / optimize.TRIALS_CSV, float_precision="round_trip")
    return df[df["state"].isin(["COMPLETE", "PRUNED"])].drop(columns="number").sort_values("k").reset_index(drop=True)


def test_a_search_writes_its_trials_and_prints_the_best_settings(tmp_path, capsys):
    out = tmp_path / "search"
    assert main(["optimize", *SMALL, f"out={out}"]) == 0
    printed = capsys.readouterr().out
    df = trials(out)
    assert df["k"].tolist() == [0, 1, 2, 3] and (df["state"] == "COMPLETE").all()
    summary = json.loads((out / optimize.SUMMARY).read_text())
    assert summary["trials"] == {"complete": 4, "pruned": 0, "fail": 0}
    best = summary["best"]
    assert best["value"] == df["value"].max() and best["k"] == int(df.loc[df["value"].idxmax(), "k"])
    # the trial's value is its last frozen evaluation (at the budget), as its run.json has it
    meta = json.loads((out / "trials" / str(best["k"]) / "run.json").read_text())
    assert meta["status"] == "complete" and meta["last_evaluation"]["mean_s"] == best["value"]
    assert meta["config"]["seed"] == 100 and meta["config"]["eval_every_sim_hours"] == 0.02
    for p in ("alpha", "lam", "epsilon"):
        assert meta["config"]["algorithm"][p] == best["settings"][p] == df.loc[df["k"] == best["k"], p].iloc[0]
    # the printed line composes into a train config with exactly these settings
    line = next(x for x in printed.splitlines() if x.startswith("keepaway-bench train "))
    assert line == best["train"]
    cfg = to_container(compose_config("train", line.split()[2:]))
    assert cfg["task"]["perception"] == "full" and cfg["algorithm"]["name"] == "sarsa"
    assert {p: cfg["algorithm"][p] for p in best["settings"]} == best["settings"]
    assert f"search folder: {out}" in printed


def test_a_killed_search_goes_on_with_the_same_trials(tmp_path, capsys):
    """A search killed (SIGKILL) during its third trial and run again with the same out= ends with the
    trials of an uninterrupted search: the same settings and values for every k."""
    whole, killed = tmp_path / "whole", tmp_path / "killed"
    assert main(["optimize", *SMALL, f"out={whole}"]) == 0
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen([sys.executable, "-m", "keepaway_bench.cli", "optimize", *SMALL, f"out={killed}"],
                            env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 300
    while not (killed / "trials" / "2" / "run.json").exists():
        assert proc.poll() is None and time.time() < deadline, "the search ended before its third trial"
        time.sleep(0.005)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    study = optuna.load_study(study_name="optimize", storage=f"sqlite:///{killed / optimize.STUDY_DB}")
    states = [t.state.name for t in study.get_trials()]
    assert states == ["COMPLETE", "COMPLETE", "RUNNING"]  # the kill left the third trial running
    assert json.loads((killed / "trials" / "2" / "run.json").read_text())["status"] == "running"
    capsys.readouterr()
    assert main(["optimize", *SMALL, f"out={killed}"]) == 0
    pd.testing.assert_frame_equal(trials(killed), trials(whole))
    assert json.loads((killed / optimize.SUMMARY).read_text())["trials"] == {"complete": 4, "pruned": 0, "fail": 1}
    assert json.loads((killed / "trials" / "2" / "run.json").read_text())["status"] == "complete"
    # more trials later: the search goes on from 4
    assert main(["optimize", *[a for a in SMALL if not a.startswith("trials=")], "trials=5", f"out={killed}"]) == 0
    assert trials(killed)["k"].tolist() == [0, 1, 2, 3, 4]


def test_the_median_pruner_stops_a_trial_at_an_evaluation(tmp_path, monkeypatch):
    """A pruned trial's train run stops after the evaluation that pruned it (status pruned), and the
    search goes on with the next trial."""
    asked = []

    def should_prune(trial):
        asked.append(trial.user_attrs["k"])
        return trial.user_attrs["k"] == 1

    monkeypatch.setattr(optuna.trial.Trial, "should_prune", should_prune)
    out = tmp_path / "search"
    assert main(["optimize", *SMALL, f"out={out}"]) == 0
    df = trials(out)
    assert df["state"].tolist() == ["COMPLETE", "PRUNED", "COMPLETE", "COMPLETE"]
    assert asked == [0, 1, 2, 3]  # asked once per trial: never at the last evaluation (the budget's)
    meta = json.loads((out / "trials" / "1" / "run.json").read_text())
    assert meta["status"] == "pruned" and meta["pruned_at_sim_hours"] == pytest.approx(0.02, abs=0.002)
    assert meta["sim_hours"] < 0.04 and df.loc[1, "evaluations"] == 1
    assert pd.read_parquet(out / "trials" / "1" / "evaluations.parquet")["evaluation"].nunique() == 1


def test_a_train_run_stops_where_on_evaluation_says(tmp_path):
    cfg = to_container(compose_config("train", ["algorithm=sarsa", "task.perception=full", "budget.sim_hours=0.06",
                                                "eval_every_sim_hours=0.02", "eval_episodes=3", "progress=false",
                                                f"out={tmp_path / 'run'}"]))
    seen = []
    out, _ = run_train(cfg, on_evaluation=lambda h, m: seen.append((h, m)) or len(seen) == 2)
    meta = json.loads((Path(out) / "run.json").read_text())
    assert len(seen) == 2 and meta["status"] == "pruned" and meta["pruned_at_sim_hours"] == seen[1][0]
    evals = pd.read_parquet(Path(out) / "evaluations.parquet")
    assert evals.groupby("evaluation")["duration"].mean().div(10).tolist() == pytest.approx([m for _, m in seen])


@pytest.mark.parametrize("override, message", [
    ("trials=0", "trials: 0 is not allowed; allowed: integers >= 1"),
    ("algorithm=nope", "config: In 'optimize': Could not find 'algorithm/nope'; allowed: "),
    ("algorithm=handcoded", "algorithm: 'handcoded' does not learn; evaluate it with keepaway-bench eval"),
    ("algorithm=ippo", "search: no search space for 'ippo' (configs/search_space/ippo.yaml); give search=<file.yaml>"),
    ("search={empty}", "search: '{empty}' is an empty search space; allowed: one entry or more"),
    ("search={unknown}", "search: unknown.yaml: tiles: not a setting of the algorithm; allowed: alpha, gamma, lam,"),
    ("search={reversed}", "search: reversed.yaml: alpha: float must be [low, high] with low < high"),
    ("eval_every_sim_hours=1", "eval_every_sim_hours: 1.0 is not allowed; allowed: a number > 0 and at most "
                               "budget.sim_hours (0.04)"),
    ("budget.episodes=5", "budget: optimize needs budget.sim_hours"),
    ("pruner.warmup_evals=-1", "pruner.warmup_evals: -1 is not allowed; allowed: integers >= 0"),
    ("-m", "-m: unknown flag of optimize; allowed: --cfg, -h, --help"),
])
def test_bad_search_input_is_one_line_and_no_folder(tmp_path, capsys, override, message):
    spaces = {"empty": "# nothing\n", "unknown": "tiles: {int: [1, 4]}\n", "reversed": "alpha: {float: [0.5, 0.1]}\n"}
    for name, text in spaces.items():
        (tmp_path / f"{name}.yaml").write_text(text)
    override = override.format(**{k: tmp_path / f"{k}.yaml" for k in spaces})
    message = message.format(**{k: tmp_path / f"{k}.yaml" for k in spaces})
    out = tmp_path / "search"
    assert main(["optimize", *SMALL, override, f"out={out}"]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"error: {message}") and err.count("\n") == 1 and not out.exists()


def test_a_search_goes_on_only_with_its_own_config(tmp_path, capsys):
    out = tmp_path / "search"
    assert main(["optimize", *SMALL, "trials=1", f"out={out}"]) == 0
    capsys.readouterr()
    assert main(["optimize", *SMALL, "trials=1", "seed=7", f"out={out}"]) == 2
    assert capsys.readouterr().err == (f"error: out: {str(out)!r} holds a search with another seed (only trials, "
                                       "progress, out may change when a search goes on); give another out=\n")
    (tmp_path / "other").mkdir()
    (tmp_path / "other" / "file").write_text("x")
    assert main(["optimize", *SMALL, f"out={tmp_path / 'other'}"]) == 2
    assert "exists and holds no search (optimize.json)" in capsys.readouterr().err


def test_every_installed_search_space_reads_against_its_learner():
    """configs/search_space/<name>.yaml names only settings of <name>'s config, each a valid range."""
    import dataclasses

    from keepaway_bench.algorithms import registry

    files = sorted((ROOT / "configs" / "search_space").glob("*.yaml"))
    assert [f.stem for f in files] == ["dqn", "ppo", "sarsa", "torchrl_dqn", "torchrl_ppo"]
    for f in files:
        config_cls = registry.get(f.stem).config_cls
        params = optimize.read_search_space(f, [x.name for x in dataclasses.fields(config_cls)])
        assert params and "Source:" in f.read_text()
        for p in params:  # every value the space can give is accepted by the learner's config
            values = p.choices if p.kind == "choices" else (p.low, p.high)
            for v in values:
                config_cls(**{p.name: int(v) if p.kind == "int" else v})


def test_param_distributions_round_trip_lists(tmp_path):
    p = optimize.Param("net_arch", "choices", choices=([64], [64, 64]))
    assert p.distribution().choices == ("[64]", "[64, 64]") and p.value("[64, 64]") == [64, 64]
    (tmp_path / "s.yaml").write_text("net_arch: {choices: []}\n")
    with pytest.raises(ConfigError, match="choices must be a non-empty list"):
        optimize.read_search_space(tmp_path / "s.yaml", ["net_arch"])
