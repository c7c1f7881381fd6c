"""`keepaway-bench eval`: run a frozen policy for N episodes and write a run folder (DESIGN.md §5)."""

from __future__ import annotations

import dataclasses
import math
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from ..algorithms import base
from ..algorithms.baselines import POLICY_EXTERNAL
from ..analysis.curves import CYCLES_PER_HOUR
from ..game import Episode, Game
from ..sim import params as prm_mod
from ..task import ConfigError, TaskSpec
from .records import KwyWriter, episodes_frame, write_parquet_atomic
from .run_folder import RunFolder



@dataclasses.dataclass
class Summary:
    """Episode-duration statistics in seconds (§14.2): mean with a 95% normal-approximation CI."""

    task: str  # configuration name (§3.1)
    episodes: int
    mean_s: float
    ci95_s: float
    median_s: float
    sd_s: float
    frac_out: float
    frac_taken: float
    frac_truncated: float
    sim_hours: float

    @classmethod
    def of(cls, task: str, durations_cycles: np.ndarray, reasons: np.ndarray) -> "Summary":
        d = np.asarray(durations_cycles, dtype=np.float64) / 10.0
        n = len(d)
        sd = float(d.std(ddof=1)) if n > 1 else 0.0
        return cls(task, n, float(d.mean()), 1.96 * sd / math.sqrt(n) if n > 1 else math.nan, float(np.median(d)), sd,
                   float(np.mean(reasons == "o")), float(np.mean(reasons == "t")), float(np.mean(reasons == "x")),
                   float(np.sum(durations_cycles)) / CYCLES_PER_HOUR)

    def line(self) -> str:
        return (f"{self.episodes} episodes: mean {self.mean_s:.2f} s (95% CI ±{self.ci95_s:.2f}), "
                f"median {self.median_s:.2f} s, sd {self.sd_s:.2f} s, "
                f"out {100 * self.frac_out:.1f}% / taken {100 * self.frac_taken:.1f}%"
                + (f" / truncated {100 * self.frac_truncated:.1f}%" if self.frac_truncated > 0 else "")
                + f", {self.sim_hours:.2f} simulated h")


def make_agent_config(entry: base.AlgorithmEntry, cfg: dict[str, Any], task: TaskSpec | None = None) -> Any:
    """The algorithm's config dataclass from its YAML section; unknown keys are refused, and so are bad
    values where the config has a ``check()``. A config with ``for_task(task)`` (handcoded_tuned's table
    of tuned parameters) gives the config of ``task``."""
    data = {k: v for k, v in cfg.items() if k != "name"}
    allowed = {f.name for f in dataclasses.fields(entry.config_cls)}
    for k in data:
        if k not in allowed:
            raise ConfigError(f"algorithm.{k}: unknown field for {entry.name!r}; allowed: {', '.join(sorted(allowed)) or 'none'}")
    config = entry.config_cls(**data)
    if hasattr(config, "check"):  # value checks before any run folder is made
        config.check()
    if task is not None and hasattr(config, "for_task"):
        config = config.for_task(task)
    return config


def resolve_algorithm(cfg: dict[str, Any], learner: bool, task: TaskSpec | None = None) -> tuple[base.AlgorithmEntry, Any]:
    """The registered algorithm of cfg['algorithm'] and its config (of ``task``: make_agent_config);
    ``learner`` says which kind the command needs (train: learners; eval: fixed policies)."""
    alg = cfg.get("algorithm") or {}
    name = alg.get("name")
    try:
        entry = base.get(name)
    except KeyError as e:
        raise ConfigError(str(e.args[0])) from None
    if entry.learner != learner:
        raise ConfigError(f"algorithm: {name!r} learns; train it with keepaway-bench train" if entry.learner
                          else f"algorithm: {name!r} does not learn; evaluate it with keepaway-bench eval")
    return entry, make_agent_config(entry, alg, task)


def validate(cfg: dict[str, Any]) -> tuple[TaskSpec, base.AlgorithmEntry, Any]:
    """The task and the benchmark policy of an eval config (run_eval checks the counts first)."""
    task = TaskSpec.from_mapping(cfg["task"])
    entry, agent_cfg = resolve_algorithm(cfg, learner=False, task=task)
    return task, entry, agent_cfg


def check_eval(cfg: dict[str, Any]) -> None:
    """What run_eval checks before a run folder is made (with ``run``: the saved agents load)."""
    check_counts(cfg)
    if cfg.get("run"):
        from .train import load_agents

        load_agents(Path(cfg["run"]))
    else:
        validate(cfg)


def check_counts(cfg: dict[str, Any]) -> None:
    if isinstance(cfg["episodes"], bool) or not isinstance(cfg["episodes"], int) or cfg["episodes"] < 1:
        raise ConfigError(f"episodes: {cfg['episodes']!r} is not allowed; allowed: integers >= 1")
    if isinstance(cfg["seed"], bool) or not isinstance(cfg["seed"], int) or cfg["seed"] < 0:
        raise ConfigError(f"seed: {cfg['seed']!r} is not allowed; allowed: integers >= 0")


def default_out(task: TaskSpec, name: str) -> Path:
    return Path("outputs") / "eval" / task.task_id / name / time.strftime("%Y-%m-%d_%H-%M-%S")


def run_eval(cfg: dict[str, Any]) -> tuple[Path, Summary]:
    """Validate, then run cfg['episodes'] episodes on one field and write the run folder: a benchmark
    policy (``algorithm``), or with ``run`` the saved agents of a train run folder, frozen (greedy, no
    learning), on the evaluation fields of ``seed`` (the fields of train's frozen evaluations)."""
    check_counts(cfg)
    seed = int(cfg["seed"])
    first_field = 0
    if cfg.get("run"):
        from .train import EVAL_FIELD, load_agents

        task, entry, agents, trained = load_agents(Path(cfg["run"]))
        cfg = {**cfg, "task": trained.pop("task"), "algorithm": trained.pop("algorithm")}
        first_field = EVAL_FIELD
        policy, prm, source = POLICY_EXTERNAL, None, {"trained": trained}
    else:
        task, entry, agent_cfg = validate(cfg)
        agents = [entry.agent_cls(task.keepers, task.takers, agent_cfg, seed=seed * 1000 + k) for k in range(task.keepers)]
        native = getattr(entry.agent_cls, "native_policy", POLICY_EXTERNAL)
        policy = native if cfg.get("native", True) else POLICY_EXTERNAL
        native_params = agents[0].native_params() if hasattr(agents[0], "native_params") else {}
        prm = prm_mod.build(task, **native_params)
        source = {}
    out = Path(cfg["out"]) if cfg.get("out") else default_out(task, entry.name)
    n_eps = int(cfg["episodes"])
    run = RunFolder(out, {"command": "eval", "config": cfg, "task": task.name, "task_id": task.task_id,
                          "algorithm": entry.name, "seed": seed, "first_field": first_field, **source,
                          "path": "python" if policy == POLICY_EXTERNAL else "native"})
    kwy = KwyWriter(out / "episodes.kwy", task)
    rows: list[tuple] = []
    t0 = time.time()
    cycles = 0
    bar = tqdm(total=n_eps, desc=f"eval {entry.name} {task.name}", unit="ep", disable=not cfg.get("progress", True),
               file=sys.stderr, dynamic_ncols=True)

    def on_episode(ep: Episode) -> bool:
        nonlocal cycles
        cycles += ep.duration
        kwy.write(ep.number, ep.start, ep.end, ep.reason)
        rows.append((ep.number, ep.start, ep.end, ep.duration, ep.reason, cycles / CYCLES_PER_HOUR, time.time() - t0))
        bar.update(1)
        if len(rows) % 50 == 0:
            d = np.array([r[3] for r in rows[-1000:]]) / 10.0
            bar.set_postfix(mean_s=f"{d.mean():.2f}", cyc_s=f"{cycles / max(time.time() - t0, 1e-9):,.0f}")
        return len(rows) < n_eps

    try:
        game = Game(task, seed, batch=1, first_field=first_field, prm=prm)
        with base.torch_threads(entry):
            game.run([agents] if policy == POLICY_EXTERNAL else None, policy, on_episode)
    except BaseException as e:
        run.finish("failed", error=f"{type(e).__name__}: {e}")
        raise
    finally:
        bar.close()
        kwy.close()
    df = episodes_frame(rows)
    write_parquet_atomic(df, out / "episodes.parquet")
    s = Summary.of(task.name, df["duration"].to_numpy(), df["reason"].to_numpy())
    wall = time.time() - t0
    run.finish("complete", summary=dataclasses.asdict(s), cycles=int(cycles), sim_hours=s.sim_hours,
               cycles_per_s=round(cycles / max(wall, 1e-9), 1))
    return out, s
