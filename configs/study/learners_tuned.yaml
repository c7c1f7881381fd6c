# @package _global_
# learners_tuned (issue 21): dqn and ppo with their defaults (configs/algorithm/dqn.yaml, ppo.yaml) and with
# the settings keepaway-bench optimize found (dqn_tuned.yaml, ppo_tuned.yaml; the searches are in
# results/v1/study/optimize/), side by side on the learners study's protocol (3v2 20x20 full, 5 seeds x 40
# simulated hours), each trial ending with a frozen evaluation of its agents (greedy: the searches' objective)
# on 1000 episodes of the evaluation fields:
#   keepaway-bench train -m +study=learners_tuned
# A frozen evaluation does not change a run's training episodes, so the default jobs' training equals
# results/v1/study/learners' dqn and ppo jobs of the same seeds.
defaults:
  - override /hydra/launcher: local

hydra:
  sweeper:
    params:
      algorithm: dqn,dqn_tuned,ppo,ppo_tuned
      seed: range(5)

task:
  perception: full

budget:
  sim_hours: 40

eval_every_sim_hours: 40
eval_episodes: 1000
