# The hand-coded keepers (spec §11) with parameters chosen per configuration by the project's tuning sweep
# ("hand-coded, tuned by keepaway-bench sweep"). Each line is the `selected` of a tune folder under
# results/study/handcoded_tuning/ (results/study/README.md gives the command); `keepaway-bench tune` prints the line.
# The lines below were tuned under profile classic, version 0 (the default then); the default task
# (modern, version 1) has none yet.
name: handcoded_tuned
params:
  3v2-20x20/classic/full: {hold_distance: 4, dist_weight: 8, hold_score: 120}  # results/study/handcoded_tuning/0
  3v2-20x20/classic/unrestricted: {hold_distance: 3, dist_weight: 5, hold_score: 75}  # results/study/handcoded_tuning/1
  3v2-20x20/classic/narrow: {hold_distance: 5, dist_weight: 4, hold_score: 45}  # results/study/handcoded_tuning/2
