# @package _global_
# S1 vision (spec §15.2): how does perception affect learning?  keepaway-bench train -m +study=vision
# Protocol §15.1: Sarsa (§12), 3v2 20x20 (the default task; results/study/vision: task.profile=classic task.version=0),
# 5 seeds x 40 simulated hours per perception mode.
defaults:
  - override /hydra/launcher: local
  - override /algorithm: sarsa

hydra:
  sweeper:
    params:
      task.perception: full,unrestricted,narrow
      seed: range(5)

budget:
  sim_hours: 40
