# keepaway-bench optimize: the search space of torchrl_dqn (configs/algorithm/torchrl_dqn.yaml).
# Source: rl-baselines3-zoo's sample_dqn_params (rl_zoo3/hyperparams_opt.py, DLR-RM/rl-baselines3-zoo at
# 0a9df50), narrowed as configs/search_space/dqn.yaml; target_update_interval counts gradient steps here (16 per
# 64 decisions: 250 = dqn's 1000 decisions), and SB3's train_freq is frames_per_batch / optim_steps.
# Each entry: float: [low, high] | int: [low, high] (with log: true for a log scale) | choices: [...].
learning_rate: {float: [1.0e-5, 1.0e-2], log: true}
batch_size: {choices: [32, 64, 128, 256]}
buffer_size: {choices: [10000, 50000, 100000]}
learning_starts: {choices: [1000, 5000]}
target_update_interval: {choices: [1, 250, 1250, 2500]}
optim_steps: {choices: [4, 8, 16, 64]}
exploration_decisions: {choices: [10000, 50000, 100000, 200000]}
exploration_final_eps: {float: [0.0, 0.2]}
gamma: {choices: [0.98, 0.99, 0.995, 0.999, 1.0]}
net_arch: {choices: [[64], [64, 64], [256, 256]]}
