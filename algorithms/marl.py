"""IPPO and MAPPO on the PettingZoo parallel env, built from TorchRL's components (algorithms/base.py,
spec §9.2, §13).

Both train n keepers on ``n_envs`` fields, each a :class:`~keepaway_bench.envs.pettingzoo_env.KeepawayParallelEnv`
(field i of the run's seed). ``agents=independent`` (the default, as for Sarsa: the paper's independent
learners) gives every keeper its own actor (and, for IPPO, its own critic); ``agents=shared`` (BenchMARL's
default, ``share_policy_params``) one network for all, with the keeper's one-hot index appended to its input. The actor is TorchRL's ``MLP`` under a
``ProbabilisticActor`` (``torch.distributions.Categorical``), the loss TorchRL's ``ClipPPOLoss``.

- ``ippo``: each keeper's critic sees its own state vector (the actor's input).
- ``mappo``: one centralised critic sees the global state (``KeepawayParallelEnv.state()``: the true
  positions of every player and the ball's position and velocity, in the region's fixed frame), by
  default with the deciding keeper's own state vector beside it (``critic_obs``: Yu et al. 2022's
  agent-specific global state), and the keeper's one-hot index; only in training, the saved agent is the
  actor alone.

SMDP-correct (§9.2, §13): a keeper's transition runs from one of its decisions to its next one (or to the
episode end), and its reward is the time between them (the PettingZoo env's per-keeper reward, in
seconds). Only decisions are samples: the steps at which a keeper does not decide are left out of every
loss (a mask, in effect), and advantages (GAE) run over each keeper's own decision sequence. gamma
discounts per decision; the default 1 is the paper's undiscounted return (§12.2), where the two agree.
A rollout is ``n_steps`` env steps (decision cycles) per field; a decision whose transition has not ended
when the rollout ends waits for the next rollout (it is trained on then, with the log-probability of the
policy that took it), and the last ended transition of each keeper bootstraps from the value of that
waiting decision. Every episode end is terminal (keepaway has no time limit unless
``task.max_episode_cycles`` is set: then its truncation too ends the sequence without a bootstrap).

Training state: the loop's safe point is after each rollout's update; a checkpoint due then holds the
networks, the optimiser, every field's state, the waiting decisions and the random streams, and a run
killed there and resumed equals the uninterrupted one (docs/training.md, "Resume").

Saved agents: ``policy.pt`` (the actor's state dict, weights only) and ``policy.json``; one actor per
keeper or one shared actor is read from the weights themselves.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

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
)
from .torchrl import training_context


@dataclass
class IPPOConfig(AlgorithmConfig):
    """IPPO / MAPPO settings (configs/algorithm/{ippo,mappo}.yaml say where each default comes from)."""

    n_envs: int = 32
    n_steps: int = 200  # env steps (decision cycles) per field per rollout
    learning_rate: float = 5e-4
    adam_eps: float = 1e-5
    minibatch_size: int = 6400
    minibatch_iters: int = 15  # minibatches per rollout, drawn without replacement pass after pass
    gamma: float = 1.0
    gae_lambda: float = 0.95
    clip_epsilon: float = 0.2
    entropy_coeff: float = 0.01
    critic_coeff: float = 1.0
    max_grad_norm: float = 10.0
    net_arch: list = field(default_factory=lambda: [64, 64])

    def check(self) -> None:
        check_fields(self, positive=("learning_rate", "adam_eps", "clip_epsilon", "max_grad_norm"),
                     counts=("n_envs", "n_steps", "minibatch_size", "minibatch_iters"),
                     nonnegative=("entropy_coeff", "critic_coeff"), units=("gamma", "gae_lambda"))


@dataclass
class MAPPOConfig(IPPOConfig):
    """MAPPO settings: IPPO's, and what the centralised critic sees beside the global state."""

    critic_obs: bool = True  # the deciding keeper's state vector too (Yu et al. 2022's agent-specific global state)

    def check(self) -> None:
        super().check()
        if not isinstance(self.critic_obs, bool):
            raise ConfigError(f"algorithm.critic_obs: {self.critic_obs!r} is not allowed; allowed: true, false")


def keeper_nets(n_in: int, n_out: int, n: int, net_arch: list, shared: bool) -> Any:
    """A torch module mapping (input, keeper index) to ``n_out`` outputs: one TorchRL MLP (Tanh) per keeper,
    or one shared MLP whose input has the keeper's one-hot index appended."""
    import torch
    from torchrl.modules import MLP

    class KeeperNets(torch.nn.Module):
        def __init__(self) -> None:
            super().__init__()
            self.n, self.shared = n, shared
            width = n_in + n if shared else n_in
            self.nets = torch.nn.ModuleList([MLP(in_features=width, out_features=n_out, num_cells=list(net_arch),
                                                 activation_class=torch.nn.Tanh, device="cpu")
                                             for _ in range(1 if shared else n)])

        def forward(self, x: Any, keeper: Any) -> Any:
            if self.shared:
                return self.nets[0](torch.cat([x, torch.nn.functional.one_hot(keeper, self.n).to(x.dtype)], -1))
            out = torch.stack([net(x) for net in self.nets], dim=-2)  # (..., n, n_out)
            index = keeper[..., None, None].expand(*keeper.shape, 1, out.shape[-1])
            return out.gather(-2, index).squeeze(-2)

    return KeeperNets()


def sample_actions(actor: Any, x: np.ndarray, keepers: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Actions drawn from the actor's distribution for observations ``x`` of ``keepers``, and their
    log-probabilities. Drawn, not the most likely: a ProbabilisticActor called outside a collector takes
    its distribution's mode unless the exploration type says otherwise."""
    import torch
    from tensordict import TensorDict
    from tensordict.nn import InteractionType, set_interaction_type

    with torch.no_grad(), set_interaction_type(InteractionType.RANDOM):
        td = actor(TensorDict({"observation": torch.from_numpy(x), "keeper": torch.from_numpy(keepers)},
                              batch_size=[len(keepers)]))
    return td["action"].numpy(), td["action_log_prob"].numpy()


class _Rollout:
    """The decisions of one rollout and how their transitions ended.

    Per decision: the actor's input, the critic's input, the keeper, the action and its log-probability.
    Per ended transition (``reward`` not NaN): whether it ended the episode (``done``) and what its value
    bootstraps from: the keeper's next decision in this rollout (``next``), or a decision the rollout
    ended before taking (``boot``, an index into ``boot_critic`` / ``boot_keeper``)."""

    COLUMNS = ("obs", "critic", "keeper", "action", "logp")

    def __init__(self) -> None:
        self.rows: dict[str, list] = {k: [] for k in self.COLUMNS}
        self.reward: list[float] = []
        self.done: list[bool] = []
        self.next: list[int] = []
        self.boot: list[int] = []
        self.boot_critic: list[np.ndarray] = []
        self.boot_keeper: list[int] = []

    def __len__(self) -> int:
        return len(self.reward)

    def add(self, obs: np.ndarray, critic: np.ndarray, keeper: int, action: int, logp: float) -> int:
        """A decision, its transition running; returns its index."""
        for k, v in zip(self.COLUMNS, (obs, critic, keeper, action, logp)):
            self.rows[k].append(v)
        self.reward.append(np.nan)
        self.done.append(False)
        self.next.append(-1)
        self.boot.append(-1)
        return len(self.reward) - 1

    def end(self, i: int, reward: float, done: bool) -> None:
        self.reward[i], self.done[i] = reward, done

    def bootstrap(self, i: int, critic: np.ndarray, keeper: int) -> None:
        self.boot[i] = len(self.boot_critic)
        self.boot_critic.append(critic)
        self.boot_keeper.append(keeper)

    def advantages(self, values: np.ndarray, boot_values: np.ndarray, gamma: float,
                   lam: float) -> tuple[np.ndarray, np.ndarray]:
        """GAE over each keeper's own decisions (§9.2): (indices of the ended transitions, their advantages).
        A transition's next decision always comes later, so one backward pass serves every sequence; a next
        decision whose own transition has not ended contributes its value only (the sequence is cut there)."""
        m = len(self)
        reward = np.asarray(self.reward)
        ended = ~np.isnan(reward)
        adv = np.zeros(m)
        for i in range(m - 1, -1, -1):
            if not ended[i]:
                continue
            nxt, boot = self.next[i], self.boot[i]
            if self.done[i]:
                adv[i] = reward[i] - values[i]
                continue
            v_next = values[nxt] if nxt >= 0 else boot_values[boot]
            carry = adv[nxt] if nxt >= 0 and ended[nxt] else 0.0
            adv[i] = reward[i] + gamma * v_next - values[i] + gamma * lam * carry
        idx = np.flatnonzero(ended)
        return idx, adv[idx]


class _MARLPPO:
    """IPPO (``CRITIC = "local"``) or MAPPO (``"global"``) on the PettingZoo parallel env (module docstring)."""

    KIND = ""
    CRITIC = ""

    def __init__(self, actor: Any, task: TaskSpec, net_arch: list) -> None:
        self.actor, self.task, self.net_arch = actor, task, list(net_arch)

    # -- the saved agent ------------------------------------------------------------------------
    def agents(self) -> list[ScaledPolicy]:
        """One greedy agent per keeper: the actor's most likely action for that keeper."""
        import torch

        def greedy(k: int) -> Any:
            def act(obs: np.ndarray) -> int:
                with torch.no_grad():
                    return int(self.actor(torch.from_numpy(obs)[None], torch.tensor([k]))[0].argmax())
            return act

        scale = feature_scale(self.task)
        return [ScaledPolicy(greedy(k), scale) for k in range(self.task.keepers)]

    def save(self, folder: Path) -> None:
        """policy.pt (the actor's state dict) and policy.json (common.save_policy)."""
        save_policy(folder, self.actor, self.KIND, self.task, self.net_arch)

    @classmethod
    def load(cls, folder: Path, task: TaskSpec, config: Any) -> "_MARLPPO":
        """The saved actor of ``folder``, shared or one per keeper as its weights say (one set of layers or
        n), weights only; a bad file is a one-line ConfigError naming it."""
        arch = read_policy_meta(folder, cls.KIND, task)
        shared = keeper_nets(task.n_features, task.keepers, task.keepers, arch, shared=True)
        try:
            load_weights(shared, folder, cls.KIND)
            actor = shared
        except ConfigError:  # not a shared actor: one actor per keeper, or not an actor at all (raises)
            actor = keeper_nets(task.n_features, task.keepers, task.keepers, arch, shared=False)
            load_weights(actor, folder, cls.KIND)
        actor.eval()
        return cls(actor, task, arch)

    # -- training --------------------------------------------------------------------------------
    @classmethod
    def learn(cls, task: TaskSpec, config: IPPOConfig, seed: int, session: Any) -> "_MARLPPO":
        """Train until the session's budget is spent (a resumed run first restores session.resume_state)."""
        config.check()
        with training_context(seed):
            return cls._learn(task, config, seed, session)

    @classmethod
    def _learn(cls, task: TaskSpec, c: IPPOConfig, seed: int, session: Any) -> "_MARLPPO":
        import torch
        from tensordict.nn import TensorDictModule
        from torchrl.data import Categorical as CategoricalSpec
        from torchrl.modules import ProbabilisticActor, ValueOperator
        from torchrl.objectives import ClipPPOLoss

        from ..envs.pettingzoo_env import KeepawayParallelEnv

        n, B = task.keepers, c.n_envs
        shared = session.sharing == "shared"
        envs = [KeepawayParallelEnv(task, on_episode_end=session.record, field=b) for b in range(B)]
        scale = feature_scale(task)
        with_obs = cls.CRITIC == "local" or c.critic_obs
        n_critic = (envs[0].state_space.shape[0] if cls.CRITIC == "global" else 0) + (task.n_features if with_obs else 0)
        actor_net = keeper_nets(task.n_features, n, n, c.net_arch, shared)
        # MAPPO's critic is one for all keepers (it sees the whole field); IPPO's follows agents=
        critic_net = keeper_nets(n_critic, 1, n, c.net_arch, shared or cls.CRITIC == "global")
        actor = ProbabilisticActor(TensorDictModule(actor_net, in_keys=["observation", "keeper"], out_keys=["logits"]),
                                   in_keys=["logits"], spec=CategoricalSpec(n), return_log_prob=True,
                                   distribution_class=torch.distributions.Categorical)
        critic = ValueOperator(critic_net, in_keys=["critic", "keeper"])
        loss = ClipPPOLoss(actor, critic, clip_epsilon=c.clip_epsilon, entropy_coeff=c.entropy_coeff,
                           critic_coeff=c.critic_coeff, loss_critic_type="l2", normalize_advantage=False)
        params = list(loss.parameters())
        optim = torch.optim.Adam(params, lr=c.learning_rate, eps=c.adam_eps)
        learner = cls(actor_net, task, c.net_arch)

        def scaled(o: np.ndarray) -> np.ndarray:
            return (o / scale).astype(np.float32)

        def critic_input(b: int, x: np.ndarray) -> np.ndarray:
            if cls.CRITIC == "local":
                return x
            return np.concatenate([envs[b].state(), x]) if with_obs else envs[b].state()

        # per field: the keepers' observations and who decides in the current cycle
        obs = np.zeros((B, n, task.n_features), dtype=np.float32)
        deciding = np.zeros((B, n), dtype=np.bool_)
        # decisions whose transitions run on past the rollout that took them: (field, keeper) -> row values
        carried: dict[tuple[int, int], tuple] = {}

        def present(b: int, o: dict, infos: dict) -> None:
            for k in range(n):
                obs[b, k] = scaled(o[f"keeper_{k + 1}"])
                deciding[b, k] = bool(infos[f"keeper_{k + 1}"]["deciding"])

        if session.resume_state is not None:
            carried = learner._restore(session.resume_state, envs, loss, optim, obs, deciding)
        else:
            for b, env in enumerate(envs):
                present(b, *env.reset(seed=seed))

        while True:
            roll = _Rollout()
            running = np.full((B, n), -1, dtype=np.int64)  # each keeper's decision whose transition runs
            ended_at = np.full((B, n), -1, dtype=np.int64)  # its ended transition waiting for its next decision
            for (b, k), row in carried.items():
                running[b, k] = roll.add(*row)
            for _ in range(c.n_steps):
                fields, keepers = np.nonzero(deciding)
                x = obs[fields, keepers]
                acts, logps = sample_actions(actor, x, keepers)
                for j, (b, k) in enumerate(zip(fields, keepers)):
                    i = roll.add(x[j], critic_input(b, x[j]), int(k), int(acts[j]), float(logps[j]))
                    if ended_at[b, k] >= 0:
                        roll.next[ended_at[b, k]] = i
                        ended_at[b, k] = -1
                    running[b, k] = i
                for b, env in enumerate(envs):
                    mine = fields == b
                    o, rewards, terms, truncs, infos = env.step(
                        {f"keeper_{k + 1}": int(a) for k, a in zip(keepers[mine], acts[mine])})
                    over = all(terms.values()) or all(truncs.values())
                    if over:
                        o, infos = env.reset()
                    present(b, o, infos)
                    for k in range(n):
                        i = running[b, k]
                        if i < 0 or not (over or deciding[b, k]):
                            continue
                        roll.end(i, rewards[f"keeper_{k + 1}"], over)
                        running[b, k] = -1
                        if not over:
                            ended_at[b, k] = i
                if not session.step(learner, len(keepers)):
                    return learner
            for b, k in zip(*np.nonzero(ended_at >= 0)):  # their next decisions are the current cycle's
                roll.bootstrap(int(ended_at[b, k]), critic_input(int(b), obs[b, k]), int(k))
            carried = {(int(b), int(k)): tuple(roll.rows[col][running[b, k]] for col in _Rollout.COLUMNS)
                       for b, k in zip(*np.nonzero(running >= 0))}
            log_losses(session, learner._update(roll, loss, optim, params, c))
            session.safe_point(learner, lambda: learner._train_state(envs, loss, optim, carried))

    @staticmethod
    def _update(roll: _Rollout, loss: Any, optim: Any, params: list, c: IPPOConfig) -> dict[str, Any]:
        """PPO on the rollout's ended transitions: values from the critic before the update, GAE per keeper,
        ``minibatch_iters`` minibatches of ``minibatch_size`` drawn without replacement pass after pass.
        Returns the last minibatch's losses (none without an ended transition)."""
        import torch
        from tensordict import TensorDict

        critic = loss.critic_network
        rows = {k: torch.as_tensor(np.asarray(v)) for k, v in roll.rows.items()}
        with torch.no_grad():
            values = critic(TensorDict({"critic": rows["critic"], "keeper": rows["keeper"]},
                                       batch_size=[len(roll)]))["state_value"].squeeze(-1).numpy()
            boot_values = np.zeros(0)
            if roll.boot_critic:
                boot = TensorDict({"critic": torch.as_tensor(np.stack(roll.boot_critic)),
                                   "keeper": torch.as_tensor(roll.boot_keeper)}, batch_size=[len(roll.boot_critic)])
                boot_values = critic(boot)["state_value"].squeeze(-1).numpy()
        idx, adv = roll.advantages(values.astype(np.float64), boot_values.astype(np.float64), c.gamma, c.gae_lambda)
        if len(idx) == 0:
            return {}
        t = torch.as_tensor(idx)
        data = TensorDict({"observation": rows["obs"][t], "keeper": rows["keeper"][t], "critic": rows["critic"][t],
                           "action": rows["action"][t], "action_log_prob": rows["logp"][t].float(),
                           "advantage": torch.as_tensor(adv, dtype=torch.float32)[:, None],
                           "value_target": torch.as_tensor(adv + values[idx], dtype=torch.float32)[:, None]},
                          batch_size=[len(idx)])
        size = min(c.minibatch_size, len(idx))
        order = torch.randperm(len(idx))
        pos = 0
        for _ in range(c.minibatch_iters):
            if pos + size > len(idx):
                order, pos = torch.randperm(len(idx)), 0
            out = loss(data[order[pos:pos + size]])
            pos += size
            total = out["loss_objective"] + out["loss_critic"] + out["loss_entropy"]
            optim.zero_grad()
            total.backward()
            torch.nn.utils.clip_grad_norm_(params, c.max_grad_norm)
            optim.step()
        return {k: out[k].detach() for k in ("loss_objective", "loss_critic", "loss_entropy")}

    # -- training state (a resume's; docs/training.md "Resume") ---------------------------------------
    def _train_state(self, envs: list, loss: Any, optim: Any, carried: dict) -> TrainState:
        """The networks, the optimiser, every field's state, the decisions carried into the next rollout
        and the random streams."""
        keys = sorted(carried)
        st = TrainState(tensors={"loss": loss.state_dict(), "optimizer": optim.state_dict()},
                        meta={"algorithm": self.KIND})
        for b, env in enumerate(envs):
            st.arrays.update({f"field{b}/{k}": v for k, v in env.state_arrays().items()})
        st.arrays["carried_at"] = np.array(keys, dtype=np.int64).reshape(-1, 2)
        for j, col in enumerate(_Rollout.COLUMNS):
            st.arrays[f"carried_{col}"] = np.array([carried[key][j] for key in keys])
        save_streams(st)
        return st

    def _restore(self, st: TrainState, envs: list, loss: Any, optim: Any, obs: np.ndarray,
                 deciding: np.ndarray) -> dict:
        """Set the loop built as for a new run to a train_state: the networks, the optimiser, the fields,
        their observations and deciders; returns the carried decisions. A state that does not fit this
        run is a one-line ConfigError."""
        scale = feature_scale(self.task)
        with restoring(self.KIND):
            loss.load_state_dict(st.tensors["loss"])
            optim.load_state_dict(st.tensors["optimizer"])
            for b, env in enumerate(envs):
                arrays = {k.split("/", 1)[1]: v for k, v in st.arrays.items() if k.startswith(f"field{b}/")}
                env.load_state(arrays)
                obs[b] = (arrays["env_obs"] / scale).astype(np.float32)
                deciding[b] = arrays["env_deciders"]
            at = st.arrays["carried_at"]
            cols = [st.arrays[f"carried_{col}"] for col in _Rollout.COLUMNS]
            carried = {(int(b), int(k)): (cols[0][j], cols[1][j], int(cols[2][j]), int(cols[3][j]), float(cols[4][j]))
                       for j, (b, k) in enumerate(at)}
            restore_streams(st)
        return carried


class IPPO(_MARLPPO):
    """Independent PPO: each keeper's critic sees its own state vector."""

    KIND, CRITIC = "ippo", "local"


class MAPPO(_MARLPPO):
    """MAPPO: one centralised critic sees the global state (KeepawayParallelEnv.state())."""

    KIND, CRITIC = "mappo", "global"
