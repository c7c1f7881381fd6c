# MAPPO on the PettingZoo parallel env (algorithms/marl.py): one centralised critic sees the global state
# (every player and the ball, KeepawayParallelEnv.state()) and the keeper. agents=independent (the default:
# one actor per keeper) or agents=shared (one actor, with the keeper's one-hot index as input). Defaults:
# MAPPO's own (Yu et al. 2022, "The Surprising Effectiveness of PPO in Cooperative Multi-Agent Games",
# code marlbenchmark/on-policy, onpolicy/config.py); gamma is the paper's.
# Not reproduced from on-policy: its value normalisation, Huber and clipped value loss, orthogonal
# initialisation, input LayerNorm, ReLU (the networks here are TorchRL MLPs with Tanh) and recurrent policy.
# BenchMARL's settings (lr 5e-5, 10 fields x 600 steps, 45 minibatches of 400, lambda 0.9, no entropy bonus,
# [256, 256]) are in results/v1/study/learners_marl_benchmarl.
name: mappo
n_envs: 32              # on-policy n_rollout_threads
n_steps: 200            # env steps per field per rollout: 6400 per rollout (on-policy episode_length)
learning_rate: 5.0e-4   # on-policy lr and critic_lr
adam_eps: 1.0e-5        # on-policy opti_eps
minibatch_size: 6400    # the whole rollout (on-policy num_mini_batch 1)
minibatch_iters: 15     # on-policy ppo_epoch (one minibatch per epoch)
gamma: 1.0              # the paper's undiscounted SMDP return (§12.2); on-policy 0.99
gae_lambda: 0.95        # on-policy gae_lambda
clip_epsilon: 0.2       # on-policy clip_param (PPO's, Schulman et al. 2017)
entropy_coeff: 0.01     # on-policy entropy_coef
critic_coeff: 1.0       # on-policy value_loss_coef (an l2 loss here)
max_grad_norm: 10.0     # on-policy max_grad_norm
net_arch: [64, 64]      # on-policy hidden_size 64, layer_N 1 (two hidden layers)
critic_obs: true        # the critic sees the deciding keeper's state vector beside the global state: on-policy's
                        # agent-specific global state (Yu et al. 2022); false: the global state alone
