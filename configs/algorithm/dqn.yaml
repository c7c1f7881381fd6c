# Stable-Baselines3 DQN on the shared-policy gymnasium env (algorithms/sb3.py).
# Defaults: SB3's DQN defaults where they suit a 13-variable state, scaled for keepaway's ~20k decisions
# per simulated hour; the rest as noted.
name: dqn
learning_rate: 5.0e-4      # rl-zoo's LunarLander-v2 DQN (6.3e-4), rounded; SB3's 1e-4 is tuned for Atari
buffer_size: 100000        # about 5 simulated hours of decisions
learning_starts: 1000      # SB3 default is 100; 1000 decisions = 10-20 random-policy episodes first
batch_size: 64             # rl-zoo's CartPole-v1 DQN
gamma: 1.0                 # the paper's undiscounted SMDP return (§12.2); SB3 discounts per decision
train_freq: 4              # SB3 default
gradient_steps: 1          # SB3 default
target_update_interval: 1000  # rl-zoo's Acrobot/MountainCar DQN (600-1000); SB3's 10000 is for Atari
exploration_decisions: 100000  # epsilon 1 -> final over the first ~5 simulated hours of decisions
exploration_final_eps: 0.01    # the paper's epsilon (§12.2)
net_arch: [64, 64]         # SB3's MlpPolicy default size
