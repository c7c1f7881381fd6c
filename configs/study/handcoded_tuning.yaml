# @package _global_
# S2 benchmarks, the tuned hand-coded keepers (spec §11, §15.2): the project's tuning sweep for each
# perception mode of 3v2 20x20 (the default task; results/study/handcoded_tuning: task.profile=classic task.version=0)
# (343 settings x 1000 episodes, the 5 best x 5000, the selected
# one x 10 000).  keepaway-bench tune -m +study=handcoded_tuning
# Other configurations: e.g. keepaway-bench tune -m task.length=15,25 'task.width=${task.length}'
defaults:
  - override /hydra/launcher: local

hydra:
  sweeper:
    params:
      task.perception: full,unrestricted,narrow
