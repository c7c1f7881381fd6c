# @package _global_
# physics_transfer (beyond AB05): how much of a learned policy is the physics model? Sarsa and the best
# framework learner of the learners study (torchrl_ppo) are trained under each physics backend
# (task.physics: rcss, the soccer server's step; pymunk, rigid contacts in Chipmunk, docs/physics.md),
# 5 seeds x 40 simulated hours, 3v2 20x20 with full perception (the learners study's task, so that
# perception noise does not hide the physics), then each trained run is evaluated frozen under both:
#   keepaway-bench train -m +study=physics_transfer hydra.sweep.dir=results/v1/study/physics_transfer/train
#   keepaway-bench eval -m +study=physics_transfer_eval hydra.sweep.dir=results/v1/study/physics_transfer/frozen
# and the benchmark policies under both backends:
#   keepaway-bench eval -m +study=benchmarks task.perception=full task.physics=rcss,pymunk
#       hydra.sweep.dir=results/v1/study/physics_transfer/benchmarks
# results/v1/study/physics_transfer (the default profile and version; docs/studies.md).
defaults:
  - override /hydra/launcher: local

hydra:
  sweeper:
    params:
      algorithm: sarsa,torchrl_ppo
      task.physics: rcss,pymunk
      seed: range(5)

task:
  perception: full

budget:
  sim_hours: 40
