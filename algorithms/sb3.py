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

Saved agents: ``model.zip`` in the run's checkpoint/ (SB3's own format; its tensors are loaded with
torch's weights-only loader, its settings from the zip's JSON).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..task import ConfigError, TaskSpec
from .base import register

# SB3 needs a total step count for its schedules; the run's budget stops training long before this.
TOTAL_TIMESTEPS = 2**40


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
    ok = not isinstance(value, bool) and isinstance(value, int if integer else (int, float))
    if not ok or value < 0 or (value == 0 and not zero):
        kind = "integers" if integer else "numbers"
        raise ConfigError(f"algorithm.{name}: {value!r} is out of range; allowed: {kind} {'>= 0' if zero else '> 0'}")


def _check_unit(name: str, value: Any) -> None:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0 <= value <= 1:
        raise ConfigError(f"algorithm.{name}: {value!r} is out of range; allowed: a number in [0, 1]")


def _check_net(net_arch: Any) -> None:
    if not isinstance(net_arch, list) or not net_arch or any(isinstance(h, bool) or not isinstance(h, int) or h < 1
                                                            for h in net_arch):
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
    """A trained (or training) SB3 model on one task: save/load as model.zip, per-keeper agents."""

    ALGO = ""  # "DQN" | "PPO": the stable_baselines3 class

    def __init__(self, model: Any, task: TaskSpec) -> None:
        self.model, self.task = model, task

    @classmethod
    def _algo(cls) -> Any:
        import stable_baselines3

        return getattr(stable_baselines3, cls.ALGO)

    @classmethod
    def _learn(cls, model: Any, task: TaskSpec, session: Any) -> "_SB3Learner":
        """Train until the session's budget is spent. SB3's logger writes nowhere (by default it makes a
        folder under /tmp for every run); the run folder is the record."""
        from stable_baselines3.common.logger import Logger

        model.set_logger(Logger(folder=None, output_formats=[]))
        learner = cls(model, task)
        model.learn(total_timesteps=TOTAL_TIMESTEPS, callback=_budget_callback(session, learner))
        return learner

    def agents(self) -> list[ScaledPolicy]:
        policy = ScaledPolicy(lambda x: self.model.predict(x, deterministic=True)[0], feature_scale(self.task))
        return [policy] * self.task.keepers

    def save(self, folder: Path) -> None:
        self.model.save(folder / "model.zip")

    @classmethod
    def load(cls, folder: Path, task: TaskSpec, config: Any) -> "_SB3Learner":
        path = folder / "model.zip"
        try:
            model = cls._algo().load(path, device="cpu")
        except (OSError, ValueError, KeyError, RuntimeError) as e:
            raise ConfigError(f"run: {path} is missing or not an SB3 {cls.ALGO} model ({type(e).__name__}: {e})") from None
        shape = model.observation_space.shape
        if shape != (task.n_features,) or model.action_space.n != task.keepers:
            raise ConfigError(f"run: {path} was trained for another task (observations {shape}, "
                              f"{model.action_space.n} actions); this task has ({task.n_features},), {task.keepers}")
        return cls(model, task)


def scaled_env(env: Any, task: TaskSpec) -> Any:
    """The gymnasium env with the state vector divided by feature_scale."""
    import gymnasium as gym
    from gymnasium import spaces

    scale = feature_scale(task)
    space = spaces.Box(low=0.0, high=env.observation_space.high / scale, dtype=np.float32)
    return gym.wrappers.TransformObservation(env, lambda o: (o / scale).astype(np.float32), space)


class SB3DQN(_SB3Learner):
    """Stable-Baselines3 DQN on the shared-policy gymnasium env."""

    ALGO = "DQN"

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
                    exploration_final_eps=c.exploration_final_eps, policy_kwargs={"net_arch": list(c.net_arch)},
                    seed=seed, device="cpu", verbose=0)
        return cls._learn(model, task, session)


class SB3PPO(_SB3Learner):
    """Stable-Baselines3 PPO on the SB3 VecEnv over ``n_envs`` fields of the batched vector env."""

    ALGO = "PPO"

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
                    policy_kwargs={"net_arch": list(c.net_arch)}, seed=seed, device="cpu", verbose=0)
        return cls._learn(model, task, session)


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
