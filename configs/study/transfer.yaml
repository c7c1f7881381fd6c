# @package _global_
# S7 transfer (spec §15.2, beyond AB05): does 3v2 knowledge speed up 4v3?
#   keepaway-bench train -m +study=transfer
# Sarsa on 4v3 30x30 unrestricted (the default profile and version; results/study/transfer: task.profile=classic
# task.version=0), 5 seeds x 50 simulated hours (§15.1), from scratch
# (init_from=null) or initialised from the Sarsa keepers of 3v2 20x20 after 40 h (init_from=3v2:40: the
# source run, same seed and settings, is trained first into each job's source/ folder) through the S7
# mapping: each 4v3 variable takes the weights and tile width of its 3v2 variable, pass to the 3rd
# closest takes pass to the 2nd closest, weights x 13/19. Keeper 4 starts from keeper 3's weights.
defaults:
  - override /hydra/launcher: local
  - override /algorithm: sarsa
  - override /task: 4v3

hydra:
  sweeper:
    params:
      init_from: null,3v2:40
      seed: range(5)

budget:
  sim_hours: 50
