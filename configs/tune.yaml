# keepaway-bench tune: the tuning sweep of the hand-coded keepers for one configuration (spec §11).
#   keepaway-bench tune task.perception=full        one configuration
#   keepaway-bench tune -m +study=handcoded_tuning  the study's configurations in parallel
defaults:
  - tune_schema
  - task: 3v2
  - _self_

grid:                 # step 1: 7 x 7 x 7 = 343 settings
  hold_distance: [3, 4, 5, 6, 7, 8, 10]   # m
  dist_weight: [1, 2, 3, 4, 5, 6, 8]
  hold_score: [45, 60, 75, 90, 105, 120, 150]
screen_episodes: 1000 # step 2: every setting on the same 1000 episodes (common random numbers)
top: 5                # step 3: the 5 best settings ...
select_episodes: 5000 #   ... on 5000 fresh episodes each; the best mean is selected
final_episodes: 10000 # step 4: the selected setting on 10 000 independent episodes
fields: null          # each stage's episodes split over this many fields (see-phase draws), the same for every
                      # setting; null: 20, or the smallest stage's episodes if fewer
seed: 0
out: null             # tune folder; default outputs/tune/<task id>/<perception>/<date>_<time>
progress: true
