"""`keepaway-bench tune`: the project's tuning sweep of the hand-coded keepers (spec §11, ``handcoded_tuned``).

For one configuration (``<task>/<profile>/<perception>``):

1. screen every setting of the grid (hold_distance x dist_weight x hold_score, 343 by default) on
   ``screen_episodes`` episodes with common random numbers: every setting plays the same ``fields``
   fields of ``seed``, the fields ``keepaway-bench eval seed=<seed> fields=<fields>`` plays;
2. re-evaluate the ``top`` best settings on ``select_episodes`` fresh episodes each (``fields`` other
   fields, the same for each of them) and select the best mean;
3. evaluate the selected setting on ``final_episodes`` independent episodes (again other fields).

Every stage splits its episodes over ``fields`` fields (see-phase draws, spec §7.2), so a setting is not
chosen for one phase draw; the CIs in screen.csv and select.csv are t intervals over the field means.

The tune folder is a run folder: run.json (status, the selected parameters, the label "hand-coded, tuned
by keepaway-bench sweep"), screen.csv and select.csv (every setting's mean, sd and 95% CI), and the final
evaluation's episodes.kwy / episodes.parquet, which the leaderboard reads as an eval row of
``handcoded_tuned``. The selected parameters go into ``configs/algorithm/handcoded_tuned.yaml``.
"""

from __future__ import annotations

import itertools
import math
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from tqdm import tqdm

from ..sim import params as prm_mod
from ..sim.native_policy import POLICY_HANDCODED
from ..task import ConfigError, TaskSpec
from .evaluate import check_fields, compile_notice, evaluate_into, play_fields
from .records import Summary
from .run_folder import RunFolder, sigterm_interrupts, task_fields

LABEL = "hand-coded, tuned by keepaway-bench sweep"  # spec §11, step 4
PARAMETERS = ("hold_distance", "dist_weight", "hold_score")
# the first field of each stage: fresh episodes in each (a stage plays fields first..first + fields - 1)
SCREEN_FIELD, SELECT_FIELD, FINAL_FIELD = 0, 2**20, 2**21


def validate(cfg: dict[str, Any]) -> tuple[TaskSpec, list[tuple[float, float, float]]]:
    """The task and the grid's settings; one-line errors for bad counts and grids."""
    task = TaskSpec.from_mapping(cfg["task"])
    for name in ("screen_episodes", "select_episodes", "final_episodes", "top"):
        v = cfg[name]
        if isinstance(v, bool) or not isinstance(v, int) or v < 1:
            raise ConfigError(f"{name}: {v!r} is not allowed; allowed: integers >= 1")
    stage_fields(cfg)
    if isinstance(cfg["seed"], bool) or not isinstance(cfg["seed"], int) or cfg["seed"] < 0:
        raise ConfigError(f"seed: {cfg['seed']!r} is not allowed; allowed: integers >= 0")
    axes = []
    for name in PARAMETERS:
        values = cfg["grid"][name]
        if (not values or any(isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v)
                              for v in values) or len(set(values)) != len(values)):
            raise ConfigError(f"grid.{name}: {values!r} is not allowed; allowed: a list of distinct numbers")
        if name != "hold_score" and min(values) <= 0:
            raise ConfigError(f"grid.{name}: {values!r} is not allowed; allowed: numbers > 0")
        axes.append([float(v) for v in values])
    settings = list(itertools.product(*axes))
    if cfg["top"] > len(settings):
        raise ConfigError(f"top: {cfg['top']} is not allowed; allowed: 1..{len(settings)} (the grid's settings)")
    return task, settings


def stage_fields(cfg: dict[str, Any]) -> int:
    """The fields of every stage: ``fields``, at most the smallest stage's episodes (null: 20, or fewer)."""
    return check_fields(cfg.get("fields"), min(cfg[n] for n in ("screen_episodes", "select_episodes", "final_episodes")))


def play(task: TaskSpec, setting: tuple[float, float, float], seed: int, first_field: int, episodes: int,
         fields: int) -> np.ndarray:
    """(episodes, 3) durations in cycles, reason codes ('o' = 0, 't' = 1, 'x' = 2) and fields (0-based) of
    the hand-coded keepers with ``setting`` on fields first_field.. of ``seed`` (the native runner)."""
    prm = prm_mod.build(task, **dict(zip(PARAMETERS, setting)))
    per_field = play_fields(task, seed, episodes, fields, first_field=first_field, policy=POLICY_HANDCODED, prm=prm)
    return np.array([(ep.duration, "otx".index(ep.reason), f) for f, eps in enumerate(per_field) for ep in eps],
                    dtype=np.int64)


def scores(task: TaskSpec, settings: list[tuple[float, float, float]], results: list[np.ndarray]) -> pd.DataFrame:
    """One row per setting: its parameters, episodes, mean / sd of the duration in seconds and the 95% CI
    half-width (``Summary``: a t interval over the field means)."""
    rows = []
    for s, r in zip(settings, results):
        sm = Summary.of(task.name, r[:, 0], np.array(list("otx"))[r[:, 1]], r[:, 2])
        rows.append({**dict(zip(PARAMETERS, s)), "episodes": sm.episodes, "mean_s": sm.mean_s, "sd_s": sm.sd_s,
                     "ci95_s": sm.ci95_s, "frac_out": sm.frac_out})
    return pd.DataFrame(rows)


def default_out(task: TaskSpec) -> Path:
    return Path("outputs") / "tune" / task.task_id / task.perception / time.strftime("%Y-%m-%d_%H-%M-%S")


@sigterm_interrupts()
def run_tuning(cfg: dict[str, Any]) -> tuple[Path, Summary]:
    """The three stages of spec §11's sweep for cfg['task']; returns the tune folder and the final
    evaluation's summary."""
    task, settings = validate(cfg)
    seed = int(cfg["seed"])
    out = Path(cfg["out"]) if cfg.get("out") else default_out(task)
    run = RunFolder(out, {"command": "tune", "config": cfg, **task_fields(task),
                          "algorithm": "handcoded_tuned", "seed": seed, "first_field": FINAL_FIELD,
                          "label": LABEL, "path": "native"})
    progress = bool(cfg.get("progress", True))
    fields = stage_fields(cfg)
    compile_notice(progress, ["engine._reset_all", "engine._advance_parallel" if fields > 1 else "engine._advance_serial"])
    t0 = time.time()
    with run.guard():
        bar = tqdm(settings, desc=f"tune {task.name}: screen", unit="setting", disable=not progress, file=sys.stderr,
                   dynamic_ncols=True)
        screen = scores(task, settings, [play(task, s, seed, SCREEN_FIELD, cfg["screen_episodes"], fields) for s in bar])
        screen = screen.sort_values("mean_s", ascending=False, kind="stable")  # ties keep the grid order
        screen.to_csv(out / "screen.csv", index=False, float_format="%.6g")
        best = [tuple(float(r[p]) for p in PARAMETERS) for _, r in screen.head(cfg["top"]).iterrows()]
        bar = tqdm(best, desc=f"tune {task.name}: select", unit="setting", disable=not progress, file=sys.stderr,
                   dynamic_ncols=True)
        select = scores(task, best, [play(task, s, seed, SELECT_FIELD, cfg["select_episodes"], fields) for s in bar])
        select = select.sort_values("mean_s", ascending=False, kind="stable")
        select.to_csv(out / "select.csv", index=False, float_format="%.6g")
        chosen = tuple(float(select.iloc[0][p]) for p in PARAMETERS)
        prm = prm_mod.build(task, **dict(zip(PARAMETERS, chosen)))
        s, record = evaluate_into(out, task, seed, cfg["final_episodes"], fields, first_field=FINAL_FIELD,
                                  policy=POLICY_HANDCODED, prm=prm, desc=f"tune {task.name}: final", progress=progress)
        selected = dict(zip(PARAMETERS, chosen))
        default = screen[(screen.hold_distance == 5.0) & (screen.dist_weight == 4.0) & (screen.hold_score == 90.0)]
        run.finish("complete", **record, selected=selected, settings=len(settings),
                   screen_best_mean_s=float(screen.iloc[0].mean_s),
                   screen_default_mean_s=float(default.iloc[0].mean_s) if len(default) else None,
                   tune_wall_s=round(time.time() - t0, 1))
    return out, s


def yaml_entry(task_name: str, selected: dict[str, float], folder: Path) -> str:
    """The line of configs/algorithm/handcoded_tuned.yaml that installs a tuning result."""
    values = ", ".join(f"{p}: {selected[p]:g}" for p in PARAMETERS)
    return f"  {task_name}: {{{values}}}  # {folder}"
