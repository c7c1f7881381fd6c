"""Typed Hydra configs (structured configs in the ConfigStore) and their composition.

A wrong key or a wrong type in an override is refused by OmegaConf before anything runs.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Optional

from hydra import compose, initialize_config_module
from hydra.core.config_store import ConfigStore
from hydra.errors import HydraException
from omegaconf import DictConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException

from ..task import ConfigError


@dataclass
class TaskConfig:
    """TaskSpec fields (keepaway_bench.task.TaskSpec)."""

    keepers: int = 3
    takers: int = 2
    length: float = 20.0
    width: float = 20.0
    profile: str = "classic"
    perception: str = "full"
    turnover_cycles: int = 4
    possession_radius: float = 1.085
    max_episode_cycles: int = 0
    soccer_artifacts: bool = True


@dataclass
class EvalConfig:
    """`keepaway-bench eval`: run a frozen policy for a number of episodes."""

    task: TaskConfig = field(default_factory=TaskConfig)
    algorithm: Any = None
    episodes: int = 1000
    seed: int = 0
    out: Optional[str] = None  # run folder; default outputs/eval/<task>/<algorithm>/<time>
    progress: bool = True
    native: bool = True  # use the compiled policy path when the algorithm has one


def _store() -> None:
    cs = ConfigStore.instance()
    cs.store(name="eval_schema", node=EvalConfig)
    cs.store(group="task", name="task_schema", node=TaskConfig)


def compose_config(config_name: str, overrides: list[str]) -> DictConfig:
    """Compose configs/<config_name>.yaml with command-line overrides; ConfigError on a bad one."""
    _store()
    try:
        with initialize_config_module(config_module="keepaway_bench.configs", version_base="1.3"):
            cfg = compose(config_name=config_name, overrides=overrides)
    except (HydraException, OmegaConfBaseException) as e:
        msg = " ".join(str(e).split())
        raise ConfigError(f"config: {msg}") from None
    return cfg


def to_container(cfg: DictConfig) -> dict[str, Any]:
    return OmegaConf.to_container(cfg, resolve=True)  # type: ignore[return-value]
