"""Aggregates of a leaderboard over the tasks of a study, through rliable (Agarwal et al. 2021).

Scores are the leaderboard's normalised run scores (``leaderboard.leaderboard``'s
``df.attrs["normalised_runs"]``): per task, 0 = the final of its ``random`` eval row, 1 = that of its
``handcoded`` eval row. Only tasks with both count. An entry is a learner's leaderboard algorithm (a train
row or a frozen evaluation, its variant labels included; the benchmark policies are not entries); one with
rows of more than one kind or budget is one entry per (kind, budget), ``sarsa (train, 40 h)``.

rliable takes a (runs x tasks) matrix per entry: an entry whose tasks have different run counts keeps the
first runs (folder order) of the smallest count, with a warning. rliable 1.2.0 draws its resamples from
numpy's global generator (``np.random.choice``; its ``random_state`` does not reach them), so every
bootstrap here runs under :func:`seeded`: the global state seeded with ``seed`` for each entry (each pair)
and put back afterwards. Results are the same for the same scores, ``reps`` and ``seed``.
"""

from __future__ import annotations

import contextlib
import itertools
from typing import Iterator, Mapping

import numpy as np
import pandas as pd

METRICS = ("iqm", "median", "mean", "optimality_gap")
METRIC_NAMES = {"iqm": "IQM", "median": "Median", "mean": "Mean", "optimality_gap": "Optimality gap"}
AGGREGATE_COLUMNS = ["algorithm", "tasks", "runs"] + [f"{m}{s}" for m in METRICS for s in ("", "_low", "_high")]
IMPROVEMENT_COLUMNS = ["x", "y", "probability", "ci_low", "ci_high"]
GAMMA = 1.0  # the optimality gap's target: the hand-coded keepers' level
PROFILE_REPS = 2000  # at most this many resamples for the profiles' bands (rliable's default there)


@contextlib.contextmanager
def seeded(seed: int) -> Iterator[None]:
    """numpy's global generator seeded with ``seed`` inside the block, its previous state restored after."""
    state = np.random.get_state()
    np.random.seed(seed)
    try:
        yield
    finally:
        np.random.set_state(state)


def probability_of_improvement(x: np.ndarray, y: np.ndarray) -> float:
    """``rliable.metrics.probability_of_improvement`` (P(X > Y) per task, ties counting half, averaged over
    the tasks), vectorised: rliable's calls scipy's mannwhitneyu per task, about 0.4 ms, which at 10 000
    resamples per pair takes minutes. A test checks both give the same values."""
    greater = (x[:, None, :] > y[None, :, :]).mean(axis=(0, 1))
    ties = (x[:, None, :] == y[None, :, :]).mean(axis=(0, 1))
    return float(np.mean(greater + 0.5 * ties))


def _aggregate(scores: np.ndarray) -> np.ndarray:
    from rliable import metrics

    return np.array([metrics.aggregate_iqm(scores), metrics.aggregate_median(scores), metrics.aggregate_mean(scores),
                     metrics.aggregate_optimality_gap(scores, gamma=GAMMA)])


def entries(board: pd.DataFrame) -> dict[str, dict[str, list[float]]]:
    """Per entry, per task with both references (in the board's task order), its runs' normalised scores."""
    runs: Mapping[tuple[str, str, str, str], list[float]] = board.attrs.get("normalised_runs", {})
    keys = list(board.attrs.get("learner_rows", []))
    shapes: dict[str, set[tuple[str, str]]] = {}
    for _, alg, kind, budget in keys:
        shapes.setdefault(alg, set()).add((kind, budget))
    order = {t: k for k, t in enumerate(board.attrs.get("references", {}))}
    out: dict[str, dict[str, list[float]]] = {}
    for task, alg, kind, budget in sorted(keys, key=lambda k: order.get(k[0], len(order))):
        name = alg if len(shapes[alg]) == 1 else f"{alg} ({kind}" + (f", {budget})" if budget else ")")
        out.setdefault(name, {})[task] = list(runs[task, alg, kind, budget])
    return out


def matrices(board: pd.DataFrame, warnings: list[str] | None = None) -> dict[str, tuple[tuple[str, ...], np.ndarray]]:
    """Per entry, its tasks and its (runs x tasks) matrix of normalised scores: with the first runs of the
    smallest run count where its tasks have different counts (a warning naming it)."""
    warnings = [] if warnings is None else warnings
    out = {}
    for name, per_task in entries(board).items():
        tasks = tuple(per_task)
        counts = [len(per_task[t]) for t in tasks]
        n = min(counts)
        if len(set(counts)) > 1:
            warnings.append(f"aggregate of {name}: its tasks have different run counts "
                            f"({', '.join(f'{t}: {c}' for t, c in zip(tasks, counts))}); the first {n} runs of each "
                            "task are used")
        out[name] = (tasks, np.array([per_task[t][:n] for t in tasks], dtype=np.float64).T)
    sets = {tasks for tasks, _ in out.values()}
    if len(sets) > 1:
        warnings.append("the aggregates are over different task sets: " + "; ".join(
            f"{name}: {len(tasks)} ({', '.join(tasks)})" for name, (tasks, _) in out.items()))
    return out


def aggregates(board: pd.DataFrame, reps: int = 10000, seed: int = 0) -> pd.DataFrame:
    """One row per entry: its task and per-task run counts, and IQM, median, mean and optimality gap
    (gamma 1) of its normalised scores, each with its 95% stratified bootstrap interval
    (``rliable.library.get_interval_estimates``, ``reps`` resamples, ``seed``); sorted by IQM descending.
    Warnings (uneven run counts, different task sets) are in ``df.attrs["warnings"]``."""
    from rliable import library

    warnings: list[str] = []
    rows = []
    for name, (tasks, scores) in matrices(board, warnings).items():
        with seeded(seed):
            point, interval = library.get_interval_estimates({name: scores}, _aggregate, reps=reps)
        row: dict[str, object] = {"algorithm": name, "tasks": len(tasks), "runs": scores.shape[0]}
        for k, m in enumerate(METRICS):
            row[m], row[f"{m}_low"], row[f"{m}_high"] = (float(point[name][k]), float(interval[name][0, k]),
                                                        float(interval[name][1, k]))
        rows.append(row)
    df = pd.DataFrame(rows, columns=AGGREGATE_COLUMNS)
    df = df.sort_values("iqm", ascending=False, kind="mergesort").reset_index(drop=True)
    df.attrs["warnings"] = warnings
    return df


def improvement(board: pd.DataFrame, reps: int = 10000, seed: int = 0, order: list[str] | None = None) -> pd.DataFrame:
    """P(X > Y) for every ordered pair of entries with the same tasks, with its 95% stratified
    independent bootstrap interval (``get_interval_estimates`` on the pair ``(scores_x, scores_y)``).
    Each unordered pair is bootstrapped once, X before Y in ``order`` (default: the entries' order); the
    reverse pair is 1 - P from the same resamples, interval (1 - high, 1 - low)."""
    from rliable import library, metrics

    mats = matrices(board)
    names = [n for n in (order or list(mats)) if n in mats]
    rows = []
    for x, y in itertools.combinations(names, 2):
        (tx, sx), (ty, sy) = mats[x], mats[y]
        if tx != ty:
            continue
        with seeded(seed):
            _, interval = library.get_interval_estimates({"pair": (sx, sy)}, probability_of_improvement, reps=reps)
        p, (lo, hi) = float(metrics.probability_of_improvement(sx, sy)), np.ravel(interval["pair"])
        rows += [{"x": x, "y": y, "probability": p, "ci_low": float(lo), "ci_high": float(hi)},
                 {"x": y, "y": x, "probability": 1.0 - p, "ci_low": 1.0 - float(hi), "ci_high": 1.0 - float(lo)}]
    df = pd.DataFrame(rows, columns=IMPROVEMENT_COLUMNS)
    rank = {n: k for k, n in enumerate(names)}
    return df.sort_values(["x", "y"], key=lambda c: c.map(rank), kind="mergesort").reset_index(drop=True)


def profiles(board: pd.DataFrame, taus: np.ndarray, reps: int = PROFILE_REPS, seed: int = 0
             ) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
    """Performance profiles (``rliable.library.create_performance_profile``: per entry the share of its
    runs, over all its tasks, with a normalised score above each tau) and their 95% bands (min(``reps``,
    2000) stratified bootstrap resamples, ``seed``)."""
    from rliable import library

    curves, bands = {}, {}
    for name, (_, scores) in matrices(board).items():
        with seeded(seed):
            c, b = library.create_performance_profile({name: scores}, taus, reps=min(reps, PROFILE_REPS))
        curves[name], bands[name] = np.asarray(c[name]), np.asarray(b[name])
    return curves, bands
