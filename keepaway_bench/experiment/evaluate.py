"""`keepaway-bench eval`: run a frozen policy for N episodes and write a run folder (docs/evaluation.md)."""

from __future__ import annotations

import dataclasses
import math
import sys
import time
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np
from tqdm import tqdm

from ..algorithms.base import AlgorithmEntry, field_team, has_field_copies, torch_threads
from ..game import Episode, Game
from ..sim.native_policy import POLICY_EXTERNAL
from ..sim.world import field_seeds
from ..task import CYCLES_PER_HOUR, CYCLES_PER_SECOND, ConfigError, TaskSpec
from .agents import load_agents, native_setup, resolve_algorithm
from .records import Summary, episodes_frame, write_kwy_atomic, write_parquet_atomic
from .run_folder import RunFolder, sigterm_interrupts, task_fields

EVAL_FIELD = 2**30  # field index of train's frozen evaluation episodes (seeded apart from the training field, §2.3)
DEFAULT_FIELDS = 20  # fields of an evaluation (eval, train's frozen evaluations, tune, fidelity): see-phase draws
COMPILE_NOTICE = "compiling the simulator (first run only, about a minute; cached afterwards)..."


def compiled(kernels: Sequence[str]) -> bool:
    """Whether numba's on-disk cache (keepaway_bench/_numba_cache.py: a folder keyed by the package's
    sources, or numba's own __pycache__ folders) holds every one of ``kernels`` (``module.function``)."""
    import numba

    if numba.config.CACHE_DIR:
        roots = [Path(numba.config.CACHE_DIR)]
    else:
        here = Path(__file__).resolve().parents[1]
        roots = [here, here.parent / "algorithms"]
    found = {p.name.split("-")[0] for root in roots if root.is_dir() for p in root.rglob("*.nbi")}
    return all(k in found for k in kernels)


def compile_notice(progress: bool, kernels: Sequence[str]) -> None:
    """With ``progress``, one line on stderr before a run whose ``kernels`` numba compiles first (a cold
    cache: the first run after installing or editing the package); nothing when they are cached."""
    if progress and not compiled(kernels):
        print(COMPILE_NOTICE, file=sys.stderr, flush=True)


def restart_clock(bar: tqdm) -> None:
    """Start ``bar``'s clock now, at its count: called at the first episode, once the kernels are compiled
    or loaded, so the elapsed time and the estimate do not count the compilation."""
    n = bar.n
    bar.reset()
    bar.update(n)


def check_fields(fields: Any, episodes: int, name: str = "fields") -> int:
    """The field count of an evaluation of ``episodes`` episodes: ``fields`` (an int in 1..episodes, each
    field plays at least one episode; else a one-line error), or for None DEFAULT_FIELDS, or ``episodes``
    where that is fewer."""
    if fields is None:
        return min(DEFAULT_FIELDS, episodes)
    if isinstance(fields, bool) or not isinstance(fields, int) or not 1 <= fields <= episodes:
        raise ConfigError(f"{name}: {fields!r} is not allowed; allowed: integers 1..{episodes} "
                          "(at most one field per episode)")
    return fields


def eval_fields(cfg: dict[str, Any]) -> int:
    """The fields of a run's frozen evaluations (null: 20, or eval_episodes if fewer); a run made before
    the option existed evaluated on one."""
    return check_fields(cfg["eval_fields"], int(cfg.get("eval_episodes", 100)), "eval_fields") if "eval_fields" in cfg else 1


def field_quotas(episodes: int, fields: int) -> list[int]:
    """Episodes per field: ``episodes`` split evenly, the first ``episodes % fields`` fields one more."""
    base, extra = divmod(episodes, fields)
    return [base + (f < extra) for f in range(fields)]


def fields_apart(policy: int, team: Sequence[Any] | None) -> bool:
    """Whether each field gets its own players (a native policy, or agents with ``for_field``), so the
    fields of an evaluation can run in one batch; else one set of agents plays them one after another."""
    return policy != POLICY_EXTERNAL or all(has_field_copies(a) for a in team or ())


def play_fields(task: TaskSpec, seed: int, episodes: int, fields: int, *, first_field: int = 0,
                policy: int = POLICY_EXTERNAL, team: Sequence[Any] | None = None, prm: np.ndarray | None = None,
                batch: int | None = None, parallel: bool = True,
                on_episode: Callable[[int, Episode], None] | None = None) -> list[list[Episode]]:
    """The episodes of an evaluation (docs/evaluation.md): field f (0-based) is field ``first_field + f`` of
    ``seed`` (``world.field_seeds``) and plays ``field_quotas(episodes, fields)[f]`` episodes, exactly
    as it would alone. ``policy``: a native code, or POLICY_EXTERNAL with ``team``, one agent per keeper,
    whose ``for_field`` copies play each field (agents without it play the fields one after another).
    ``batch`` fields run in one engine call (default: all), over the cores with ``parallel``; neither
    changes an episode. ``on_episode(f, episode)`` sees each episode as it ends. Returns the episodes
    of each field in order."""
    quotas = field_quotas(episodes, fields)
    per_field = fields_apart(policy, team)
    if not per_field:
        batch = 1  # one set of agents: the fields one after another
    elif batch is None:
        batch = fields
    out: list[list[Episode]] = [[] for _ in range(fields)]
    for g0 in range(0, fields, batch):
        group = range(g0, min(fields, g0 + batch))
        game = Game(task, seed, batch=len(group), first_field=first_field + g0, prm=prm,
                    parallel=parallel and len(group) > 1)
        teams = None
        if policy == POLICY_EXTERNAL:
            teams = [field_team(team, first_field + f) if per_field else list(team) for f in group]

        def record(ep: Episode) -> bool:
            f = g0 + ep.field
            out[f].append(dataclasses.replace(ep, field=f))
            if on_episode is not None:
                on_episode(f, out[f][-1])
            return len(out[f]) < quotas[f]

        game.run(teams, policy, record)
    return out


def merged_rows(per_field: list[list[Episode]], wall_s: dict[tuple[int, int], float] | None = None) -> list[tuple]:
    """episodes_frame rows with a leading field column (EVAL_EPISODE_COLUMNS): the fields one after
    another, numbered 1.. on one merged clock (each episode starts where the previous one ended), so
    the .kwy log of an evaluation stays a valid keepaway-0.6 log (§14.1)."""
    rows: list[tuple] = []
    cycles = 0
    for f, eps in enumerate(per_field):
        for ep in eps:
            start = cycles
            cycles += ep.duration
            wall = (wall_s or {}).get((f, ep.number), math.nan)
            rows.append((f, ep.number, len(rows) + 1, start, cycles, ep.duration, ep.reason,
                         cycles / CYCLES_PER_HOUR, wall))
    return rows


def validate(cfg: dict[str, Any]) -> tuple[TaskSpec, AlgorithmEntry, Any]:
    """The task and the benchmark policy of an eval config without ``run`` (run_eval checks the counts first)."""
    if cfg.get("physics") is not None:
        raise ConfigError(f"physics: {cfg['physics']!r} acts only with run=<train run folder> (a trained "
                          "policy under another backend); for a benchmark policy set task.physics")
    task = TaskSpec.from_mapping(cfg["task"])
    entry, agent_cfg = resolve_algorithm(cfg, learner=False, task=task)
    return task, entry, agent_cfg


def check_eval(cfg: dict[str, Any]) -> None:
    """What run_eval checks before a run folder is made (with ``run``: the saved agents load)."""
    check_counts(cfg)
    if cfg.get("run"):
        task = load_agents(Path(cfg["run"]))[0]
        if cfg.get("physics") is not None:
            task.with_physics(cfg["physics"])
    else:
        validate(cfg)


def check_counts(cfg: dict[str, Any]) -> None:
    if isinstance(cfg["episodes"], bool) or not isinstance(cfg["episodes"], int) or cfg["episodes"] < 1:
        raise ConfigError(f"episodes: {cfg['episodes']!r} is not allowed; allowed: integers >= 1")
    if isinstance(cfg["seed"], bool) or not isinstance(cfg["seed"], int) or cfg["seed"] < 0:
        raise ConfigError(f"seed: {cfg['seed']!r} is not allowed; allowed: integers >= 0")
    check_fields(cfg.get("fields"), cfg["episodes"])


def default_out(task: TaskSpec, name: str) -> Path:
    return Path("outputs") / "eval" / task.task_id / name / time.strftime("%Y-%m-%d_%H-%M-%S")


def evaluate_into(out: Path, task: TaskSpec, seed: int, episodes: int, fields: int, *, first_field: int = 0,
                  policy: int = POLICY_EXTERNAL, team: Sequence[Any] | None = None, prm: np.ndarray | None = None,
                  desc: str = "eval", progress: bool = True) -> tuple[Summary, dict[str, Any]]:
    """Play an evaluation (:func:`play_fields`) and write its episodes.parquet (with the field columns)
    and episodes.kwy (one merged log: :func:`merged_rows`) into ``out``. Returns the summary and the
    run.json entries: ``fields`` (each field's index, seed, episodes and mean), cycles, cycles/s."""
    t0 = time.time()
    ended: dict[tuple[int, int], float] = {}
    cycles = 0
    batched = fields > 1 and fields_apart(policy, team)
    compile_notice(progress, ["engine._reset_all", "engine._advance_parallel" if batched else "engine._advance_serial"])
    bar = tqdm(total=episodes, desc=desc, unit="ep", disable=not progress, file=sys.stderr, dynamic_ncols=True)

    def on_episode(f: int, ep: Episode) -> None:
        nonlocal cycles
        cycles += ep.duration
        ended[f, ep.number] = time.time() - t0
        if len(ended) == 1:  # the first episode: the kernels are compiled
            restart_clock(bar)
        bar.update(1)
        if len(ended) % 50 == 0:
            bar.set_postfix(fields=fields, cyc_s=f"{cycles / max(time.time() - t0, 1e-9):,.0f}")

    try:
        per_field = play_fields(task, seed, episodes, fields, first_field=first_field, policy=policy, team=team,
                                prm=prm, on_episode=on_episode)
    finally:
        bar.close()
    wall = time.time() - t0
    df = episodes_frame(merged_rows(per_field, ended), with_fields=True)
    write_parquet_atomic(df, out / "episodes.parquet")
    write_kwy_atomic(out / "episodes.kwy", task, df)
    s = Summary.of(task.name, df["duration"].to_numpy(), df["reason"].to_numpy(), df["field"].to_numpy())
    seeds = field_seeds(seed, fields, first=first_field)
    per = [{"field": first_field + f, "seed": int(seeds[f]), "episodes": len(eps),
            "mean_s": float(np.mean([e.duration for e in eps]) / CYCLES_PER_SECOND)} for f, eps in enumerate(per_field)]
    return s, {"summary": dataclasses.asdict(s), "fields": per, "cycles": int(cycles), "sim_hours": s.sim_hours,
               "cycles_per_s": round(cycles / max(wall, 1e-9), 1)}


@sigterm_interrupts()
def run_eval(cfg: dict[str, Any]) -> tuple[Path, Summary]:
    """Validate, then run cfg['episodes'] episodes on cfg['fields'] fields and write the run folder: a
    benchmark policy (``algorithm``), or with ``run`` the saved agents of a train run folder, frozen
    (greedy, no learning), on the evaluation fields of ``seed`` (the fields of train's frozen evaluations)."""
    check_counts(cfg)
    seed = int(cfg["seed"])
    fields = check_fields(cfg.get("fields"), int(cfg["episodes"]))
    first_field = 0
    if cfg.get("run"):
        task, entry, agents, trained = load_agents(Path(cfg["run"]))
        if trained["status"] != "complete":  # a run in progress, or one that was cut off: legitimate, but say so
            print(f"warning: run: {cfg['run']} is {trained['status']}, not complete; evaluating its "
                  f"{trained['checkpoint']}/ at {trained['sim_hours']:.4g} simulated hours "
                  f"({trained['episodes']} episodes)", file=sys.stderr)
        task_cfg = trained.pop("task")
        trained["physics"] = task.physics  # the backend it was trained under (the leaderboard's label)
        if cfg.get("physics") is not None:  # the policy trained under one backend, evaluated under another
            task = task.with_physics(cfg["physics"])
            task_cfg = task.to_dict()
        cfg = {**cfg, "task": task_cfg, "algorithm": trained.pop("algorithm")}
        first_field = EVAL_FIELD
        policy, prm, source = POLICY_EXTERNAL, None, {"trained": trained}
    else:
        task, entry, agent_cfg = validate(cfg)
        agents = entry.make_team(task, agent_cfg, seed)
        policy, prm = native_setup(entry, agents, task, bool(cfg.get("native", True)))
        source = {}
    out = Path(cfg["out"]) if cfg.get("out") else default_out(task, entry.name)
    run = RunFolder(out, {"command": "eval", "config": cfg, **task_fields(task),
                          "algorithm": entry.name, "seed": seed, "first_field": first_field, **source,
                          "path": "python" if policy == POLICY_EXTERNAL else "native"})
    with run.guard(), torch_threads(entry):
        s, record = evaluate_into(out, task, seed, int(cfg["episodes"]), fields, first_field=first_field,
                                  policy=policy, team=agents if policy == POLICY_EXTERNAL else None, prm=prm,
                                  desc=f"eval {entry.name} {task.name}", progress=bool(cfg.get("progress", True)))
        run.finish("complete", **record)
    return out, s
