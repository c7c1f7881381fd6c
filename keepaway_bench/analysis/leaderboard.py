"""A leaderboard of run folders: one row per task x algorithm x kind, in Markdown and CSV.

    keepaway-bench leaderboard <folder> [<folder> ...] [threshold=handcoded|<seconds>] [last_hours=5]
        [bootstrap=10000] [seed=0] [nested=true] [out=<path prefix>]

Each folder is a run folder (it has run.json) or a folder searched recursively for run folders (every
directory with a run.json; one with episodes.parquet, episodes.kwy or checkpoint/ but no run.json is
listed as excluded; ``checkpoint/`` directories are skipped; ``nested=false`` also skips the run folders inside a run folder,
e.g. the ``teammates/`` and ``source/`` runs of §15.2 S6 / S7 jobs, where they repeat other folders' runs), e.g. ``results/`` or
``results/compare_3v2_full`` (whose ``<learner>/seed<k>/eval/`` evaluations of saved agents are rows of
their own, algorithm ``<algorithm> (frozen eval)``). A train run with frozen evaluations
(``eval_every_sim_hours``, evaluations.parquet) adds a row of the same name for its last evaluation, with
the run's budget (so not merged with evaluations of saved agents). Arguments with '=' are options, the
others folders.

Rows: (task configuration name, algorithm, kind); kind ``train`` (learning runs) or ``eval`` (benchmark
policies, frozen evaluations of saved agents, and the final evaluation of a ``keepaway-bench tune``
folder, algorithm ``handcoded_tuned (<selected parameters>)``: "hand-coded, tuned by keepaway-bench
sweep", spec §11). Only complete runs count; running and failed runs, and
runs whose files cannot be read, are listed below the table as excluded.

Score of a run, in seconds: train, the mean episode duration over the episodes of its last ``last_hours``
simulated hours; eval, the mean duration of all its episodes. Columns: ``seeds`` (complete runs),
``fields`` (the fields, i.e. see-phase draws, behind the row: a training trial is one, an evaluation
plays many), ``start`` (train rows: mean over runs of the mean duration of the first 1000 episodes, the jumpstart
of a transferred learner, §15.2 S7), ``final`` (mean score over runs), ``ci_low``/``ci_high`` (95% percentile bootstrap interval of that mean
over runs; for an eval row of one run, the t interval over its fields' means that ``eval`` prints),
``iqm`` (interquartile mean of the scores), ``normalised`` (the mean over runs of (score - random) /
(handcoded - random), the finals of the task's ``random`` and ``handcoded`` eval rows: 0 = random, 1 = the
hand-coded keepers of the same task; empty for a task without both), ``hours_to_threshold`` (train rows: median over the runs that
reach it of the first simulated hour at which the 1000-episode window mean reaches the threshold) with
``reached`` ("k/n" runs), ``wall_s`` and ``cycles_per_s`` (means), ``version`` (keepaway_bench version),
``env`` (the env version of the row's dynamics, "v0" or "v1" as in the gymnasium ids: run.json's
``env_version``; rows of different env versions are never merged).
``threshold=handcoded`` takes, per task, the ``final`` of the task's ``handcoded`` eval row.

Below the table, the aggregates over the tasks with both references (``analysis.aggregate``, rliable):
per algorithm the IQM, median, mean and optimality gap of the normalised scores with stratified bootstrap
intervals (``bootstrap`` resamples, ``seed``), and the probability of improvement of every pair of
algorithms with the same tasks.

The text goes to stdout; with ``out=<prefix>`` also to ``<prefix>.md``, the table to ``<prefix>.csv``, the
aggregates to ``<prefix>_aggregates.csv`` and the probabilities to ``<prefix>_improvement.csv``.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence

import numpy as np
import pandas as pd

from ..atomic import write_atomic
from ..options import parse_options
from ..stats import mean_ci
from ..task import CYCLES_PER_SECOND, ConfigError, env_version
from .aggregate import aggregates, improvement
from .curves import WINDOW, learning_curve

DEFAULTS = {"threshold": "handcoded", "last_hours": "5", "bootstrap": "10000", "seed": "0", "out": "", "nested": "true"}
REQUIRED_KEYS = ("command", "status", "task", "algorithm", "seed")
COLUMNS = ["task", "algorithm", "kind", "budget", "seeds", "fields", "start", "final", "ci_low", "ci_high", "iqm", "normalised",
           "hours_to_threshold", "reached", "wall_s", "cycles_per_s", "version", "env"]
FROZEN = " (frozen eval)"
REFERENCES = ("random", "handcoded")  # a task's normalised score: 0 at its random eval row's final, 1 at its handcoded one
BENCHMARKS = ("random", "handcoded", "always_hold")  # the benchmark policies' eval rows


@dataclass
class Run:
    """One complete run folder: its run.json and its episode durations (cycles) and cumulative hours."""

    path: Path
    meta: dict[str, Any]
    durations: np.ndarray
    sim_hours: np.ndarray
    fields: np.ndarray | None = None  # each episode's field (an evaluation's episodes.parquet); None: one field
    final_eval: bool = False  # the last frozen evaluation of a train run (its evaluations.parquet), an eval row
    kind: str = field(init=False)
    algorithm: str = field(init=False)

    def __post_init__(self) -> None:
        self.kind = "train" if self.meta["command"] == "train" and not self.final_eval else "eval"
        frozen = self.final_eval or (self.kind == "eval" and isinstance(self.meta.get("trained"), dict))
        self.algorithm = str(self.meta["algorithm"])
        if frozen:  # a policy evaluated under another physics backend than it was trained under (eval physics=)
            trained_under = self.meta["trained"].get("physics")
            task_cfg = (self.meta.get("config") or {}).get("task") or {}
            if trained_under is not None and trained_under != task_cfg.get("physics", "rcss"):
                self.algorithm += f" (trained under {trained_under})"
            self.algorithm += FROZEN
        if self.meta["command"] == "tune":  # the final evaluation of a tuning sweep (spec §11, step 4)
            chosen = self.meta.get("selected") or {}
            order = ["hold_distance", "dist_weight", "hold_score"]  # spec §11's order
            keys = sorted(chosen, key=lambda k: order.index(k) if k in order else len(order))
            self.algorithm += " (" + ", ".join(f"{k}={chosen[k]:g}" for k in keys) + ")"

    @property
    def budget(self) -> str:
        """A train run's budget as configured ('40 h' or '5000 episodes'); '' for eval runs. Runs of
        different budgets are different rows (sweeps of 40 and 200 hours are not averaged together). A train
        run's final evaluation has its run's budget: it is not the same row as a saved agent's evaluation."""
        if self.kind != "train" and not self.final_eval:
            return ""
        b = (self.meta.get("config") or {}).get("budget") or {}
        if b.get("sim_hours") is not None:
            return f"{b['sim_hours']:g} h"
        return f"{b['episodes']} episodes" if b.get("episodes") is not None else "?"

    @property
    def version(self) -> tuple[str, str | None]:
        """(keepaway_bench version, git commit) the run was made with."""
        versions = self.meta.get("versions")
        v = versions.get("keepaway_bench") if isinstance(versions, dict) else None
        return (str(v) if v is not None else "?", self.meta.get("git_commit"))

    @property
    def env_version(self) -> str:
        """The env version of the run's dynamics ("v0", "v1"): run.json's ``env_version``. A run folder
        written before run.json had it (package 0.1.0) takes it from its task's ``version`` field, and
        one whose task has no such field is "v0": every run folder made before that field existed ran
        version 0 of the dynamics."""
        if "env_version" in self.meta:
            return str(self.meta["env_version"])
        task = (self.meta.get("config") or {}).get("task")
        version = task.get("version", 0) if isinstance(task, dict) else 0
        return env_version(version) if isinstance(version, int) and not isinstance(version, bool) else "?"


def trim_mean(x: Sequence[float], proportion: float = 0.25) -> float:
    """``scipy.stats.trim_mean(x, proportion)`` without scipy: sort, cut ``int(proportion * n)`` values
    from each end, mean of the rest (rliable's IQM is ``trim_mean(x, 0.25)``)."""
    a = np.sort(np.asarray(x, dtype=np.float64))
    if len(a) == 0:
        return float("nan")
    cut = int(proportion * len(a))  # proportion < 0.5: at least one value is left
    return float(a[cut:len(a) - cut].mean())


def bootstrap_ci(scores: Sequence[float], reps: int, seed: int) -> tuple[float, float]:
    """95% percentile bootstrap interval of the mean: ``reps`` resamples of the runs with replacement,
    from ``numpy.random.default_rng(seed)`` (a fresh generator per call: a row's interval depends only on
    its own scores). This is rliable's stratified bootstrap with one task per row: resampling within the
    task is resampling the row's runs. NaN for fewer than two runs."""
    s = np.asarray(scores, dtype=np.float64)
    if len(s) < 2:
        return float("nan"), float("nan")
    rng = np.random.default_rng(seed)
    means = s[rng.integers(0, len(s), size=(reps, len(s)))].mean(axis=1)
    lo, hi = np.percentile(means, [2.5, 97.5])
    return float(lo), float(hi)


def field_t_interval(run: Run) -> tuple[float, float]:
    """An evaluation run's 95% interval for its mean (s): a t interval over its field means, the interval
    ``keepaway-bench eval`` prints (experiment/evaluate.py Summary); NaN for a run on one field."""
    if run.fields is None or len(np.unique(run.fields)) < 2:
        return float("nan"), float("nan")
    means = np.array([run.durations[run.fields == f].mean() for f in np.unique(run.fields)]) / CYCLES_PER_SECOND
    mean, half = mean_ci(means)
    centre = float(run.durations.mean()) / CYCLES_PER_SECOND
    return centre - half, centre + half


def run_score(run: Run, last_hours: float) -> float:
    """Train: mean duration (s) of the episodes with sim_hours > total - last_hours; eval: of all."""
    d = run.durations
    if run.kind == "train":
        d = d[run.sim_hours > run.sim_hours[-1] - last_hours]
    return float(d.mean()) / CYCLES_PER_SECOND


def hours_to(run: Run, threshold: float) -> float | None:
    """The first simulated hour at which the run's 1000-episode window mean (``learning_curve``) reaches
    ``threshold`` seconds; None if it never does."""
    x, y = learning_curve(run.durations)
    hit = np.flatnonzero(y >= threshold)
    return float(x[hit[0]]) if len(hit) else None


CHECKPOINTS = ("checkpoint", "checkpoint.tmp", "checkpoint.old")  # a train run's saved agents, never runs
RUN_FILES = ("episodes.parquet", "episodes.kwy")  # with checkpoint/: what a run folder holds beside run.json


def _run_folders(root: Path, nested: bool = True) -> list[Path]:
    """``root`` itself if it is a run folder, and every directory below it that is one, outside
    ``checkpoint/`` directories, in sorted order: a directory with a run.json, or with run-folder files
    (episodes.parquet, episodes.kwy, checkpoint/) but no run.json (:func:`_read_run` excludes it).
    ``nested`` False: not the run folders inside a run folder (a train run's ``teammates/`` or
    ``source/`` run, §15.2 S6 / S7)."""
    found = []
    for dirpath, dirnames, filenames in os.walk(root):
        is_run = "run.json" in filenames or any(f in filenames for f in RUN_FILES) or "checkpoint" in dirnames
        dirnames[:] = sorted(d for d in dirnames if d not in CHECKPOINTS)
        if is_run:
            found.append(Path(dirpath))
            if not nested:
                dirnames[:] = []
    return found


def _read_run(path: Path, excluded: list[tuple[str, str]], warnings: list[str]) -> Run | None:
    meta_file = path / "run.json"
    if not meta_file.exists():
        warnings.append(f"{path}: run-folder files but no run.json; run skipped")
        excluded.append((str(path), "no run.json"))
        return None
    try:
        meta = json.loads(meta_file.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError) as e:
        warnings.append(f"{meta_file}: not a readable JSON file ({type(e).__name__}); run skipped")
        excluded.append((str(path), "invalid run.json"))
        return None
    missing = [k for k in REQUIRED_KEYS if not isinstance(meta, dict) or k not in meta]
    if missing:
        warnings.append(f"{meta_file}: lacks {', '.join(missing)}; run skipped")
        excluded.append((str(path), "invalid run.json"))
        return None
    if meta["command"] not in ("train", "eval", "tune"):
        warnings.append(f"{meta_file}: command {meta['command']!r} is not train, eval or tune; run skipped")
        excluded.append((str(path), f"command {meta['command']}"))
        return None
    if meta["status"] != "complete":
        error = f" ({meta['error']})" if meta.get("error") else ""
        excluded.append((str(path), f"{meta['status']}{error}"))
        return None
    pq = path / "episodes.parquet"
    try:
        df = pd.read_parquet(pq)
        durations = df["duration"].to_numpy(dtype=np.float64)
        hours = df["sim_hours"].to_numpy(dtype=np.float64)
        fields = df["field"].to_numpy(dtype=np.int64) if "field" in df.columns else None
        if len(durations) == 0:
            raise ValueError("no episodes")
    except Exception as e:  # pyarrow raises several types for a corrupt file
        reason = str(e).splitlines()[0] if str(e) else type(e).__name__
        warnings.append(f"{pq}: unreadable episodes table ({reason}); run skipped")
        excluded.append((str(path), "unreadable episodes.parquet"))
        return None
    return Run(path, meta, durations, hours, fields)


def _final_eval(run: Run, warnings: list[str]) -> Run | None:
    """The last frozen evaluation of a complete train run (``eval_every_sim_hours``: evaluations.parquet, on
    the evaluation fields, greedy, no learning) as an eval run of its own; None without one."""
    pq = run.path / "evaluations.parquet"
    if run.kind != "train" or not pq.exists():
        return None
    try:
        df = pd.read_parquet(pq)
        last = df[df["evaluation"] == df["evaluation"].max()]
        if len(last) == 0:
            raise ValueError("no episodes")
    except Exception as e:  # pyarrow raises several types for a corrupt file
        warnings.append(f"{pq}: unreadable evaluations table ({str(e).splitlines()[0] if str(e) else type(e).__name__}); "
                        "its final evaluation skipped")
        return None
    meta = {k: v for k, v in run.meta.items() if k not in ("wall_s", "cycles_per_s")}  # the training's, not its
    meta["trained"] = {"run": str(run.path)}
    return Run(run.path, meta, last["duration"].to_numpy(dtype=np.float64), last["sim_hours"].to_numpy(dtype=np.float64),
               last["field"].to_numpy(dtype=np.int64), final_eval=True)


def collect(paths: Sequence[str | os.PathLike], nested: bool = True) -> tuple[list[Run], list[tuple[str, str]], list[str]]:
    """The complete runs under ``paths``, the excluded ones as (folder, why) and warnings (one line each,
    without the ``warning: `` prefix). A path that is not a run folder and contains none is a
    ConfigError. A folder reached through two paths is read once."""
    runs: list[Run] = []
    excluded: list[tuple[str, str]] = []
    warnings: list[str] = []
    seen: set[Path] = set()
    for p in paths:
        root = Path(p)
        folders = _run_folders(root, nested) if root.is_dir() else []
        if not folders:
            raise ConfigError(f"leaderboard: {p} is not a run folder and contains none")
        for folder in folders:
            key = folder.resolve()
            if key in seen:
                continue
            seen.add(key)
            run = _read_run(folder, excluded, warnings)
            if run is not None:
                runs += [r for r in (run, _final_eval(run, warnings)) if r is not None]
    _label_variants(runs)
    return runs, excluded, warnings


def _label_variants(runs: list[Run]) -> None:
    """Runs of one algorithm with different settings (e.g. sarsa with two tile widths in the scaling study)
    are different rows: the settings that differ among an algorithm's runs, where a run's value is not
    the registered default, are added to its name, ``sarsa (tile_widths=linear)`` beside ``sarsa``
    (fields the registered config no longer has are left out); a run whose settings are those of another
    file of configs/algorithm/ for the algorithm is named by that file, ``dqn (dqn_tuned)``. A frozen
    evaluation takes the settings of the run it evaluates."""
    def settings(r: Run) -> dict[str, Any]:
        alg = (r.meta.get("config") or {}).get("algorithm")
        out = {k: v for k, v in alg.items() if k != "name"} if isinstance(alg, dict) else {}
        out = {**_config_defaults(str(r.meta["algorithm"])), **out}  # a field a run predates has its default
        for key in ("teammates", "init"):  # fixed teammates (§15.2 S6), a transferred start (S7)
            if r.meta.get(key):
                out[key] = r.meta[key]
        return out

    by_name: dict[str, list[Run]] = {}
    for r in runs:
        by_name.setdefault(r.algorithm, []).append(r)
    for rs in by_name.values():
        seen = [settings(r) for r in rs]
        keys = sorted({k for cfg in seen for k in cfg if any(c.get(k) != cfg.get(k) for c in seen)})
        fields = _config_defaults(str(rs[0].meta["algorithm"]))
        defaults = {**fields, "teammates": None, "init": None}
        if fields:  # a field the registered config no longer has (e.g. sarsa's old shared_weights) is not named
            keys = [k for k in keys if k in defaults]
        named = _named_configs(str(rs[0].meta["algorithm"]))
        for r, cfg in zip(rs, seen):
            shown = [k for k in keys if k not in defaults or cfg.get(k) != defaults[k]]
            if not shown:
                continue
            pretrained = bool(r.meta.get("teammates") or r.meta.get("init"))
            same = [] if pretrained else [stem for stem, values in named.items()
                                          if all(cfg.get(k) == v for k, v in values.items())]
            variant = same[0] if same else ", ".join(f"{k}={'null' if cfg.get(k) is None else cfg.get(k)}" for k in shown)
            name, frozen = (r.algorithm[:-len(FROZEN)], FROZEN) if r.algorithm.endswith(FROZEN) else (r.algorithm, "")
            r.algorithm = f"{name} ({variant}){frozen}"


def _named_configs(name: str) -> dict[str, dict[str, Any]]:
    """The settings of every other file of configs/algorithm/ for algorithm ``name`` (``dqn_tuned.yaml``:
    ``name: dqn``), by file name: a run with exactly one of them is labelled ``dqn (dqn_tuned)``."""
    from importlib.resources import files

    import yaml

    out = {}
    for f in sorted((files("keepaway_bench.configs") / "algorithm").iterdir(), key=lambda f: f.name):
        if not f.name.endswith(".yaml") or f.name == f"{name}.yaml":
            continue
        values = yaml.safe_load(f.read_text())
        if isinstance(values, dict) and values.get("name") == name:
            out[f.name[:-len(".yaml")]] = {k: v for k, v in values.items() if k != "name"}
    return out


def _config_defaults(name: str) -> dict[str, Any]:
    """The registered algorithm's config defaults (none for one that is not installed)."""
    try:
        from ..algorithms import registry

        return dataclasses.asdict(registry.get(name).config_cls())
    except Exception:  # not registered here, or a config without defaults
        return {}


def _version_label(keys: list[tuple[str, str | None]]) -> str:
    """The row's version; with mixed ones all of them joined by '+', with the commit where commits differ."""
    if len({c for _, c in keys}) <= 1:
        return "+".join(sorted({v for v, _ in keys}))
    return "+".join(sorted({v + (f"@{c[:7]}" if c else "") for v, c in keys}))


def leaderboard(runs: Sequence[Run], last_hours: float = 5.0, threshold: float | None = None,
                bootstrap: int = 10000, seed: int = 0) -> pd.DataFrame:
    """The table, one row per (task, env, algorithm, kind, budget), sorted by task, env, kind, then final
    descending.

    ``threshold``: seconds, or None for each task's ``handcoded`` eval row's final (empty columns for a
    task without one). Warnings (mixed versions, no handcoded row, a seed twice in a row, a train run
    shorter than ``last_hours``) are in ``df.attrs["warnings"]``; ``df.attrs["thresholds"]`` maps each
    task to the threshold used (seconds or None; a task name with rows of two env versions appears once per
    env, as ``<task> (<env>)``). ``df.attrs["references"]`` maps each task with both a random and a
    handcoded eval row (of different finals) to (random final, handcoded final), and
    ``df.attrs["normalised_runs"]`` each row of such a task, keyed (task, algorithm, kind, budget), to its
    runs' normalised scores in folder order; ``df.attrs["learner_rows"]`` the keys of those that are
    learners (train rows and frozen evaluations: what ``analysis.aggregate`` aggregates)."""
    warnings: list[str] = []
    groups: dict[tuple[str, str, str, str, str], list[Run]] = {}
    for r in runs:  # runs of different dynamics (env) are different rows even under one task name
        groups.setdefault((str(r.meta["task"]), r.env_version, r.algorithm, r.kind, r.budget), []).append(r)
    rows = []
    for (task, env, alg, kind, budget), rs in groups.items():
        scores = [run_score(r, last_hours) for r in rs]
        # runs are the clusters; an eval row of one run: its fields are (docs/evaluation.md, spec §7.2)
        lo, hi = field_t_interval(rs[0]) if kind == "eval" and len(rs) == 1 else bootstrap_ci(scores, bootstrap, seed)
        keys = [r.version for r in rs]
        version = _version_label(keys)
        if len(set(keys)) > 1:
            warnings.append(f"row {task} / {alg} / {kind}: mixed versions {version.replace('+', ', ')}")
        # a frozen evaluation is identified by the run it evaluates (they all play the evaluation seed)
        seeds = [r.meta["trained"].get("run") if r.algorithm.endswith(FROZEN) else r.meta["seed"] for r in rs]
        twice = sorted({str(s) for s in seeds if seeds.count(s) > 1})
        if twice:
            warnings.append(f"row {task} / {alg} / {kind}: seed {', '.join(twice)} in more than one of its "
                            f"{len(rs)} runs (folders of different sweeps?)")
        for r in rs:
            if kind == "train" and r.sim_hours[-1] < last_hours:
                warnings.append(f"{r.path}: {r.sim_hours[-1]:.2f} simulated hours < last_hours={last_hours:g}; "
                                "its score is the mean of all its episodes")
        start = (float(np.mean([r.durations[:WINDOW].mean() / CYCLES_PER_SECOND for r in rs])) if kind == "train"
                 else float("nan"))
        n_fields = sum(1 if r.fields is None else len(np.unique(r.fields)) for r in rs)
        rows.append({"task": task, "algorithm": alg, "kind": kind, "budget": budget, "seeds": len(rs),
                     "fields": n_fields, "start": start,
                     "final": float(np.mean(scores)),
                     "ci_low": lo, "ci_high": hi, "iqm": trim_mean(scores, 0.25),
                     "wall_s": _mean(r.meta.get("wall_s") for r in rs),
                     "cycles_per_s": _mean(r.meta.get("cycles_per_s") for r in rs), "version": version,
                     "env": env, "_runs": rs, "_scores": scores})
    # a task's threshold is its handcoded row of the same dynamics; a task is named with its env only where
    # one task name has rows of two env versions (the names of version 1 end in /v1, so only for run.json
    # files that disagree with their task name)
    tasks = sorted({(row["task"], row["env"]) for row in rows})
    label = {(t, e): t if sum(t == u for u, _ in tasks) == 1 else f"{t} ({e})" for t, e in tasks}
    thresholds: dict[str, float | None] = {}
    threshold_ci: dict[str, tuple[float, float]] = {}
    for key in tasks:
        name = label[key]
        if threshold is not None:
            thresholds[name] = float(threshold)
            continue
        same = [row for row in rows if (row["task"], row["env"]) == key]
        hc = [row for row in same if row["kind"] == "eval" and row["algorithm"] == "handcoded"]
        thresholds[name] = hc[0]["final"] if hc else None
        if hc:
            threshold_ci[name] = (hc[0]["ci_low"], hc[0]["ci_high"])
        if not hc and any(row["kind"] == "train" for row in same):
            warnings.append(f"task {name}: no handcoded eval run among the folders; hours_to_threshold is empty "
                            "(add one, or give threshold=<seconds>)")
    references: dict[str, tuple[float, float]] = {}
    for key in tasks:
        name = label[key]
        same = [row for row in rows if (row["task"], row["env"]) == key]
        ref = {a: next((row["final"] for row in same if row["kind"] == "eval" and row["algorithm"] == a), None)
               for a in REFERENCES}
        missing = [a for a in REFERENCES if ref[a] is None]
        others = any(row["kind"] == "train" or row["algorithm"] not in BENCHMARKS for row in same)
        if missing and others:
            warnings.append(f"task {name}: no {' and no '.join(missing)} eval run among the folders; normalised is "
                            "empty (0 = random, 1 = hand-coded keepers of the same task)")
        elif not missing and ref["handcoded"] == ref["random"]:
            warnings.append(f"task {name}: its random and handcoded eval rows have the same final "
                            f"({ref['random']:.2f} s); normalised is empty")
        elif not missing:
            references[name] = (ref["random"], ref["handcoded"])
    normalised_runs: dict[tuple[str, str, str, str], list[float]] = {}
    for row in rows:
        name, scores = label[row["task"], row["env"]], row.pop("_scores")
        row["normalised"] = float("nan")
        if name in references:
            lo, hi = references[name]
            normalised_runs[name, row["algorithm"], row["kind"], row["budget"]] = [(s - lo) / (hi - lo) for s in scores]
            row["normalised"] = float(np.mean(normalised_runs[name, row["algorithm"], row["kind"], row["budget"]]))
    for row in rows:
        rs, thr = row.pop("_runs"), thresholds[label[row["task"], row["env"]]]
        row["hours_to_threshold"], row["reached"] = float("nan"), ""
        if row["kind"] == "train" and thr is not None:
            hit = [h for h in (hours_to(r, thr) for r in rs) if h is not None]
            row["hours_to_threshold"] = float(np.median(hit)) if hit else float("nan")
            row["reached"] = f"{len(hit)}/{len(rs)}"
    df = pd.DataFrame(rows, columns=COLUMNS)
    df = df.sort_values(["task", "env", "kind", "final"], ascending=[True, True, True, False], kind="mergesort")
    df = df.reset_index(drop=True)
    df.attrs["warnings"] = warnings
    df.attrs["thresholds"] = thresholds
    df.attrs["threshold_ci"] = threshold_ci
    df.attrs["references"] = references
    df.attrs["normalised_runs"] = normalised_runs
    # the learners' rows (train runs and frozen evaluations of them), which analysis.aggregate compares; the
    # benchmark policies' eval rows are the references and their siblings
    df.attrs["learner_rows"] = [k for k in normalised_runs if k[2] == "train" or k[1].endswith(FROZEN)]
    return df


def _mean(values: Any) -> float:
    v = [float(x) for x in values if isinstance(x, (int, float)) and not isinstance(x, bool)]
    return float(np.mean(v)) if v else float("nan")


def _cell(v: Any) -> str:
    if isinstance(v, (bool, np.bool_)):
        return str(v)
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        return "" if math.isnan(v) else f"{v:.2f}"
    return "" if v is None else str(v).replace("|", "\\|")


def to_markdown(df: pd.DataFrame) -> str:
    """A GitHub Markdown table of ``df``: numbers with two decimals, NaN as an empty cell."""
    cols = [str(c) for c in df.columns]
    lines = ["| " + " | ".join(cols) + " |", "|" + "|".join("---" for _ in cols) + "|"]
    for row in df.itertuples(index=False):
        lines.append("| " + " | ".join(_cell(v) for v in row) + " |")
    return "\n".join(lines) + "\n"


def _write_atomic(path: Path, text: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    write_atomic(path, lambda tmp: tmp.write_text(text, encoding="utf-8"))


def score_options(tool: str, opts: dict[str, str]) -> tuple[float, int, int]:
    """The options of a run's score and its intervals, shared by leaderboard and plot: last_hours (a
    number > 0), bootstrap (resamples, >= 100) and seed (>= 0); a ConfigError naming the option otherwise."""
    try:
        last_hours = float(opts["last_hours"])
    except ValueError:
        last_hours = float("nan")
    if not (math.isfinite(last_hours) and last_hours > 0):
        raise ConfigError(f"{tool}: last_hours={opts['last_hours']!r} is not allowed; allowed: a number > 0")
    try:
        bootstrap, seed = int(opts["bootstrap"]), int(opts["seed"])
    except ValueError:
        raise ConfigError(f"{tool}: bootstrap and seed must be integers") from None
    if bootstrap < 100:
        raise ConfigError(f"{tool}: bootstrap={bootstrap} is not allowed; allowed: integers >= 100")
    if seed < 0:
        raise ConfigError(f"{tool}: seed={seed} is not allowed; allowed: integers >= 0")
    return last_hours, bootstrap, seed


def _options(args: list[str]) -> tuple[list[str], float | None, float, int, int, str, bool]:
    folders = [a for a in args if "=" not in a]
    opts = parse_options([a for a in args if "=" in a], DEFAULTS, "leaderboard")
    if not folders:
        raise ConfigError("leaderboard: give at least one run folder or folder of run folders")
    threshold: float | None = None
    if opts["threshold"] != "handcoded":
        try:
            threshold = float(opts["threshold"])
        except ValueError:
            threshold = float("nan")
        if not (math.isfinite(threshold) and threshold > 0):
            raise ConfigError(f"leaderboard: threshold={opts['threshold']!r} is not allowed; "
                              "allowed: handcoded or a number of seconds > 0")
    last_hours, bootstrap, seed = score_options("leaderboard", opts)
    if opts["nested"] not in ("true", "false"):
        raise ConfigError(f"leaderboard: nested={opts['nested']!r} is not allowed; allowed: true, false")
    return folders, threshold, last_hours, bootstrap, seed, opts["out"], opts["nested"] == "true"


def _notes(df: pd.DataFrame, last_hours: float, bootstrap: int, seed: int, threshold: float | None) -> str:
    thr = df.attrs.get("thresholds", {})
    cis = df.attrs.get("threshold_ci", {})
    where = "threshold given" if threshold is not None else "final of the task's handcoded eval row"

    def told(t: str, v: float | None) -> str:
        if v is None:
            return f"{t}: none"
        lo, hi = cis.get(t, (math.nan, math.nan))
        return f"{t}: {v:.2f} s" + (f" (95% CI {lo:.2f}-{hi:.2f})" if math.isfinite(lo) else "")

    per_task = "; ".join(told(t, v) for t, v in thr.items())
    return (f"Seconds. fields: the fields (see-phase draws) behind the row, summed over its runs (a training "
            f"trial is one field). start (train rows): mean over runs of the mean of the first {WINDOW} episodes; final: mean over runs of each run's score (train: mean episode duration over its last "
            f"{last_hours:g} simulated hours; eval: over all its episodes); ci_low/ci_high: 95% percentile "
            f"bootstrap interval over runs (B={bootstrap}, seed={seed}), for an eval row of one run a t interval "
            f"over its fields' means (each field its own see-phase draw); iqm: interquartile mean of the run "
            f"scores; normalised: 0 = random, 1 = hand-coded keepers of the same task (the mean over runs of (score - "
            f"random) / (handcoded - random), the finals of the task's random and handcoded eval rows; empty "
            f"without both); hours_to_threshold: median over the runs that reach it (reached: k/n) of the first "
            f"simulated hour at which the {WINDOW}-episode window mean reaches the threshold ({where}; "
            f"{per_task or 'no tasks'}). env: the env version of the row's dynamics (v0, v1: the suffix of the "
            f"gymnasium ids, run.json's env_version)."
            + (" handcoded_tuned: hand-coded, tuned by keepaway-bench sweep (spec §11), with the selected "
               "parameters." if df["algorithm"].str.startswith("handcoded_tuned").any() else "") + "\n")


NO_LEARNERS = "no learner (train run or frozen evaluation) on the tasks with both references"


def aggregate_sections(df: pd.DataFrame, bootstrap: int, seed: int) -> tuple[str, pd.DataFrame, pd.DataFrame, list[str]]:
    """The Markdown sections of the aggregates over tasks and of the probabilities of improvement ('' when
    no task has both references or no learner has normalised scores), their tables and
    warnings."""
    refs = df.attrs.get("references", {})
    agg = aggregates(df, bootstrap, seed)
    imp = improvement(df, bootstrap, seed, order=agg["algorithm"].tolist())
    warnings = list(agg.attrs["warnings"])
    if not refs:
        return "", agg, imp, warnings + ["no task has both a random and a handcoded eval row; the aggregates over "
                                         "tasks (normalised scores) are left out"]
    if agg.empty:
        return "", agg, imp, warnings + [f"{NO_LEARNERS}; the aggregates over tasks are left out"]
    runs = ", ".join(f"{a}: {n}" for a, n in zip(agg["algorithm"], agg["runs"]))
    text = ("\n## Aggregate over tasks (normalised scores)\n\n" + to_markdown(agg) + "\n"
            f"Normalised scores: per task 0 = random, 1 = hand-coded keepers of the same task ((score - random) / "
            f"(handcoded - random), the finals of its random and handcoded eval rows), over the {len(refs)} "
            f"task(s) with both ({', '.join(refs)}); tasks: the tasks an algorithm is aggregated over; runs: its "
            f"runs per task ({runs}). iqm, median, mean: rliable's aggregate_iqm (interquartile mean of all runs "
            f"x tasks), aggregate_median and aggregate_mean (of the per-task means); optimality_gap: "
            f"aggregate_optimality_gap with gamma=1 (the hand-coded level: the mean shortfall below 1). "
            f"_low/_high: 95% stratified bootstrap interval (rliable get_interval_estimates, runs resampled "
            f"within each task, B={bootstrap}, seed={seed}).\n")
    text += "\n## Probability of improvement\n\n"
    if imp.empty:
        text += "No two algorithms are aggregated over the same tasks.\n"
    else:
        text += (to_markdown(imp) + "\nprobability: P(X > Y), rliable's probability_of_improvement: per task the "
                 "probability that a run of x has a higher normalised score than a run of y (ties half), averaged "
                 f"over the tasks; only pairs with the same tasks. ci_low/ci_high: 95% stratified independent "
                 f"bootstrap interval (B={bootstrap}, seed={seed}; the runs of x and of y resampled apart within each "
                 "task); a pair and its reverse share their resamples (P(Y > X) = 1 - P(X > Y)).\n")
    return text, agg, imp, warnings


def main(args: list[str]) -> int:
    """The command: 0 on success, 2 (one line on stderr) for a bad option or folder."""
    try:
        folders, threshold, last_hours, bootstrap, seed, out, nested = _options(args)
        runs, excluded, warnings = collect(folders, nested)
    except ConfigError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    df = leaderboard(runs, last_hours=last_hours, threshold=threshold, bootstrap=bootstrap, seed=seed)
    sections, agg, imp, agg_warnings = aggregate_sections(df, bootstrap, seed)
    for w in warnings + df.attrs["warnings"] + (agg_warnings if runs else []):
        print(f"warning: {w}", file=sys.stderr)
    if not runs:
        print("warning: no complete run among the folders; the table is empty", file=sys.stderr)
    text = to_markdown(df) + "\n" + _notes(df, last_hours, bootstrap, seed, threshold) + sections
    if excluded:
        text += "\nExcluded runs (not averaged in):\n\n" + "".join(f"- `{p}`: {why}\n" for p, why in excluded)
    print(text, end="")
    if out:
        _write_atomic(Path(out + ".md"), text)
        _write_atomic(Path(out + ".csv"), df.to_csv(index=False))
        _write_atomic(Path(out + "_aggregates.csv"), agg.to_csv(index=False))  # header only without aggregates
        _write_atomic(Path(out + "_improvement.csv"), imp.to_csv(index=False))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
