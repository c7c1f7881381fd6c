# @package _global_
# S2 benchmarks (spec §15.2), the benchmark policies' part: random, always_hold and handcoded in every
# perception mode, 10 000 episodes per configuration on fixed seeds shared by all policies (§15.1).
#   keepaway-bench eval -m +study=benchmarks
# (the learned side of S2 is the vision study's sarsa runs)
defaults:
  - override /hydra/launcher: local

hydra:
  sweeper:
    params:
      algorithm: random,always_hold,handcoded
      task.perception: full,unrestricted,narrow

episodes: 10000
seed: 0
