# DQN from TorchRL's components on the shared-policy gymnasium env (algorithms/torchrl.py).
# Defaults: those of the SB3 dqn (configs/algorithm/dqn.yaml) where the two have the same setting, so the
# two DQNs compare; TorchRL's own batching (frames_per_batch, optim_steps) keeps SB3's update ratio.
name: torchrl_dqn
learning_rate: 5.0e-4      # as dqn.yaml (rl-zoo's LunarLander DQN, rounded); TorchRL's CartPole DQN: 2.5e-4
buffer_size: 100000        # as dqn.yaml: about 5 simulated hours of decisions
learning_starts: 1000      # the collector's init_random_frames; as dqn.yaml (TorchRL's CartPole DQN: 10000)
batch_size: 64             # as dqn.yaml (rl-zoo's CartPole DQN); TorchRL's CartPole DQN: 128
gamma: 1.0                 # the paper's undiscounted SMDP return (§12.2); TorchRL discounts per decision
frames_per_batch: 64       # decisions per collected batch: fewer collector calls than SB3's train_freq 4
optim_steps: 16            # gradient steps per batch: 1 per 4 decisions, SB3's train_freq 4 / gradient_steps 1
target_update_interval: 250  # HardUpdate every 250 gradient steps = dqn.yaml's 1000 decisions
exploration_decisions: 100000  # EGreedyModule annealing_num_steps: epsilon 1 -> final over ~5 simulated hours
exploration_final_eps: 0.01    # the paper's epsilon (§12.2)
max_grad_norm: 10.0        # SB3's DQN default and TorchRL's CartPole DQN (sota-implementations/dqn)
net_arch: [64, 64]         # SB3's MlpPolicy default size (ReLU, as SB3's DQN)
