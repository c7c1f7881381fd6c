"""Learners compared on equal terms (issue: the learner registry): the same task, the same budget of
simulated hours, the same run folders, the same evaluation.

    python -m keepaway_bench.experiment.compare [learners=sarsa,dqn,ppo,torchrl_dqn,torchrl_ppo]
        [policies=random,always_hold,handcoded] [seeds=3] [sim_hours=10] [eval_episodes=1000]
        [task=3v2] [perception=full] [profile=modern] [version=1] [workers=2] [out=results/compare_3v2_full]
        [rerun=false]

For each learner and seed 0..seeds-1: `keepaway-bench train` (one process per run, ``workers`` at a
time), then `keepaway-bench eval run=<run> episodes=<eval_episodes>` of its saved agents (frozen, on the
evaluation fields of seed 0). Each benchmark policy: `keepaway-bench eval` with the same seeds. Keeps
run.json and episodes.parquet of every run under out/<name>/seed<k>/ (train) and .../eval/ (checkpoints
and .kwy files are dropped) and writes out/summary.md: per learner the mean over seeds, with a 95% t
interval, of (a) the last 1000 training episodes and (b) the frozen evaluation (spec §15.1), the wall
time of a training run and its decisions per second. ``profile`` and ``version`` are task.profile and
task.version (the defaults are TaskSpec's). Runs already complete in ``out`` on the same configuration are
kept unless ``rerun=true`` (a sweep that was stopped goes on where it was; with everything done the command only
rewrites the summary).
"""

from __future__ import annotations

import functools
import json
import shutil
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pandas as pd

from ..analysis.curves import WINDOW
from ..stats import mean_ci
from ..task import CYCLES_PER_SECOND, ConfigError, TaskSpec, parse_options
from .config import compose_config
from .run_folder import read_run_json, remove_run_folder

DEFAULTS = {"learners": "sarsa,dqn,ppo,torchrl_dqn,torchrl_ppo", "policies": "random,always_hold,handcoded",
            "seeds": "3", "sim_hours": "10", "eval_episodes": "1000", "task": "3v2", "perception": "full",
            "profile": TaskSpec().profile, "version": str(TaskSpec().version),
            "workers": "2", "out": "results/compare_3v2_full", "rerun": "false"}


def _cli(args: list[str]) -> None:
    """Run one keepaway-bench command in its own process; its error, if any, is raised with its stderr."""
    done = subprocess.run([sys.executable, "-m", "keepaway_bench.cli", *args, "progress=false"],
                          capture_output=True, text=True)
    if done.returncode != 0:
        raise RuntimeError(f"keepaway-bench {' '.join(args)} failed:\n{done.stderr.strip()}")


def _task_overrides(opts: dict[str, str]) -> list[str]:
    return [f"task={opts['task']}", f"task.perception={opts['perception']}", f"task.profile={opts['profile']}",
            f"task.version={opts['version']}"]


def task_name(opts: dict[str, str]) -> str:
    """The configuration name of the options' task (TaskSpec.name); ConfigError for a bad one. Composed
    once per task (main asks first, before the worker threads do)."""
    return _task_name(tuple(_task_overrides(opts)))


@functools.lru_cache(maxsize=None)
def _task_name(overrides: tuple[str, ...]) -> str:
    return TaskSpec.from_mapping(dict(compose_config("eval", list(overrides))["task"])).name


def _complete(path: Path, opts: dict[str, str]) -> bool:
    """A kept run: run.json complete, on the options' configuration."""
    meta = read_run_json(path)
    return meta is not None and meta.get("status") == "complete" and meta.get("task") == task_name(opts)


def _learner_job(name: str, seed: int, opts: dict[str, str], out: Path) -> None:
    run = out / name / f"seed{seed}"
    if opts["rerun"] == "false" and _complete(run / "eval", opts):
        return
    remove_run_folder(run)
    task = _task_overrides(opts)
    _cli(["train", f"algorithm={name}", *task, f"seed={seed}", f"budget.sim_hours={opts['sim_hours']}", f"out={run}"])
    _cli(["eval", f"run={run}", f"episodes={opts['eval_episodes']}", f"out={run / 'eval'}"])
    shutil.rmtree(run / "checkpoint")
    for kwy in (run / "episodes.kwy", run / "eval" / "episodes.kwy"):
        kwy.unlink()


def _policy_job(name: str, seed: int, opts: dict[str, str], out: Path) -> None:
    run = out / name / f"seed{seed}"
    if opts["rerun"] == "false" and _complete(run, opts):
        return
    remove_run_folder(run)
    _cli(["eval", f"algorithm={name}", *_task_overrides(opts), f"seed={seed}", f"episodes={opts['eval_episodes']}", f"out={run}"])
    (run / "episodes.kwy").unlink()


def _fmt(values: list[float]) -> str:
    m, h = mean_ci(values)
    return f"{m:.2f} ± {h:.2f}"


def summarize(out: Path, learners: list[str], policies: list[str], opts: dict[str, str]) -> str:
    seeds = int(opts["seeds"])
    cmd = " ".join(f"{k}={v}" for k, v in opts.items() if k not in ("workers", "rerun"))
    lines = [f"{task_name(opts)}, {seeds} seeds (0..{seeds - 1}), "
             f"{opts['sim_hours']} simulated hours of training per learner; command: "
             f"`python -m keepaway_bench.experiment.compare {cmd}`.", "",
             f"Mean episode duration (s) across seeds with a 95% t interval: (a) the last {WINDOW} training "
             f"episodes, (b) a frozen evaluation of the saved agents ({opts['eval_episodes']} episodes, greedy, "
             "no learning, on the evaluation fields). Wall time and decisions per second of one training run "
             "(mean over seeds, on this machine, two runs at a time).", "",
             "| learner | (a) last training episodes | (b) frozen evaluation | train wall time (s) | decisions/s |",
             "|---|---|---|---|---|"]
    for name in learners:
        last, frozen, wall, dps = [], [], [], []
        for seed in range(seeds):
            run = out / name / f"seed{seed}"
            meta = json.loads((run / "run.json").read_text())
            last.append(pd.read_parquet(run / "episodes.parquet")["duration"].iloc[-WINDOW:].mean() / CYCLES_PER_SECOND)
            frozen.append(json.loads((run / "eval" / "run.json").read_text())["summary"]["mean_s"])
            wall.append(meta["wall_s"])
            dps.append(meta["decisions_per_s"])
        lines.append(f"| {name} | {_fmt(last)} | {_fmt(frozen)} | {sum(wall) / seeds:,.0f} | {sum(dps) / seeds:,.0f} |")
    for name in policies:
        means = [json.loads((out / name / f"seed{seed}" / "run.json").read_text())["summary"]["mean_s"]
                 for seed in range(seeds)]
        lines.append(f"| {name} (benchmark policy) | — | {_fmt(means)} | — | — |")
    text = "\n".join(lines) + "\n"
    (out / "summary.md").write_text(text)
    return text


def main(args: list[str]) -> int:
    try:
        opts = parse_options(args, DEFAULTS, "compare")
        seeds, workers = int(opts["seeds"]), int(opts["workers"])
        if seeds < 1 or workers < 1:
            raise ConfigError("seeds, workers: allowed: integers >= 1")
        if opts["rerun"] not in ("true", "false"):
            raise ConfigError(f"rerun: {opts['rerun']!r} is not allowed; allowed: true, false")
        task_name(opts)
    except (ConfigError, ValueError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    learners = [x for x in opts["learners"].split(",") if x]
    policies = [x for x in opts["policies"].split(",") if x]
    out = Path(opts["out"])
    jobs = [(_learner_job, n, s) for n in learners for s in range(seeds)]
    jobs += [(_policy_job, n, s) for n in policies for s in range(seeds)]
    with ThreadPoolExecutor(max_workers=workers) as pool:
        futures = [(f"{n} seed {s}", pool.submit(job, n, s, opts, out)) for job, n, s in jobs]
        for label, fut in futures:
            fut.result()
            print(f"done: {label}", flush=True)
    print(summarize(out, learners, policies, opts))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
