# keepaway-bench eval: run a benchmark policy (or a saved agent) for a number of episodes.
defaults:
  - eval_schema
  - task: 3v2
  - algorithm: handcoded
  - _self_

episodes: 1000
fields: null     # the episodes are split evenly over this many fields (see-phase draws, spec §7.2); null: 20,
                 # or the episodes if fewer. The interval is a t interval over the field means (docs/evaluation.md)
seed: 0
out: null        # run folder; default outputs/eval/<task id>/<algorithm>/<date>_<time>
run: null        # a train run folder: evaluate its saved agents frozen (its task and algorithm; evaluation fields)
progress: true
native: true     # benchmark policies run inside the compiled loop (same decisions, no Python per step)
