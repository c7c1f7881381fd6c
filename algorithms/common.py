"""Helpers shared by the framework learners (sb3.py, torchrl.py): the scaled state vector, the greedy
agent over a trained network, config checks, saved agents as policy.pt + policy.json, and the training
state a resumed run goes on from (TrainState, the random streams; docs/training.md "Resume").

Saved agents are weights-only torch state dicts, loaded with ``weights_only=True`` (a pickled object in a
received run folder is refused, never run), beside a JSON file that says what network rebuilds them.
"""

from __future__ import annotations

import contextlib
import json
import math
import pickle
import warnings
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterator

import numpy as np

from ..task import ConfigError, TaskSpec
from .base import StatelessPolicy

WEIGHTS = "policy.pt"  # a saved agent's weights-only torch state dict
META = "policy.json"  # what rebuilds its network: algorithm, n_features, n_actions, net_arch
OLD_ZIP = "model.zip"  # SB3's own format, written before; never loaded (it unpickles)


def feature_scale(task: TaskSpec) -> np.ndarray:
    """Per-variable divisors of the §10 state vector: metres by the region's longer side, degrees by 180."""
    s = np.full(task.n_features, float(max(task.length, task.width)), dtype=np.float32)
    s[-(task.keepers - 1):] = 180.0
    return s


class ScaledPolicy(StatelessPolicy):
    """The Agent protocol (base.Agent) over a trained network: greedy action of the scaled state vector.
    One object serves every keeper (the policy is shared and keeps no per-keeper state)."""

    def __init__(self, predict: Any, scale: np.ndarray) -> None:
        self._predict, self._scale = predict, scale

    def act(self, obs: np.ndarray) -> int:
        return int(self._predict(np.asarray(obs, dtype=np.float32) / self._scale))


def _check_positive(name: str, value: Any, integer: bool = False, zero: bool = False) -> None:
    ok = not isinstance(value, bool) and isinstance(value, int if integer else (int, float)) and math.isfinite(value)
    if not ok or value < 0 or (value == 0 and not zero):
        kind = "integers" if integer else "finite numbers"
        raise ConfigError(f"algorithm.{name}: {value!r} is out of range; allowed: {kind} {'>= 0' if zero else '> 0'}")


def _check_unit(name: str, value: Any) -> None:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0 <= value <= 1:
        raise ConfigError(f"algorithm.{name}: {value!r} is out of range; allowed: a number in [0, 1]")


def _is_count(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool) and value >= 1


def _is_net(net_arch: Any) -> bool:
    return isinstance(net_arch, list) and bool(net_arch) and all(_is_count(h) for h in net_arch)


def _check_net(net_arch: Any) -> None:
    if not _is_net(net_arch):
        raise ConfigError(f"algorithm.net_arch: {net_arch!r} is not allowed; allowed: a list of layer sizes >= 1")


def check_fields(c: Any, positive: tuple = (), counts: tuple = (), counts_or_zero: tuple = (),
                 nonnegative: tuple = (), units: tuple = ()) -> None:
    """One-line ConfigErrors for a learner config: ``positive`` numbers > 0, ``counts`` integers > 0,
    ``counts_or_zero`` integers >= 0, ``nonnegative`` numbers >= 0, ``units`` numbers in [0, 1], and
    ``net_arch`` a list of layer sizes."""
    for name in positive:
        _check_positive(name, getattr(c, name))
    for name in counts:
        _check_positive(name, getattr(c, name), integer=True)
    for name in counts_or_zero:
        _check_positive(name, getattr(c, name), integer=True, zero=True)
    for name in nonnegative:
        _check_positive(name, getattr(c, name), zero=True)
    for name in units:
        _check_unit(name, getattr(c, name))
    _check_net(c.net_arch)


# -- saved agents: policy.pt + policy.json ---------------------------------------------------------------
def one_line(e: BaseException) -> str:
    """An exception as one short line: its type and its message with whitespace collapsed."""
    text = " ".join(str(e).split())
    return f"{type(e).__name__}: {text[:200]}{'...' if len(text) > 200 else ''}"


def save_policy(folder: Path, module: Any, kind: str, task: TaskSpec, net_arch: list) -> None:
    """``module``'s weights as a torch state dict (policy.pt) and what rebuilds it (policy.json)."""
    import torch

    torch.save(module.state_dict(), folder / WEIGHTS)
    (folder / META).write_text(json.dumps({"algorithm": kind, "n_features": task.n_features,
                                           "n_actions": task.keepers, "net_arch": list(net_arch)}))


def read_policy_meta(folder: Path, kind: str, task: TaskSpec) -> list:
    """The net_arch of ``folder``/policy.json, after checking its keys and types, that it is a ``kind``
    agent and that it was trained for ``task``; anything else is a one-line ConfigError naming the file."""
    path = Path(folder) / META
    try:
        meta = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as e:  # JSONDecodeError and UnicodeDecodeError are ValueErrors
        raise ConfigError(f"run: {path} is missing or corrupt ({one_line(e)})") from None
    keys = ("algorithm", "n_features", "n_actions", "net_arch")
    if not isinstance(meta, dict) or sorted(meta) != sorted(keys):
        found = sorted(meta) if isinstance(meta, dict) else type(meta).__name__
        raise ConfigError(f"run: {path} is corrupt (keys {found}; expected {', '.join(keys)})")
    for key, ok, allowed in (("algorithm", isinstance(meta["algorithm"], str), "a name"),
                             ("n_features", _is_count(meta["n_features"]), "an integer >= 1"),
                             ("n_actions", _is_count(meta["n_actions"]), "an integer >= 1"),
                             ("net_arch", _is_net(meta["net_arch"]), "a list of layer sizes >= 1")):
        if not ok:
            raise ConfigError(f"run: {path} is corrupt ({key}: {meta[key]!r}; allowed: {allowed})")
    if meta["algorithm"] != kind:
        raise ConfigError(f"run: {path} holds a {meta['algorithm']!r} agent, not {kind!r}")
    n_in, n_out = meta["n_features"], meta["n_actions"]
    if (n_in, n_out) != (task.n_features, task.keepers):
        raise ConfigError(f"run: {path} was trained for another task (observations ({n_in},), {n_out} actions); "
                          f"this task has ({task.n_features},), {task.keepers}")
    return meta["net_arch"]


def load_weights(module: Any, folder: Path, kind: str) -> None:
    """Load ``folder``/policy.pt into ``module`` with torch's weights-only loader (tensors and plain
    containers only: a pickled object is refused, never run); a missing file, a pickle payload or
    weights of another network are a one-line ConfigError naming the file."""
    import torch

    path = Path(folder) / WEIGHTS
    try:
        with warnings.catch_warnings():  # torch warns about a foreign pickle protocol before refusing it
            warnings.filterwarnings("ignore", message="Detected pickle protocol")
            state = torch.load(path, map_location="cpu", weights_only=True)
        module.load_state_dict(state)
    except (OSError, EOFError, ValueError, KeyError, TypeError, RuntimeError, AttributeError,
            pickle.UnpicklingError, zipfile.BadZipFile) as e:
        raise ConfigError(f"run: {path} is missing or not a {kind} network ({one_line(e)})") from None


def scaled_space(task: TaskSpec) -> Any:
    """The observation space of the scaled state vector (the env's divided by feature_scale)."""
    from gymnasium import spaces

    from ..envs.common import observation_space

    return spaces.Box(low=0.0, high=observation_space(task).high / feature_scale(task), dtype=np.float32)


def scaled_env(env: Any, task: TaskSpec) -> Any:
    """The gymnasium env with the state vector divided by feature_scale."""
    import gymnasium as gym
    from gymnasium import spaces

    scale = feature_scale(task)
    space = spaces.Box(low=0.0, high=env.observation_space.high / scale, dtype=np.float32)
    return gym.wrappers.TransformObservation(env, lambda o: (o / scale).astype(np.float32), space)


# -- training state, for an exact resume (docs/training.md, "Resume") ----------------------------------
TRAIN_TENSORS = "train_state.pt"  # weights-only torch: state dicts of networks, optimisers, buffers
TRAIN_ARRAYS = "train_state.npz"  # numpy arrays: the envs' state, replay buffers, the numpy stream
TRAIN_META = "train_state.json"  # counters and the states of the generators that are not arrays


@dataclass
class TrainState:
    """A framework learner's training state at a safe point of its loop: ``tensors`` (torch state dicts
    and tensors), ``arrays`` (numpy arrays) and ``meta`` (JSON values, with ``algorithm``: the learner's
    registered name); written by ``save`` into a checkpoint folder with the layout of its arrays and
    tensors, and read back by ``load``, which checks that layout: nothing unpickled, and a state that does
    not fit is refused before a resumed run changes anything."""

    tensors: dict = field(default_factory=dict)
    arrays: dict = field(default_factory=dict)
    meta: dict = field(default_factory=dict)

    def layout(self) -> dict:
        """Every array's and tensor's name, shape and dtype (tensors by their path in the nested dicts)."""
        import torch

        def walk(prefix: str, v: Any, out: dict) -> dict:
            if isinstance(v, dict):
                for k, x in v.items():
                    walk(f"{prefix}/{k}", x, out)
            elif isinstance(v, torch.Tensor):
                out[prefix] = [list(v.shape), str(v.dtype)]
            return out

        return {"arrays": {k: [list(v.shape), str(v.dtype)] for k, v in self.arrays.items()},
                "tensors": walk("", self.tensors, {})}

    def save(self, folder: Path) -> None:
        import torch

        torch.save(self.tensors, Path(folder) / TRAIN_TENSORS)
        np.savez(Path(folder) / TRAIN_ARRAYS, **self.arrays)
        (Path(folder) / TRAIN_META).write_text(json.dumps({**self.meta, "layout": self.layout()}))

    @classmethod
    def load(cls, folder: Path, algorithm: str) -> "TrainState":
        """The state in ``folder`` (weights-only torch, numpy without pickles, JSON) of a run of
        ``algorithm``; a missing or bad file, another learner's state or arrays and tensors other than the
        recorded ones are a one-line ConfigError naming the file."""
        import torch

        folder = Path(folder)
        path = folder / TRAIN_TENSORS
        try:
            with warnings.catch_warnings():
                warnings.filterwarnings("ignore", message="Detected pickle protocol")
                tensors = torch.load(path, map_location="cpu", weights_only=True)
            path = folder / TRAIN_ARRAYS
            with np.load(path, allow_pickle=False) as f:
                arrays = {k: f[k] for k in f.files}
            path = folder / TRAIN_META
            meta = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, EOFError, ValueError, KeyError, TypeError, RuntimeError, AttributeError,
                pickle.UnpicklingError, zipfile.BadZipFile) as e:
            raise ConfigError(f"resume: {path} is missing or corrupt ({one_line(e)})") from None
        if not isinstance(tensors, dict) or not isinstance(meta, dict) or "layout" not in meta:
            raise ConfigError(f"resume: {folder} holds training state of another format (expected objects in "
                              f"{TRAIN_TENSORS} and {TRAIN_META}, with a layout)")
        if meta.get("algorithm") != algorithm:
            raise ConfigError(f"resume: {folder / TRAIN_META} is the training state of {meta.get('algorithm')!r}, "
                              f"not of this {algorithm!r} run")
        state = cls(tensors, arrays, {k: v for k, v in meta.items() if k != "layout"})
        found, recorded = state.layout(), meta["layout"]
        if found != recorded:
            what = next(f"{kind} {name}" for kind in ("arrays", "tensors")
                        for name in sorted(set(found[kind]) | set(recorded[kind]))
                        if found[kind].get(name) != recorded[kind].get(name))
            raise ConfigError(f"resume: {folder}'s training state is not what {TRAIN_META} records ({what} differs)")
        return state


@contextlib.contextmanager
def restoring(kind: str) -> Iterator[None]:
    """The body restores a TrainState into a ``kind`` run built as a new one: a state that does not fit it
    (missing entries, other shapes, another network) is a one-line ConfigError."""
    try:
        yield
    except (KeyError, ValueError, TypeError, RuntimeError, IndexError) as e:
        raise ConfigError(f"resume: the checkpoint's training state does not fit this {kind} run ({one_line(e)})") from None


def save_streams(state: TrainState) -> None:
    """Add the process-wide random streams a framework draws from to ``state``: torch's, numpy's legacy
    global one and Python's ``random``."""
    import random

    import torch

    state.tensors["torch_rng"] = torch.get_rng_state()
    _, keys, pos, has_gauss, gauss = np.random.get_state()
    state.arrays["numpy_rng_keys"] = keys
    version, internal, gauss_next = random.getstate()
    state.meta["streams"] = {"numpy": [int(pos), int(has_gauss), float(gauss)],
                             "python": [version, list(internal), gauss_next]}


def restore_streams(state: TrainState) -> None:
    """Set the streams save_streams saved (after everything that draws while being built)."""
    import random

    import torch

    torch.set_rng_state(state.tensors["torch_rng"])
    pos, has_gauss, gauss = state.meta["streams"]["numpy"]
    np.random.set_state(("MT19937", state.arrays["numpy_rng_keys"], pos, has_gauss, gauss))
    version, internal, gauss_next = state.meta["streams"]["python"]
    random.setstate((version, tuple(internal), gauss_next))


def log_losses(session: Any, losses: dict[str, Any]) -> None:
    """The last optimisation step's losses as ``train/<name>`` scalars (train logger=tensorboard; nothing
    with logger=none)."""
    if session.logging:
        for name, value in losses.items():
            session.log_scalar(f"train/{name}", float(value))
