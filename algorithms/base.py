"""The agent protocol of DESIGN.md §4 (the paper's interface, spec §9.2, §12.2) and the algorithm registry.

A registered algorithm is an agent class, a config dataclass and ``configs/algorithm/<name>.yaml``, with
capability flags the runner checks before it starts. Two kinds of learners:

- *protocol learners* (``sarsa``) are driven decision by decision by the runner through the Agent
  protocol below, one agent per keeper (or a classmethod ``team(n, m, config, seeds, shared)`` for
  keepers sharing weights); they also have ``set_learning(on)`` (off: greedy, no updates) and
  ``save(path)`` / ``load(path)`` of one .npz file that restore *all* learner state, the learning switch
  and the exploration stream included (a frozen evaluation during training saves, evaluates and loads);
- *framework learners* (SB3, TorchRL) own their training loop on a keepaway env: their class has
  ``learn(task, config, seed, session)`` (the session records every episode, says when the budget is
  spent and writes checkpoints) and ``load(folder, task, config)``; the trained object's ``agents()``
  gives per-keeper Agent objects, so every learner is evaluated by the same code.

External packages register algorithms through the entry-point group ``keepaway_bench.algorithms``: each
entry point names a function that calls :func:`register` (with ``config_module``, the Python package that
holds its ``algorithm/<name>.yaml``, added to Hydra's search path).
"""

from __future__ import annotations

import contextlib
import importlib.util
from dataclasses import dataclass
from importlib.metadata import entry_points
from typing import Iterator, Protocol, runtime_checkable

import numpy as np

from ..task import ConfigError

ENTRY_POINT_GROUP = "keepaway_bench.algorithms"
SHARING = ("independent", "shared")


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

    # Optional: ``for_field(field) -> Agent``, a frozen agent for evaluation field ``field`` that shares
    # this one's weights and has its own per-episode state and random stream, drawn from its own and
    # ``field`` (the stateless policies return themselves). Evaluations play many fields in one batch
    # (DESIGN.md §5); an agent without it is evaluated one field after another, the same object on each.


@dataclass(frozen=True)
class AlgorithmEntry:
    """A registered algorithm and what it can do.

    learner: trained with `keepaway-bench train` (else a fixed policy run with `keepaway-bench eval`).
    on_policy: learns only from its current policy's experience (PPO). needs_torch: imports torch.
    independent / shared: supports one learner per keeper / one policy for all keepers (``agents=``).
    config_module: the package whose ``algorithm/`` folder holds this algorithm's YAML (plugins).
    """

    name: str
    agent_cls: type
    config_cls: type
    learner: bool = False
    on_policy: bool = False
    needs_torch: bool = False
    independent: bool = True
    shared: bool = False
    config_module: str | None = None

    @property
    def owns_loop(self) -> bool:
        """A framework learner: trains through an env with ``learn`` (no resume from a checkpoint)."""
        return hasattr(self.agent_cls, "learn")

    def sharing(self, agents: str | None) -> str:
        """The ``agents`` setting to use: the requested one if supported, the learner's default for None."""
        allowed = [s for s, ok in zip(SHARING, (self.independent, self.shared)) if ok]
        if agents is None:
            return allowed[0]
        if agents not in SHARING:
            raise ConfigError(f"agents: {agents!r} is unknown; allowed: {', '.join(SHARING)}")
        if agents not in allowed:
            raise ConfigError(f"agents: {self.name!r} does not support {agents!r} keepers; allowed: {', '.join(allowed)}")
        return agents

    def check_installed(self) -> None:
        """A torch learner without torch installed: one line saying what to install."""
        if self.needs_torch and importlib.util.find_spec("torch") is None:
            raise ConfigError(f"algorithm: {self.name!r} needs torch; install it with pip install -e '.[rl]' -c constraints.txt")


@contextlib.contextmanager
def torch_threads(entry: AlgorithmEntry, threads: int = 1) -> Iterator[None]:
    """Run a torch learner's training or evaluation on ``threads`` torch threads (restored afterwards).
    Keepaway's networks are tiny: more threads only add overhead, many times over on busy cores (SB3 DQN
    took 24 decisions/s with the default threads on this 2-core VM under load, about 1100 with one)."""
    if not entry.needs_torch:
        yield
        return
    import torch

    before = torch.get_num_threads()
    torch.set_num_threads(threads)
    try:
        yield
    finally:
        torch.set_num_threads(before)


REGISTRY: dict[str, AlgorithmEntry] = {}
_loaded = False


def register(name: str, agent_cls: type, config_cls: type, *, learner: bool = False, on_policy: bool = False,
             needs_torch: bool = False, independent: bool = True, shared: bool = False,
             config_module: str | None = None) -> None:
    """Add an algorithm to the registry under ``name`` (flags: :class:`AlgorithmEntry`)."""
    if name in REGISTRY:
        raise ValueError(f"algorithm {name!r} is already registered")
    if not (independent or shared):
        raise ValueError(f"algorithm {name!r}: supports neither independent nor shared keepers")
    REGISTRY[name] = AlgorithmEntry(name, agent_cls, config_cls, learner, on_policy, needs_torch, independent, shared,
                                    config_module)


def load_all() -> dict[str, AlgorithmEntry]:
    """The registry with the built-in algorithms and every installed plugin's (entry points, once)."""
    global _loaded
    from . import baselines, sarsa, sb3, torchrl  # noqa: F401  (built-ins register on import; torch loads lazily)

    if not _loaded:
        _loaded = True
        for ep in entry_points(group=ENTRY_POINT_GROUP):
            try:
                ep.load()()
            except Exception as e:  # a broken plugin names itself instead of failing somewhere later
                raise ConfigError(f"algorithm plugin {ep.name!r} ({ep.value}) failed to load: {type(e).__name__}: {e}") from None
    return REGISTRY


def benchmark_policies() -> list[str]:
    """The registered algorithms that do not learn (``handcoded``, ...): the named fixed teammates."""
    return sorted(name for name, e in load_all().items() if not e.learner)


def get(name: str) -> AlgorithmEntry:
    """The registered algorithm ``name``; an unknown name lists the registered ones."""
    registry = load_all()
    if name not in registry:
        raise KeyError(f"algorithm: {name!r} is unknown; registered: {', '.join(sorted(registry))}")
    return registry[name]


def config_modules() -> list[str]:
    """Packages that plugins add to Hydra's config search path."""
    return sorted({e.config_module for e in load_all().values() if e.config_module})
