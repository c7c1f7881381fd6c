# @package _global_
# S3 field_size (spec §15.2): does the approach carry over to other region sizes?
#   keepaway-bench train -m +study=field_size
# Protocol §15.1: Sarsa, 3v2 on square regions of 15, 20 and 25 m, 5 seeds x 40 simulated hours, the default
# profile and version (results/study/field_size and R5, spec §16, are the classic profile: task.profile=classic
# task.version=0).
defaults:
  - override /hydra/launcher: local
  - override /algorithm: sarsa

hydra:
  sweeper:
    params:
      task.length: 15,20,25
      seed: range(5)

task:
  width: ${task.length}   # square regions

budget:
  sim_hours: 40
