"""The paper's central 3v2 result: independent Sarsa keepers against the benchmark policies (spec §15.1).

    python -m keepaway_bench.experiment.reproduce [seeds=5] [sim_hours=40] [perception=unrestricted,full]
                                                  [workers=2] [out=results/sarsa_3v2] [rerun=false]
                                                  [profile=modern] [version=1] [benchmarks=]

Trains `seeds` independent 3v2-20x20 Sarsa trials per perception mode with `keepaway-bench train`
(``profile`` and dynamics ``version``: task.profile, task.version; the defaults are TaskSpec's)
(one process per trial, `workers` at a time), keeps each run's run.json, episodes.parquet and
curve.png under out/<mode>/seed<k>/ (the checkpoints are dropped), and writes out/curve.png (mean
learning curve of §14.2 with a 95% band across trials, beside the keepaway-0.6 example trial R3 and the
benchmark policies of ``benchmarks``, a folder written by experiment.fidelity; by default the committed
one of the dynamics version, results/fidelity for version 0 and results/v1/fidelity for version 1) and
out/summary.md (the last 1000 episodes of every trial).
A trial already complete in ``out`` (run.json status complete, for the same hours and configuration) is
kept unless ``rerun=true``: with every trial there, the command only rewrites the summary and the figure.
A benchmark policy of ``benchmarks`` made with another configuration is not shown beside the trials.
"""

from __future__ import annotations

import json
import math
import shutil
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pandas as pd

from ..analysis.curves import WINDOW, learning_curve
from ..stats import t95
from ..task import CYCLES_PER_SECOND, ConfigError, TaskSpec, int_or_text, parse_options
from .run_folder import read_run_json, remove_run_folder

# spec §16 R3: keepaway-0.6 tools/example.kwy, 1000-episode window means at h simulated hours
R3 = [(1, 7.1), (2, 8.3), (4, 8.8), (6, 9.5), (8, 10.2), (12, 11.1), (15, 11.1), (20, 12.0), (30, 12.0),
      (35, 12.7), (40, 11.9)]
FIDELITY = {0: Path("results/fidelity"), 1: Path("results/v1/fidelity")}  # the committed benchmark policies by version


def _complete(run: Path, hours: float, task: TaskSpec) -> bool:
    """A kept trial: run.json complete, trained for ``hours`` on ``task``'s configuration, with its episodes table."""
    meta = read_run_json(run)
    return (meta is not None and meta.get("status") == "complete" and (run / "episodes.parquet").exists() and meta.get("task") == task.name
            and meta.get("config", {}).get("budget", {}).get("sim_hours") == hours)


def _task(mode: str, base: TaskSpec) -> TaskSpec:
    return TaskSpec(profile=base.profile, version=base.version, perception=mode)


def _train(mode: str, seed: int, hours: float, out: Path, rerun: bool, base: TaskSpec) -> Path:
    run = out / mode / f"seed{seed}"
    task = _task(mode, base)
    if not rerun and _complete(run, hours, task):
        return run
    remove_run_folder(run)
    cmd = [sys.executable, "-m", "keepaway_bench.cli", "train", f"task.perception={mode}",
           f"task.profile={task.profile}", f"task.version={task.version}", f"seed={seed}",
           f"budget.sim_hours={hours}", "progress=false", f"out={run}"]
    subprocess.run(cmd, check=True, capture_output=True, text=True)
    shutil.rmtree(run / "checkpoint")
    (run / "episodes.kwy").unlink()
    return run


def summarize(out: Path, modes: list[str], seeds: int, hours: float, base: TaskSpec | None = None,
              benchmarks: Path | None = None) -> str:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    grid = np.linspace(0, hours, 161)
    fig, ax = plt.subplots(figsize=(7, 4.5), dpi=110)
    base = base or TaskSpec()
    benchmarks = benchmarks or FIDELITY[base.version]
    lines = [f"{base.task_id}/{base.profile}" + (f" (dynamics v{base.version})" if base.version else "")
             + f", {seeds} independent Sarsa trials per mode, {hours:g} simulated hours each, "
             f"seeds 0..{seeds - 1}; command: `python -m keepaway_bench.experiment.reproduce seeds={seeds} "
             f"sim_hours={hours:g} perception={','.join(modes)} profile={base.profile} version={base.version}"
             + ("" if benchmarks == FIDELITY[base.version] else f" benchmarks={benchmarks}") + "`.", "",
             "Mean episode duration (s) of the last 1000 episodes of each trial; across trials the mean and a "
             f"95% t interval; the benchmark policies from {benchmarks} (2000 episodes on 20 fields, seed 0, "
             "with the t interval over the field means):", "",
             "| perception | per trial | across trials | handcoded | random |", "|---|---|---|---|---|"]
    for mode in modes:
        curves, finals = [], []
        for seed in range(seeds):
            df = pd.read_parquet(out / mode / f"seed{seed}" / "episodes.parquet")
            x, y = learning_curve(df["duration"].to_numpy())
            curves.append(np.interp(grid, x, y, left=np.nan))
            finals.append(df["duration"].iloc[-WINDOW:].mean() / CYCLES_PER_SECOND)
        c = np.array(curves)
        c[:, np.isnan(c).any(axis=0)] = np.nan  # the band starts once every trial has a full window
        known = ~np.isnan(c[0])
        m = np.full(len(grid), np.nan)
        half = np.zeros(len(grid))
        m[known] = c[:, known].mean(axis=0)
        if seeds > 1:
            half[known] = t95(seeds - 1) * c[:, known].std(axis=0, ddof=1) / math.sqrt(seeds)
        ax.plot(grid, m, label=f"Sarsa, {mode} (mean of {seeds})")
        ax.fill_between(grid, m - half, m + half, alpha=0.25)
        f = np.array(finals)
        ci = t95(seeds - 1) * f.std(ddof=1) / math.sqrt(seeds) if seeds > 1 else float("nan")
        ref = {}
        for pol in ("handcoded", "random"):
            run_json = json.loads((benchmarks / mode / pol / "run.json").read_text())
            if run_json.get("task") != _task(mode, base).name:  # another configuration: not comparable
                ref[pol] = f"— ({benchmarks} has {run_json.get('task')})"
                continue
            meta = run_json["summary"]
            ref[pol] = f"{meta['mean_s']:.2f} ± {meta['ci95_s']:.2f}"
            ax.axhline(meta["mean_s"], ls=":" if pol == "random" else "--", lw=1,
                       color=ax.lines[-1].get_color(), alpha=0.7)
        lines.append(f"| {mode} | {', '.join(f'{v:.2f}' for v in f)} | {f.mean():.2f} ± {ci:.2f} | "
                     f"{ref['handcoded']} | {ref['random']} |")
    ax.plot(*zip(*R3), "k.-", label="keepaway-0.6 example trial (R3)")
    ax.set_xlabel("simulated hours")
    ax.set_ylabel(f"mean episode duration (s), {WINDOW}-episode window")
    ax.set_title("3v2 20x20: Sarsa keepers; dashed = hand-coded, dotted = random (same colour = same mode)",
                 fontsize=8)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "curve.png")
    plt.close(fig)
    text = "\n".join(lines) + "\n"
    (out / "summary.md").write_text(text)
    return text


def main(args: list[str]) -> int:
    try:
        opts = parse_options(args, {"seeds": "5", "sim_hours": "40", "perception": "unrestricted,full",
                                    "workers": "2", "out": "results/sarsa_3v2", "rerun": "false",
                                    "profile": TaskSpec().profile, "version": str(TaskSpec().version),
                                    "benchmarks": ""}, "reproduce")
        if opts["rerun"] not in ("true", "false"):
            raise ConfigError(f"reproduce: rerun={opts['rerun']!r} is not allowed; allowed: true, false")
        base = TaskSpec(profile=opts["profile"], version=int_or_text(opts["version"]))  # type: ignore[arg-type]
        benchmarks = Path(opts["benchmarks"]) if opts["benchmarks"] else FIDELITY[base.version]
        modes = opts["perception"].split(",")
        missing = [m for m in modes for pol in ("handcoded", "random")
                   if not (benchmarks / m / pol / "run.json").is_file()]
        if missing:
            raise ConfigError(f"reproduce: benchmarks: {benchmarks} has no {missing[0]}/<policy>/run.json; allowed: "
                              "a folder written by python -m keepaway_bench.experiment.fidelity")
    except ConfigError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    seeds, hours, workers = int(opts["seeds"]), float(opts["sim_hours"]), int(opts["workers"])
    out = Path(opts["out"])
    jobs = [(mode, seed) for mode in modes for seed in range(seeds)]
    with ThreadPoolExecutor(max_workers=workers) as pool:
        for run in pool.map(lambda j: _train(j[0], j[1], hours, out, opts["rerun"] == "true", base), jobs):
            print(f"done: {run}", flush=True)
    print(summarize(out, modes, seeds, hours, base, benchmarks))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
