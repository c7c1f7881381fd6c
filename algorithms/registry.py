"""The algorithm registry: one table of the built-in algorithms, imported only when used, and the
algorithms of installed plugins (their capability flags: ``base.AlgorithmEntry``).

A built-in is a row of :data:`BUILTINS`: its agent class and config class as ``module:Class`` strings
(modules of ``keepaway_bench.algorithms``) and its capability flags (:class:`base.AlgorithmEntry`).
Listing the names and flags imports no implementation; :func:`get` imports the one module it needs.

External packages register algorithms through the entry-point group ``keepaway_bench.algorithms``: each
entry point names a function that calls :func:`register` (with ``config_module``, the Python package that
holds its ``algorithm/<name>.yaml``, added to Hydra's search path).
"""

from __future__ import annotations

import dataclasses
import importlib
from importlib.metadata import entry_points
from typing import Any

from ..sim.native_policy import POLICY_ALWAYS_HOLD, POLICY_HANDCODED, POLICY_RANDOM
from ..task import ConfigError
from .base import AlgorithmConfig, AlgorithmEntry

ENTRY_POINT_GROUP = "keepaway_bench.algorithms"

_FRAMEWORK = {"learner": True, "needs_torch": True, "independent": False, "shared": True, "owns_loop": True}
BUILTINS: dict[str, tuple[str, str, dict[str, Any]]] = {
    "random": ("baselines:RandomAgent", "baselines:NoConfig", {"native_policy": POLICY_RANDOM}),
    "always_hold": ("baselines:AlwaysHoldAgent", "baselines:NoConfig", {"native_policy": POLICY_ALWAYS_HOLD}),
    "handcoded": ("baselines:HandCodedAgent", "baselines:HandCodedConfig", {"native_policy": POLICY_HANDCODED}),
    "handcoded_tuned": ("baselines:HandCodedAgent", "baselines:HandCodedTunedConfig",
                        {"native_policy": POLICY_HANDCODED}),
    "sarsa": ("sarsa.agent:SarsaAgent", "sarsa.agent:SarsaConfig",
              {"learner": True, "independent": True, "shared": True, "team": True, "fused": True, "transfer": True}),
    "dqn": ("sb3:SB3DQN", "sb3:DQNConfig", _FRAMEWORK),
    "ppo": ("sb3:SB3PPO", "sb3:PPOConfig", {**_FRAMEWORK, "on_policy": True}),
    "torchrl_dqn": ("torchrl:TorchRLDQN", "torchrl:TorchRLDQNConfig", _FRAMEWORK),
    "torchrl_ppo": ("torchrl:TorchRLPPO", "torchrl:TorchRLPPOConfig", {**_FRAMEWORK, "on_policy": True}),
    "ippo": ("marl:IPPO", "marl:IPPOConfig", {**_FRAMEWORK, "on_policy": True, "independent": True}),
    "mappo": ("marl:MAPPO", "marl:MAPPOConfig", {**_FRAMEWORK, "on_policy": True, "independent": True}),
}
"""name -> (agent class, config class, capability flags) of every built-in algorithm."""

REGISTRY: dict[str, AlgorithmEntry] = {}
"""The algorithms loaded so far: the built-ins used and every plugin's (after :func:`load_all`)."""
_plugins_loaded = False


def _entry(name: str, agent_cls: type, config_cls: type, flags: dict[str, Any]) -> AlgorithmEntry:
    if not (flags.get("independent", True) or flags.get("shared", False)):
        raise ValueError(f"algorithm {name!r}: supports neither independent nor shared keepers")
    if not (dataclasses.is_dataclass(config_cls) and issubclass(config_cls, AlgorithmConfig)):
        raise ValueError(f"algorithm {name!r}: config class {config_cls.__name__} is not allowed; allowed: a "
                         "dataclass derived from keepaway_bench.algorithms.base.AlgorithmConfig")
    return AlgorithmEntry(name, agent_cls, config_cls, **flags)


def register(name: str, agent_cls: type, config_cls: type, **flags: Any) -> None:
    """Add a plugin's algorithm under ``name``, with the capability flags of :class:`base.AlgorithmEntry`."""
    if name in BUILTINS or name in REGISTRY:
        raise ValueError(f"algorithm {name!r} is already registered")
    REGISTRY[name] = _entry(name, agent_cls, config_cls, flags)


def _load_builtin(name: str) -> AlgorithmEntry:
    if name not in REGISTRY:
        agent, config, flags = BUILTINS[name]
        classes = []
        for path in (agent, config):
            module, cls = path.split(":")
            classes.append(getattr(importlib.import_module(f"{__package__}.{module}"), cls))
        REGISTRY[name] = _entry(name, *classes, flags)
    return REGISTRY[name]


def _load_plugins() -> None:
    global _plugins_loaded
    if _plugins_loaded:
        return
    _plugins_loaded = True
    for ep in entry_points(group=ENTRY_POINT_GROUP):
        try:
            ep.load()()
        except Exception as e:  # a broken plugin names itself instead of failing somewhere later
            raise ConfigError(f"algorithm plugin {ep.name!r} ({ep.value}) failed to load: {type(e).__name__}: {e}") from None


def load_all() -> dict[str, AlgorithmEntry]:
    """Every algorithm: the built-ins and every installed plugin's (entry points, loaded once)."""
    for name in BUILTINS:
        _load_builtin(name)
    _load_plugins()
    return REGISTRY


def get(name: str) -> AlgorithmEntry:
    """The algorithm ``name`` (a built-in imports only its own module); an unknown name lists them all."""
    if name in BUILTINS:
        return _load_builtin(name)
    _load_plugins()
    if name not in REGISTRY:
        raise KeyError(f"algorithm: {name!r} is unknown; registered: {', '.join(sorted({*BUILTINS, *REGISTRY}))}")
    return REGISTRY[name]


def benchmark_policies() -> list[str]:
    """The algorithms that do not learn (``handcoded``, ...): the named fixed teammates."""
    _load_plugins()
    plugins = [name for name, e in REGISTRY.items() if name not in BUILTINS and not e.learner]
    return sorted([name for name, (_, _, flags) in BUILTINS.items() if not flags.get("learner")] + plugins)


def config_modules() -> list[str]:
    """Packages that plugins add to Hydra's config search path."""
    _load_plugins()
    return sorted({e.config_module for e in REGISTRY.values() if e.config_module})
