# PPO from TorchRL's components on the batched vector env (algorithms/torchrl.py).
# Defaults: those of the SB3 ppo (configs/algorithm/ppo.yaml), which are SB3's defaults with the rollout
# sized to keepaway's decisions, so the two PPOs compare.
name: torchrl_ppo
n_envs: 16            # fields of the batched vector env (one numba call per step for all of them)
learning_rate: 3.0e-4 # SB3 default and TorchRL's PPO tutorial
n_steps: 256          # decisions per field per batch: 4096 frames per update (TorchRL's Atari PPO: 4096)
batch_size: 256       # minibatch size; rl-zoo's classic-control PPO (SB3 default 64, TorchRL tutorial 64)
n_epochs: 4           # rl-zoo's Atari/classic PPO (SB3 default 10, TorchRL tutorial 10; fewer, faster)
gamma: 1.0            # the paper's undiscounted SMDP return (§12.2); TorchRL discounts per decision
gae_lambda: 0.95      # SB3 default and TorchRL's PPO tutorial
clip_epsilon: 0.2     # SB3 default (clip_range) and TorchRL's PPO tutorial
entropy_coeff: 0.01   # rl-zoo's LunarLander PPO and TorchRL's Atari PPO (keeps passes explored)
critic_coeff: 0.5     # SB3 default (vf_coef); TorchRL's ClipPPOLoss default is 1.0
max_grad_norm: 0.5    # SB3 default and TorchRL's Atari PPO
net_arch: [64, 64]    # SB3's MlpPolicy default size (Tanh), separate actor and critic networks
