"""Environments over the one keepaway game (DESIGN.md §3): gymnasium, PettingZoo, vector, SB3.

Registered gymnasium ids (the standard tasks of spec §3.1; any TaskSpec field can be overridden
through ``gymnasium.make(id, **kwargs)`` and ``gymnasium.make_vec(id, num_envs, **kwargs)``, which builds
:class:`KeepawayVectorEnv` with NEXT_STEP autoreset, the semantics ``make_vec`` gives in every mode):

    keepaway_bench/Keepaway-3v2-v0   3v2 on 20x20
    keepaway_bench/Keepaway-4v3-v0   4v3 on 30x30
    keepaway_bench/Keepaway-5v4-v0   5v4 on 35x35
"""

from __future__ import annotations

from typing import Any

import gymnasium

from .gym_env import KeepawayEnv
from .pettingzoo_env import KeepawayAECEnv, KeepawayParallelEnv
from .vector_env import KeepawayVectorEnv

STANDARD_TASKS = {"3v2": (3, 2, 20.0), "4v3": (4, 3, 30.0), "5v4": (5, 4, 35.0)}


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


for _name, (_n, _m, _size) in STANDARD_TASKS.items():
    _id = f"keepaway_bench/Keepaway-{_name}-v0"
    if _id not in gymnasium.registry:
        gymnasium.register(_id, entry_point="keepaway_bench.envs.gym_env:KeepawayEnv",
                           kwargs={"keepers": _n, "takers": _m, "length": _size, "width": _size},
                           vector_entry_point="keepaway_bench.envs.vector_env:make_vector_env")

__all__ = ["KeepawayEnv", "KeepawayAECEnv", "KeepawayParallelEnv", "KeepawayVectorEnv", "aec_env", "parallel_env"]
