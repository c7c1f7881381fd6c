# SB3 PPO (configs/algorithm/ppo.yaml) with the settings keepaway-bench optimize found on 3v2 20x20 full
# (modern, version 1): the best of 20 trials (TPE, median pruner) of 10 simulated hours each, seed 100,
# trial 15 of results/v1/study/optimize/ppo (its frozen evaluation after 10 h: 24.63 s), made with
#   keepaway-bench optimize algorithm=ppo task.perception=full trials=20 budget.sim_hours=10 out=results/v1/study/optimize/ppo
# The search space is configs/search_space/ppo.yaml; n_envs and vf_coef were not searched (ppo.yaml's).
name: ppo
n_envs: 16
learning_rate: 0.0010615709702788997
n_steps: 64
batch_size: 256
n_epochs: 20
gamma: 0.999
gae_lambda: 0.99
clip_range: 0.2
ent_coef: 0.012410313646132612
vf_coef: 0.5
max_grad_norm: 1.6934904144613596
net_arch: [64, 64]
