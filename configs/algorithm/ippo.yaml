# Independent PPO on the PettingZoo parallel env (algorithms/marl.py): each keeper's critic sees its own
# state vector. agents=independent (the default: one actor and one critic per keeper) or agents=shared
# (one of each, with the keeper's one-hot index as input). Defaults: BenchMARL's IPPO
# (benchmarl/conf/algorithm/ippo.yaml, benchmarl/conf/experiment/base_experiment.yaml,
# benchmarl/conf/model/layers/mlp.yaml), except gamma, which is the paper's.
name: ippo
n_envs: 10              # BenchMARL on_policy_n_envs_per_worker
n_steps: 600            # env steps per field per rollout: 6000 per rollout (BenchMARL on_policy_collected_frames_per_batch)
learning_rate: 5.0e-5   # BenchMARL lr
adam_eps: 1.0e-6        # BenchMARL adam_eps
minibatch_size: 400     # BenchMARL on_policy_minibatch_size
minibatch_iters: 45     # BenchMARL on_policy_n_minibatch_iters (3 passes over 6000)
gamma: 1.0              # the paper's undiscounted SMDP return (§12.2); BenchMARL 0.99
gae_lambda: 0.9         # BenchMARL lmbda
clip_epsilon: 0.2       # BenchMARL clip_epsilon (PPO's, Schulman et al. 2017)
entropy_coeff: 0.0      # BenchMARL entropy_coef
critic_coeff: 1.0       # BenchMARL critic_coef (loss_critic_type l2)
max_grad_norm: 5.0      # BenchMARL clip_grad_norm with clip_grad_val 5
net_arch: [256, 256]    # BenchMARL's MLP num_cells, Tanh
