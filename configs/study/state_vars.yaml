# @package _global_
# S4 state_vars (spec §15.2): which inputs matter?  keepaway-bench train -m +study=state_vars
# Sarsa (§12) on the default configuration 3v2 20x20 unrestricted (results/study/state_vars: task.profile=classic
# task.version=0, the default then), 5 seeds x 40 simulated hours
# (§15.1) per input set: all 13 variables; the hand-coded policy's 5; all but one of the 7 groups of §10;
# all plus 2 or 5 irrelevant variables drawn U(0, L) at every decision (tile width 3).
defaults:
  - override /hydra/launcher: local
  - override /algorithm: sarsa

hydra:
  sweeper:
    params:
      algorithm.state_vars: all,handcoded5,drop:k1_center,drop:k1_keepers,drop:k1_takers,drop:keepers_center,drop:takers_center,drop:lane_dist,drop:lane_angle,all+rand2,all+rand5
      seed: range(5)

budget:
  sim_hours: 40
