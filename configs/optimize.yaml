# keepaway-bench optimize: an Optuna search over one learner's settings (docs/training.md, "Searching a
# learner's settings"). Every trial is a train run of this config with the settings the sampler picks.
#   keepaway-bench optimize algorithm=dqn trials=16 budget.sim_hours=10
defaults:
  - optimize_schema
  - task: 3v2
  - algorithm: dqn
  - _self_

trials: 20            # trials in all; a search resumed (the same out=) runs the ones still missing
search: null          # the search space: null = configs/search_space/<algorithm>.yaml; or a YAML file of the same form
budget:
  sim_hours: 10.0     # each trial's training budget (simulated hours)
  episodes: null
seed: 100             # every trial's training seed (and evaluation fields); outside the studies' range(5),
                      # so a tuned setting is not scored on the seeds it was picked on
eval_every_sim_hours: 2.0  # a frozen evaluation every N simulated hours: the pruner's steps; the last one
                           # (at the budget) is the trial's value
eval_episodes: 100    # episodes per frozen evaluation ...
eval_fields: null     # ... on this many fields (null: 20, or eval_episodes if fewer)
sampler:
  startup_trials: 5   # TPE's random trials before it models (TPESampler's n_startup_trials: Optuna's
                      # default 10 is half of a search of 20 trials)
pruner:
  startup_trials: 5   # the median pruner prunes nothing before this many trials have finished (MedianPruner's
                      # n_startup_trials, Optuna's default)
  warmup_evals: 1     # ... nor within a trial's first N evaluations (Optuna's n_warmup_steps)
out: null             # the search folder; default outputs/optimize/<task id>/<algorithm>/<date>_<time>;
                      # an existing one goes on (study.db: Optuna's SQLite storage)
progress: true
