# @package _global_
# learners_tuned (issue 21): the learners study (configs/study/learners.yaml: 3v2 20x20 full, 5 seeds x 40
# simulated hours) for dqn and ppo with the settings keepaway-bench optimize found
# (configs/algorithm/dqn_tuned.yaml, ppo_tuned.yaml; searches in results/v1/study/optimize/), to set beside
# the defaults of results/v1/study/learners:
#   keepaway-bench train -m +study=learners_tuned
# results/v1/study/learners_tuned/ppo and /dqn: one algorithm per sweep folder
# (train -m +study=learners_tuned algorithm=ppo_tuned hydra.sweep.dir=results/v1/study/learners_tuned/ppo).
defaults:
  - override /hydra/launcher: local

hydra:
  sweeper:
    params:
      algorithm: dqn_tuned,ppo_tuned
      seed: range(5)

task:
  perception: full

budget:
  sim_hours: 40
