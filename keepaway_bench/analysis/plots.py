"""Paper-style figures of run folders (PNG, matplotlib's Agg canvas).

    keepaway-bench plot <folder> [<folder> ...] out=<folder>
        [kind=all|curves|histograms|summary|intervals|improvement|profiles] [window=1000] [last_hours=5]
        [bootstrap=10000] [seed=0]

Folders are found and read as by ``keepaway-bench leaderboard`` (``leaderboard.collect``: run folders or
folders searched recursively for them; excluded and unreadable runs are warnings). Figures, each written
atomically into ``out``:

- ``curves.png`` (train runs): per task a subplot; per (algorithm, budget) the mean across runs of the
  §14.2 learning curves (``curves.learning_curve`` with ``window`` episodes), each run's curve linearly
  interpolated on a common grid of simulated hours from the first hour at which every run has a full
  window to the last hour every run reaches, with the 95% t band across runs (``stats.mean_ci``);
  benchmark policies' eval rows of the task (``final`` of the leaderboard) as horizontal lines (handcoded
  dashed, random dotted, always_hold dash-dot).
- ``histograms.png`` (eval runs: benchmark policies and frozen evaluations): per task a subplot; per
  policy (its runs pooled) a step histogram of episode durations (s), as shares of its episodes, on
  bins shared by the task's policies; the last bin also holds the episodes longer than the x range.
- ``summary.png``: every leaderboard row's ``final`` (s) as a horizontal bar with its bootstrap 95%
  interval, one panel per task, rows in the leaderboard's order (top to bottom).
- ``intervals.png``: per algorithm the IQM, median, mean and optimality gap of its normalised scores over
  the tasks with random and handcoded eval rows, with their 95% stratified bootstrap intervals
  (``aggregate.aggregates``, ``bootstrap`` resamples, ``seed``; rliable's ``plot_interval_estimates``).
- ``improvement.png``: P(X > Y) with its interval for each pair of algorithms with the same tasks, X the one
  higher in the aggregate table (``aggregate.improvement``; rliable's ``plot_probability_of_improvement``).
- ``profiles.png``: performance profiles, per algorithm the share of its runs (over its tasks) with a
  normalised score above tau, with 95% bootstrap bands (``aggregate.profiles``, at most 2000 resamples;
  rliable's ``plot_performance_profiles``); tau = 0 is random, 1 the hand-coded keepers.

A kind without runs to show is skipped with a warning. The written paths go to stdout.
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence

import numpy as np
import pandas as pd

from ..atomic import write_atomic
from ..options import parse_options
from ..stats import mean_ci
from ..task import CYCLES_PER_SECOND, ConfigError
from .aggregate import (IMPROVEMENT_COLUMNS, METRIC_NAMES, METRICS, PROFILE_REPS, aggregates, entries, improvement,
                        profiles)
from .curves import WINDOW, learning_curve
from .leaderboard import FROZEN, NO_LEARNERS, Run, collect, leaderboard, score_options

DEFAULTS = {"out": "", "kind": "all", "window": str(WINDOW), "last_hours": "5", "bootstrap": "10000", "seed": "0"}
KINDS = ("curves", "histograms", "summary", "intervals", "improvement", "profiles")
TAUS = 101  # points of a performance profile's tau grid
GRID_POINTS = 400  # points of the common hours grid of a curve group
BENCHMARK_STYLES = {"handcoded": "--", "random": ":", "always_hold": "-."}
BENCHMARK_COLOURS = {"handcoded": "black", "random": "tab:gray", "always_hold": "tab:brown"}
PALETTE = ["tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:pink", "tab:olive", "tab:cyan",
           "navy", "darkgoldenrod", "teal", "crimson"]
MAX_BINS = 60  # at most this many histogram bins over the x range
TAIL_QUANTILE = 99.0  # the histogram x range ends at this percentile of the task's pooled durations


@dataclass
class CurveGroup:
    """The mean learning curve of one (task, algorithm, budget) group of train runs on its hours grid."""

    task: str
    algorithm: str
    budget: str
    runs: int
    hours: np.ndarray
    mean: np.ndarray
    half: np.ndarray  # half-width of the 95% t interval across runs (nan for one run)
    curves: list[tuple[np.ndarray, np.ndarray]] = field(repr=False, default_factory=list)

    @property
    def label(self) -> str:
        return f"{self.algorithm}, {self.budget} (n={self.runs})"


@dataclass
class TaskHistograms:
    """One task's shared bin edges (s) and, per policy, the shares of its pooled episodes per bin."""

    task: str
    edges: np.ndarray
    shares: dict[str, np.ndarray]
    stats: dict[str, dict[str, float]]  # per policy: episodes, runs, mean, median (s)


def _colours(keys: Sequence[Any]) -> dict[Any, str]:
    """A colour per key, benchmark policies their own, the others from PALETTE in sorted order."""
    out: dict[Any, str] = {}
    others = sorted({k for k in keys if k not in BENCHMARK_COLOURS}, key=str)
    for k in keys:
        out[k] = BENCHMARK_COLOURS.get(k) if k in BENCHMARK_COLOURS else PALETTE[others.index(k) % len(PALETTE)]
    return out


def _grid(n_axes: int, ncols_max: int = 2) -> tuple[int, int]:
    ncols = min(n_axes, ncols_max)
    return math.ceil(n_axes / ncols), ncols


def _new_figure(width: float, height: float):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height), layout="constrained")
    FigureCanvasAgg(fig)
    return fig


# ---------------------------------------------------------------------------------------------- curves

def curve_groups(runs: Sequence[Run], window: int = WINDOW, points: int = GRID_POINTS,
                 warnings: list[str] | None = None) -> dict[str, list[CurveGroup]]:
    """Per task, the mean curve of each (algorithm, budget) group of its train runs (sorted by algorithm,
    budget). A run with fewer than ``window`` episodes has no full window and is left out (a warning); a
    group whose runs share no span of hours is skipped (a warning)."""
    warnings = [] if warnings is None else warnings
    by: dict[tuple[str, str, str], list[Run]] = {}
    for r in runs:
        if r.kind == "train":
            by.setdefault((str(r.meta["task"]), r.algorithm, r.budget), []).append(r)
    out: dict[str, list[CurveGroup]] = {}
    for (task, alg, budget), rs in sorted(by.items()):
        curves = []
        for r in rs:
            if len(r.durations) < window:
                warnings.append(f"{r.path}: {len(r.durations)} episodes < window={window}; left out of the curves")
                continue
            curves.append(learning_curve(r.durations, window))
        if not curves:
            continue
        start, end = max(x[0] for x, _ in curves), min(x[-1] for x, _ in curves)
        if not end > start:
            warnings.append(f"curves of {task} / {alg} / {budget}: its runs share no span of simulated hours "
                            "with a full window; skipped")
            continue
        hours = np.linspace(start, end, points)
        ys = np.array([np.interp(hours, x, y) for x, y in curves])
        stats = [mean_ci(ys[:, j]) for j in range(points)]
        out.setdefault(task, []).append(CurveGroup(task, alg, budget, len(curves), hours,
                                                   np.array([m for m, _ in stats]), np.array([h for _, h in stats]),
                                                   curves))
    return out


def curves_figure(runs: Sequence[Run], board: pd.DataFrame, window: int = WINDOW,
                  warnings: list[str] | None = None):
    """The learning-curve figure and its data (``curve_groups``); (None, {}) without train runs."""
    groups = curve_groups(runs, window, warnings=warnings)
    if not groups:
        return None, groups
    tasks = sorted(groups)
    colours = _colours([(g.algorithm, g.budget) for t in tasks for g in groups[t]])
    nrows, ncols = _grid(len(tasks))
    legend_rows = max(math.ceil((len(groups[t]) + 3) / 2) for t in tasks)  # groups and benchmark lines
    fig = _new_figure(6.8 * ncols, (4.3 + 0.2 * legend_rows) * nrows)
    axes = fig.subplots(nrows, ncols, squeeze=False).ravel()
    for ax, task in zip(axes, tasks):
        for g in groups[task]:
            c = colours[(g.algorithm, g.budget)]
            ax.plot(g.hours, g.mean, color=c, lw=1.6, label=g.label)
            if g.runs > 1:
                ax.fill_between(g.hours, g.mean - g.half, g.mean + g.half, color=c, alpha=0.2, lw=0)
        refs = board[(board["task"] == task) & (board["kind"] == "eval") & board["algorithm"].isin(BENCHMARK_STYLES)]
        for _, row in refs.iterrows():
            alg = row["algorithm"]
            ax.axhline(row["final"], color=BENCHMARK_COLOURS[alg], ls=BENCHMARK_STYLES[alg], lw=1.2,
                       label=f"{alg} (eval, n={row['seeds']}): {row['final']:.1f} s")
        ax.set_title(task, fontsize=10)
        ax.set_xlabel("simulated hours")
        ax.set_ylabel(f"episode duration (s), mean of {window} episodes")
        ax.set_xlim(left=0)
        ax.set_ylim(bottom=0)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.13), ncols=2, frameon=False)
    for ax in axes[len(tasks):]:
        ax.set_visible(False)
    fig.suptitle(f"Learning curves: mean over runs, 95% t interval across runs (window {window} episodes)",
                 fontsize=11)
    return fig, groups


# ------------------------------------------------------------------------------------------ histograms

def _nice_step(span: float, max_bins: int) -> float:
    """The smallest of 0.1, 0.2, 0.5, 1, 2, 5, 10, ... seconds giving at most ``max_bins`` bins."""
    step = 0.1
    while span / step > max_bins:
        for m in (2.0, 2.5, 2.0):  # 0.1 -> 0.2 -> 0.5 -> 1 -> ...
            step *= m
            if span / step <= max_bins:
                break
    return round(step, 10)


def histogram_data(runs: Sequence[Run], max_bins: int = MAX_BINS,
                   tail_quantile: float = TAIL_QUANTILE) -> dict[str, TaskHistograms]:
    """Per task with eval runs: shared bins from 0 to the ``tail_quantile`` percentile of the task's pooled
    durations (the last bin open-ended: it also counts longer episodes) and per policy the share of its
    pooled episodes in each bin (summing to 1)."""
    by: dict[str, dict[str, list[Run]]] = {}
    for r in runs:
        if r.kind == "eval":
            by.setdefault(str(r.meta["task"]), {}).setdefault(r.algorithm, []).append(r)
    out: dict[str, TaskHistograms] = {}
    for task, policies in sorted(by.items()):
        cycles = {p: np.concatenate([r.durations for r in rs]) for p, rs in policies.items()}
        pooled = np.concatenate(list(cycles.values()))
        top = max(float(np.percentile(pooled, tail_quantile)) / CYCLES_PER_SECOND, 0.1)
        step = _nice_step(top, max_bins)
        step_c = int(round(step * 10))  # bin width in cycles (durations are whole cycles)
        nbins = max(1, math.ceil(top / step))
        edges_c = np.arange(nbins + 1) * step_c - 0.5  # bin k holds k*step_c .. (k+1)*step_c - 1 cycles
        shares, stats = {}, {}
        for p in sorted(cycles, key=_policy_order):
            d = cycles[p]
            counts, _ = np.histogram(np.minimum(d, edges_c[-1] - 0.5), bins=edges_c)
            shares[p] = counts / len(d)
            stats[p] = {"episodes": len(d), "runs": len(policies[p]), "mean": float(d.mean()) / CYCLES_PER_SECOND,
                        "median": float(np.median(d)) / CYCLES_PER_SECOND}
        out[task] = TaskHistograms(task, (edges_c + 0.5) / CYCLES_PER_SECOND, shares, stats)
    return out


def _policy_order(p: str) -> tuple[int, str]:
    """Benchmark policies first (handcoded, random, always_hold), then the others by name."""
    order = list(BENCHMARK_STYLES)
    return (order.index(p), p) if p in order else (len(order), p)


def histograms_figure(runs: Sequence[Run]):
    """The episode-length histogram figure and its data (``histogram_data``); (None, {}) without eval runs."""
    data = histogram_data(runs)
    if not data:
        return None, data
    tasks = sorted(data)
    colours = _colours(sorted({p.removesuffix(FROZEN) for t in tasks for p in data[t].shares}))
    nrows, ncols = _grid(len(tasks))
    fig = _new_figure(6.8 * ncols, 4.6 * nrows)
    axes = fig.subplots(nrows, ncols, squeeze=False).ravel()
    for ax, task in zip(axes, tasks):
        h = data[task]
        for p, s in h.shares.items():
            st = h.stats[p]
            ax.stairs(s, h.edges, color=colours[p.removesuffix(FROZEN)], lw=1.4,
                      ls="--" if p.endswith(FROZEN) else "-",
                      label=f"{p} (n={st['episodes']}): mean {st['mean']:.1f} s, median {st['median']:.1f} s")
        ax.set_title(task, fontsize=10)
        ax.set_xlabel(f"episode duration (s); last bin: {h.edges[-2]:g} s and longer")
        ax.set_ylabel(f"share of episodes per {h.edges[1] - h.edges[0]:g} s bin")
        ax.set_xlim(0, h.edges[-1] * 1.01)  # the open-ended last bin stays visible
        ax.set_ylim(bottom=0)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7.5, loc="upper right", framealpha=0.9)
    for ax in axes[len(tasks):]:
        ax.set_visible(False)
    fig.suptitle("Episode durations of evaluation runs (each policy's runs pooled)", fontsize=11)
    return fig, data


# --------------------------------------------------------------------------------------------- summary

def _row_label(row: pd.Series) -> str:
    kind = f"train, {row['budget']}" if row["kind"] == "train" else (
        "" if str(row["algorithm"]).endswith(FROZEN) else "eval")
    return f"{row['algorithm']}" + (f" ({kind})" if kind else "") + f", n={row['seeds']}"


def summary_figure(board: pd.DataFrame, last_hours: float = 5.0):
    """Every leaderboard row's final score with its bootstrap interval; (None, []) for an empty board.
    The data: per row, in the leaderboard's order, (task, label, final, ci_low, ci_high)."""
    if board.empty:
        return None, []
    tasks = list(dict.fromkeys(board["task"]))
    counts = [int((board["task"] == t).sum()) for t in tasks]
    width = 7.5 + 0.06 * max(len(_row_label(r)) for _, r in board.iterrows())
    fig = _new_figure(width, 0.6 + sum(0.32 * c + 0.55 for c in counts))
    axes = fig.subplots(len(tasks), 1, sharex=True, squeeze=False, gridspec_kw={"height_ratios": counts}).ravel()
    data = []
    top = float(np.nanmax(np.concatenate([board["final"].to_numpy(float), board["ci_high"].to_numpy(float)])))
    for ax, task in zip(axes, tasks):
        rows = board[board["task"] == task]
        y = np.arange(len(rows))
        labels, colours, finals, lows, highs = [], [], [], [], []
        for _, row in rows.iterrows():
            alg = str(row["algorithm"])
            labels.append(_row_label(row))
            colours.append("tab:blue" if row["kind"] == "train" else
                           "tab:orange" if alg.endswith(FROZEN) else BENCHMARK_COLOURS.get(alg, "tab:gray"))
            finals.append(float(row["final"]))
            lows.append(float(row["ci_low"]))
            highs.append(float(row["ci_high"]))
            data.append((task, labels[-1], finals[-1], lows[-1], highs[-1]))
        f, lo, hi = np.array(finals), np.array(lows), np.array(highs)
        ax.barh(y, f, color=colours, alpha=0.75, height=0.7)
        ci = np.isfinite(lo) & np.isfinite(hi)  # one run: no interval, no whiskers
        if ci.any():
            ax.errorbar(f[ci], y[ci], xerr=np.vstack([f[ci] - lo[ci], hi[ci] - f[ci]]), fmt="none",
                        ecolor="black", elinewidth=1, capsize=3)
        for yi, fi, hi_ in zip(y, f, hi):
            ax.text((hi_ if np.isfinite(hi_) else fi) + 0.01 * top, yi, f"{fi:.1f}", va="center", fontsize=8)
        ax.set_yticks(y, labels, fontsize=8.5)
        ax.invert_yaxis()  # the leaderboard's first row on top
        ax.set_title(task, fontsize=10, loc="left")
        ax.grid(axis="x", alpha=0.3)
        ax.set_xlim(0, top * 1.1)
    axes[-1].set_xlabel("final score (s): train runs, mean episode duration of their last "
                        f"{last_hours:g} simulated hours; eval runs, "
                        "of all their episodes\nbar: mean over the row's n runs; whiskers: bootstrap 95% interval "
                        "of that mean (none for one run)", fontsize=8.5)
    fig.suptitle("Leaderboard: final score per task, algorithm and kind", fontsize=11)
    return fig, data


# ------------------------------------------------------------------------- aggregates over tasks (rliable)

NORMALISED = "normalised score (0 = random, 1 = hand-coded keepers of the task)"


def _algorithm_colours(names: Sequence[str]) -> dict[str, str]:
    return {n: PALETTE[k % len(PALETTE)] for k, n in enumerate(names)}


def intervals_figure(agg: pd.DataFrame):
    """rliable's ``plot_interval_estimates`` of the aggregate table (``aggregate.aggregates``): per algorithm
    the four aggregates as a bar over their interval with a tick at the point estimate, the table's first
    row on top; None for an empty table. rliable draws through pyplot: the figure is taken off pyplot's
    list and drawn on matplotlib's Agg canvas."""
    if agg.empty:
        return None
    from matplotlib import pyplot as plt
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from rliable import plot_utils

    names = agg["algorithm"].tolist()[::-1]  # rliable's first algorithm is the bottom row
    rows = agg.set_index("algorithm")
    point = {n: rows.loc[n, list(METRICS)].to_numpy(float) for n in names}
    interval = {n: np.array([[rows.loc[n, f"{m}_low"] for m in METRICS], [rows.loc[n, f"{m}_high"] for m in METRICS]],
                            dtype=float) for n in names}
    fig, _ = plot_utils.plot_interval_estimates(point, interval, [METRIC_NAMES[m] for m in METRICS], algorithms=names,
                                                colors=_algorithm_colours(names[::-1]), row_height=0.55,
                                                xlabel=NORMALISED, xlabel_y_coordinate=-0.5 / (0.55 * len(names)))
    plt.close(fig)
    FigureCanvasAgg(fig)
    fig.suptitle(f"Aggregates over tasks: point estimate and 95% stratified bootstrap interval "
                 f"(runs per task: {', '.join(str(n) for n in sorted(set(agg['runs'])))})", y=1.08, fontsize=13)
    return fig


def improvement_figure(imp: pd.DataFrame, order: Sequence[str]):
    """rliable's ``plot_probability_of_improvement``: one bar per pair (X the one earlier in ``order``, the
    aggregate table's), P(X > Y) as a tick on its interval; None without pairs. Returns the figure and
    the pairs drawn, top to bottom: (x, y, probability, ci_low, ci_high)."""
    rank = {n: k for k, n in enumerate(order)}
    pairs = [tuple(r) for r in imp[IMPROVEMENT_COLUMNS].itertuples(index=False) if rank[r.x] < rank[r.y]]
    if not pairs:
        return None, []
    from rliable import plot_utils

    drawn = pairs[::-1]  # rliable's first pair is the bottom bar
    probs = {f"{x}\t{y}": p for x, y, p, _, _ in drawn}
    cis = {f"{x}\t{y}": np.array([lo, hi]) for x, y, _, lo, hi in drawn}
    width = 7.0 + 0.08 * max(len(n) for n in order)
    fig = _new_figure(width, 1.2 + 0.45 * len(pairs))
    ax = fig.subplots()
    plot_utils.plot_probability_of_improvement(probs, cis, pair_separator="\t", ax=ax, xticks=[0, 0.25, 0.5, 0.75, 1],
                                               colors=[PALETTE[k % len(PALETTE)] for k in range(len(drawn))],
                                               xlabel="P(X > Y): a run of X scores above a run of Y (normalised)",
                                               ticklabelsize="medium", labelsize="medium")
    ax.set_xlim(-0.02, 1.02)
    ax.axvline(0.5, color="black", lw=0.8, ls=":")
    fig.suptitle("Probability of improvement, 95% stratified independent bootstrap interval", fontsize=11)
    return fig, pairs


def profiles_figure(board: pd.DataFrame, agg: pd.DataFrame, reps: int = 10000, seed: int = 0):
    """rliable's performance profiles (``aggregate.profiles``) on a grid of ``TAUS`` taus from
    min(0, lowest score) to max(1, highest score), with their bootstrap bands; None without aggregates.
    Returns the figure, the taus and the profiles."""
    if agg.empty:
        return None, np.array([]), {}
    from rliable import plot_utils

    scores = np.concatenate([np.ravel(v) for per_task in entries(board).values() for v in per_task.values()])
    taus = np.linspace(min(0.0, float(scores.min())), max(1.0, float(scores.max())) * 1.02, TAUS)
    curves, bands = profiles(board, taus, reps, seed)
    names = agg["algorithm"].tolist()
    fig = _new_figure(9.0, 5.5)
    ax = fig.subplots()
    plot_utils.plot_performance_profiles({n: curves[n] for n in names}, taus, {n: bands[n] for n in names}, ax=ax,
                                         colors=_algorithm_colours(names), xlabel=r"normalised score $\tau$ "
                                         "(0 = random, 1 = hand-coded keepers of the task)",
                                         ylabel=r"fraction of runs with score $> \tau$", labelsize="medium",
                                         ticklabelsize="medium")
    for x, text in ((0.0, "random"), (1.0, "hand-coded")):
        ax.axvline(x, color="black", lw=0.8, ls="--" if x else ":")
        ax.text(x, 1.02, text, ha="center", fontsize=8, transform=ax.get_xaxis_transform())
    ax.legend(fontsize=8, loc="upper right", framealpha=0.9)
    fig.suptitle(f"Performance profiles over the tasks with both references; 95% stratified bootstrap bands "
                 f"(B={min(reps, PROFILE_REPS)})", fontsize=11)
    return fig, taus, curves


# ---------------------------------------------------------------------------------------------- output

def save_png(fig, path: Path, tight: bool = False) -> Path:
    """Write ``fig`` as a PNG at ``path`` atomically (a temporary file in the same folder, then rename);
    ``tight``: cropped to what is drawn (rliable's interval figure draws outside its canvas)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    crop = {"bbox_inches": "tight"} if tight else {}
    return write_atomic(path, lambda tmp: fig.savefig(tmp, format="png", dpi=120, **crop))


def _options(args: list[str]) -> tuple[list[str], Path, list[str], int, float, int, int]:
    folders = [a for a in args if "=" not in a]
    opts = parse_options([a for a in args if "=" in a], DEFAULTS, "plot")
    if not folders:
        raise ConfigError("plot: give at least one run folder or folder of run folders")
    if not opts["out"]:
        raise ConfigError("plot: out=<folder> is required (the folder the figures are written to)")
    if opts["kind"] == "all":
        kinds = list(KINDS)
    elif opts["kind"] in KINDS:
        kinds = [opts["kind"]]
    else:
        raise ConfigError(f"plot: kind={opts['kind']!r} is not allowed; allowed: all, {', '.join(KINDS)}")
    try:
        window = int(opts["window"])
    except ValueError:
        window = 0
    if window < 1:
        raise ConfigError(f"plot: window={opts['window']!r} is not allowed; allowed: integers >= 1")
    last_hours, bootstrap, seed = score_options("plot", opts)
    out = Path(opts["out"])
    if out.exists() and not out.is_dir():
        raise ConfigError(f"plot: out={opts['out']} is not a folder")
    return folders, out, kinds, window, last_hours, bootstrap, seed


def make_plots(folders: Sequence[str], out: Path, kinds: Sequence[str] = KINDS, window: int = WINDOW,
               last_hours: float = 5.0, bootstrap: int = 10000, seed: int = 0) -> tuple[list[Path], list[str]]:
    """Write the figures of ``kinds``; the paths written and the warnings (one line each, no prefix)."""
    try:
        runs, excluded, warnings = collect(folders)
    except ConfigError as e:
        raise ConfigError(str(e).replace("leaderboard: ", "plot: ", 1)) from None
    # collect warns about unreadable folders itself; running and failed runs are only in `excluded`
    warnings = list(warnings) + [f"{p}: excluded ({why})" for p, why in excluded
                                 if not why.startswith(("invalid", "unreadable", "command "))]
    if not runs:
        raise ConfigError("plot: no complete run among the folders; nothing to plot")
    board = leaderboard(runs, last_hours=last_hours, bootstrap=bootstrap, seed=seed)
    agg = aggregates(board, bootstrap, seed) if set(kinds) & {"intervals", "improvement", "profiles"} else None
    warnings += agg.attrs["warnings"] if agg is not None else []
    no_aggregates = ("no task with both a random and a handcoded eval row" if not board.attrs["references"] else
                     NO_LEARNERS)
    written = []
    for kind in kinds:
        if kind == "curves":
            fig, _ = curves_figure(runs, board, window, warnings)
            why = "no train run with at least window episodes"
        elif kind == "histograms":
            fig, _ = histograms_figure(runs)
            why = "no eval run"
        elif kind == "summary":
            fig, _ = summary_figure(board, last_hours)
            why = "no leaderboard row"
        elif kind == "intervals":
            fig, why = intervals_figure(agg), no_aggregates
        elif kind == "improvement":
            order = agg["algorithm"].tolist()
            fig, _ = improvement_figure(improvement(board, bootstrap, seed, order=order), order)
            why = no_aggregates if agg.empty else "no two algorithms with the same tasks"
        else:
            fig, _, _ = profiles_figure(board, agg, bootstrap, seed)
            why = no_aggregates
        if fig is None:
            warnings.append(f"{kind}: {why} among the folders; {kind}.png not written")
            continue
        written.append(save_png(fig, out / f"{kind}.png", tight=kind in ("intervals", "improvement")))
    return written, warnings


def main(args: list[str]) -> int:
    """The command: 0 on success, 2 (one line on stderr) for bad options or folders."""
    try:
        folders, out, kinds, window, last_hours, bootstrap, seed = _options(args)
        written, warnings = make_plots(folders, out, kinds, window, last_hours, bootstrap, seed)
    except ConfigError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    for w in warnings:
        print(f"warning: {w}", file=sys.stderr)
    for p in written:
        print(p)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
