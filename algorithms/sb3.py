"""DQN and PPO from Stable-Baselines3, trained on keepaway's own envs (DESIGN.md §4, spec §13).

- ``dqn``: SB3's DQN on the `shared`-mode gymnasium env (one Q-network decides for whichever keeper has
  the ball, reward = seconds since the previous decision point of any keeper).
- ``ppo``: SB3's PPO on the SB3 VecEnv over the batched vector env (``n_envs`` fields in one numba call).

Both stop when the simulated-hours (or episodes) budget of the train run is spent, and every episode the
envs play goes to the run folder. The learners see the state vector scaled to about [0, 1] (distances
divided by the region's longer side, angles by 180 degrees; ``feature_scale``); the saved agent applies
the same scaling.

Discounting: ``gamma`` defaults to 1 as in the paper (§12.2), but SB3 discounts per *decision*, not per
elapsed time: with gamma < 1 a hold (1 cycle) and a pass (many cycles) are discounted alike. The SMDP
reward already carries the elapsed time, so with gamma = 1 the two agree.

Saved agents: ``policy.pt`` (a weights-only torch state dict of the SB3 policy) and ``policy.json``
(algorithm, n_features, n_actions, net_arch) in the run's checkpoint/, as the TorchRL learners save
theirs (``save_policy``, ``read_policy_meta``, ``load_weights``). Loading rebuilds the policy from the
run's config and the task's spaces. SB3's own ``model.zip`` is never written or read: its JSON holds
cloudpickled objects that SB3 unpickles on load, so a received run folder could run code; a checkpoint
that holds only a ``model.zip`` (the format before) is refused.
"""

from __future__ import annotations

import json
import math
import pickle
import warnings
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..task import ConfigError, TaskSpec
from .base import register

# SB3 needs a total step count for its schedules; the run's budget stops training long before this.
TOTAL_TIMESTEPS = 2**40

WEIGHTS = "policy.pt"  # a saved agent's weights-only torch state dict
META = "policy.json"  # what rebuilds its network: algorithm, n_features, n_actions, net_arch
OLD_ZIP = "model.zip"  # SB3's own format, written before; never loaded (it unpickles)


def feature_scale(task: TaskSpec) -> np.ndarray:
    """Per-variable divisors of the §10 state vector: metres by the region's longer side, degrees by 180."""
    s = np.full(task.n_features, float(max(task.length, task.width)), dtype=np.float32)
    s[-(task.keepers - 1):] = 180.0
    return s


class ScaledPolicy:
    """The Agent protocol (base.Agent) over a trained network: greedy action of the scaled state vector.
    One object serves every keeper (the policy is shared and keeps no per-keeper state)."""

    def __init__(self, predict: Any, scale: np.ndarray) -> None:
        self._predict, self._scale = predict, scale

    def act(self, obs: np.ndarray) -> int:
        return int(self._predict(np.asarray(obs, dtype=np.float32) / self._scale))

    def for_field(self, field: int) -> "ScaledPolicy":
        """Itself: the greedy network keeps no state between decisions (base.py, Agent.for_field)."""
        return self

    def start_episode(self, obs: np.ndarray) -> int:
        return self.act(obs)

    def step(self, reward: float, obs: np.ndarray) -> int:
        return self.act(obs)

    def end_episode(self, reward: float) -> None:
        return None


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


# -- saved agents: policy.pt + policy.json, shared with the TorchRL learners --------------------------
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


@dataclass
class DQNConfig:
    """SB3 DQN settings (configs/algorithm/dqn.yaml says where each default comes from)."""

    learning_rate: float = 5e-4
    buffer_size: int = 100_000
    learning_starts: int = 1_000
    batch_size: int = 64
    gamma: float = 1.0
    train_freq: int = 4
    gradient_steps: int = 1
    target_update_interval: int = 1_000
    exploration_decisions: int = 100_000  # decisions over which epsilon falls from 1 to exploration_final_eps
    exploration_final_eps: float = 0.01
    net_arch: list = field(default_factory=lambda: [64, 64])

    def check(self) -> None:
        check_fields(self, positive=("learning_rate",), counts=("buffer_size", "batch_size", "train_freq",
                     "gradient_steps", "target_update_interval", "exploration_decisions"),
                     counts_or_zero=("learning_starts",), units=("gamma", "exploration_final_eps"))


@dataclass
class PPOConfig:
    """SB3 PPO settings (configs/algorithm/ppo.yaml says where each default comes from)."""

    n_envs: int = 16  # fields of the batched vector env
    learning_rate: float = 3e-4
    n_steps: int = 256  # decisions per field per rollout
    batch_size: int = 256
    n_epochs: int = 4
    gamma: float = 1.0
    gae_lambda: float = 0.95
    clip_range: float = 0.2
    ent_coef: float = 0.01
    vf_coef: float = 0.5
    max_grad_norm: float = 0.5
    net_arch: list = field(default_factory=lambda: [64, 64])

    def check(self) -> None:
        check_fields(self, positive=("learning_rate", "clip_range", "max_grad_norm"),
                     counts=("n_envs", "n_steps", "batch_size", "n_epochs"), nonnegative=("ent_coef", "vf_coef"),
                     units=("gamma", "gae_lambda"))


def _budget_callback(session: Any, learner: Any) -> Any:
    """An SB3 callback: the session's step after every env step; False (stop) once the budget is spent."""
    from stable_baselines3.common.callbacks import BaseCallback

    class Budget(BaseCallback):
        def _on_step(self) -> bool:
            return session.step(learner, self.training_env.num_envs)

    return Budget()


class _SB3Learner:
    """A trained (or training) SB3 policy on one task: save/load as policy.pt + policy.json, agents."""

    ALGO = ""  # "DQN" | "PPO": the stable_baselines3 class
    KIND = ""  # "dqn" | "ppo": the registered name, written to policy.json
    ACTIVATION = ""  # torch.nn class of the hidden layers (SB3's default for the algorithm's MlpPolicy)

    def __init__(self, policy: Any, task: TaskSpec, net_arch: list) -> None:
        self.policy, self.task, self.net_arch = policy, task, list(net_arch)

    @classmethod
    def _algo(cls) -> Any:
        import stable_baselines3

        return getattr(stable_baselines3, cls.ALGO)

    @classmethod
    def _policy_kwargs(cls, config: Any) -> dict:
        """The MlpPolicy settings of training and of a loaded agent: the config's layers, the activation."""
        import torch

        return {"net_arch": list(config.net_arch), "activation_fn": getattr(torch.nn, cls.ACTIVATION)}

    @classmethod
    def _learn(cls, model: Any, task: TaskSpec, config: Any, session: Any) -> "_SB3Learner":
        """Train until the session's budget is spent. SB3's logger writes nowhere (by default it makes a
        folder under /tmp for every run); the run folder is the record."""
        from stable_baselines3.common.logger import Logger

        model.set_logger(Logger(folder=None, output_formats=[]))
        learner = cls(model.policy, task, config.net_arch)
        model.learn(total_timesteps=TOTAL_TIMESTEPS, callback=_budget_callback(session, learner))
        return learner

    def agents(self) -> list[ScaledPolicy]:
        policy = ScaledPolicy(lambda x: self.policy.predict(x, deterministic=True)[0], feature_scale(self.task))
        return [policy] * self.task.keepers

    def save(self, folder: Path) -> None:
        """policy.pt (the SB3 policy's state dict) and policy.json in ``folder``."""
        save_policy(folder, self.policy, self.KIND, self.task, self.net_arch)

    @classmethod
    def load(cls, folder: Path, task: TaskSpec, config: Any) -> "_SB3Learner":
        """The saved agent of ``folder``: the algorithm's MlpPolicy rebuilt from ``config`` (the run's
        config) on the task's spaces, with policy.pt's weights. Nothing is unpickled: an old checkpoint
        with only SB3's model.zip is refused unopened; a bad file is a one-line ConfigError naming it."""
        from gymnasium import spaces

        folder = Path(folder)
        if not (folder / META).exists() and (folder / OLD_ZIP).exists():
            raise ConfigError(f"run: {folder / OLD_ZIP} is the old SB3 save format, which is not loaded because "
                              f"loading it unpickles (it can run code); train the run again for a checkpoint of "
                              f"{WEIGHTS} and {META}")
        arch = read_policy_meta(folder, cls.KIND, task)
        if arch != list(config.net_arch):
            raise ConfigError(f"run: {folder / META} has net_arch {arch}, the run's config "
                              f"{list(config.net_arch)}")
        lr = float(config.learning_rate)
        policy = cls._algo().policy_aliases["MlpPolicy"](scaled_space(task), spaces.Discrete(task.keepers),
                                                         lambda _: lr, **cls._policy_kwargs(config))
        load_weights(policy, folder, cls.KIND)
        policy.set_training_mode(False)
        return cls(policy, task, arch)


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


class SB3DQN(_SB3Learner):
    """Stable-Baselines3 DQN on the shared-policy gymnasium env."""

    ALGO, KIND, ACTIVATION = "DQN", "dqn", "ReLU"

    @classmethod
    def learn(cls, task: TaskSpec, config: DQNConfig, seed: int, session: Any) -> "SB3DQN":
        from stable_baselines3 import DQN

        from ..envs.gym_env import KeepawayEnv

        config.check()
        env = scaled_env(KeepawayEnv(task, mode="shared", on_episode_end=session.record), task)
        c = config
        model = DQN("MlpPolicy", env, learning_rate=c.learning_rate, buffer_size=c.buffer_size,
                    learning_starts=c.learning_starts, batch_size=c.batch_size, gamma=c.gamma, train_freq=c.train_freq,
                    gradient_steps=c.gradient_steps, target_update_interval=c.target_update_interval,
                    exploration_fraction=c.exploration_decisions / TOTAL_TIMESTEPS,
                    exploration_final_eps=c.exploration_final_eps, policy_kwargs=cls._policy_kwargs(c),
                    seed=seed, device="cpu", verbose=0)
        return cls._learn(model, task, c, session)


class SB3PPO(_SB3Learner):
    """Stable-Baselines3 PPO on the SB3 VecEnv over ``n_envs`` fields of the batched vector env."""

    ALGO, KIND, ACTIVATION = "PPO", "ppo", "Tanh"

    @classmethod
    def learn(cls, task: TaskSpec, config: PPOConfig, seed: int, session: Any) -> "SB3PPO":
        from stable_baselines3 import PPO

        from ..envs.sb3_vec_env import KeepawaySB3VecEnv
        from ..envs.vector_env import KeepawayVectorEnv

        config.check()
        c = config
        venv = KeepawayVectorEnv(c.n_envs, task, parallel=False, on_episode_end=session.record)
        env = scaled_vec_env(KeepawaySB3VecEnv(venv), feature_scale(task))
        model = PPO("MlpPolicy", env, learning_rate=c.learning_rate, n_steps=c.n_steps, batch_size=c.batch_size,
                    n_epochs=c.n_epochs, gamma=c.gamma, gae_lambda=c.gae_lambda, clip_range=c.clip_range,
                    ent_coef=c.ent_coef, vf_coef=c.vf_coef, max_grad_norm=c.max_grad_norm,
                    policy_kwargs=cls._policy_kwargs(c), seed=seed, device="cpu", verbose=0)
        return cls._learn(model, task, c, session)


def scaled_vec_env(venv: Any, scale: np.ndarray) -> Any:
    """An SB3 VecEnvWrapper dividing observations (and terminal observations) by ``scale``."""
    from gymnasium import spaces
    from stable_baselines3.common.vec_env import VecEnvWrapper

    class Scaled(VecEnvWrapper):
        def __init__(self) -> None:
            space = spaces.Box(low=0.0, high=venv.observation_space.high / scale, dtype=np.float32)
            super().__init__(venv, observation_space=space)

        def reset(self) -> np.ndarray:
            return (self.venv.reset() / scale).astype(np.float32)

        def step_wait(self) -> Any:
            obs, rewards, dones, infos = self.venv.step_wait()
            for info in infos:
                if "terminal_observation" in info:
                    info["terminal_observation"] = (info["terminal_observation"] / scale).astype(np.float32)
            return (obs / scale).astype(np.float32), rewards, dones, infos

    return Scaled()


SB3_FLAGS = dict(learner=True, needs_torch=True, independent=False, shared=True)
register("dqn", SB3DQN, DQNConfig, **SB3_FLAGS)
register("ppo", SB3PPO, PPOConfig, on_policy=True, **SB3_FLAGS)
