"""The keepers of a run (docs/layout.md): the algorithm a config names, its config, the native-policy
set-up, and the saved agents of a train run folder. Used by eval, train and render.
"""

from __future__ import annotations

import dataclasses
import json
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

from ..algorithms import registry
from ..algorithms.base import AlgorithmConfig, AlgorithmEntry
from ..sim import params as prm_mod
from ..sim.native_policy import POLICY_EXTERNAL
from ..task import CYCLES_PER_HOUR, STANDARD_TASKS, ConfigError, TaskSpec
from .checkpoint import CHECKPOINT, find_checkpoint, read_state
from .run_folder import recorded_task

PRETRAINED = "pretrained:"  # teammates=pretrained:<hours> (§15.2 S6 (b))


def make_agent_config(entry: AlgorithmEntry, cfg: dict[str, Any], task: TaskSpec | None = None) -> AlgorithmConfig:
    """The algorithm's config dataclass from its YAML section; unknown keys and bad values (its
    ``check()``) are refused. With ``task``, the config of ``task`` (``for_task``: e.g. handcoded_tuned's
    table of tuned parameters)."""
    data = {k: v for k, v in cfg.items() if k != "name"}
    allowed = {f.name for f in dataclasses.fields(entry.config_cls)}
    for k in data:
        if k not in allowed:
            raise ConfigError(f"algorithm.{k}: unknown field for {entry.name!r}; allowed: {', '.join(sorted(allowed)) or 'none'}")
    config = entry.config_cls(**data)
    config.check()  # value checks before any run folder is made
    return config if task is None else config.for_task(task)


def resolve_algorithm(cfg: dict[str, Any], learner: bool, task: TaskSpec | None = None) -> tuple[AlgorithmEntry, Any]:
    """The registered algorithm of cfg['algorithm'] and its config (of ``task``: make_agent_config);
    ``learner`` says which kind the command needs (train: learners; eval: fixed policies)."""
    alg = cfg.get("algorithm") or {}
    name = alg.get("name")
    try:
        entry = registry.get(name)
    except KeyError as e:
        raise ConfigError(str(e.args[0])) from None
    if entry.learner != learner:
        raise ConfigError(f"algorithm: {name!r} learns; train it with keepaway-bench train" if entry.learner
                          else f"algorithm: {name!r} does not learn; evaluate it with keepaway-bench eval")
    return entry, make_agent_config(entry, alg, task)


def native_setup(entry: AlgorithmEntry, agents: list, task: TaskSpec, native: bool = True) -> tuple[int, np.ndarray]:
    """The policy code and the parameter array that play ``agents`` of a fixed policy: the compiled loop's
    own policy (``entry.native_policy``, with the first agent's ``native_params()``) unless ``native`` is
    false or there is none; else POLICY_EXTERNAL, the agents deciding through Python."""
    if native and entry.native_policy != POLICY_EXTERNAL:
        return entry.native_policy, prm_mod.build(task, **agents[0].native_params())
    return POLICY_EXTERNAL, prm_mod.build(task)


def read_train_run(run_dir: Path, option: str) -> dict[str, Any]:
    """run.json of a train run folder given as ``option`` (run= or resume=); anything else is a one-line error."""
    try:
        meta = json.loads((run_dir / "run.json").read_text())
    except (OSError, json.JSONDecodeError) as e:
        raise ConfigError(f"{option}: {str(run_dir)!r} is not a train run folder ({type(e).__name__})") from None
    if meta.get("command") != "train" or "config" not in meta:
        raise ConfigError(f"{option}: {str(run_dir)!r} is not a train run folder (command {meta.get('command')!r})")
    return meta


def fixed_teammates(cfg: dict[str, Any], task: TaskSpec, run_dir: Path) -> tuple[list, str]:
    """The fixed teammates of a train run with ``teammates`` (§15.2 S6; keeper 1's slot is not used) and
    their label: a benchmark policy's agents (seeds of the team rule, AlgorithmEntry.make_team), or the
    frozen agents of a train run folder, for pretrained:<hours> the one in run_dir/teammates/."""
    spec = cfg["teammates"]
    if spec in registry.benchmark_policies():
        from ..envs.common import make_teammates

        return make_teammates(spec, task, int(cfg["seed"])), spec
    source = run_dir / "teammates" if spec.startswith(PRETRAINED) else Path(spec)
    _, source_entry, frozen, info = load_agents(source)
    return frozen, f"frozen {source_entry.name} after {info['sim_hours']:.3g} h"


def init_source(cfg: dict[str, Any], run_dir: Path) -> Path:
    """The train run folder whose learners a run with ``init_from`` starts from (§15.2 S7): for
    <task>:<hours>, run_dir/source/ (which the run trains first), else the folder named."""
    name, _, hours = cfg["init_from"].partition(":")
    return run_dir / "source" if hours and name in STANDARD_TASKS else Path(cfg["init_from"])


def transfer_from_run(agents: list, task: TaskSpec, source_dir: Path) -> str:
    """Initialise ``agents`` from the saved learners of ``source_dir`` (§15.2 S7): keeper k takes source
    keeper min(k, n_source)'s weights through features.transfer_variable_map. Returns the source's label."""
    from ..features import transfer_variable_map

    source_task, source_entry, sources, info = load_agents(source_dir)
    vmap = transfer_variable_map((source_task.keepers, source_task.takers), (task.keepers, task.takers))
    for k, agent in enumerate(agents):
        agent.transfer_from(sources[min(k, len(sources) - 1)], vmap)
    return f"{source_task.task_id} {source_entry.name} after {info['sim_hours']:.3g} h"


def load_agents(run_dir: Path) -> tuple[TaskSpec, AlgorithmEntry, list, dict[str, Any]]:
    """The saved agents of a train run folder (its checkpoint/), frozen: greedy, no learning. Returns the
    run's task, its algorithm, one agent per keeper, and what was loaded (folder, the run's status, the
    checkpoint folder (find_checkpoint), simulated hours and episodes of training, the run's task,
    algorithm and agents settings)."""
    meta = recorded_task(read_train_run(run_dir, "run"))
    cfg = meta["config"]
    task = TaskSpec.from_mapping(cfg["task"])
    entry, agent_cfg = resolve_algorithm(cfg, learner=True, task=task)
    ck = find_checkpoint(run_dir) or run_dir / CHECKPOINT
    state = read_state(ck, "run", task.name)
    if entry.owns_loop:
        agents = entry.agent_cls.load(ck, task, agent_cfg).agents()
    else:
        agents = entry.make_team(task, agent_cfg, int(cfg["seed"]), entry.sharing(cfg.get("agents")))
        n_learners = len(agents)
        if cfg.get("init_from") is not None:  # the learners' tile widths are the source's (transfer_from)
            transfer_from_run(agents, task, init_source(cfg, run_dir))
        if cfg.get("teammates") is not None:
            agents, n_learners = agents[:1] + fixed_teammates(cfg, task, run_dir)[0][1:], 1
        for k, a in enumerate(agents[:n_learners]):
            try:
                a.load(ck / f"keeper_{k + 1}.npz")
            except (OSError, EOFError, KeyError, ValueError, zipfile.BadZipFile) as e:
                raise ConfigError(f"run: keeper {k + 1}'s saved agent in {ck} cannot be loaded ({type(e).__name__}: {e})") from None
            a.set_learning(False)
    return task, entry, agents, {"run": str(run_dir), "status": meta.get("status"), "checkpoint": ck.name,
                                 "sim_hours": state["cycles"] / CYCLES_PER_HOUR, "episodes": state["episodes"],
                                 "task": cfg["task"], "algorithm": cfg["algorithm"], "agents": cfg.get("agents")}
