"""Environments over the one keepaway game (docs/python.md): gymnasium, PettingZoo, vector, SB3.

``import keepaway_bench`` registers the gymnasium ids of the standard tasks (spec §3.1; the list is in
its docstring); any TaskSpec field can be overridden through ``gymnasium.make(id, **kwargs)`` and
``gymnasium.make_vec(id, num_envs, **kwargs)``, which builds :class:`KeepawayVectorEnv` with
NEXT_STEP autoreset (``vector_env.make_vector_env``), the semantics ``make_vec`` gives in every mode.
"""

from __future__ import annotations

from typing import Any

from ..task import STANDARD_TASKS
from .gym_env import KeepawayEnv
from .pettingzoo_env import KeepawayAECEnv, KeepawayParallelEnv
from .vector_env import KeepawayVectorEnv


def _task_kwargs(task: str, kwargs: dict[str, Any]) -> dict[str, Any]:
    if task not in STANDARD_TASKS:
        raise ValueError(f"task: {task!r} is unknown; allowed: {', '.join(STANDARD_TASKS)}")
    n, m, size = STANDARD_TASKS[task]
    return {"keepers": n, "takers": m, "length": size, "width": size, **kwargs}


def aec_env(task: str = "3v2", **kwargs: Any) -> KeepawayAECEnv:
    """PettingZoo AEC env of a standard task; kwargs: TaskSpec fields and ``reward_unit``."""
    return KeepawayAECEnv(**_task_kwargs(task, kwargs))


def parallel_env(task: str = "3v2", **kwargs: Any) -> KeepawayParallelEnv:
    """PettingZoo parallel env of a standard task; kwargs: TaskSpec fields and ``reward_unit``."""
    return KeepawayParallelEnv(**_task_kwargs(task, kwargs))


__all__ = ["KeepawayEnv", "KeepawayAECEnv", "KeepawayParallelEnv", "KeepawayVectorEnv", "aec_env", "parallel_env"]
