# @package _global_
# learners (beyond AB05): every built-in learner on one task for the same budget.
#   keepaway-bench train -m +study=learners
# 3v2 20x20 (the default task), full perception, 5 seeds x 40 simulated hours (§15.1); the framework learners
# with their default settings (configs/algorithm/*.yaml). results/v1/study/learners: the defaults (modern, version 1),
# made before ippo and mappo were added, which are in results/v1/study/learners_marl
# (train -m +study=learners algorithm=ippo,mappo hydra.sweep.dir=results/v1/study/learners_marl);
# results/study/learners: task.profile=classic task.version=0.
defaults:
  - override /hydra/launcher: local

hydra:
  sweeper:
    params:
      algorithm: sarsa,dqn,ppo,torchrl_dqn,torchrl_ppo,ippo,mappo
      seed: range(5)

task:
  perception: full

budget:
  sim_hours: 40
