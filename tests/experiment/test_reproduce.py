"""`python -m keepaway_bench.experiment.reproduce`: the paper's 3v2 figure and table from the run folders
of a Sarsa sweep (keepaway_bench/experiment/reproduce.py)."""

import json
import shutil
from pathlib import Path

import pandas as pd
import pytest

from keepaway_bench.cli import main
from keepaway_bench.experiment import reproduce
from keepaway_bench.task import CYCLES_PER_SECOND

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def sweep(tmp_path_factory) -> Path:
    """Two tiny Sarsa trials of the vision study under full perception (seeds 0 and 1)."""
    folder = tmp_path_factory.mktemp("reproduce") / "sweep"
    assert main(["train", "-m", "+study=vision", "task.perception=full", "seed=0,1", "budget.sim_hours=0.005",
                 "hydra/launcher=basic", f"hydra.sweep.dir={folder}"]) == 0
    return folder


def test_the_summary_of_a_sweep_has_every_trial_and_the_committed_benchmark_policies(sweep, monkeypatch, capsys):
    monkeypatch.chdir(REPO)  # results/v1/fidelity is read from the repository
    assert reproduce.main([f"runs={sweep}"]) == 0
    summary = (sweep / "summary.md").read_text()
    assert (sweep / "curve.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    finals = [pd.read_parquet(sweep / k / "episodes.parquet")["duration"].iloc[-1000:].mean() / CYCLES_PER_SECOND for k in "01"]
    assert f"| full | {finals[0]:.2f}, {finals[1]:.2f} | " in summary
    hand = json.loads(Path("results/v1/fidelity/full/handcoded/run.json").read_text())["summary"]
    assert f"| {hand['mean_s']:.2f} ± {hand['ci95_s']:.2f} |" in summary and "benchmarks=" not in summary
    assert (f"commands: `keepaway-bench train -m +study=vision task.perception=full seed=0,1 budget.sim_hours=0.005 "
            f"hydra.sweep.dir={sweep}`, then `python -m keepaway_bench.experiment.reproduce runs={sweep}`.") in summary
    assert reproduce.main([f"runs={sweep}", "benchmarks=results/fidelity"]) == 0  # classic / version 0's: not comparable
    assert "— (results/fidelity has 3v2-20x20/classic/full)" in (sweep / "summary.md").read_text()


@pytest.mark.parametrize("args, message", [
    ([], "reproduce: runs: missing; allowed: a sweep folder"),
    (["runs=RUNS", "speed=2"], "reproduce: 'speed=2' is not allowed; allowed: runs=, benchmarks=, out="),
    (["runs=EMPTY"], "reproduce: runs: EMPTY holds no complete sarsa train run"),
    (["runs=RUNS", "benchmarks=EMPTY"], "reproduce: benchmarks: EMPTY has no full/<policy>/run.json"),
    (["runs=MIXED"], "reproduce: runs: MIXED mixes tasks or budgets (1 tasks, hours ['0.005', '0.006'])"),
])
def test_bad_input_is_one_line_and_writes_nothing(sweep, tmp_path, monkeypatch, capsys, args, message):
    monkeypatch.chdir(REPO)
    (tmp_path / "empty").mkdir()
    mixed = tmp_path / "mixed"
    shutil.copytree(sweep / "0", mixed / "0")
    shutil.copytree(sweep / "1", mixed / "1")
    meta = json.loads((mixed / "1" / "run.json").read_text())
    meta["config"]["budget"]["sim_hours"] = 0.006
    (mixed / "1" / "run.json").write_text(json.dumps(meta))
    names = {"RUNS": str(sweep), "EMPTY": str(tmp_path / "empty"), "MIXED": str(mixed)}
    for k, v in names.items():
        args = [a.replace(k, v) for a in args]
        message = message.replace(k, v)
    before = sorted(p.name for p in sweep.iterdir())
    assert reproduce.main(args) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"error: {message}") and err.count("\n") == 1
    assert sorted(p.name for p in sweep.iterdir()) == before and not (mixed / "summary.md").exists()
