# keepaway-bench optimize: the search space of torchrl_ppo (configs/algorithm/torchrl_ppo.yaml).
# Source: rl-baselines3-zoo's sample_ppo_params (rl_zoo3/hyperparams_opt.py, DLR-RM/rl-baselines3-zoo at
# 0a9df50), as configs/search_space/ppo.yaml under TorchRL's names (clip_epsilon = clip_range, entropy_coeff =
# ent_coef).
# Each entry: float: [low, high] | int: [low, high] (with log: true for a log scale) | choices: [...].
learning_rate: {float: [1.0e-5, 2.0e-3], log: true}
n_steps: {choices: [64, 128, 256, 512]}
batch_size: {choices: [64, 128, 256, 512]}
n_epochs: {choices: [1, 5, 10, 20]}
gamma: {choices: [0.97, 0.99, 0.995, 0.999, 1.0]}
gae_lambda: {choices: [0.9, 0.95, 0.98, 0.99, 1.0]}
clip_epsilon: {choices: [0.1, 0.2, 0.3, 0.4]}
entropy_coeff: {float: [1.0e-8, 0.1], log: true}
max_grad_norm: {float: [0.3, 2.0]}
net_arch: {choices: [[64], [64, 64], [256, 256]]}
