"""Pieces shared by the environment adapters: task construction, spaces, reward units, checks."""

from __future__ import annotations

import inspect
import math
from dataclasses import fields
from typing import Any, Sequence

import numpy as np
from gymnasium import spaces

from ..algorithms import base, registry
from ..game import Episode, saved_array
from ..task import ConfigError, TaskSpec

REWARD_UNITS = {"seconds": 0.1, "cycles": 1.0}  # one cycle is 100 ms (§3.2)


class ArgumentError(ConfigError, TypeError):
    """An env argument that cannot be taken: an unknown keyword or a render mode the env cannot honour.

    A TypeError, as Python raises for an unexpected keyword argument: gymnasium's ``make`` passes it on,
    and SB3's ``make_vec_env`` (``render_mode="rgb_array"``) and TorchRL's ``GymEnv`` (``frameskip``)
    retry without the keyword on a TypeError. Also a ConfigError: one line naming the argument.
    """


def check_keywords(owner: type, task_kwargs: dict[str, Any]) -> None:
    """The keywords an env did not name itself must be TaskSpec fields; any other one is refused with
    Python's wording ("got an unexpected keyword argument 'x'", which TorchRL's GymEnv looks for)."""
    allowed = {f.name for f in fields(TaskSpec)}
    extra = sorted(set(task_kwargs) - allowed)
    if extra:
        own = [p.name for p in list(inspect.signature(owner.__init__).parameters.values())[1:]
               if p.kind is not p.VAR_KEYWORD]
        raise ArgumentError(f"{extra[0]}: {owner.__name__}() got an unexpected keyword argument {extra[0]!r}; "
                            f"allowed: {', '.join(own)}, or TaskSpec fields ({', '.join(sorted(allowed))})")


def check_render_mode(render_mode: Any, metadata: dict[str, Any]) -> str | None:
    """gymnasium's ``render_mode`` (Env API, "Rendering"): None, or one of ``metadata["render_modes"]``.
    The keepaway envs render nothing (their list is empty): episodes are drawn from a run folder's
    records (``keepaway-bench render``)."""
    modes = list(metadata.get("render_modes", []))
    if render_mode is not None and render_mode not in modes:
        raise ArgumentError(f"render_mode: {render_mode!r} is not supported; allowed: "
                            f"{', '.join(map(repr, [None, *modes]))} (metadata['render_modes'] is {modes})")
    return render_mode


def check_seed(seed: Any, name: str = "seed") -> int | None:
    """A reset seed: None or an integer >= 0 (gymnasium's ``Env.reset``; a bool, a float or a string is
    refused, numpy integers are taken). Every env checks its seed here, so all refuse alike."""
    if seed is None:
        return None
    if isinstance(seed, (bool, np.bool_)) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"{name}: {seed!r} is not allowed; allowed: integers >= 0 or None")
    return int(seed)


def check_options(options: Any) -> None:
    """A reset's ``options``: the keepaway envs take none, so anything but None or an empty dict is refused
    (gymnasium's ``Env.reset`` leaves their meaning to the env; ignoring them would hide a mistake)."""
    if options is not None and options != {}:
        raise ValueError(f"options: {options!r} is not supported; allowed: None (the keepaway envs take no reset options)")


def make_task(task: TaskSpec | None, task_kwargs: dict[str, Any], owner: type) -> TaskSpec:
    """A TaskSpec from an instance or from TaskSpec keyword arguments (not both); ``owner`` is the env
    class whose unknown keywords are refused (:func:`check_keywords`)."""
    check_keywords(owner, task_kwargs)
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


def check_teammates(spec: Any, task: TaskSpec, learner: int) -> None:
    """``teammates`` of learner mode (``learner``: the 0-based learning keeper, whose slot is not used):

    * a benchmark policy by name (``algorithms.registry.benchmark_policies``), one agent per keeper;
    * or a sequence of n agent objects (``start_episode``, ``step``, ``end_episode``: algorithms/base.py),
      e.g. the frozen agents of a train run folder (``keepaway_bench.experiment.agents.load_agents``).

    A learner's name is refused: it would give untrained teammates that learn, not fixed ones (the
    train runner refuses it too, ``teammates=``; it trains ``pretrained:<hours>`` teammates first).
    """
    n = task.keepers
    allowed = (f"a benchmark policy ({', '.join(registry.benchmark_policies())}) or a sequence of {n} agent objects "
               "(start_episode, step, end_episode)")
    if isinstance(spec, str):
        if spec not in registry.load_all():
            raise ConfigError(f"teammates: {spec!r} is unknown; allowed: {allowed}")
        if registry.get(spec).learner:
            raise ConfigError(f"teammates: {spec!r} is a learner (untrained teammates that learn); allowed: {allowed}")
        return
    if not isinstance(spec, Sequence):
        raise ConfigError(f"teammates: {type(spec).__name__} is not allowed; allowed: {allowed}")
    if len(spec) != n:
        raise ConfigError(f"teammates: {len(spec)} agents given; expected {n} (one per keeper)")
    for k, agent in enumerate(spec):
        if k != learner and not isinstance(agent, base.Agent):
            raise ConfigError(f"teammates: item {k} ({type(agent).__name__}) is not an agent; allowed: {allowed}")


def make_teammates(spec: Any, task: TaskSpec, seed: int) -> list:
    """The fixed keepers' agents (checked by check_teammates; the learner's slot is not used). Named
    policies get the team seed rule of every runner (``AlgorithmEntry.make_team``), and their config's
    ``for_task`` (handcoded_tuned: the parameters tuned for this configuration)."""
    if isinstance(spec, str):
        entry = registry.get(spec)
        return entry.make_team(task, entry.config_cls().for_task(task), seed)
    return list(spec)


# -- env state, for a framework learner's checkpoint (docs/training.md, "Resume") -------------------
def env_state(env: Any, own: tuple[str, ...]) -> dict[str, np.ndarray]:
    """``env``'s state between two steps: its Game's arrays (Game.state_arrays) and its own attributes
    ``own`` (as ``env_<name>`` without the leading underscore). RuntimeError before the first reset."""
    if env.game is None:
        raise RuntimeError("state_arrays: reset() was not called; there is no state yet")
    out = dict(env.game.state_arrays())
    out.update({f"env_{name.lstrip('_')}": np.array(getattr(env, name)) for name in own})
    return out


def load_env_state(env: Any, arrays: Any, own: tuple[str, ...], new_game: Any) -> None:
    """Restore what env_state gave, into ``env`` (of the same task and size; ``new_game()`` builds its
    Game if it has none yet). A missing array or one of another shape or dtype raises KeyError or
    ValueError naming it; then nothing of the env's own attributes has changed."""
    values = {}
    for name in own:
        src = saved_array(arrays, f"env_{name.lstrip('_')}", getattr(env, name))
        values[name] = src.copy() if src.ndim else src.item()
    if env.game is None:
        env.game = new_game()
    env.game.load_state(arrays)
    for name, v in values.items():
        setattr(env, name, v)
