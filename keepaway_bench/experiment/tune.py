"""`keepaway-bench tune`: the project's tuning sweep of the hand-coded keepers (spec §11, ``handcoded_tuned``).

For one configuration (``<task>/<profile>/<perception>``):

1. screen every setting of the grid (hold_distance x dist_weight x hold_score, 343 by default) on
   ``screen_episodes`` episodes with common random numbers: every setting plays field 0 of ``seed``;
2. re-evaluate the ``top`` best settings on ``select_episodes`` fresh episodes each (field 1) and select
   the best mean;
3. evaluate the selected setting on ``final_episodes`` independent episodes (field 2).

The tune folder is a run folder: run.json (status, the selected parameters, the label "hand-coded, tuned
by keepaway-bench sweep"), screen.csv and select.csv (every setting's mean, sd and 95% CI), and the final
evaluation's episodes.kwy / episodes.parquet, which the leaderboard reads as an eval row of
``handcoded_tuned``. The selected parameters go into ``configs/algorithm/handcoded_tuned.yaml``.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from tqdm import tqdm

from ..algorithms.baselines import POLICY_HANDCODED
from ..analysis.curves import CYCLES_PER_HOUR
from ..game import Episode, Game
from ..sim import params as prm_mod
from ..task import ConfigError, TaskSpec
from .evaluate import Summary
from .records import KwyWriter, episodes_frame, write_parquet_atomic
from .run_folder import RunFolder

LABEL = "hand-coded, tuned by keepaway-bench sweep"  # spec §11, step 4
PARAMETERS = ("hold_distance", "dist_weight", "hold_score")
SCREEN_FIELD, SELECT_FIELD, FINAL_FIELD = 0, 1, 2  # one field stream per stage: fresh episodes in each


def validate(cfg: dict[str, Any]) -> tuple[TaskSpec, list[tuple[float, float, float]]]:
    """The task and the grid's settings; one-line errors for bad counts and grids."""
    task = TaskSpec.from_mapping(cfg["task"])
    for name in ("screen_episodes", "select_episodes", "final_episodes", "top"):
        v = cfg[name]
        if isinstance(v, bool) or not isinstance(v, int) or v < 1:
            raise ConfigError(f"{name}: {v!r} is not allowed; allowed: integers >= 1")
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


def play(task: TaskSpec, setting: tuple[float, float, float], seed: int, field: int, episodes: int,
         on_episode: Any = None) -> np.ndarray:
    """(episodes, 2) durations in cycles and reason codes ('o' = 0, 't' = 1, 'x' = 2) of the hand-coded
    keepers with ``setting`` on field ``field`` of ``seed`` (the native runner)."""
    prm = prm_mod.build(task, **dict(zip(PARAMETERS, setting)))
    game = Game(task, seed, batch=1, first_field=field, prm=prm)
    out = np.zeros((episodes, 2), dtype=np.int64)
    count = 0

    def record(ep: Episode) -> bool:
        nonlocal count
        out[count] = ep.duration, "otx".index(ep.reason)
        count += 1
        if on_episode is not None:
            on_episode(ep)
        return count < episodes

    game.run(None, POLICY_HANDCODED, record)
    return out


def scores(settings: list[tuple[float, float, float]], results: list[np.ndarray]) -> pd.DataFrame:
    """One row per setting: its parameters, episodes, mean / sd / 95% CI of the duration in seconds."""
    rows = []
    for s, r in zip(settings, results):
        d = r[:, 0] / 10.0
        sd = float(d.std(ddof=1)) if len(d) > 1 else 0.0
        rows.append({**dict(zip(PARAMETERS, s)), "episodes": len(d), "mean_s": float(d.mean()), "sd_s": sd,
                     "ci95_s": 1.96 * sd / math.sqrt(len(d)), "frac_out": float(np.mean(r[:, 1] == 0))})
    return pd.DataFrame(rows)


def default_out(task: TaskSpec) -> Path:
    return Path("outputs") / "tune" / task.task_id / task.perception / time.strftime("%Y-%m-%d_%H-%M-%S")


def run_tuning(cfg: dict[str, Any]) -> tuple[Path, Summary]:
    """The three stages of spec §11's sweep for cfg['task']; returns the tune folder and the final
    evaluation's summary."""
    task, settings = validate(cfg)
    seed = int(cfg["seed"])
    out = Path(cfg["out"]) if cfg.get("out") else default_out(task)
    run = RunFolder(out, {"command": "tune", "config": cfg, "task": task.name, "task_id": task.task_id,
                          "algorithm": "handcoded_tuned", "seed": seed, "first_field": FINAL_FIELD,
                          "label": LABEL, "path": "native"})
    progress = bool(cfg.get("progress", True))
    t0 = time.time()
    kwy = None
    try:
        bar = tqdm(settings, desc=f"tune {task.name}: screen", unit="setting", disable=not progress, file=sys.stderr,
                   dynamic_ncols=True)
        screen = scores(settings, [play(task, s, seed, SCREEN_FIELD, cfg["screen_episodes"]) for s in bar])
        screen = screen.sort_values("mean_s", ascending=False, kind="stable")  # ties keep the grid order
        screen.to_csv(out / "screen.csv", index=False, float_format="%.6g")
        best = [tuple(float(r[p]) for p in PARAMETERS) for _, r in screen.head(cfg["top"]).iterrows()]
        bar = tqdm(best, desc=f"tune {task.name}: select", unit="setting", disable=not progress, file=sys.stderr,
                   dynamic_ncols=True)
        select = scores(best, [play(task, s, seed, SELECT_FIELD, cfg["select_episodes"]) for s in bar])
        select = select.sort_values("mean_s", ascending=False, kind="stable")
        select.to_csv(out / "select.csv", index=False, float_format="%.6g")
        chosen = tuple(float(select.iloc[0][p]) for p in PARAMETERS)

        kwy = KwyWriter(out / "episodes.kwy", task)
        rows: list[tuple] = []
        cycles = 0
        t_final = time.time()

        def record(ep: Episode) -> None:
            nonlocal cycles
            cycles += ep.duration
            kwy.write(ep.number, ep.start, ep.end, ep.reason)
            rows.append((ep.number, ep.start, ep.end, ep.duration, ep.reason, cycles / CYCLES_PER_HOUR,
                         time.time() - t_final))

        play(task, chosen, seed, FINAL_FIELD, cfg["final_episodes"], record)
    except BaseException as e:
        run.finish("failed", error=f"{type(e).__name__}: {e}")
        raise
    finally:
        if kwy is not None:
            kwy.close()
    df = episodes_frame(rows)
    write_parquet_atomic(df, out / "episodes.parquet")
    s = Summary.of(task.name, df["duration"].to_numpy(), df["reason"].to_numpy())
    selected = dict(zip(PARAMETERS, chosen))
    default = screen[(screen.hold_distance == 5.0) & (screen.dist_weight == 4.0) & (screen.hold_score == 90.0)]
    run.finish("complete", summary=dataclasses.asdict(s), selected=selected, cycles=int(cycles),
               sim_hours=s.sim_hours, settings=len(settings),
               screen_best_mean_s=float(screen.iloc[0].mean_s),
               screen_default_mean_s=float(default.iloc[0].mean_s) if len(default) else None,
               tune_wall_s=round(time.time() - t0, 1),
               cycles_per_s=round(cycles / max(time.time() - t_final, 1e-9), 1))
    return out, s


def yaml_entry(task_name: str, selected: dict[str, float], folder: Path) -> str:
    """The line of configs/algorithm/handcoded_tuned.yaml that installs a tuning result."""
    values = ", ".join(f"{p}: {selected[p]:g}" for p in PARAMETERS)
    return f"  {task_name}: {{{values}}}  # {folder}"
