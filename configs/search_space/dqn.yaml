# keepaway-bench optimize: the search space of dqn (SB3 DQN, configs/algorithm/dqn.yaml).
# Source: rl-baselines3-zoo's sample_dqn_params (rl_zoo3/hyperparams_opt.py, DLR-RM/rl-baselines3-zoo at
# 0a9df50), its ranges narrowed to what a budget of a few simulated hours (~20k decisions an hour) can use:
#   learning_rate 1e-5..1 -> 1e-5..1e-2; batch_size without 16, 100, 512; buffer_size without 1e6 (more
#   than a search trial's decisions); learning_starts without 10000, 20000; target_update_interval without
#   15000, 20000; train_freq without 128, 256, 1000 (gradient_steps stays 1); exploration_fraction 0..0.5 of
#   the run -> exploration_decisions (this config counts decisions); gamma gains the paper's 1.0 (§12.2)
#   and drops 0.9, 0.95; net_arch: rl-zoo's tiny / small / medium.
# Each entry: float: [low, high] | int: [low, high] (with log: true for a log scale) | choices: [...].
learning_rate: {float: [1.0e-5, 1.0e-2], log: true}
batch_size: {choices: [32, 64, 128, 256]}
buffer_size: {choices: [10000, 50000, 100000]}
learning_starts: {choices: [0, 1000, 5000]}
target_update_interval: {choices: [1, 1000, 5000, 10000]}
train_freq: {choices: [1, 4, 8, 16]}
exploration_decisions: {choices: [10000, 50000, 100000, 200000]}
exploration_final_eps: {float: [0.0, 0.2]}
gamma: {choices: [0.98, 0.99, 0.995, 0.999, 1.0]}
net_arch: {choices: [[64], [64, 64], [256, 256]]}
