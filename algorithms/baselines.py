"""Benchmark keeper policies: random, always_hold, handcoded, handcoded_tuned (spec §11).

Each policy is a numba kernel of the simulator (``keepaway_bench.sim.native_policy``, which the
compiled loop runs itself) wrapped in an agent class with the protocol of ``base.Agent``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from importlib import resources
from typing import Any

import numpy as np
from omegaconf import OmegaConf

from ..sim.native_policy import handcoded_action
from ..task import ConfigError, TaskSpec
from .base import AlgorithmConfig, StatelessPolicy


@dataclass
class HandCodedConfig(AlgorithmConfig):
    """Parameters of the hand-coded policy (§11, A.4)."""

    hold_distance: float = 5.0
    dist_weight: float = 4.0
    hold_score: float = 90.0

    def check(self, where: str = "algorithm") -> None:
        """One-line errors naming the field: every parameter a finite number, the first two > 0 (the
        tuning grid's ranges, spec §11)."""
        for name, positive in (("hold_distance", True), ("dist_weight", True), ("hold_score", False)):
            v = getattr(self, name)
            ok = isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and (v > 0 or not positive)
            if not ok:
                raise ConfigError(f"{where}.{name}: {v!r} is out of range; allowed: a finite number"
                                  + (" > 0" if positive else ""))


class HandCodedAgent(StatelessPolicy):
    """keepaway-0.6's hand-coded keeper policy, labelled upstream as the policy of AB05."""

    def __init__(self, n_keepers: int, n_takers: int, config: HandCodedConfig | None = None, seed: int = 0) -> None:
        self.n, self.m = n_keepers, n_takers
        self.config = config or HandCodedConfig()

    def native_params(self) -> dict[str, float]:
        """The parameters the native runner needs (keepaway_bench.sim.params.build)."""
        c = self.config
        return {"hold_distance": c.hold_distance, "dist_weight": c.dist_weight, "hold_score": c.hold_score}

    def act(self, obs: np.ndarray) -> int:
        c = self.config
        return int(handcoded_action(np.asarray(obs, dtype=np.float64), self.n, self.m,
                                    float(c.hold_distance), float(c.dist_weight), float(c.hold_score)))


def tuned_table() -> dict[str, dict[str, float]]:
    """The installed results of ``keepaway-bench tune``: configuration name -> parameters
    (configs/algorithm/handcoded_tuned.yaml, written from the tune folders under results/study/handcoded_tuning/)."""
    text = (resources.files("keepaway_bench.configs") / "algorithm" / "handcoded_tuned.yaml").read_text("utf-8")
    return dict(OmegaConf.to_container(OmegaConf.create(text))["params"])  # type: ignore[index]


@dataclass
class HandCodedTunedConfig(AlgorithmConfig):
    """``handcoded_tuned`` (spec §11): the hand-coded rule with parameters chosen per configuration
    (``<task>/<profile>/<perception>``) by the project's tuning sweep."""

    params: dict = field(default_factory=tuned_table)  # configuration name -> the three parameters

    def for_task(self, task: TaskSpec) -> HandCodedConfig:
        """The tuned parameters of ``task``'s configuration; a one-line error where it was not tuned."""
        p: Any = self.params.get(task.name)
        if p is None:
            raise ConfigError(f"algorithm.params: {task.name!r} has no tuned parameters; tuned: "
                              f"{', '.join(sorted(self.params)) or 'none'} (keepaway-bench tune task=... makes them)")
        try:
            config = HandCodedConfig(float(p["hold_distance"]), float(p["dist_weight"]), float(p["hold_score"]))
        except (KeyError, TypeError, ValueError):
            raise ConfigError(f"algorithm.params.{task.name}: {p!r} is not allowed; expected hold_distance, "
                              "dist_weight and hold_score numbers") from None
        config.check(f"algorithm.params.{task.name}")
        return config


@dataclass
class NoConfig(AlgorithmConfig):
    """A policy without parameters."""


class AlwaysHoldAgent(StatelessPolicy):
    """Always hold the ball (HandCodedAgent::alwaysHold)."""

    def __init__(self, n_keepers: int, n_takers: int, config: NoConfig | None = None, seed: int = 0) -> None:
        self.n = n_keepers

    def native_params(self) -> dict[str, float]:
        """None: the native runner's always-hold policy has no parameters (keepaway_bench.sim.native_policy)."""
        return {}

    def act(self, obs: np.ndarray) -> int:
        return 0


class RandomAgent:
    """Uniform over hold and the n - 1 passes (HandCodedAgent::random).

    The Python agent draws from its own numpy Generator; the native runner draws from each
    field's policy stream, so the two paths give different (equally distributed) episodes.
    """

    def __init__(self, n_keepers: int, n_takers: int, config: NoConfig | None = None, seed: int = 0) -> None:
        self.n, self.m, self.seed = n_keepers, n_takers, seed
        self.rng = np.random.default_rng(seed)

    def native_params(self) -> dict[str, float]:
        """None: the native runner draws from each field's policy stream (keepaway_bench.sim.native_policy)."""
        return {}

    def for_field(self, field: int) -> "RandomAgent":
        """An agent for evaluation field ``field`` with its own stream, seeded by (seed, field) (base.py,
        Agent.for_field), so a field plays the same episodes alone or in any batch."""
        twin = RandomAgent(self.n, self.m, seed=self.seed)
        twin.rng = np.random.default_rng([self.seed, int(field)])
        return twin

    def start_episode(self, obs: np.ndarray) -> int:
        return int(self.rng.integers(self.n))

    def step(self, reward: float, obs: np.ndarray) -> int:
        return int(self.rng.integers(self.n))

    def end_episode(self, reward: float) -> None:
        return None
