"""The agent protocol (the paper's interface, spec §9.2, §12.2), the algorithms' config
base class and the capability flags of a registered algorithm (the registry itself: ``registry.py``).

A registered algorithm is an agent class, a config dataclass and ``configs/algorithm/<name>.yaml``, with
capability flags (:class:`AlgorithmEntry`) that the runner reads instead of probing the classes. Two kinds
of learners:

- *protocol learners* (``sarsa``) are driven decision by decision by the runner through the Agent
  protocol below, one agent per keeper (or, with the ``team`` flag, a classmethod
  ``team(n, m, config, seeds, shared)`` for keepers sharing weights); they also have ``set_learning(on)``
  (off: greedy, no updates) and ``save(path)`` / ``load(path)`` of one .npz file that restore *all*
  learner state, the learning switch and the exploration stream included (a frozen evaluation during
  training saves, evaluates and loads);
- *framework learners* (SB3, TorchRL; the ``owns_loop`` flag) own their training loop on a keepaway env:
  their class has ``learn(task, config, seed, session)`` (the session records every episode, says when the
  budget is spent, writes checkpoints at the loop's safe points with the learner's ``TrainState``, and in a
  resumed run hands that state back: ``session.resume_state``) and ``load(folder, task, config)``; the trained object's
  ``agents()`` gives per-keeper Agent objects, so every learner is evaluated by the same code.
"""

from __future__ import annotations

import abc
import contextlib
import importlib.util
from dataclasses import dataclass
from typing import Any, Iterator, Protocol, Sequence, runtime_checkable

import numpy as np

from ..sim.native_policy import POLICY_EXTERNAL
from ..task import ConfigError, TaskSpec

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

    # Optional, per agent (a team can mix agents of several algorithms): ``for_field(field) -> Agent``, a
    # frozen agent for evaluation field ``field`` that shares this one's weights and has its own
    # per-episode state and random stream, drawn from its own and ``field`` (the stateless policies return
    # themselves). Evaluations play many fields in one batch (docs/evaluation.md); a team with an agent without
    # it is evaluated one field after another, the same objects on each. has_field_copies and field_team
    # below are the one place that asks for it.


def has_field_copies(agent: Any) -> bool:
    """Whether ``agent`` makes its own copy per evaluation field (the optional ``Agent.for_field``)."""
    return callable(getattr(agent, "for_field", None))


def field_team(team: Sequence[Any], field: int) -> list[Any]:
    """The agents that play evaluation field ``field``: each one's ``for_field`` copy where it has one, else
    the agent itself."""
    return [a.for_field(field) if has_field_copies(a) else a for a in team]


class StatelessPolicy(abc.ABC):
    """Base of a policy that keeps no state between decisions: every decision is ``act(obs)``, and one
    object serves every evaluation field (``for_field`` returns itself)."""

    @abc.abstractmethod
    def act(self, obs: np.ndarray) -> int:
        """The action for state vector ``obs`` (0 holds, a passes to the a-th closest teammate)."""

    def start_episode(self, obs: np.ndarray) -> int:
        return self.act(obs)

    def step(self, reward: float, obs: np.ndarray) -> int:
        return self.act(obs)

    def end_episode(self, reward: float) -> None:
        return None

    def for_field(self, field: int) -> "StatelessPolicy":
        """Itself: nothing to copy (Agent.for_field above)."""
        return self


class AlgorithmConfig:
    """Base of every algorithm's config dataclass (the fields of configs/algorithm/<name>.yaml)."""

    def check(self) -> None:
        """One-line ConfigErrors naming a field with a bad value; the base has no value rules."""

    def for_task(self, task: TaskSpec) -> "AlgorithmConfig":
        """The config to use on ``task`` (e.g. handcoded_tuned's tuned parameters); the base: itself."""
        return self


@dataclass(frozen=True)
class AlgorithmEntry:
    """A registered algorithm and what it can do (registry.py builds it from the flags declared there).

    learner: trained with `keepaway-bench train` (else a fixed policy run with `keepaway-bench eval`).
    on_policy: learns only from its current policy's experience (PPO). needs_torch: imports torch.
    independent / shared: supports one learner per keeper / one policy for all keepers (``agents=``).
    owns_loop: a framework learner, trained through an env with ``learn`` (resumed from its TrainState).
    team: the agent class has ``team(n, m, config, seeds, shared)``, which builds all keepers.
    fused: a team of its agents can train inside the compiled loop (algorithms/sarsa/fused.py).
    transfer: an agent has ``transfer_from(source, variable_map)`` (spec §15.2 S7, ``init_from=``).
    native_policy: a policy code of keepaway_bench.sim.native_policy: the compiled loop plays the policy
    itself, with the parameters of the first agent's ``native_params()``; POLICY_EXTERNAL: no native path.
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
    owns_loop: bool = False
    team: bool = False
    fused: bool = False
    transfer: bool = False
    native_policy: int = POLICY_EXTERNAL
    config_module: str | None = None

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

    def make_team(self, task: TaskSpec, config: AlgorithmConfig, seed: int, sharing: str = "independent") -> list:
        """One protocol agent per keeper, keeper k (0-based) seeded ``seed * 1000 + k`` (the team seed rule
        of every runner), sharing weights with ``sharing='shared'`` (the ``team`` flag)."""
        n, m = task.keepers, task.takers
        seeds = [seed * 1000 + k for k in range(n)]
        if self.team:
            return self.agent_cls.team(n, m, config, seeds, shared=sharing == "shared")
        if sharing == "shared":
            raise ConfigError(f"agents: {self.name!r} has no shared team; allowed: independent")
        return [self.agent_cls(n, m, config, seed=s) for s in seeds]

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
