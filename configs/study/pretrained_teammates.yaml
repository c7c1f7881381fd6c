# @package _global_
# S6 pretrained_teammates (spec §15.2): does a learner do better with fixed, competent teammates?
#   keepaway-bench train -m +study=pretrained_teammates
# Sarsa on 3v2 20x20 unrestricted (the default task; results/study/pretrained_teammates: task.profile=classic
# task.version=0), 5 seeds x 40 simulated hours (§15.1). Keeper 1 learns from
# scratch beside keepers 2 and 3 that are
#   (b) teammates=pretrained:40: frozen greedy Sarsa keepers of condition (a), all keepers learning from
#       scratch for 40 h with the same seed, trained first into each job's teammates/ folder (these nested
#       runs are condition (a): the leaderboard's plain `sarsa` rows);
#   (c) teammates=handcoded: the hand-coded keepers (§11).
defaults:
  - override /hydra/launcher: local
  - override /algorithm: sarsa

hydra:
  sweeper:
    params:
      teammates: pretrained:${budget.sim_hours},handcoded
      seed: range(5)

budget:
  sim_hours: 40
