"""DQN and PPO from Stable-Baselines3, trained on keepaway's own envs (algorithms/base.py, spec §13).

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
theirs (``common.save_policy``, ``common.read_policy_meta``, ``common.load_weights``). Loading rebuilds
the policy from the run's config and the task's spaces. SB3's own ``model.zip`` is never written or read: its JSON holds
cloudpickled objects that SB3 unpickles on load, so a received run folder could run code; a checkpoint
that holds only a ``model.zip`` (the format before) is refused.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..game import saved_array
from ..task import ConfigError, TaskSpec
from .base import AlgorithmConfig
from .common import (
    META,
    OLD_ZIP,
    WEIGHTS,
    ScaledPolicy,
    TrainState,
    check_fields,
    feature_scale,
    load_weights,
    read_policy_meta,
    restore_streams,
    restoring,
    save_policy,
    save_streams,
    scaled_env,
    scaled_space,
)

# SB3 needs a total step count for its schedules; the run's budget stops training long before this.
TOTAL_TIMESTEPS = 2**40

@dataclass
class DQNConfig(AlgorithmConfig):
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
class PPOConfig(AlgorithmConfig):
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


def _budget_callback(session: Any, learner: "_SB3Learner") -> Any:
    """An SB3 callback: the session's step after every env step (False, stop, once the budget is spent),
    and its safe point at the start of every rollout, where the previous rollout and its training are
    done (a checkpoint that fell due is written there: the state a resume goes on from)."""
    from stable_baselines3.common.callbacks import BaseCallback

    class Budget(BaseCallback):
        def _on_step(self) -> bool:
            return session.step(learner, self.training_env.num_envs)

        def _on_rollout_start(self) -> None:
            session.safe_point(learner, lambda: learner.train_state(self.model))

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
        """Train until the session's budget is spent; a resumed run first restores the session's
        resume_state. SB3's logger writes nowhere (by default it makes a folder under /tmp for every run;
        the run folder is the record), or with logger=tensorboard its own scalars into the run's
        tensorboard/ folder, at its num_timesteps (the decisions so far)."""
        from stable_baselines3.common.logger import Logger, TensorBoardOutputFormat

        formats = [TensorBoardOutputFormat(str(session.log_folder))] if session.logging else []
        model.set_logger(Logger(folder=None, output_formats=formats))
        learner = cls(model.policy, task, config.net_arch)
        if session.resume_state is not None:
            learner.restore(model, session.resume_state)
        # a resumed learn counts its total from num_timesteps on: the schedules see TOTAL_TIMESTEPS either way
        model.learn(total_timesteps=TOTAL_TIMESTEPS - model.num_timesteps, callback=_budget_callback(session, learner),
                    reset_num_timesteps=session.resume_state is None)
        return learner

    # -- training state (a resume's; docs/training.md "Resume") ---------------------------------------
    COUNTERS = ("num_timesteps", "_n_updates", "_episode_num", "_current_progress_remaining")

    # each subclass has _env(model), the keepaway env under SB3's wrappers, and _own_state / _restore_own
    # for what only it has
    def train_state(self, model: Any) -> TrainState:
        """Everything ``model.learn`` goes on from at the start of a rollout: the policy (with DQN's target
        network) and its optimiser, the env's state, SB3's counters and last observations, the action
        space's generator and the process-wide random streams (SB3 draws from numpy's global one)."""
        st = TrainState(tensors={"policy": model.policy.state_dict(), "optimizer": model.policy.optimizer.state_dict()},
                        arrays={**self._env(model).state_arrays(), "sb3_last_obs": model._last_obs,
                                "sb3_last_episode_starts": model._last_episode_starts},
                        meta={"algorithm": self.KIND, "counters": {k: getattr(model, k) for k in self.COUNTERS},
                              "action_space": model.action_space.np_random.bit_generator.state})
        self._own_state(model, st)
        save_streams(st)
        return st

    def restore(self, model: Any, st: TrainState) -> None:
        """Set ``model`` (built as for a new run) to a train_state; state that does not fit this run (another
        network, task or config) is a one-line ConfigError."""
        with restoring(self.KIND):
            model.policy.load_state_dict(st.tensors["policy"])
            model.policy.optimizer.load_state_dict(st.tensors["optimizer"])
            self._env(model).load_state(st.arrays)
            model._last_obs = st.arrays["sb3_last_obs"].copy()
            model._last_episode_starts = st.arrays["sb3_last_episode_starts"].copy()
            for k in self.COUNTERS:
                setattr(model, k, st.meta["counters"][k])
            model.action_space.np_random.bit_generator.state = st.meta["action_space"]
            self._restore_own(model, st)
            restore_streams(st)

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


class SB3DQN(_SB3Learner):
    """Stable-Baselines3 DQN on the shared-policy gymnasium env."""

    ALGO, KIND, ACTIVATION = "DQN", "dqn", "ReLU"
    COUNTERS = _SB3Learner.COUNTERS + ("_n_calls", "exploration_rate")
    BUFFER = ("observations", "next_observations", "actions", "rewards", "dones", "timeouts")

    @staticmethod
    def _env(model: Any) -> Any:
        return model.env.envs[0].unwrapped

    def _own_state(self, model: Any, st: TrainState) -> None:
        """The replay buffer and the Monitor's episode so far."""
        buf = model.replay_buffer
        st.arrays.update({f"buffer_{k}": getattr(buf, k) for k in self.BUFFER})
        st.meta["buffer"] = {"pos": buf.pos, "full": buf.full}
        st.meta["monitor_rewards"] = [float(r) for r in model.env.envs[0].rewards]

    def _restore_own(self, model: Any, st: TrainState) -> None:
        buf = model.replay_buffer
        for k in self.BUFFER:
            getattr(buf, k)[...] = saved_array(st.arrays, f"buffer_{k}", getattr(buf, k))
        buf.pos, buf.full = int(st.meta["buffer"]["pos"]), bool(st.meta["buffer"]["full"])
        monitor = model.env.envs[0]
        monitor.rewards = list(st.meta["monitor_rewards"])
        monitor.needs_reset = False  # the restored env is in mid-episode, as the saved one was
        model.env._reset_seeds()  # the first reset, which seeds, is behind the saved run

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
    """Stable-Baselines3 PPO on the SB3 VecEnv over ``n_envs`` fields of the batched vector env. At the
    start of a rollout its rollout buffer is empty: the training state has none."""

    ALGO, KIND, ACTIVATION = "PPO", "ppo", "Tanh"

    @staticmethod
    def _env(model: Any) -> Any:
        return model.env.venv.venv

    def _own_state(self, model: Any, st: TrainState) -> None:
        """The SB3 adapter's episode returns and lengths so far."""
        st.arrays.update(sb3_returns=model.env.venv._returns, sb3_lengths=model.env.venv._lengths)

    def _restore_own(self, model: Any, st: TrainState) -> None:
        adapter = model.env.venv
        adapter._returns[...] = saved_array(st.arrays, "sb3_returns", adapter._returns)
        adapter._lengths[...] = saved_array(st.arrays, "sb3_lengths", adapter._lengths)
        adapter._reset_seeds()  # the first reset, which seeds, is behind the saved run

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
