"""The leaderboard of run folders (keepaway-bench leaderboard): synthetic run folders, no simulator."""

import json

import numpy as np
import pandas as pd
import pytest

from keepaway_bench import cli
from keepaway_bench.analysis.leaderboard import COLUMNS, bootstrap_ci, collect, leaderboard, main, trim_mean
from keepaway_bench.experiment.run_folder import task_fields
from keepaway_bench.task import TaskSpec

TASK = "3v2-20x20/classic/full"
NO_REFERENCES = (f"task {TASK}: no random and no handcoded eval run among the folders; normalised is empty "
                 "(0 = random, 1 = hand-coded keepers of the same task)")


def make_run(folder, durations, command="train", status="complete", task=TASK, algorithm="sarsa", seed=0,
             version="0.1.0", commit="c0ffee0000", trained=None, wall_s=10.0, cycles_per_s=1000.0, **extra):
    """A run folder as RunFolder / train / eval write it: run.json and episodes.parquet (durations in cycles).
    Without ``extra`` run.json is that of package 0.1.0 (no env_version); ``extra``: more run.json keys."""
    folder.mkdir(parents=True, exist_ok=True)
    meta = {"command": command, "status": status, "task": task, "task_id": task.split("/")[0],
            "algorithm": algorithm, "seed": seed, "versions": {"keepaway_bench": version}, "git_commit": commit,
            "wall_s": wall_s, "cycles_per_s": cycles_per_s, **extra}
    if trained is not None:
        meta.update(trained=trained, first_field=1000000)
    (folder / "run.json").write_text(json.dumps(meta))
    d = np.asarray(durations, dtype=np.int64)
    end = np.cumsum(d)
    pd.DataFrame({"episode": np.arange(1, len(d) + 1), "start": end - d, "end": end, "duration": d,
                  "reason": ["t"] * len(d), "sim_hours": end / 36000.0,
                  "wall_s": np.arange(len(d), dtype=np.float64)}).to_parquet(folder / "episodes.parquet", index=False)
    return folder


def board(*paths, **kw):
    runs, excluded, warnings = collect([str(p) for p in paths])
    kw.setdefault("bootstrap", 1000)
    return leaderboard(runs, **kw), excluded, warnings


def test_final_iqm_and_bootstrap_ci(tmp_path):
    for k, score in enumerate([1, 2, 3, 4, 100]):  # seconds; each run's episodes all last `score` s
        make_run(tmp_path / "rand" / f"seed{k}", [10 * score] * 20, command="eval", algorithm="random", seed=k)
    for k in range(3):
        make_run(tmp_path / "hc" / f"seed{k}", [70] * 20, command="eval", algorithm="handcoded", seed=k)
    df, _, _ = board(tmp_path)
    r = df.set_index("algorithm").loc["random"]
    assert r["seeds"] == 5 and r["final"] == pytest.approx(22.0) and r["iqm"] == pytest.approx(3.0)
    assert r["ci_low"] <= r["final"] <= r["ci_high"] and r["ci_high"] - r["ci_low"] > 10
    h = df.set_index("algorithm").loc["handcoded"]
    assert h["ci_low"] == h["ci_high"] == pytest.approx(7.0)  # identical runs: zero width
    again, _, _ = board(tmp_path)
    assert again[["ci_low", "ci_high"]].equals(df[["ci_low", "ci_high"]])  # deterministic for a seed
    scores = [1.3, 2.9, 3.7, 4.1, 8.6, 11.2, 15.5]
    assert bootstrap_ci(scores, 1000, 0) != bootstrap_ci(scores, 1000, 1)  # the seed is used
    assert df["kind"].tolist() == ["eval", "eval"] and df["final"].is_monotonic_decreasing


def test_trim_mean_is_scipy_trim_mean_and_one_run_has_no_interval():
    assert trim_mean([100, 4, 3, 2, 1]) == pytest.approx(3.0)
    assert trim_mean([1, 2, 3, 10, 20]) == pytest.approx(5.0)  # scipy cuts int(0.25 n) = 1 from each end
    assert trim_mean([1, 2, 3, 4, 5, 6, 7, 80]) == pytest.approx(4.5)  # cuts 2: mean of 3..6
    assert trim_mean([5.0]) == 5.0
    assert all(np.isnan(bootstrap_ci([5.0], 1000, 0)))
    assert bootstrap_ci([1.0, 2.0, 9.0], 1000, 3) == bootstrap_ci([1.0, 2.0, 9.0], 1000, 3)


def test_train_score_is_the_mean_of_the_last_hours(tmp_path):
    # 100 episodes of 36 s (1 h in all), then 50 of 360 s (5 h): 6 simulated hours
    make_run(tmp_path / "run", [360] * 100 + [3600] * 50)
    df, _, _ = board(tmp_path, last_hours=5.0)
    assert df["final"].iloc[0] == pytest.approx(360.0)  # only the long episodes end after hour 1
    df, _, _ = board(tmp_path, last_hours=5.5)
    assert df["final"].iloc[0] == pytest.approx((50 * 36 + 50 * 360) / 100)  # episodes 51..150
    df, _, _ = board(tmp_path, last_hours=100.0)
    assert df["final"].iloc[0] == pytest.approx((100 * 36 + 50 * 360) / 150)


def test_hours_to_threshold_median_and_reached(tmp_path):
    # 1000 episodes of 10 s, then 1000 of 30 s: the 1000-episode mean is 10 + 0.02 k after k long ones,
    # 20 s at k = 500, at (1000 * 100 + 500 * 300) cycles; with 50 s episodes at k = 250
    make_run(tmp_path / "a", [100] * 1000 + [300] * 1000, seed=0)
    make_run(tmp_path / "b", [100] * 1000 + [500] * 1000, seed=1)
    make_run(tmp_path / "c", [100] * 2000, seed=2)  # never
    expected = np.median([250000 / 36000, 225000 / 36000])
    df, _, _ = board(tmp_path, threshold=20.0)
    assert df["reached"].iloc[0] == "2/3" and df["hours_to_threshold"].iloc[0] == pytest.approx(expected)
    df, _, _ = board(tmp_path, threshold=60.0)
    assert df["reached"].iloc[0] == "0/3" and np.isnan(df["hours_to_threshold"].iloc[0])
    # threshold=handcoded: without a handcoded eval run the column is empty, with a warning
    df, _, _ = board(tmp_path)
    assert np.isnan(df["hours_to_threshold"].iloc[0]) and df["reached"].iloc[0] == ""
    assert any("no handcoded eval run" in w and TASK in w for w in df.attrs["warnings"])
    make_run(tmp_path / "hc", [200] * 10, command="eval", algorithm="handcoded")  # 20 s
    make_run(tmp_path / "hc_other_task", [600] * 10, command="eval", algorithm="handcoded", task="4v3-30x30/classic/full")
    df, _, _ = board(tmp_path)
    train = df[df["kind"] == "train"].iloc[0]
    assert train["reached"] == "2/3" and train["hours_to_threshold"] == pytest.approx(expected)
    assert np.isnan(df[df["kind"] == "eval"]["hours_to_threshold"]).all()


def test_failed_running_and_unreadable_runs_are_excluded(tmp_path, capsys):
    make_run(tmp_path / "ok", [100] * 10, command="eval", algorithm="random", seed=0)
    make_run(tmp_path / "failed", [9000] * 10, command="eval", algorithm="random", seed=1, status="failed")
    make_run(tmp_path / "running", [9000] * 10, command="eval", algorithm="random", seed=2, status="running")
    bad = make_run(tmp_path / "corrupt", [9000] * 10, command="eval", algorithm="random", seed=3)
    (bad / "episodes.parquet").write_bytes(b"not a parquet file")
    (make_run(tmp_path / "badjson", [9000] * 10) / "run.json").write_text("{not json")
    (make_run(tmp_path / "nokeys", [9000] * 10) / "run.json").write_text(json.dumps({"command": "eval"}))
    make_run(tmp_path / "ok" / "checkpoint", [9000] * 10, status="failed")  # checkpoint/ is not a run
    df, excluded, warnings = board(tmp_path)
    assert len(df) == 1 and df["seeds"].iloc[0] == 1 and df["final"].iloc[0] == pytest.approx(10.0)
    why = {p.split("/")[-1]: w for p, w in excluded}
    assert why["failed"] == "failed" and why["running"] == "running"
    assert why["corrupt"] == "unreadable episodes.parquet" and "checkpoint" not in why
    assert any(str(bad / "episodes.parquet") in w for w in warnings)
    assert any(str(tmp_path / "badjson" / "run.json") in w for w in warnings)
    assert any(str(tmp_path / "nokeys" / "run.json") in w and "status" in w for w in warnings)
    assert main([str(tmp_path)]) == 0
    out, err = capsys.readouterr()
    assert "Excluded runs" in out and f"`{tmp_path / 'failed'}`: failed" in out
    assert f"warning: {bad / 'episodes.parquet'}" in err


def test_mixed_versions_warn_and_are_joined(tmp_path, capsys):
    make_run(tmp_path / "s0", [100] * 10, seed=0, version="0.1.0")
    make_run(tmp_path / "s1", [100] * 10, seed=1, version="0.2.0")
    make_run(tmp_path / "e0", [100] * 10, command="eval", algorithm="random", seed=0, commit="aaaaaaa1")
    make_run(tmp_path / "e1", [100] * 10, command="eval", algorithm="random", seed=1, commit="bbbbbbb2")
    df, _, _ = board(tmp_path, threshold=5.0)
    v = df.set_index("algorithm")["version"]
    assert v["sarsa"] == "0.1.0+0.2.0" and v["random"] == "0.1.0@aaaaaaa+0.1.0@bbbbbbb"
    assert any(f"row {TASK} / sarsa / train" in w and "0.1.0" in w and "0.2.0" in w for w in df.attrs["warnings"])
    assert main([str(tmp_path), "threshold=5"]) == 0
    assert "warning: row 3v2-20x20/classic/full / sarsa / train: mixed versions" in capsys.readouterr().err


def test_frozen_evaluations_nested_in_train_runs_are_their_own_rows(tmp_path):
    train = make_run(tmp_path / "sarsa" / "seed0", [100] * 10)
    make_run(train / "eval", [150] * 10, command="eval", trained={"run": str(train)})
    df, _, _ = board(tmp_path / "sarsa" / "seed0", threshold=5.0)  # a run folder: its eval/ is found too
    assert sorted(zip(df["algorithm"], df["kind"])) == [("sarsa", "train"), ("sarsa (frozen eval)", "eval")]
    df2, _, _ = board(tmp_path, train, threshold=5.0)  # the same folders twice: read once
    assert df2["seeds"].tolist() == [1, 1]
    # frozen evaluations of two different trained runs all play evaluation seed 0: not "a seed twice"
    other = make_run(tmp_path / "sarsa" / "seed1", [100] * 10, seed=1)
    make_run(other / "eval", [170] * 10, command="eval", trained={"run": str(other)})
    df3, _, _ = board(tmp_path, threshold=5.0, last_hours=0.01)
    assert df3["seeds"].tolist() == [2, 2] and df3.attrs["warnings"] == [NO_REFERENCES]


def _evaluations(folder, evaluations):
    """evaluations.parquet of a train run: ``evaluations`` is a list of (sim_hours, durations, fields)."""
    rows = [(h, k, f, e, d, "t") for k, (h, ds, fs) in enumerate(evaluations) for e, (d, f) in enumerate(zip(ds, fs))]
    pd.DataFrame(rows, columns=["sim_hours", "evaluation", "field", "episode", "duration", "reason"]).to_parquet(
        folder / "evaluations.parquet", index=False)


def test_the_last_frozen_evaluation_of_a_train_run_is_a_row_of_its_own(tmp_path, capsys):
    """A train run with evaluations.parquet (eval_every_sim_hours): its last evaluation is a frozen eval row
    with the run's budget, its fields' t interval, and no wall time; the earlier evaluations do not count."""
    budget = {"config": {"budget": {"sim_hours": 0.03, "episodes": None}}}
    for seed, last in ((0, [120, 140, 160, 180]), (1, [200, 200, 220, 220])):
        run = make_run(tmp_path / f"s{seed}", [100] * 10, seed=seed, **budget)
        _evaluations(run, [(0.01, [50] * 4, [0, 0, 1, 1]), (0.03, last, [0, 0, 1, 1])])
    make_run(tmp_path / "e" / "eval", [90] * 4, command="eval", trained={"run": "x"})  # a saved agent's: own row
    df, _, _ = board(tmp_path, threshold=5.0, last_hours=0.01)
    rows = {(a, b): r for a, b, r in zip(df["algorithm"], df["budget"], df.to_dict("records"))}
    assert sorted(rows) == [("sarsa", "0.03 h"), ("sarsa (frozen eval)", ""), ("sarsa (frozen eval)", "0.03 h")]
    final = rows["sarsa (frozen eval)", "0.03 h"]
    assert final["kind"] == "eval" and final["seeds"] == 2 and final["fields"] == 4
    assert final["final"] == pytest.approx((15.0 + 21.0) / 2) and np.isnan(final["wall_s"])
    _evaluations(tmp_path / "s1", [])  # an empty table: the run's train row stays, its final eval is skipped
    df, _, warnings = board(tmp_path, threshold=5.0, last_hours=0.01)
    assert sorted(zip(df["algorithm"], df["seeds"])) == [("sarsa", 2), ("sarsa (frozen eval)", 1), ("sarsa (frozen eval)", 1)]
    assert any("evaluations.parquet: unreadable evaluations table (no episodes)" in w for w in warnings)


def test_missing_folder_and_bad_options_exit_2(tmp_path, capsys):
    missing = tmp_path / "nope"
    assert main([str(missing)]) == 2
    assert capsys.readouterr().err.strip() == f"error: leaderboard: {missing} is not a run folder and contains none"
    (tmp_path / "empty").mkdir()
    assert cli.main(["leaderboard", str(tmp_path / "empty")]) == 2
    assert "contains none" in capsys.readouterr().err
    make_run(tmp_path / "r", [100] * 10)
    for bad in ["threshold=abc", "threshold=-1", "last_hours=0", "last_hours=x", "bootstrap=99", "seed=-1", "foo=1"]:
        assert cli.main(["leaderboard", str(tmp_path / "r"), bad]) == 2, bad
        err = capsys.readouterr().err
        assert err.startswith("error: leaderboard") and err.count("\n") == 1, (bad, err)


def test_cli_writes_markdown_and_csv_matching_the_table(tmp_path, capsys):
    runs = tmp_path / "runs"
    for k in range(3):
        make_run(runs / "sarsa" / f"seed{k}", [100] * 1000 + [300 + 100 * k] * 1000, seed=k)
        make_run(runs / "hc" / f"seed{k}", [200 + k] * 50, command="eval", algorithm="handcoded", seed=k)
        make_run(runs / "rand" / f"seed{k}", [50 + k] * 50, command="eval", algorithm="random", seed=k)
    make_run(runs / "other", [400] * 50, command="eval", algorithm="random", task="4v3-30x30/classic/full")
    prefix = tmp_path / "out" / "lb"
    assert cli.main(["leaderboard", str(runs), f"out={prefix}", "bootstrap=1000"]) == 0
    stdout = capsys.readouterr().out
    md, csv = prefix.with_suffix(".md"), prefix.with_suffix(".csv")
    assert md.read_text() == stdout and not list(prefix.parent.glob("*.tmp"))
    expected, _, _ = board(runs)
    got = pd.read_csv(csv)
    assert list(got.columns) == list(expected.columns) and len(got) == len(expected) == 4
    assert got[["task", "algorithm", "kind"]].values.tolist() == expected[["task", "algorithm", "kind"]].values.tolist()
    assert expected["algorithm"].tolist()[:3] == ["handcoded", "random", "sarsa"]  # task, kind, final desc
    for c in ["seeds", "start", "final", "ci_low", "ci_high", "iqm", "hours_to_threshold", "wall_s", "cycles_per_s"]:
        assert np.allclose(got[c].to_numpy(float), expected[c].to_numpy(float), equal_nan=True), c
    assert got["reached"].fillna("").tolist() == expected["reached"].tolist() == ["", "", "3/3", ""]
    assert expected["budget"].tolist() == ["", "", "?", ""]  # synthetic train runs have no configured budget
    table = [line for line in md.read_text().split("\n## ")[0].splitlines() if line.startswith("|")]
    assert len(table) == 2 + len(expected)
    for line, (_, row) in zip(table[2:], expected.iterrows()):
        cells = [c.strip() for c in line.strip("|").split("|")]
        assert cells[:6] == [row["task"], row["algorithm"], row["kind"], row["budget"], str(row["seeds"]),
                             str(row["fields"])]
        assert cells[7] == f"{row['final']:.2f}" and cells[6] == ("" if np.isnan(row["start"]) else f"{row['start']:.2f}")


def test_runs_of_different_budgets_are_different_rows(tmp_path):
    for hours, k in ((40, 0), (40, 1), (200, 0)):
        run = make_run(tmp_path / f"h{hours}" / f"seed{k}", [100 + hours] * 100, seed=k)
        meta = json.loads((run / "run.json").read_text())
        meta["config"] = {"budget": {"sim_hours": hours, "episodes": None}}
        (run / "run.json").write_text(json.dumps(meta))
    df, _, _ = board(tmp_path, threshold=1.0, last_hours=0.1)
    assert df["budget"].tolist() == ["200 h", "40 h"] and df["seeds"].tolist() == [1, 2]
    assert df["final"].tolist() == [30.0, 14.0] and df.attrs["warnings"] == [NO_REFERENCES]  # no "seed twice"


def test_runs_of_one_algorithm_with_different_settings_are_different_rows(tmp_path):
    for widths, k in (("keepaway06", 0), ("keepaway06", 1), ("linear", 0)):
        run = make_run(tmp_path / widths / f"seed{k}", [100] * 50, seed=k)
        meta = json.loads((run / "run.json").read_text())
        meta["config"] = {"algorithm": {"name": "sarsa", "alpha": 0.125, "tile_widths": widths}}
        (run / "run.json").write_text(json.dumps(meta))
    df, _, _ = board(tmp_path, threshold=1.0, last_hours=0.01)
    assert sorted(zip(df["algorithm"], df["seeds"])) == [("sarsa", 2),  # keepaway06 is the default: not named
                                                         ("sarsa (tile_widths=linear)", 1)]
    assert df.attrs["warnings"] == [NO_REFERENCES]  # alpha is the same everywhere, so it is not in the names


def test_start_is_the_mean_of_the_first_1000_episodes_of_train_rows(tmp_path):
    """start: the jumpstart measure of §15.2 S7 (first 1000 episodes), per run, then averaged."""
    for k in range(2):
        make_run(tmp_path / "sarsa" / f"seed{k}", [50 + 10 * k] * 1000 + [300] * 500, seed=k)
    make_run(tmp_path / "hc", [70] * 20, command="eval", algorithm="handcoded")
    df, _, _ = board(tmp_path)
    rows = df.set_index("algorithm")
    assert rows.loc["sarsa", "start"] == pytest.approx(5.5) and np.isnan(rows.loc["handcoded", "start"])


def _with_algorithm(run, **settings):
    meta = json.loads((run / "run.json").read_text())
    meta["config"] = {"algorithm": {"name": meta["algorithm"], **settings}}
    (run / "run.json").write_text(json.dumps(meta))


def test_a_setting_a_run_predates_takes_its_default_in_the_row_name(tmp_path):
    """A run written before a config field existed (no state_vars) is a run with its default value; a
    default value is not named."""
    old = make_run(tmp_path / "old", [100] * 50, seed=0)
    _with_algorithm(old, alpha=0.125, shared_weights=False)  # a field sarsa's config no longer has
    for k, inputs in ((1, "all"), (2, "handcoded5")):
        _with_algorithm(make_run(tmp_path / inputs, [100] * 50, seed=k), alpha=0.125, state_vars=inputs)
    df, _, _ = board(tmp_path, threshold=1.0, last_hours=0.1)
    assert dict(zip(df["algorithm"], df["seeds"])) == {"sarsa": 2, "sarsa (state_vars=handcoded5)": 1}


def test_nested_false_skips_the_runs_inside_a_run(tmp_path, capsys):
    outer = make_run(tmp_path / "job", [100] * 50, seed=0)
    make_run(outer / "teammates", [200] * 50, seed=0)
    assert len(collect([tmp_path])[0]) == 2 and len(collect([tmp_path], nested=False)[0]) == 1
    assert main([str(tmp_path), "nested=maybe"]) == 2
    assert capsys.readouterr().err == "error: leaderboard: nested='maybe' is not allowed; allowed: true, false\n"


def make_task_run(folder, durations, task: TaskSpec, **kw):
    """A run folder of ``task`` as package 0.2.0 writes it: run.json's task fields (task_fields: name, task
    id, env_version) and the task in its config."""
    fields = task_fields(task)
    return make_run(folder, durations, task=fields.pop("task"), version="0.2.0", config={"task": task.to_dict()},
                    **{k: v for k, v in fields.items() if k != "task_id"}, **kw)


def test_a_row_carries_the_env_version_of_its_runs(tmp_path, capsys):
    """env: run.json's env_version; a folder written before it (package 0.1.0) takes its task's version
    field, and without one it is v0."""
    v1 = TaskSpec(profile="modern", perception="full", version=1)
    make_task_run(tmp_path / "new_v1", [100] * 10, v1, command="eval", algorithm="random")
    make_task_run(tmp_path / "new_v0", [100] * 10, TaskSpec(profile="classic", perception="full", version=0),
                  command="eval", algorithm="random")
    make_run(tmp_path / "old", [120] * 10, command="eval", algorithm="handcoded")  # no env_version, no config
    make_run(tmp_path / "old_v1", [130] * 10, command="eval", algorithm="handcoded", task=v1.name,
             config={"task": {"profile": "modern", "perception": "full", "version": 1}})
    assert json.loads((tmp_path / "new_v1" / "run.json").read_text())["env_version"] == "v1"
    df, _, _ = board(tmp_path)
    assert COLUMNS[-2:] == ["version", "env"] and list(df.columns) == COLUMNS
    got = sorted(zip(df["task"], df["algorithm"], df["env"]))
    assert got == [(TASK, "handcoded", "v0"), (TASK, "random", "v0"),
                   ("3v2-20x20/modern/full/v1", "handcoded", "v1"), ("3v2-20x20/modern/full/v1", "random", "v1")]
    assert main([str(tmp_path)]) == 0
    table = [line for line in capsys.readouterr().out.splitlines() if line.startswith("|")]
    header = [c.strip() for c in table[0].strip("|").split("|")]
    assert header[-1] == "env" and len(header) == len(COLUMNS)
    cells = {tuple(c.strip() for c in line.strip("|").split("|"))[:2]: line.strip("|").split("|")[-1].strip()
             for line in table[2:]}
    assert cells == {(TASK, "handcoded"): "v0", (TASK, "random"): "v0",
                     ("3v2-20x20/modern/full/v1", "handcoded"): "v1", ("3v2-20x20/modern/full/v1", "random"): "v1"}


def test_runs_differing_only_in_task_version_are_two_rows_with_their_own_thresholds(tmp_path):
    """Two env versions are never merged: runs whose tasks differ only in version give a row each, and a
    train row's threshold is the handcoded row of its own dynamics."""
    for version in (0, 1):
        task = TaskSpec(profile="modern", perception="full", version=version)
        for k in range(2):  # 10 s episodes, then 30 s (v0) or 50 s (v1) ones
            make_task_run(tmp_path / f"v{version}" / f"seed{k}", [100] * 1000 + [300 + 200 * version] * 1000, task,
                          seed=k)
        make_task_run(tmp_path / f"v{version}" / "hc", [200 + 200 * version] * 50, task, command="eval",
                      algorithm="handcoded")  # 20 s (v0), 40 s (v1)
    df, _, _ = board(tmp_path, last_hours=1.0)
    train = df[df["kind"] == "train"].set_index("env")
    assert sorted(train.index) == ["v0", "v1"] and train["seeds"].tolist() == [2, 2]
    assert train.loc["v0", "task"] == "3v2-20x20/modern/full" and train.loc["v1", "task"] == "3v2-20x20/modern/full/v1"
    assert train.loc["v0", "final"] == pytest.approx(30.0) and train.loc["v1", "final"] == pytest.approx(50.0)
    # the window mean reaches 20 s after 500 long episodes of 30 s, 40 s after 750 of 50 s
    assert train.loc["v0", "hours_to_threshold"] == pytest.approx((1000 * 100 + 500 * 300) / 36000)
    assert train.loc["v1", "hours_to_threshold"] == pytest.approx((1000 * 100 + 750 * 500) / 36000)
    assert df.attrs["thresholds"] == {"3v2-20x20/modern/full": 20.0, "3v2-20x20/modern/full/v1": 40.0}
    # run.json files that disagree with their task name (one name, two env versions): still two rows
    for version in (0, 1):
        make_run(tmp_path / "same_name" / f"v{version}", [600 + 100 * version] * 20, command="eval",
                 algorithm="always_hold", task="4v3-30x30/classic/full", env_version=f"v{version}")
    df, _, _ = board(tmp_path / "same_name")
    assert sorted(zip(df["env"], df["final"])) == [("v0", 60.0), ("v1", 70.0)]
    assert df.attrs["thresholds"] == {"4v3-30x30/classic/full (v0)": None, "4v3-30x30/classic/full (v1)": None}


# ------------------------------------------------------------------ normalised scores and aggregates (rliable)

OTHER = "3v2-20x20/classic/unrestricted"


def study(root):
    """Two tasks with references (TASK: random 10 s, handcoded 20 s; OTHER: random 5 s, handcoded 25 s) and
    four sarsa runs per task whose normalised scores are 0, 0.5, 1, 1.5 (TASK) and 0, 0.25, 1, 2 (OTHER)."""
    for task, (rand, hc), scores in ((TASK, (10, 20), (10, 15, 20, 25)), (OTHER, (5, 25), (5, 10, 25, 45))):
        name = task.split("/")[-1]
        make_run(root / name / "random", [10 * rand] * 20, command="eval", algorithm="random", task=task)
        make_run(root / name / "handcoded", [10 * hc] * 20, command="eval", algorithm="handcoded", task=task)
        for k, s in enumerate(scores):
            make_run(root / name / "sarsa" / f"seed{k}", [10 * s] * 20, task=task, seed=k)
    return root


def test_a_run_halfway_between_the_references_normalises_to_a_half(tmp_path):
    study(tmp_path)
    make_run(tmp_path / "hold", [150] * 20, command="eval", algorithm="always_hold")  # 15 s on TASK
    df, _, _ = board(tmp_path)
    rows = df.set_index(["task", "algorithm"])["normalised"]
    assert rows[TASK, "always_hold"] == pytest.approx(0.5)
    assert rows[TASK, "random"] == 0.0 and rows[TASK, "handcoded"] == 1.0
    assert rows[TASK, "sarsa"] == pytest.approx(0.75) and rows[OTHER, "sarsa"] == pytest.approx(0.8125)
    assert df.attrs["references"] == {TASK: (10.0, 20.0), OTHER: (5.0, 25.0)}
    assert df.attrs["normalised_runs"][OTHER, "sarsa", "train", "?"] == pytest.approx([0, 0.25, 1, 2])


def test_a_task_without_a_reference_has_no_normalised_score_and_a_warning(tmp_path):
    make_run(tmp_path / "sarsa", [100] * 20)
    make_run(tmp_path / "random", [50] * 20, command="eval", algorithm="random")
    df, _, _ = board(tmp_path)
    assert df["normalised"].isna().all() and df.attrs["references"] == {}
    assert (f"task {TASK}: no handcoded eval run among the folders; normalised is empty (0 = random, 1 = hand-coded "
            "keepers of the same task)") in df.attrs["warnings"]


def test_aggregates_are_rliables_on_the_normalised_matrix(tmp_path):
    from keepaway_bench.analysis.aggregate import aggregates, matrices

    df, _, _ = board(study(tmp_path))
    ((tasks, scores),) = matrices(df).values()
    assert tasks == (TASK, OTHER)
    np.testing.assert_allclose(scores, [[0, 0], [0.5, 0.25], [1, 1], [1.5, 2]])
    agg = aggregates(df, reps=1000, seed=0)
    (row,) = agg.to_dict("records")
    assert (row["algorithm"], row["tasks"], row["runs"]) == ("sarsa", 2, 4)
    assert row["iqm"] == pytest.approx((0.25 + 0.5 + 1 + 1) / 4)  # the middle 4 of the 8 scores
    assert row["mean"] == pytest.approx((0.75 + 0.8125) / 2) and row["median"] == pytest.approx((0.75 + 0.8125) / 2)
    assert row["optimality_gap"] == pytest.approx(1 - (0 + 0 + 0.5 + 0.25 + 1 + 1 + 1 + 1) / 8)  # scores cut at 1
    for m in ("iqm", "median", "mean", "optimality_gap"):
        assert row[f"{m}_low"] <= row[m] <= row[f"{m}_high"] and row[f"{m}_low"] < row[f"{m}_high"], m
    np.random.seed(7)
    expected = np.random.rand()
    np.random.seed(7)
    again = aggregates(df, reps=1000, seed=0)
    assert np.random.rand() == expected  # numpy's global state is put back
    assert again.equals(agg)  # the same seed: the same intervals
    assert not aggregates(df, reps=1000, seed=1).equals(agg)


def test_probability_of_improvement(tmp_path):
    from rliable import metrics

    from keepaway_bench.analysis.aggregate import improvement, probability_of_improvement

    study(tmp_path)
    for task, scores in ((TASK, (5, 6, 7, 8)), (OTHER, (1, 2, 3, 4))):  # below every sarsa run of the task
        for k, s in enumerate(scores):
            make_run(tmp_path / task.split("/")[-1] / "dqn" / f"seed{k}", [10 * s] * 20, task=task, seed=k,
                     algorithm="dqn")
    for task, scores in ((TASK, (10, 15, 20, 25)), (OTHER, (5, 10, 25, 45))):  # sarsa's scores
        for k, s in enumerate(scores):
            make_run(tmp_path / task.split("/")[-1] / "ppo" / f"seed{k}", [10 * s] * 20, task=task, seed=k,
                     algorithm="ppo")
    df, _, _ = board(tmp_path)
    imp = improvement(df, reps=500, seed=0, order=["sarsa", "ppo", "dqn"])
    assert len(imp) == 6
    p = {(x, y): (v, lo, hi) for x, y, v, lo, hi in imp.itertuples(index=False)}
    assert p["sarsa", "dqn"] == (1.0, 1.0, 1.0) and p["dqn", "sarsa"] == (0.0, 0.0, 0.0)
    assert p["sarsa", "ppo"][0] == 0.5 and p["ppo", "sarsa"][0] == 0.5
    assert p["sarsa", "ppo"][1] < 0.5 < p["sarsa", "ppo"][2]
    assert p["ppo", "sarsa"][1:] == pytest.approx((1 - p["sarsa", "ppo"][2], 1 - p["sarsa", "ppo"][1]))
    assert improvement(df, reps=500, seed=0, order=["sarsa", "ppo", "dqn"]).equals(imp)
    rng = np.random.default_rng(0)  # the vectorised form is rliable's, ties included
    for _ in range(20):
        x, y = rng.integers(0, 4, size=(5, 3)).astype(float), rng.integers(0, 4, size=(3, 3)).astype(float)
        assert probability_of_improvement(x, y) == pytest.approx(metrics.probability_of_improvement(x, y))
    assert probability_of_improvement(x, x) == metrics.probability_of_improvement(x, x) == 0.5


def test_uneven_run_counts_use_the_smallest_with_a_warning(tmp_path):
    from keepaway_bench.analysis.aggregate import aggregates

    study(tmp_path)
    make_run(tmp_path / "full" / "sarsa" / "seed9", [300] * 20, seed=9)  # a fifth run on TASK only (last in order)
    df, _, _ = board(tmp_path)
    agg = aggregates(df, reps=200, seed=0)
    assert agg["runs"].tolist() == [4] and agg["mean"].iloc[0] == pytest.approx((0.75 + 0.8125) / 2)
    assert agg.attrs["warnings"] == [f"aggregate of sarsa: its tasks have different run counts ({TASK}: 5, {OTHER}: 4); "
                                     "the first 4 runs of each task are used"]


def test_aggregates_over_different_task_sets_are_flagged(tmp_path):
    from keepaway_bench.analysis.aggregate import aggregates, improvement

    study(tmp_path)
    make_run(tmp_path / "hold", [150] * 20, command="eval", algorithm="always_hold")  # a benchmark: not aggregated
    for k in range(4):  # a learner on TASK only
        make_run(tmp_path / "ppo" / f"seed{k}", [150] * 20, algorithm="ppo", seed=k)
    df, _, _ = board(tmp_path)
    agg = aggregates(df, reps=200, seed=0)
    assert dict(zip(agg["algorithm"], agg["tasks"])) == {"sarsa": 2, "ppo": 1}
    assert agg.attrs["warnings"] == [f"the aggregates are over different task sets: sarsa: 2 ({TASK}, {OTHER}); "
                                     f"ppo: 1 ({TASK})"]
    assert improvement(df, reps=200, seed=0).empty  # no pair with the same tasks


def test_cli_writes_the_aggregate_and_improvement_csvs(tmp_path, capsys):
    from keepaway_bench.analysis.aggregate import aggregates, improvement

    study(tmp_path / "runs")
    for k, s in enumerate((12, 13, 14, 15)):
        make_run(tmp_path / "runs" / "full" / "dqn" / f"seed{k}", [10 * s] * 20, algorithm="dqn", seed=k)
        make_run(tmp_path / "runs" / "unrestricted" / "dqn" / f"seed{k}", [10 * s] * 20, algorithm="dqn", seed=k,
                 task=OTHER)
    prefix = tmp_path / "out" / "lb"
    assert cli.main(["leaderboard", str(tmp_path / "runs"), f"out={prefix}", "bootstrap=300", "seed=3"]) == 0
    out = capsys.readouterr().out
    assert "\n## Aggregate over tasks (normalised scores)\n" in out and "\n## Probability of improvement\n" in out
    assert "B=300, seed=3" in out and "gamma=1" in out and "0 = random, 1 = hand-coded keepers" in out
    df, _, _ = board(tmp_path / "runs")
    agg, imp = aggregates(df, 300, 3), improvement(df, 300, 3, order=["sarsa", "dqn"])
    got_agg, got_imp = pd.read_csv(f"{prefix}_aggregates.csv"), pd.read_csv(f"{prefix}_improvement.csv")
    assert got_agg["algorithm"].tolist() == agg["algorithm"].tolist() == ["sarsa", "dqn"]
    np.testing.assert_allclose(got_agg.iloc[:, 1:].to_numpy(float), agg.iloc[:, 1:].to_numpy(float))
    assert got_imp[["x", "y"]].values.tolist() == [["sarsa", "dqn"], ["dqn", "sarsa"]]
    np.testing.assert_allclose(got_imp.iloc[:, 2:].to_numpy(float), imp.iloc[:, 2:].to_numpy(float))
    assert "normalised" in pd.read_csv(f"{prefix}.csv").columns
    assert sorted(p.name for p in prefix.parent.iterdir()) == ["lb.csv", "lb.md", "lb_aggregates.csv",
                                                               "lb_improvement.csv"]  # no temp files
    # without references: one warning line, no sections, header-only tables
    make_run(tmp_path / "bare", [100] * 20, command="eval", algorithm="random")
    assert cli.main(["leaderboard", str(tmp_path / "bare"), f"out={tmp_path / 'bare_out'}", "bootstrap=100"]) == 0
    captured = capsys.readouterr()
    assert captured.err == ("warning: no task has both a random and a handcoded eval row; the aggregates over tasks "
                            "(normalised scores) are left out\n") and "## " not in captured.out
    assert pd.read_csv(tmp_path / "bare_out_aggregates.csv").empty


def test_a_run_with_the_settings_of_a_named_config_file_is_labelled_by_it(tmp_path):
    """configs/algorithm/ppo_tuned.yaml (name: ppo): a ppo run with exactly its settings is
    ``ppo (ppo_tuned)``; with one setting off, the settings that differ from ppo's defaults are named."""
    from pathlib import Path

    import yaml

    tuned = yaml.safe_load((Path(__file__).parents[2] / "configs" / "algorithm" / "ppo_tuned.yaml").read_text())
    default = yaml.safe_load((Path(__file__).parents[2] / "configs" / "algorithm" / "ppo.yaml").read_text())
    other = {**tuned, "n_epochs": 7}
    for name, alg in (("defaults", default), ("tuned", tuned), ("other", other)):
        make_run(tmp_path / name, [200] * 20, algorithm="ppo", config={"algorithm": alg})
    df, _, _ = board(tmp_path)
    differ = [k for k in sorted(default) if k != "name" and other[k] != default[k]]
    assert sorted(df["algorithm"]) == sorted(["ppo", "ppo (ppo_tuned)",
                                              "ppo (" + ", ".join(f"{k}={other[k]}" for k in differ) + ")"])
