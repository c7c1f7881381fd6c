"""Figures of run folders (keepaway-bench plot): synthetic run folders, no simulator."""

import json

import numpy as np
import pandas as pd
import pytest

from keepaway_bench import cli
from keepaway_bench.stats import t95
from keepaway_bench.analysis.leaderboard import collect, leaderboard
from keepaway_bench.analysis.plots import (curve_groups, curves_figure, histogram_data, histograms_figure, main,
                                           summary_figure)

TASK = "3v2-20x20/classic/full"
PNG = b"\x89PNG\r\n\x1a\n"


def make_run(folder, durations, command="train", task=TASK, algorithm="sarsa", seed=0, sim_hours=1, trained=None):
    """A run folder as train / eval write it: run.json and episodes.parquet (durations in cycles)."""
    folder.mkdir(parents=True, exist_ok=True)
    meta = {"command": command, "status": "complete", "task": task, "algorithm": algorithm, "seed": seed,
            "versions": {"keepaway_bench": "0.1.0"}, "git_commit": "c0ffee0000",
            "config": {"budget": {"sim_hours": sim_hours, "episodes": None}}}
    if trained is not None:
        meta["trained"] = trained
    (folder / "run.json").write_text(json.dumps(meta))
    d = np.asarray(durations, dtype=np.int64)
    end = np.cumsum(d)
    pd.DataFrame({"episode": np.arange(1, len(d) + 1), "duration": d, "reason": ["t"] * len(d),
                  "sim_hours": end / 36000.0}).to_parquet(folder / "episodes.parquet", index=False)
    return folder


def two_train_runs(root):
    # 360 cycles = 36 s = 0.01 h per episode; run b's last 10 episodes last 72 s (0.02 h)
    make_run(root / "sarsa" / "seed0", [360] * 20, seed=0)
    make_run(root / "sarsa" / "seed1", [360] * 10 + [720] * 10, seed=1)


def eval_runs(root, task=TASK):
    make_run(root / "random" / "seed0", [20, 30, 30, 40, 50, 160], command="eval", algorithm="random", task=task)
    make_run(root / "random" / "seed1", [30, 40, 40, 70], command="eval", algorithm="random", task=task, seed=1)
    make_run(root / "handcoded" / "seed0", [100, 120, 80, 300, 90], command="eval", algorithm="handcoded", task=task)


def load(*paths):
    runs, _, _ = collect([str(p) for p in paths])
    return runs, leaderboard(runs, bootstrap=200)


def test_curve_mean_is_the_mean_of_the_runs_interpolated_curves(tmp_path):
    two_train_runs(tmp_path)
    runs, _ = load(tmp_path)
    (g,) = curve_groups(runs, window=5, points=16)[TASK]
    assert (g.algorithm, g.budget, g.runs) == ("sarsa", "1 h", 2)
    # both runs' first full window ends at episode 5 (0.05 h), both end at 0.2 h: the grid is 0.05, 0.06, ...
    assert g.hours[0] == pytest.approx(0.05) and g.hours[-1] == pytest.approx(0.2)
    # at 0.13 h run a's window mean is 36 s; run b's lies between episode 11 (0.12 h: 4 x 36 s + 72 s over 5
    # = 43.2 s) and 12 (0.14 h: 50.4 s), i.e. 46.8 s: mean 41.4 s, t interval t95(1) * sd / sqrt(2)
    assert g.hours[8] == pytest.approx(0.13)
    assert g.mean[8] == pytest.approx(41.4)
    assert g.half[8] == pytest.approx(t95(1) * np.std([36.0, 46.8], ddof=1) / np.sqrt(2))
    assert g.mean[0] == pytest.approx(36.0) and g.mean[-1] == pytest.approx(54.0)  # 36 and 72 s at the ends


def test_curves_figure_draws_the_mean_and_a_zero_width_band_for_identical_runs(tmp_path):
    for k in range(2):
        make_run(tmp_path / f"seed{k}", [360] * 10 + [720] * 10, seed=k)
    runs, board = load(tmp_path)
    fig, groups = curves_figure(runs, board, window=5)
    (g,) = groups[TASK]
    assert np.all(g.half == 0)
    ax = fig.axes[0]
    (line,) = [ln for ln in ax.get_lines() if ln.get_label() == "sarsa, 1 h (n=2)"]
    np.testing.assert_allclose(line.get_ydata(), g.mean)
    assert line.get_ydata()[-1] == pytest.approx(72.0)


def test_curves_show_benchmark_eval_lines_and_one_subplot_per_task(tmp_path):
    two_train_runs(tmp_path / "a")
    make_run(tmp_path / "b" / "seed0", [360] * 20, task="3v2-20x20/classic/unrestricted")
    eval_runs(tmp_path / "e")
    runs, board = load(tmp_path)
    fig, groups = curves_figure(runs, board, window=5)
    assert sorted(groups) == ["3v2-20x20/classic/full", "3v2-20x20/classic/unrestricted"]
    visible = [ax for ax in fig.axes if ax.get_visible()]
    assert [ax.get_title() for ax in visible] == sorted(groups)
    refs = {ln.get_label().split(" ")[0]: ln for ln in visible[0].get_lines() if "(eval" in ln.get_label()}
    assert set(refs) == {"random", "handcoded"}
    assert refs["handcoded"].get_linestyle() == "--" and refs["random"].get_linestyle() == ":"
    hc = board[board["algorithm"] == "handcoded"]["final"].iloc[0]
    assert refs["handcoded"].get_ydata()[0] == pytest.approx(hc)
    assert not [ln for ln in visible[1].get_lines() if "(eval" in ln.get_label()]  # no evals of that task


def test_histogram_shares_are_np_histogram_of_the_pooled_durations(tmp_path):
    eval_runs(tmp_path)
    runs, _ = load(tmp_path)
    h = histogram_data(runs, tail_quantile=100.0)[TASK]
    assert list(h.shares) == ["handcoded", "random"]  # benchmark order, all runs of a policy pooled
    pooled = np.array([20, 30, 30, 40, 50, 160, 30, 40, 40, 70]) / 10.0
    counts, _ = np.histogram(pooled, bins=h.edges)
    np.testing.assert_allclose(h.shares["random"], counts / len(pooled))
    assert h.shares["random"].sum() == pytest.approx(1.0)
    assert h.stats["random"] == {"episodes": 10, "runs": 2, "mean": pytest.approx(5.1), "median": pytest.approx(4.0)}
    # with the x range cut at a percentile, the longer episodes are in the last bin: shares still sum to 1
    cut = histogram_data(runs, tail_quantile=50.0)[TASK]
    assert cut.edges[-1] < 30.0 and cut.shares["handcoded"].sum() == pytest.approx(1.0)
    fig, _ = histograms_figure(runs)
    steps = {p.get_label().split(" ")[0]: p for p in fig.axes[0].patches}
    values, edges, _ = steps["random"].get_data()
    hist = histogram_data(runs)[TASK]
    np.testing.assert_allclose(values, hist.shares["random"])
    np.testing.assert_allclose(edges, hist.edges)


def test_summary_has_one_bar_per_leaderboard_row_in_its_order(tmp_path):
    two_train_runs(tmp_path / "t")
    eval_runs(tmp_path / "e")
    eval_runs(tmp_path / "u", task="3v2-20x20/classic/unrestricted")
    make_run(tmp_path / "t" / "sarsa" / "seed0" / "eval", [500, 600], command="eval", trained={"run": "x"})
    runs, board = load(tmp_path)
    fig, data = summary_figure(board)
    assert len(data) == len(board) == 6
    assert [(t, f) for t, _, f, _, _ in data] == list(zip(board["task"], board["final"]))
    widths, labels = [], []
    for ax in fig.axes:
        assert ax.yaxis_inverted()  # y = 0, the task's first row, on top
        widths += [p.get_width() for p in sorted(ax.patches, key=lambda p: p.get_y())]  # top to bottom
        labels += [t.get_text() for t in sorted(ax.get_yticklabels(), key=lambda t: t.get_position()[1])]
    np.testing.assert_allclose(widths, board["final"])
    assert labels == [label for _, label, _, _, _ in data]
    assert labels[:3] == ["sarsa (frozen eval), n=1", "handcoded (eval), n=1", "random (eval), n=2"]  # 55, 13.8, 5.1 s
    assert "sarsa (train, 1 h), n=2" in labels
    # whiskers (the bootstrap interval) only for rows of two or more runs, spanning ci_low..ci_high
    from matplotlib.container import ErrorbarContainer

    whiskers = sorted(tuple(sorted(seg[:, 0])) for ax in fig.axes for c in ax.containers
                      if isinstance(c, ErrorbarContainer) for seg in c.lines[2][0].get_segments())
    rows = board[board["seeds"] > 1]
    assert len(rows) == len(whiskers) == 3  # random on both tasks, sarsa train
    np.testing.assert_allclose(whiskers, sorted(zip(rows["ci_low"], rows["ci_high"])))


def test_bad_input_exits_2_with_one_line(tmp_path, capsys):
    two_train_runs(tmp_path / "runs")
    (tmp_path / "empty").mkdir()
    out = f"out={tmp_path / 'fig'}"
    cases = [[], [out], [str(tmp_path / "empty"), out], [str(tmp_path / "missing"), out],
             [str(tmp_path / "runs")], [str(tmp_path / "runs"), out, "kind=bars"],
             [str(tmp_path / "runs"), out, "window=0"], [str(tmp_path / "runs"), out, "window=x"],
             [str(tmp_path / "runs"), out, "colour=red"], [str(tmp_path / "runs"), out, "bootstrap=99"],
             [str(tmp_path / "runs"), out, "bootstrap=x"], [str(tmp_path / "runs"), out, "seed=-1"]]
    for args in cases:
        assert cli.main(["plot", *args]) == 2, args
        err = capsys.readouterr().err
        assert err.startswith("error: plot: ") and err.count("\n") == 1, (args, err)
    assert not (tmp_path / "fig").exists()


def test_a_kind_without_runs_is_skipped_with_a_warning(tmp_path, capsys):
    two_train_runs(tmp_path / "runs")
    out = tmp_path / "fig"
    assert main([str(tmp_path / "runs"), f"out={out}", "window=5", "bootstrap=100"]) == 0
    captured = capsys.readouterr()
    no_refs = "no task with both a random and a handcoded eval row among the folders"
    assert captured.err == ("warning: histograms: no eval run among the folders; histograms.png not written\n"
                            + "".join(f"warning: {k}: {no_refs}; {k}.png not written\n"
                                      for k in ("intervals", "improvement", "profiles")))
    assert sorted(p.name for p in out.iterdir()) == ["curves.png", "summary.png"]
    assert captured.out.split() == [str(out / "curves.png"), str(out / "summary.png")]
    assert main([str(tmp_path / "runs"), f"out={out}", "kind=histograms"]) == 0
    assert "histograms.png not written" in capsys.readouterr().err


KINDS = ("curves", "histograms", "summary", "intervals", "improvement", "profiles")


def test_cli_writes_the_six_pngs(tmp_path, capsys):
    two_train_runs(tmp_path / "runs")
    for k in range(2):  # a second learner: a pair for improvement.png
        make_run(tmp_path / "runs" / "dqn" / f"seed{k}", [300 + 20 * k] * 20, algorithm="dqn", seed=k)
    eval_runs(tmp_path / "runs" / "policies")
    out = tmp_path / "fig"
    assert cli.main(["plot", str(tmp_path / "runs"), f"out={out}", "window=5", "bootstrap=200"]) == 0
    captured = capsys.readouterr()
    assert captured.out.split() == [str(out / f"{k}.png") for k in KINDS] and captured.err == ""
    for kind in KINDS:
        data = (out / f"{kind}.png").read_bytes()
        assert data[:8] == PNG and 10_000 < len(data) < 2_000_000, (kind, len(data))
    assert sorted(p.name for p in out.iterdir()) == sorted(f"{k}.png" for k in KINDS)  # no temp files
    for kind in ("intervals", "improvement", "profiles"):  # one kind alone writes only its figure
        assert cli.main(["plot", str(tmp_path / "runs"), f"out={tmp_path / kind}", f"kind={kind}",
                         "bootstrap=100"]) == 0
        assert capsys.readouterr().out.split() == [str(tmp_path / kind / f"{kind}.png")]
