"""keepaway-bench tune (spec §11: the project's tuning sweep) and the handcoded_tuned policy."""

import json

import pandas as pd
import pytest

from keepaway_bench.algorithms.baselines import HandCodedConfig, HandCodedTunedConfig, tuned_table
from keepaway_bench.cli import main
from keepaway_bench.experiment import tune
from keepaway_bench.task import ConfigError, TaskSpec

SMALL = ["task.perception=full", "grid.hold_distance=[4,6]", "grid.dist_weight=[4]", "grid.hold_score=[60,90]",
         "screen_episodes=20", "top=2", "select_episodes=15", "final_episodes=25", "progress=false"]


def test_tune_screens_selects_and_evaluates(tmp_path, capsys):
    out = tmp_path / "tune"
    assert main(["tune", *SMALL, "task.profile=classic", "task.version=0", f"out={out}"]) == 0  # the names below
    printed = capsys.readouterr().out
    meta = json.loads((out / "run.json").read_text())
    assert meta["status"] == "complete" and meta["command"] == "tune" and meta["label"] == tune.LABEL
    assert meta["env_version"] == "v0"
    screen, select = pd.read_csv(out / "screen.csv"), pd.read_csv(out / "select.csv")
    assert len(screen) == 4 and (screen["episodes"] == 20).all() and screen["mean_s"].is_monotonic_decreasing
    top = screen.head(2)[list(tune.PARAMETERS)].to_numpy().tolist()
    assert sorted(select[list(tune.PARAMETERS)].to_numpy().tolist()) == sorted(top) and (select["episodes"] == 15).all()
    chosen = [meta["selected"][p] for p in tune.PARAMETERS]
    assert chosen == select.iloc[0][list(tune.PARAMETERS)].tolist() and select["mean_s"].is_monotonic_decreasing
    final = pd.read_parquet(out / "episodes.parquet")
    assert len(final) == 25 and meta["summary"]["episodes"] == 25
    # every stage on 15 fields (null: 20, at most the smallest stage's 15 episodes)
    assert meta["summary"]["fields"] == 15 and final["field"].nunique() == 15 and len(meta["fields"]) == 15
    line = tune.yaml_entry("3v2-20x20/classic/full", meta["selected"], out)
    assert line in printed and line.startswith("  3v2-20x20/classic/full: {hold_distance: ")


@pytest.mark.parametrize("physics", ["rcss", "pymunk"])
def test_screening_uses_common_random_numbers_and_equals_eval(tmp_path, physics):
    """Step 2: every setting plays the same fields (seed, fields 0..F-1), which are the fields of
    `keepaway-bench eval seed=<seed> fields=<F>`: a setting's screen episodes are that eval's; the final
    evaluation plays other fields. Under either physics backend (docs/physics.md)."""
    task = TaskSpec(perception="unrestricted", physics=physics)
    a = tune.play(task, (5.0, 4.0, 90.0), 0, tune.SCREEN_FIELD, 12, 4)
    assert (tune.play(task, (5.0, 4.0, 90.0), 0, tune.SCREEN_FIELD, 12, 4) == a).all()
    assert a[:, 2].tolist() == [0, 0, 0, 1, 1, 1, 2, 2, 2, 3, 3, 3]
    out = tmp_path / "eval"
    assert main(["eval", "task.perception=unrestricted", f"task.physics={physics}", "algorithm=handcoded", "episodes=12",
                 "fields=4", "seed=0", "progress=false", f"out={out}"]) == 0
    df = pd.read_parquet(out / "episodes.parquet")
    assert df["duration"].tolist() == a[:, 0].tolist() and df["field"].tolist() == a[:, 2].tolist()
    assert (tune.play(task, (5.0, 4.0, 90.0), 0, tune.FINAL_FIELD, 12, 4)[:, 0] != a[:, 0]).any()


@pytest.mark.parametrize("override, message", [
    ("grid.hold_distance=[]", "grid.hold_distance: [] is not allowed; allowed: a list of distinct numbers"),
    ("grid.dist_weight=[4,4]", "grid.dist_weight: [4, 4] is not allowed; allowed: a list of distinct numbers"),
    ("grid.hold_distance=[0,5]", "grid.hold_distance: [0, 5] is not allowed; allowed: numbers > 0"),
    ("top=9", "top: 9 is not allowed; allowed: 1..4 (the grid's settings)"),
    ("screen_episodes=0", "screen_episodes: 0 is not allowed; allowed: integers >= 1"),
])
def test_bad_tuning_input_is_one_line_and_no_folder(tmp_path, capsys, override, message):
    out = tmp_path / "tune"
    assert main(["tune", *SMALL, override, f"out={out}"]) == 2
    err = capsys.readouterr().err
    assert err == f"error: {message}\n" and not out.exists()


def test_the_tune_folder_is_a_leaderboard_row(tmp_path, capsys):
    out = tmp_path / "tune"
    assert main(["tune", *SMALL, f"out={out}"]) == 0
    capsys.readouterr()
    assert main(["leaderboard", str(out), f"out={tmp_path / 'lb'}"]) == 0
    board = pd.read_csv(tmp_path / "lb.csv")
    s = json.loads((out / "run.json").read_text())["selected"]
    assert board["algorithm"].tolist() == [
        f"handcoded_tuned (hold_distance={s['hold_distance']:g}, dist_weight={s['dist_weight']:g}, "
        f"hold_score={s['hold_score']:g})"]
    assert board["kind"].tolist() == ["eval"] and board["final"].iloc[0] == pytest.approx(
        pd.read_parquet(out / "episodes.parquet")["duration"].mean() / 10)
    assert "hand-coded, tuned by keepaway-bench sweep" in (tmp_path / "lb.md").read_text()


def test_handcoded_tuned_takes_its_configuration_parameters(tmp_path, capsys):
    params = {"3v2-20x20/classic/full": {"hold_distance": 6, "dist_weight": 2, "hold_score": 75}}
    cfg = HandCodedTunedConfig(params=params)
    v0 = ["task.profile=classic", "task.version=0"]  # the configuration names below
    assert cfg.for_task(TaskSpec(perception="full", profile="classic", version=0)) == HandCodedConfig(6.0, 2.0, 75.0)
    with pytest.raises(ConfigError, match=r"^algorithm.params: '3v2-20x20/classic/narrow' has no tuned parameters; "
                                          r"tuned: 3v2-20x20/classic/full"):
        cfg.for_task(TaskSpec(perception="narrow", profile="classic", version=0))
    # an eval of handcoded_tuned is the eval of handcoded with the same parameters
    runs = {}
    for name, alg in (("tuned", ["algorithm=handcoded_tuned",
                                 "+algorithm.params={3v2-20x20/classic/full: {hold_distance: 6, dist_weight: 2, hold_score: 75}}"]),
                      ("plain", ["algorithm=handcoded", "algorithm.hold_distance=6", "algorithm.dist_weight=2",
                                 "algorithm.hold_score=75"])):
        runs[name] = tmp_path / name
        assert main(["eval", "task.perception=full", *v0, *alg, "episodes=15", "progress=false", f"out={runs[name]}"]) == 0
    assert (runs["tuned"] / "episodes.kwy").read_bytes() == (runs["plain"] / "episodes.kwy").read_bytes()
    capsys.readouterr()
    assert main(["eval", "task.length=31", "task.width=31", *v0, "algorithm=handcoded_tuned", "episodes=5",
                 f"out={tmp_path / 'none'}"]) == 2
    assert capsys.readouterr().err.startswith("error: algorithm.params: '3v2-31x31/classic/unrestricted' has no tuned")


def test_the_installed_table_holds_complete_tune_results():
    """Every line of configs/algorithm/handcoded_tuned.yaml names a configuration and three numbers."""
    for name, p in tuned_table().items():
        task = name.split("/")
        assert len(task) in (3, 4) and sorted(p) == sorted(tune.PARAMETERS)
        assert HandCodedTunedConfig().for_task(TaskSpec.from_mapping(_task_of(name))) == HandCodedConfig(
            float(p["hold_distance"]), float(p["dist_weight"]), float(p["hold_score"]))


def _task_of(name: str) -> dict:
    task_id, profile, perception, *version = name.split("/")
    players, region = task_id.split("-")
    n, m = players.split("v")
    length, width = region.split("x")
    return {"keepers": int(n), "takers": int(m), "length": float(length), "width": float(width), "profile": profile,
            "perception": perception,
            "version": int(version[0][1:]) if version else 0}  # a name without /v<k> is version 0 (TaskSpec.name)


def test_the_installed_table_is_the_committed_tuning_results():
    """configs/algorithm/handcoded_tuned.yaml holds, per configuration, the `selected` parameters of the
    tune folder committed for it: results/study/handcoded_tuning/ (classic, version 0) and
    results/v1/study/handcoded_tuning/ (the default, modern and version 1), and no other line."""
    from pathlib import Path

    results = Path(__file__).parents[2] / "results"
    classic = sorted((results / "study" / "handcoded_tuning").glob("*/run.json"))
    assert len(classic) == 3  # full, unrestricted, narrow
    folders = classic + sorted((results / "v1" / "study" / "handcoded_tuning").glob("*/run.json"))
    table = tuned_table()
    assert sorted(table) == sorted(json.loads(f.read_text())["task"] for f in folders)
    for f in folders:
        meta = json.loads(f.read_text())
        assert meta["status"] == "complete" and meta["command"] == "tune"
        assert {k: float(v) for k, v in table[meta["task"]].items()} == meta["selected"], meta["task"]
