# @package _global_
# S5 scaling (spec §15.2): more players. 3v2-20x20, 4v3-30x30, 5v4-35x35 (the project's pairings,
# configs/task/), Sarsa with the keepaway-0.6 tile widths and the linear ones (§12.1).
#   keepaway-bench train -m +study=scaling
# Protocol §15.1: 5 seeds; 50 simulated hours for every task (the 4v3 / 5v4 protocol; the 3v2 runs
# also hold their 40-hour point).
defaults:
  - override /hydra/launcher: local
  - override /algorithm: sarsa

hydra:
  sweeper:
    params:
      task: 3v2,4v3,5v4
      algorithm.tile_widths: keepaway06,linear
      seed: range(5)

budget:
  sim_hours: 50
