"""The SMDP agent protocol of DESIGN.md §4 (the paper's interface, spec §9.2, §12.2)."""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np


@runtime_checkable
class Agent(Protocol):
    """One keeper's decision maker.

    Rewards are the cycles elapsed since this agent's previous decision (spec §13, per keeper).
    Actions: 0 = hold, a in 1..n-1 = pass to the a-th closest teammate (§9.2).
    """

    def start_episode(self, obs: np.ndarray) -> int:
        """First decision of an episode."""
        ...

    def step(self, reward: float, obs: np.ndarray) -> int:
        """A later decision; reward = cycles since this agent's previous decision."""
        ...

    def end_episode(self, reward: float) -> None:
        """The episode ended; reward = end cycle - cycle of this agent's last decision."""
        ...


class AlgorithmEntry:
    """A registered algorithm: its agent class, its config dataclass, and whether it learns (trained
    with `keepaway-bench train`) or is a fixed policy (run with `keepaway-bench eval`)."""

    def __init__(self, name: str, agent_cls: type, config_cls: type, learner: bool = False) -> None:
        self.name, self.agent_cls, self.config_cls, self.learner = name, agent_cls, config_cls, learner


REGISTRY: dict[str, AlgorithmEntry] = {}


def register(name: str, agent_cls: type, config_cls: type, learner: bool = False) -> None:
    """Add an algorithm to the registry under ``name``."""
    if name in REGISTRY:
        raise ValueError(f"algorithm {name!r} is already registered")
    REGISTRY[name] = AlgorithmEntry(name, agent_cls, config_cls, learner)


def get(name: str) -> AlgorithmEntry:
    """The registered algorithm ``name``; an unknown name lists the registered ones."""
    from . import baselines, sarsa  # noqa: F401  (register the benchmark policies and the reference learner)

    if name not in REGISTRY:
        raise KeyError(f"algorithm: {name!r} is unknown; registered: {', '.join(sorted(REGISTRY))}")
    return REGISTRY[name]
