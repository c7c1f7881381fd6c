"""Pieces shared by the environment adapters: task construction, spaces, reward units, checks."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from gymnasium import spaces

from ..algorithms import base
from ..game import Episode
from ..task import ConfigError, TaskSpec

REWARD_UNITS = {"seconds": 0.1, "cycles": 1.0}  # one cycle is 100 ms (§3.2)


def make_task(task: TaskSpec | None, task_kwargs: dict[str, Any]) -> TaskSpec:
    """A TaskSpec from an instance or from TaskSpec keyword arguments (not both)."""
    if task is not None:
        if task_kwargs:
            raise ConfigError(f"task: give a TaskSpec or TaskSpec fields, not both (got {sorted(task_kwargs)})")
        if not isinstance(task, TaskSpec):
            raise ConfigError(f"task: {task!r} is not a TaskSpec")
        return task
    return TaskSpec.from_mapping(task_kwargs)


def reward_scale(unit: str) -> float:
    if unit not in REWARD_UNITS:
        raise ConfigError(f"reward_unit: {unit!r} is unknown; allowed: {', '.join(REWARD_UNITS)}")
    return REWARD_UNITS[unit]


def observation_space(task: TaskSpec) -> spaces.Box:
    """The state vector of §10: distances (m, >= 0) and, last, the n-1 passing angles in [0, 180] degrees.

    Distances are bounded by twice the region's diagonal plus 20 m: a usable belief (age <= 12, §7.4)
    is at most 5% (quantisation) plus 6 m (12 cycles of the §7.5 drift) away from a position in play.
    """
    n = task.keepers
    high = np.full(task.n_features, 2.0 * math.hypot(task.length, task.width) + 20.0, dtype=np.float32)
    high[-(n - 1):] = 180.0
    return spaces.Box(low=np.zeros(task.n_features, dtype=np.float32), high=high, dtype=np.float32)


def end_info(ep: Episode, keeper: int, elapsed: int) -> dict:
    """The §13 info of the step that ends episode ``ep``; keeper is the last decider's uniform number."""
    return {"cycle": ep.end, "episode_number": ep.number, "episode_cycles": ep.duration, "keeper": keeper,
            "elapsed_cycles": elapsed, "skipped_episodes": 0, "reason": ep.reason, "duration": ep.duration}


def check_action(action: Any, n: int) -> int:
    """One keeper's action: an integer 0..n-1 (0 = hold, a = pass to the a-th closest teammate)."""
    if type(action) is int or isinstance(action, np.integer):  # the common case, without array conversion
        if not 0 <= action < n:
            raise ValueError(f"action: {int(action)} is out of range; allowed: 0..{n - 1}")
        return int(action)
    a = np.asarray(action)
    if a.shape not in ((), (1,)):
        raise ValueError(f"action: shape {a.shape} is not allowed; expected a scalar integer 0..{n - 1}")
    if a.dtype == np.bool_ or not np.issubdtype(a.dtype, np.integer):
        raise ValueError(f"action: {action!r} (dtype {a.dtype}) is not allowed; expected an integer 0..{n - 1}")
    v = int(a.reshape(()))
    if not 0 <= v < n:
        raise ValueError(f"action: {v} is out of range; allowed: 0..{n - 1}")
    return v


def check_teammates(spec: Any, task: TaskSpec) -> None:
    """``teammates``: a registered algorithm name (e.g. 'handcoded') or a sequence of n agent objects."""
    if isinstance(spec, str):
        try:
            base.get(spec)
        except KeyError as e:
            raise ConfigError(f"teammates: {e.args[0]}") from None
    elif len(list(spec)) != task.keepers:
        raise ConfigError(f"teammates: {len(list(spec))} agents given; expected {task.keepers} (one per keeper)")


def make_teammates(spec: Any, task: TaskSpec, seed: int) -> list:
    """The fixed keepers' agents (checked by check_teammates; the learner's slot is not used). Named
    policies get seeds ``seed * 1000 + k``, as in the eval runner."""
    if isinstance(spec, str):
        entry = base.get(spec)
        cfg = entry.config_cls()
        if hasattr(cfg, "for_task"):  # handcoded_tuned: the parameters tuned for this configuration
            cfg = cfg.for_task(task)
        return [entry.agent_cls(task.keepers, task.takers, cfg, seed=seed * 1000 + k) for k in range(task.keepers)]
    return list(spec)
