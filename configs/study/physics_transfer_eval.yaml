# @package _global_
# physics_transfer, second step (configs/study/physics_transfer.yaml): every run of the training sweep
# evaluated frozen (greedy, no learning, the evaluation fields of seed 0) under both physics backends,
# 1000 episodes on 20 fields each:
#   keepaway-bench eval -m +study=physics_transfer_eval hydra.sweep.dir=results/v1/study/physics_transfer/frozen
# The training sweep's jobs are numbered algorithm x task.physics x seed: 0-4 sarsa under rcss, 5-9 sarsa
# under pymunk, 10-14 torchrl_ppo under rcss, 15-19 torchrl_ppo under pymunk (each run.json says which).
defaults:
  - override /hydra/launcher: local

hydra:
  sweeper:
    params:
      run: results/v1/study/physics_transfer/train/0,results/v1/study/physics_transfer/train/1,results/v1/study/physics_transfer/train/2,results/v1/study/physics_transfer/train/3,results/v1/study/physics_transfer/train/4,results/v1/study/physics_transfer/train/5,results/v1/study/physics_transfer/train/6,results/v1/study/physics_transfer/train/7,results/v1/study/physics_transfer/train/8,results/v1/study/physics_transfer/train/9,results/v1/study/physics_transfer/train/10,results/v1/study/physics_transfer/train/11,results/v1/study/physics_transfer/train/12,results/v1/study/physics_transfer/train/13,results/v1/study/physics_transfer/train/14,results/v1/study/physics_transfer/train/15,results/v1/study/physics_transfer/train/16,results/v1/study/physics_transfer/train/17,results/v1/study/physics_transfer/train/18,results/v1/study/physics_transfer/train/19
      physics: rcss,pymunk

episodes: 1000
