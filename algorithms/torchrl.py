"""DQN and PPO built from TorchRL's own components, trained on keepaway's own envs (algorithms/base.py, spec §13).

- ``torchrl_dqn``: ``GymWrapper`` over the `shared`-mode gymnasium env (one Q-network decides for whichever
  keeper has the ball), TorchRL's single-process ``Collector`` (TorchRL 0.14's name for
  ``SyncDataCollector``, which it no longer has), a ``TensorDictReplayBuffer`` on a ``LazyTensorStorage``,
  a ``QValueActor`` with ``EGreedyModule`` exploration, ``DQNLoss`` (Huber) with a ``HardUpdate`` target
  network, Adam.
- ``torchrl_ppo``: ``GymWrapper`` over the batched gymnasium ``KeepawayVectorEnv`` (``n_envs`` fields in
  one numba call), the ``Collector``, a ``ProbabilisticActor`` (``torch.distributions.Categorical`` over
  the integer action), a ``ValueOperator``, ``GAE``, ``ClipPPOLoss`` (advantages normalised per minibatch,
  as SB3), minibatches from a ``TensorDictReplayBuffer`` with ``SamplerWithoutReplacement``, Adam.
  TorchRL 0.14 supports a gymnasium VectorEnv with `SAME_STEP` autoreset in GymWrapper (its
  ``VecGymEnvTransform`` puts the ended episode's last observation in ``("next", "observation")``); it
  was picked over a ``SerialEnv`` of 16 ``KeepawayEnv``, which trains at about half the decisions per
  second (16 TorchRL env steps and numba calls per batched step instead of one). The wrapper around it
  (``_scaled_vector_env``) gives TorchRL the ``autoreset_mode`` attribute it looks for and only the info
  entries it needs (the final observations): it would otherwise copy every info entry into every frame.

Both stop when the simulated-hours (or episodes) budget of the train run is spent, checked after every
collected batch (PPO: ``n_envs * n_steps`` decisions; a budget shorter than one batch trains nothing), and
every episode the envs play goes to the run folder. The networks see the state vector divided by
``feature_scale``: a gymnasium wrapper in training (``common.scaled_env``, ``_scaled_vector_env``) and
``ScaledPolicy`` in the saved agents, the same float32 division. The runner trains and evaluates on one
torch thread (``base.torch_threads``). gamma
defaults to 1, the paper's undiscounted SMDP return (§12.2); as in SB3, TorchRL discounts per decision,
which agrees with the SMDP return only at gamma = 1.

Saved agents: ``policy.pt`` (a weights-only torch state dict of the greedy network: the Q-network for DQN,
the actor's logits network for PPO) and ``policy.json`` (algorithm, n_features, n_actions, net_arch).
"""

from __future__ import annotations

import contextlib
import logging
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterator

import numpy as np

from ..task import ConfigError, TaskSpec
from .base import AlgorithmConfig
from .common import (
    ScaledPolicy,
    TrainState,
    check_fields,
    feature_scale,
    load_weights,
    log_losses,
    read_policy_meta,
    restore_streams,
    restoring,
    save_policy,
    save_streams,
    scaled_env,
)


@dataclass
class TorchRLDQNConfig(AlgorithmConfig):
    """TorchRL DQN settings (configs/algorithm/torchrl_dqn.yaml says where each default comes from)."""

    learning_rate: float = 5e-4
    buffer_size: int = 100_000
    learning_starts: int = 1_000  # random decisions before learning (init_random_frames, whole batches)
    batch_size: int = 64
    gamma: float = 1.0
    frames_per_batch: int = 64  # decisions per collected batch
    optim_steps: int = 16  # gradient steps per collected batch
    target_update_interval: int = 250  # gradient steps between hard target-network updates
    exploration_decisions: int = 100_000  # decisions over which epsilon falls from 1 to exploration_final_eps
    exploration_final_eps: float = 0.01
    max_grad_norm: float = 10.0
    net_arch: list = field(default_factory=lambda: [64, 64])

    def check(self) -> None:
        check_fields(self, positive=("learning_rate", "max_grad_norm"), counts=("buffer_size", "batch_size",
                     "frames_per_batch", "optim_steps", "target_update_interval", "exploration_decisions"),
                     counts_or_zero=("learning_starts",), units=("gamma", "exploration_final_eps"))


@dataclass
class TorchRLPPOConfig(AlgorithmConfig):
    """TorchRL PPO settings (configs/algorithm/torchrl_ppo.yaml says where each default comes from)."""

    n_envs: int = 16  # fields of the batched vector env
    learning_rate: float = 3e-4
    n_steps: int = 256  # decisions per field per collected batch (n_envs * n_steps frames per update)
    batch_size: int = 256  # minibatch size
    n_epochs: int = 4
    gamma: float = 1.0
    gae_lambda: float = 0.95
    clip_epsilon: float = 0.2
    entropy_coeff: float = 0.01
    critic_coeff: float = 0.5
    max_grad_norm: float = 0.5
    net_arch: list = field(default_factory=lambda: [64, 64])

    def check(self) -> None:
        check_fields(self, positive=("learning_rate", "clip_epsilon", "max_grad_norm"),
                     counts=("n_envs", "n_steps", "batch_size", "n_epochs"),
                     nonnegative=("entropy_coeff", "critic_coeff"), units=("gamma", "gae_lambda"))
        frames = self.n_envs * self.n_steps
        if self.batch_size > frames:
            raise ConfigError(f"algorithm.batch_size: {self.batch_size!r} is out of range; allowed: integers in "
                              f"1..{frames} (n_envs * n_steps)")


# -- shared pieces ------------------------------------------------------------------------------------
@contextlib.contextmanager
def training_context(seed: int) -> Iterator[None]:
    """torch seeded and TorchRL's INFO chatter (spec checks, storage sizes) kept off the console (restored
    afterwards). The runner runs torch learners on one thread (base.torch_threads)."""
    import torch
    import torchrl  # noqa: F401  (its import sets its logger's level: import it before lowering that)

    log = logging.getLogger("torchrl")
    level = log.level
    log.setLevel(logging.WARNING)
    try:
        torch.manual_seed(seed)
        yield
    finally:
        log.setLevel(level)


class _Gate:
    """The env's on_episode_end: passes episodes to the session once opened. TorchRL plays a few steps
    while it wraps a vector env (to learn its info specs); those episodes are not part of the run."""

    def __init__(self, record: Any) -> None:
        self.record, self.open = record, False

    def __call__(self, ep: Any) -> None:
        if self.open:
            self.record(ep)


def _scaled_vector_env(venv: Any, scale: np.ndarray) -> Any:
    """The vector env with observations divided by ``scale`` (as common.scaled_env does for the single env)
    and its info cut down to the ended episodes' (scaled) last observations, all that TorchRL reads:
    TorchRL would otherwise copy every info entry into every frame."""
    from gymnasium import spaces
    from gymnasium.vector import AutoresetMode, VectorWrapper
    from gymnasium.vector.utils import batch_space

    class _Scaled(VectorWrapper):
        autoreset_mode = AutoresetMode.SAME_STEP  # TorchRL reads the attribute (gymnasium keeps it in metadata)

        def __init__(self) -> None:
            super().__init__(venv)
            self.single_observation_space = spaces.Box(low=0.0, high=venv.single_observation_space.high / scale,
                                                       dtype=np.float32)
            self.observation_space = batch_space(self.single_observation_space, venv.num_envs)

        def reset(self, **kwargs: Any) -> tuple[np.ndarray, dict]:
            obs, _ = self.env.reset(**kwargs)
            return (obs / scale).astype(np.float32), {}

        def step(self, actions: Any) -> tuple:
            obs, rewards, terminated, truncated, info = self.env.step(actions)
            keep = {}
            if "final_obs" in info:
                mask = info["_final_obs"]
                # one object per field, filled in place: np.array of a list would stack the observations
                # into a 2-D array when every field ended in this step, which TorchRL cannot read
                final = np.empty(len(mask), dtype=object)
                for i in np.flatnonzero(mask):
                    final[i] = (info["final_obs"][i] / scale).astype(np.float32)
                keep = {"final_obs": final, "_final_obs": mask}
            return (obs / scale).astype(np.float32), rewards, terminated, truncated, keep

    return _Scaled()


def _torchrl_env(gym_env: Any, seed: int) -> Any:
    """GymWrapper with integer actions (a scalar per field, not one-hot), over ``gym_env`` reset with ``seed``
    first. GymWrapper checks its specs by playing a few random steps, drawn from torch's generator; from an
    unseeded start the env's play, and with it the number of draws, varied from run to run (2 of 20
    torchrl_ppo runs with one seed started from another generator state, so trained differently). From a
    seeded start the check plays the same steps every time."""
    from torchrl.envs import GymWrapper

    gym_env.reset(seed=seed)
    return GymWrapper(gym_env, categorical_action_encoding=True, device="cpu")


def _keepaway_env(collector: Any) -> Any:
    """The keepaway env (KeepawayEnv or KeepawayVectorEnv) under the collector's GymWrapper and scaling."""
    return collector.env._env.unwrapped


def _mlp(n_in: int, n_out: int, net_arch: list, activation: str) -> Any:
    import torch
    from torchrl.modules import MLP

    return MLP(in_features=n_in, out_features=n_out, num_cells=list(net_arch),
               activation_class=getattr(torch.nn, activation), device="cpu")


class _TorchRLLearner:
    """A trained (or training) TorchRL network on one task: save/load as policy.pt + policy.json, agents."""

    KIND = ""  # "torchrl_dqn" | "torchrl_ppo"
    ACTIVATION = ""  # torch.nn class of the hidden layers

    def __init__(self, net: Any, task: TaskSpec, net_arch: list) -> None:
        self.net, self.task, self.net_arch = net, task, list(net_arch)

    def _greedy(self, obs: np.ndarray) -> int:
        import torch

        with torch.no_grad():
            return int(self.net(torch.from_numpy(obs)).argmax())

    @classmethod
    def learn(cls, task: TaskSpec, config: Any, seed: int, session: Any) -> "_TorchRLLearner":
        """Train until the session's budget is spent (the subclass's ``_learn``), torch seeded."""
        config.check()
        with training_context(seed):
            return cls._learn(task, config, seed, session)

    def agents(self) -> list[ScaledPolicy]:
        policy = ScaledPolicy(self._greedy, feature_scale(self.task))
        return [policy] * self.task.keepers

    def save(self, folder: Path) -> None:
        """policy.pt (the greedy network's state dict) and policy.json in ``folder`` (common.save_policy)."""
        save_policy(folder, self.net, self.KIND, self.task, self.net_arch)

    # -- training state (a resume's; docs/training.md "Resume") ---------------------------------------
    def train_state(self, collector: Any, parts: dict[str, Any], counters: dict[str, Any]) -> TrainState:
        """Everything the training loop goes on from after a collected batch is trained on: the state
        dicts of ``parts`` (the loss module with its networks and target network, the optimiser, the
        replay buffer, DQN's exploration schedule), the ``counter`` of each of ``counters`` (DQN's target
        update), the collector's frame count and carried step, the env's state and the random streams."""
        st = TrainState(tensors={**{k: v.state_dict() for k, v in parts.items()},
                                 "carrier": collector._carrier.to_dict()},
                        arrays=dict(_keepaway_env(collector).state_arrays()),
                        meta={"algorithm": self.KIND, "collector": {"frames": collector._frames, "iter": collector._iter},
                              "counters": {k: v.counter for k, v in counters.items()}})
        save_streams(st)
        return st

    def restore(self, st: TrainState, collector: Any, parts: dict[str, Any], counters: dict[str, Any]) -> None:
        """Set a loop built as for a new run to a train_state; state that does not fit this run is a
        one-line ConfigError."""
        from tensordict import TensorDict

        with restoring(self.KIND):
            for k, v in parts.items():
                v.load_state_dict(st.tensors[k])
            carrier = TensorDict.from_dict(st.tensors["carrier"], batch_size=collector._carrier.batch_size)
            missing = set(collector._carrier.keys(True, True)) - set(carrier.keys(True, True))
            if missing:  # the saved step also holds the policy's outputs, which a new collector has not made yet
                raise ValueError(f"carrier: {sorted(map(str, missing))} missing")
            collector._carrier.update(carrier)
            collector._frames = int(st.meta["collector"]["frames"])
            collector._iter = int(st.meta["collector"]["iter"])
            for k, v in counters.items():
                v.counter = int(st.meta["counters"][k])
            _keepaway_env(collector).load_state(st.arrays)
            restore_streams(st)

    @classmethod
    def load(cls, folder: Path, task: TaskSpec, config: Any) -> "_TorchRLLearner":
        """The saved agent of ``folder``: the network policy.json describes, with policy.pt's weights
        (weights-only: nothing is unpickled); a bad file is a one-line ConfigError naming it."""
        arch = read_policy_meta(folder, cls.KIND, task)
        net = _mlp(task.n_features, task.keepers, arch, cls.ACTIVATION)
        load_weights(net, folder, cls.KIND)
        net.eval()
        return cls(net, task, arch)


# -- DQN ----------------------------------------------------------------------------------------------
class TorchRLDQN(_TorchRLLearner):
    """TorchRL DQN on the shared-policy gymnasium env."""

    KIND = "torchrl_dqn"
    ACTIVATION = "ReLU"  # SB3's DQN MlpPolicy

    @classmethod
    def _learn(cls, task: TaskSpec, c: TorchRLDQNConfig, seed: int, session: Any) -> "TorchRLDQN":
        import torch
        from tensordict.nn import TensorDictSequential
        from torchrl.collectors import Collector
        from torchrl.data import LazyTensorStorage, TensorDictReplayBuffer
        from torchrl.modules import EGreedyModule, QValueActor
        from torchrl.objectives import DQNLoss, HardUpdate

        from ..envs.gym_env import KeepawayEnv

        gate = _Gate(session.record)
        env = _torchrl_env(scaled_env(KeepawayEnv(task, mode="shared", on_episode_end=gate), task), seed)
        env.set_seed(seed)
        net = _mlp(task.n_features, task.keepers, c.net_arch, cls.ACTIVATION)
        actor = QValueActor(net, in_keys=["observation"], spec=env.action_spec)
        greedy = EGreedyModule(env.action_spec, eps_init=1.0, eps_end=c.exploration_final_eps,
                               annealing_num_steps=c.exploration_decisions)
        policy = TensorDictSequential(actor, greedy)
        loss = DQNLoss(actor, loss_function="smooth_l1", delay_value=True, action_space=env.action_spec)
        loss.make_value_estimator(gamma=c.gamma)
        target = HardUpdate(loss, value_network_update_interval=c.target_update_interval)
        params = list(loss.parameters())
        optim = torch.optim.Adam(params, lr=c.learning_rate)
        buffer = TensorDictReplayBuffer(storage=LazyTensorStorage(c.buffer_size), batch_size=c.batch_size)
        gate.open = True
        random_batches = -(-c.learning_starts // c.frames_per_batch)  # TorchRL rounds up to whole batches
        collector = Collector(env, policy, frames_per_batch=c.frames_per_batch, total_frames=-1,
                              init_random_frames=random_batches * c.frames_per_batch, device="cpu",
                              auto_register_policy_transforms=False, track_traj_ids=False)
        learner = cls(net, task, c.net_arch)
        parts = {"loss": loss, "exploration": greedy, "optimizer": optim, "buffer": buffer}
        counters = {"target": target}
        if session.resume_state is not None:
            learner.restore(session.resume_state, collector, parts, counters)
        try:
            for data in collector:
                n = data.numel()
                buffer.extend(data.reshape(-1))
                greedy.step(n)
                if not session.step(learner, n):
                    break
                if len(buffer) >= max(c.learning_starts, c.batch_size):
                    for _ in range(c.optim_steps):
                        loss_value = loss(buffer.sample())["loss"]
                        optim.zero_grad()
                        loss_value.backward()
                        torch.nn.utils.clip_grad_norm_(params, c.max_grad_norm)
                        optim.step()
                        target.step()
                    log_losses(session, {"loss": loss_value.detach()})
                    collector.update_policy_weights_()
                session.safe_point(learner, lambda: learner.train_state(collector, parts, counters))
        finally:
            collector.shutdown()
        return learner


# -- PPO ----------------------------------------------------------------------------------------------
class TorchRLPPO(_TorchRLLearner):
    """TorchRL PPO on ``n_envs`` fields of the batched vector env."""

    KIND = "torchrl_ppo"
    ACTIVATION = "Tanh"  # SB3's PPO MlpPolicy and TorchRL's MLP default

    @classmethod
    def _learn(cls, task: TaskSpec, c: TorchRLPPOConfig, seed: int, session: Any) -> "TorchRLPPO":
        import torch
        from tensordict.nn import TensorDictModule
        from torchrl.collectors import Collector
        from torchrl.data import LazyTensorStorage, TensorDictReplayBuffer
        from torchrl.data.replay_buffers.samplers import SamplerWithoutReplacement
        from torchrl.modules import ProbabilisticActor, ValueOperator
        from torchrl.objectives import ClipPPOLoss
        from torchrl.objectives.value import GAE

        from ..envs.vector_env import KeepawayVectorEnv

        gate = _Gate(session.record)
        venv = KeepawayVectorEnv(c.n_envs, task, parallel=False, on_episode_end=gate)
        env = _torchrl_env(_scaled_vector_env(venv, feature_scale(task)), seed)
        env.set_seed(seed)
        net = _mlp(task.n_features, task.keepers, c.net_arch, cls.ACTIVATION)
        actor = ProbabilisticActor(TensorDictModule(net, in_keys=["observation"], out_keys=["logits"]),
                                   in_keys=["logits"], spec=env.action_spec,
                                   distribution_class=torch.distributions.Categorical, return_log_prob=True)
        critic = ValueOperator(_mlp(task.n_features, 1, c.net_arch, cls.ACTIVATION), in_keys=["observation"])
        advantage = GAE(gamma=c.gamma, lmbda=c.gae_lambda, value_network=critic, average_gae=False)
        loss = ClipPPOLoss(actor, critic, clip_epsilon=c.clip_epsilon, entropy_coeff=c.entropy_coeff,
                           critic_coeff=c.critic_coeff, loss_critic_type="l2", normalize_advantage=True)
        params = list(loss.parameters())
        optim = torch.optim.Adam(params, lr=c.learning_rate)
        frames = c.n_envs * c.n_steps
        buffer = TensorDictReplayBuffer(storage=LazyTensorStorage(frames), sampler=SamplerWithoutReplacement(),
                                        batch_size=c.batch_size)
        gate.open = True
        collector = Collector(env, actor, frames_per_batch=frames, total_frames=-1, device="cpu",
                              auto_register_policy_transforms=False, track_traj_ids=False)
        learner = cls(net, task, c.net_arch)
        parts = {"loss": loss, "optimizer": optim, "buffer": buffer}
        if session.resume_state is not None:
            learner.restore(session.resume_state, collector, parts, {})
        try:
            for data in collector:
                if not session.step(learner, data.numel()):
                    break
                with torch.no_grad():
                    data = advantage(data)
                buffer.extend(data.reshape(-1))
                for _ in range(c.n_epochs):
                    for batch in buffer:
                        out = loss(batch)
                        total = out["loss_objective"] + out["loss_critic"] + out["loss_entropy"]
                        optim.zero_grad()
                        total.backward()
                        torch.nn.utils.clip_grad_norm_(params, c.max_grad_norm)
                        optim.step()
                log_losses(session, {k: out[k].detach() for k in ("loss_objective", "loss_critic", "loss_entropy")})
                collector.update_policy_weights_()
                session.safe_point(learner, lambda: learner.train_state(collector, parts, {}))
        finally:
            collector.shutdown()
        return learner
