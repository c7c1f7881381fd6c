# The hand-coded keepers (spec §11) with parameters chosen per configuration by the project's tuning sweep
# ("hand-coded, tuned by keepaway-bench sweep"). Each line is the `selected` of a tune folder: the default
# configuration (modern, version 1) under results/v1/study/handcoded_tuning/ (results/v1/README.md gives the
# commands), classic / version 0 (the default before issue 16) under results/study/handcoded_tuning/
# (results/study/README.md); `keepaway-bench tune` prints the line.
name: handcoded_tuned
params:
  3v2-20x20/modern/full/v1: {hold_distance: 3, dist_weight: 5, hold_score: 75}  # results/v1/study/handcoded_tuning/0
  3v2-20x20/modern/unrestricted/v1: {hold_distance: 4, dist_weight: 5, hold_score: 90}  # results/v1/study/handcoded_tuning/1
  3v2-20x20/modern/narrow/v1: {hold_distance: 6, dist_weight: 4, hold_score: 45}  # results/v1/study/handcoded_tuning/2
  3v2-20x20/classic/full: {hold_distance: 4, dist_weight: 8, hold_score: 120}  # results/study/handcoded_tuning/0
  3v2-20x20/classic/unrestricted: {hold_distance: 3, dist_weight: 5, hold_score: 75}  # results/study/handcoded_tuning/1
  3v2-20x20/classic/narrow: {hold_distance: 5, dist_weight: 4, hold_score: 45}  # results/study/handcoded_tuning/2
