"""The paper's central 3v2 result (spec §15.1): a figure and a table of independent Sarsa trials beside the
benchmark policies, made from the run folders of a sweep.

    keepaway-bench train -m +study=vision task.perception=unrestricted,full hydra.sweep.dir=<runs>
    python -m keepaway_bench.experiment.reproduce runs=<runs> [benchmarks=] [out=<runs>]

The trials are an ordinary sweep (the vision study's Sarsa trials: 3v2 20x20, 5 seeds x 40 simulated
hours per mode; ``budget.sim_hours=`` and ``task.profile=`` / ``task.version=`` as for any run; the same
command resumes a stopped sweep). This tool reads every complete Sarsa train run below ``runs`` (nested
runs skipped) and writes out/curve.png (the mean learning curve of §14.2 per perception mode with a 95%
band across trials, beside the keepaway-0.6 example trial R3 and the benchmark policies of
``benchmarks``, a folder written by experiment.fidelity; by default the committed one of the trials'
dynamics version, results/fidelity for version 0 and results/v1/fidelity for version 1) and out/summary.md
(the last 1000 episodes of every trial). The trials must share one profile, dynamics version and budget.
A benchmark policy of ``benchmarks`` made with another configuration is not shown beside the trials.
"""

from __future__ import annotations

import dataclasses
import json
import math
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..analysis.curves import WINDOW, learning_curve
from ..analysis.leaderboard import Run, collect
from ..options import parse_options
from ..stats import t95
from ..task import CYCLES_PER_SECOND, ConfigError, TaskSpec
from .run_folder import recorded_task

# spec §16 R3: keepaway-0.6 tools/example.kwy, 1000-episode window means at h simulated hours
R3 = [(1, 7.1), (2, 8.3), (4, 8.8), (6, 9.5), (8, 10.2), (12, 11.1), (15, 11.1), (20, 12.0), (30, 12.0),
      (35, 12.7), (40, 11.9)]
FIDELITY = {0: Path("results/fidelity"), 1: Path("results/v1/fidelity")}  # the committed benchmark policies by version


def _task(mode: str, base: TaskSpec) -> TaskSpec:
    return dataclasses.replace(base, perception=mode)


@dataclass
class Trials:
    """The Sarsa trials of a sweep folder, per perception mode (sorted by seed), on one profile, dynamics
    version and budget."""

    base: TaskSpec
    hours: float
    by_mode: dict[str, list[Run]]

    @property
    def seeds(self) -> list[int]:
        return sorted({int(r.meta["seed"]) for runs in self.by_mode.values() for r in runs})


def collect_trials(runs: Path) -> Trials:
    """The complete Sarsa train runs below ``runs`` (nested runs skipped); ConfigError when there are none
    or they mix profiles, dynamics versions or budgets."""
    try:
        found, _, _ = collect([runs], nested=False)
    except ConfigError:  # no run folder at all
        found = []
    sarsa = [r for r in found if r.kind == "train" and r.meta["algorithm"] == "sarsa"]
    if not sarsa:
        raise ConfigError(f"reproduce: runs: {runs} holds no complete sarsa train run; allowed: a sweep folder of "
                          "keepaway-bench train -m +study=vision")
    tasks = {json.dumps({**recorded_task(r.meta)["config"]["task"], "perception": None}, sort_keys=True) for r in sarsa}
    hours = {r.meta["config"]["budget"]["sim_hours"] for r in sarsa}
    if len(tasks) > 1 or len(hours) > 1 or None in hours:
        raise ConfigError(f"reproduce: runs: {runs} mixes tasks or budgets ({len(tasks)} tasks, hours "
                          f"{sorted(map(str, hours))}); allowed: the trials of one sweep")
    base = TaskSpec.from_mapping(json.loads(tasks.pop()) | {"perception": "full"})
    by_mode: dict[str, list[Run]] = {}
    for r in sorted(sarsa, key=lambda r: int(r.meta["seed"])):
        by_mode.setdefault(r.meta["config"]["task"]["perception"], []).append(r)
    order = [m for m in ("unrestricted", "full", "narrow") if m in by_mode]
    return Trials(base, float(hours.pop()), {m: by_mode[m] for m in order})


def sweep_command(trials: Trials, runs: Path, benchmarks: Path) -> str:
    """The commands that make the trials of ``trials`` into ``runs`` and this summary of them."""
    base, default = trials.base, TaskSpec()
    extra = [f"task.perception={','.join(trials.by_mode)}"]
    if trials.seeds != list(range(5)):
        extra.append(f"seed={','.join(map(str, trials.seeds))}")
    if trials.hours != 40:
        extra.append(f"budget.sim_hours={trials.hours:g}")
    if (base.profile, base.version) != (default.profile, default.version):
        extra += [f"task.profile={base.profile}", f"task.version={base.version}"]
    return (f"`keepaway-bench train -m +study=vision {' '.join(extra)} hydra.sweep.dir={runs}`, then "
            f"`python -m keepaway_bench.experiment.reproduce runs={runs}"
            + ("" if benchmarks == FIDELITY[base.version] else f" benchmarks={benchmarks}") + "`")


def summarize(trials: Trials, out: Path, runs: Path, benchmarks: Path | None = None) -> str:
    """Write out/curve.png and out/summary.md of ``trials`` beside the benchmark policies of ``benchmarks``
    (default: the committed folder of the trials' dynamics version); returns the summary's text."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    base, hours = trials.base, trials.hours
    grid = np.linspace(0, hours, 161)
    fig, ax = plt.subplots(figsize=(7, 4.5), dpi=110)
    benchmarks = benchmarks or FIDELITY[base.version]
    seeds = trials.seeds
    lines = [f"{base.task_id}/{base.profile}" + (f" (dynamics v{base.version})" if base.version else "")
             + f", {', '.join(f'{len(v)} Sarsa trials ({m})' for m, v in trials.by_mode.items())}, "
             f"{hours:g} simulated hours each, seeds {', '.join(map(str, seeds))}; commands: "
             + sweep_command(trials, runs, benchmarks) + ".", "",
             "Mean episode duration (s) of the last 1000 episodes of each trial; across trials the mean and a "
             f"95% t interval; the benchmark policies from {benchmarks} (2000 episodes on 20 fields, seed 0, "
             "with the t interval over the field means):", "",
             "| perception | per trial | across trials | handcoded | random |", "|---|---|---|---|---|"]
    for mode, mode_runs in trials.by_mode.items():
        curves, finals = [], []
        for run in mode_runs:
            x, y = learning_curve(run.durations)
            curves.append(np.interp(grid, x, y, left=np.nan))
            finals.append(run.durations[-WINDOW:].mean() / CYCLES_PER_SECOND)
        n = len(mode_runs)
        c = np.array(curves)
        c[:, np.isnan(c).any(axis=0)] = np.nan  # the band starts once every trial has a full window
        known = ~np.isnan(c[0])
        m = np.full(len(grid), np.nan)
        half = np.zeros(len(grid))
        m[known] = c[:, known].mean(axis=0)
        if n > 1:
            half[known] = t95(n - 1) * c[:, known].std(axis=0, ddof=1) / math.sqrt(n)
        ax.plot(grid, m, label=f"Sarsa, {mode} (mean of {n})")
        ax.fill_between(grid, m - half, m + half, alpha=0.25)
        f = np.array(finals)
        ci = t95(n - 1) * f.std(ddof=1) / math.sqrt(n) if n > 1 else float("nan")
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
    ax.set_title(f"{base.task_id}: Sarsa keepers; dashed = hand-coded, dotted = random (same colour = same mode)",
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
        opts = parse_options(args, {"runs": "", "benchmarks": "", "out": ""}, "reproduce")
        if not opts["runs"]:
            raise ConfigError("reproduce: runs: missing; allowed: a sweep folder of keepaway-bench train -m "
                              "+study=vision")
        runs = Path(opts["runs"])
        if not runs.is_dir():
            raise ConfigError(f"reproduce: runs: {runs} is not a folder; allowed: a sweep folder of "
                              "keepaway-bench train -m +study=vision")
        trials = collect_trials(runs)
        benchmarks = Path(opts["benchmarks"]) if opts["benchmarks"] else FIDELITY[trials.base.version]
        missing = [m for m in trials.by_mode for pol in ("handcoded", "random")
                   if not (benchmarks / m / pol / "run.json").is_file()]
        if missing:
            raise ConfigError(f"reproduce: benchmarks: {benchmarks} has no {missing[0]}/<policy>/run.json; allowed: "
                              "a folder written by python -m keepaway_bench.experiment.fidelity")
    except ConfigError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    out = Path(opts["out"]) if opts["out"] else runs
    out.mkdir(parents=True, exist_ok=True)
    print(summarize(trials, out, runs, benchmarks))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
