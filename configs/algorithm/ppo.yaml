# Stable-Baselines3 PPO on the SB3 VecEnv over the batched vector env (algorithms/sb3.py).
# Defaults: SB3's PPO defaults, with the rollout sized to keepaway's decisions.
name: ppo
n_envs: 16            # fields of the batched vector env (one numba call per step for all of them)
learning_rate: 3.0e-4 # SB3 default
n_steps: 256          # decisions per field per rollout: 4096 per update (SB3 default 2048 on one env)
batch_size: 256       # rl-zoo's classic-control PPO (SB3 default 64)
n_epochs: 4           # rl-zoo's Atari/classic PPO (SB3 default 10; fewer passes, faster wall time)
gamma: 1.0            # the paper's undiscounted SMDP return (§12.2); SB3 discounts per decision
gae_lambda: 0.95      # SB3 default
clip_range: 0.2       # SB3 default
ent_coef: 0.01        # rl-zoo's LunarLander PPO; SB3 default 0.0 (keeps passes explored)
vf_coef: 0.5          # SB3 default
max_grad_norm: 0.5    # SB3 default
net_arch: [64, 64]    # SB3's MlpPolicy default size
