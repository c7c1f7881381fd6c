"""Typed Hydra configs (structured configs in the ConfigStore) and their composition.

A wrong key or a wrong type in an override is refused by OmegaConf before anything runs.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields, is_dataclass, make_dataclass
from typing import Any, Optional, get_type_hints

from hydra import compose, initialize_config_module
from hydra.core.config_store import ConfigStore
from hydra.errors import HydraException
from omegaconf import DictConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException

from ..task import ConfigError, TaskSpec


# The schema of the task group is derived from TaskSpec, so the field list lives in one place.
TaskConfig = make_dataclass(
    "TaskConfig",
    [(f.name, get_type_hints(TaskSpec)[f.name], field(default=f.default)) for f in fields(TaskSpec)],
)


@dataclass
class EvalConfig:
    """`keepaway-bench eval`: run a frozen policy for a number of episodes."""

    task: TaskConfig = field(default_factory=TaskConfig)
    algorithm: Any = None
    episodes: int = 1000  # episodes to play, split evenly over the fields
    fields: Optional[int] = None  # fields (see-phase draws, §7.2) the episodes are split over; null: 20 or fewer
    seed: int = 0  # the run's seed (its fields and learners follow from it)
    out: Optional[str] = None  # run folder; default outputs/eval/<task>/<algorithm>/<time>
    run: Optional[str] = None  # a train run folder: evaluate its saved agents (its own task and algorithm)
    physics: Optional[str] = None  # with run: evaluate them under this physics backend (rcss | pymunk); null: the run's
    progress: bool = True  # a progress bar on stderr
    native: bool = True  # use the compiled policy path when the algorithm has one


@dataclass
class BudgetConfig:
    """How long to train: simulated hours (§3.2: cycles / 36 000) and/or episodes; the first reached stops."""

    sim_hours: Optional[float] = 40.0  # simulated hours to train (cycles / 36 000); the first budget reached stops the run
    episodes: Optional[int] = None  # episodes to train; null: no episode budget


@dataclass
class TrainConfig:
    """`keepaway-bench train`: train one learner per keeper (docs/training.md)."""

    task: TaskConfig = field(default_factory=TaskConfig)
    algorithm: Any = None
    budget: BudgetConfig = field(default_factory=BudgetConfig)
    agents: Optional[str] = None  # independent | shared; null: the learner's default (registry flags)
    teammates: Optional[str] = None  # null: every keeper learns; else keeper 1 learns beside fixed keepers 2..n
    init_from: Optional[str] = None  # null: from scratch; <task>:<hours> or a train run folder: transfer (§15.2 S7)
    seed: int = 0  # the run's seed (its fields and learners follow from it)
    out: Optional[str] = None  # run folder; default outputs/train/<task>/<algorithm>/<time>
    progress: bool = True  # a progress bar on stderr
    checkpoint_every_sim_hours: float = 5.0  # save the learners into checkpoint/ every N simulated hours (resume= goes on from there)
    resume: Optional[str] = None  # a train run folder to continue from its checkpoint
    fused: Optional[bool] = None  # the fused numba path (sarsa, no Python per decision): null where it runs (task.physics=rcss), true: required, false: off
    eval_every_sim_hours: Optional[float] = None  # frozen evaluation (no learning, greedy) every N simulated hours
    eval_episodes: int = 100  # episodes per frozen evaluation, on fixed evaluation fields
    eval_fields: Optional[int] = None  # fields a frozen evaluation's episodes are split over; null: 20 or fewer
    logger: str = "none"  # none | tensorboard: live curves into <run>/tensorboard/ (docs/training.md)


@dataclass
class TuneGrid:
    """The settings of the tuning sweep (spec §11, step 1): every combination is screened."""

    hold_distance: list = field(default_factory=lambda: [3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 10.0])  # the hold distances (m) screened; every combination of the grid is a setting
    dist_weight: list = field(default_factory=lambda: [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 8.0])  # the distance weights screened
    hold_score: list = field(default_factory=lambda: [45.0, 60.0, 75.0, 90.0, 105.0, 120.0, 150.0])  # the hold scores screened


@dataclass
class TuneConfig:
    """`keepaway-bench tune`: the hand-coded keepers' tuning sweep for one configuration (spec §11)."""

    task: TaskConfig = field(default_factory=TaskConfig)
    grid: TuneGrid = field(default_factory=TuneGrid)
    screen_episodes: int = 1000  # per setting, the same episodes for every setting (step 2)
    top: int = 5  # settings re-evaluated (step 3)
    select_episodes: int = 5000  # per re-evaluated setting, fresh episodes (step 3)
    final_episodes: int = 10000  # the selected setting's independent evaluation (step 4)
    fields: Optional[int] = None  # every stage's episodes split over this many fields (every setting the same); null: 20
    seed: int = 0  # the sweep's seed (its fields follow from it)
    out: Optional[str] = None  # tune folder; default outputs/tune/<task>/<perception>/<time>
    progress: bool = True  # a progress bar on stderr


@dataclass
class SamplerConfig:
    """Optuna's TPE sampler (keepaway-bench optimize)."""

    startup_trials: int = 5  # random trials before TPE models the finished ones (TPESampler n_startup_trials)


@dataclass
class PrunerConfig:
    """Optuna's median pruner on the frozen evaluations (keepaway-bench optimize)."""

    startup_trials: int = 5  # no pruning before this many trials have finished (MedianPruner n_startup_trials)
    warmup_evals: int = 1  # no pruning within a trial's first N frozen evaluations (n_warmup_steps)


@dataclass
class OptimizeConfig:
    """`keepaway-bench optimize`: an Optuna search over one learner's settings (docs/training.md)."""

    task: TaskConfig = field(default_factory=TaskConfig)
    algorithm: Any = None
    trials: int = 20  # trials in all; a resumed search runs the missing ones
    search: Optional[str] = None  # the search space file; null: configs/search_space/<algorithm>.yaml
    budget: BudgetConfig = field(default_factory=lambda: BudgetConfig(sim_hours=10.0))  # each trial's training budget
    seed: int = 100  # every trial's training seed and evaluation fields
    eval_every_sim_hours: float = 2.0  # frozen evaluations (the pruner's steps); the last one is the trial's value
    eval_episodes: int = 100  # episodes per frozen evaluation
    eval_fields: Optional[int] = None  # fields a frozen evaluation's episodes are split over; null: 20 or fewer
    sampler: SamplerConfig = field(default_factory=SamplerConfig)
    pruner: PrunerConfig = field(default_factory=PrunerConfig)
    out: Optional[str] = None  # the search folder; default outputs/optimize/<task>/<algorithm>/<time>; an existing one goes on
    progress: bool = True  # a progress bar over the trials on stderr


def store_schemas() -> None:
    """The structured configs (schemas) in Hydra's ConfigStore."""
    cs = ConfigStore.instance()
    cs.store(name="eval_schema", node=EvalConfig)
    cs.store(name="train_schema", node=TrainConfig)
    cs.store(name="tune_schema", node=TuneConfig)
    cs.store(name="optimize_schema", node=OptimizeConfig)
    cs.store(group="task", name="task_schema", node=TaskConfig)


CONFIG_GROUPS = ("task", "algorithm")
SCHEMAS = {"eval": EvalConfig, "train": TrainConfig, "tune": TuneConfig, "optimize": OptimizeConfig}


def check_keys(cfg: Any, schema: type, prefix: str = "") -> None:
    """Refuse keys the schema does not have. Hydra's ``+key=value`` adds a key to a structured config
    (a plain ``key=value`` of an unknown key is refused by OmegaConf); the algorithm section is checked
    against its registry dataclass when it is built (evaluate.algorithm_config)."""
    hints = get_type_hints(schema)
    allowed = {f.name: hints[f.name] for f in fields(schema)}
    for key in cfg:
        name = f"{prefix}{key}"
        if key not in allowed:
            raise ConfigError(f"{name}: unknown option; allowed: {', '.join(prefix + k for k in allowed)}")
        if is_dataclass(allowed[key]) and isinstance(cfg[key], (dict, DictConfig)):
            check_keys(cfg[key], allowed[key], f"{name}.")


def plugin_overrides() -> list[str]:
    """The Hydra override that puts plugins' config packages (algorithms/registry.py ``config_module``) on
    the search path; none without plugins."""
    from ..algorithms.registry import config_modules

    plugins = config_modules()
    return [f"hydra.searchpath=[{','.join('pkg://' + m for m in plugins)}]"] if plugins else []


def compose_config(config_name: str, overrides: list[str]) -> DictConfig:
    """Compose configs/<config_name>.yaml with command-line overrides; ConfigError on a bad one.
    Plugins' config packages (algorithms/registry.py ``config_module``) are on Hydra's search path."""
    store_schemas()
    for o in overrides:  # Hydra answers a null group with a bare ValueError that names no group
        key, _, value = o.lstrip("+~").partition("=")
        if key in CONFIG_GROUPS and value in ("null", ""):
            raise ConfigError(f"{key}: {value or 'empty'!r} is not allowed; allowed: a name from configs/{key}/ "
                              f"(keepaway-bench {config_name} --help lists them)")
    overrides = [*plugin_overrides(), *overrides]
    try:
        with initialize_config_module(config_module="keepaway_bench.configs", version_base="1.3"):
            cfg = compose(config_name=config_name, overrides=overrides)
    except (HydraException, OmegaConfBaseException) as e:
        parts = []
        cause: BaseException | None = e
        while cause is not None:  # Hydra wraps OmegaConf's message (the useful part) as the cause
            text = " ".join(str(cause).split("\n")[0].split())
            if text and text not in parts:
                parts.append(text)
            cause = cause.__cause__
        msg = f"config: {': '.join(parts)}"
        lines = str(e).split("\n")
        for i, line in enumerate(lines):  # Hydra lists a group's options on the following lines
            if line.startswith("Available options in"):
                opts = []
                for o in lines[i + 1:]:
                    if not o.startswith("\t"):
                        break
                    if not o.strip().endswith("_schema"):
                        opts.append(o.strip())
                msg += f"; allowed: {', '.join(opts)}"
                break
        raise ConfigError(msg) from None
    if config_name in SCHEMAS:
        check_keys(cfg, SCHEMAS[config_name])
    return cfg


def to_container(cfg: DictConfig) -> dict[str, Any]:
    return OmegaConf.to_container(cfg, resolve=True)  # type: ignore[return-value]
