"""`keepaway-bench eval`: the run folder and its .kwy log (spec §14.1, §18.17), the env version it
records, bad input, the hand-coded parameters on the native path, and fidelity's pass times."""

import json
import subprocess
import sys

import pandas as pd
import pytest

from keepaway_bench.cli import main
from keepaway_bench.experiment.records import read_kwy
from keepaway_bench.task import TaskSpec

KWY_HEADER = (
    "# Keepers: 3\n# Takers:  2\n# Region:  20 x 20\n#\n# Description of Fields:\n# 1) Episode number\n"
    "# 2) Start time in simulator steps (100ms)\n# 3) End time in simulator steps (100ms)\n"
    "# 4) Duration in simulator steps (100ms)\n# 5) (o)ut of bounds / (t)aken away\n#\n"
)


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
        ("algorithm=nosuch", "Could not find 'algorithm/nosuch'; allowed: always_hold, dqn, dqn_tuned, handcoded, handcoded_tuned, "
                             "ippo, mappo, ppo, ppo_tuned, random"),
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


def test_custom_handcoded_parameters_reach_the_native_path(tmp_path):
    base = ["eval", "episodes=30", "seed=2", "progress=false"]
    custom = ["algorithm.hold_distance=7", "algorithm.hold_score=60"]
    assert main(base + custom + [f"out={tmp_path / 'native'}"]) == 0
    assert main(base + custom + ["native=false", f"out={tmp_path / 'python'}"]) == 0
    assert main(base + [f"out={tmp_path / 'default'}"]) == 0
    kwy = {k: (tmp_path / k / "episodes.kwy").read_bytes() for k in ("native", "python", "default")}
    assert kwy["native"] == kwy["python"]
    assert kwy["native"] != kwy["default"]


def test_pass_times_are_counted_per_receiver_rank():
    from keepaway_bench.experiment.fidelity import pass_times

    near, n_near, far, n_far = pass_times(TaskSpec(), 30, 0)
    assert n_near > 0 and n_far > 0
    assert 1 <= near < 40 and 1 <= far < 40


@pytest.mark.parametrize("args, message", [
    (["episodes=0"], "episodes: 0 is not allowed; allowed: integers >= 1"),
    (["seed=x"], "seed: 'x' is not allowed; allowed: integers >= 0"),
    (["version=two"], "task.version: 'two' is unknown; allowed: 0, 1"),
    (["speed=2"], "fidelity: 'speed=2' is not allowed; allowed: episodes="),
])
def test_fidelity_bad_input_is_one_line_and_writes_nothing(tmp_path, capsys, args, message):
    from keepaway_bench.experiment import fidelity

    assert fidelity.main([*args, f"out={tmp_path / 'f'}"]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"error: {message}") and err.count("\n") == 1 and not (tmp_path / "f").exists()
