# keepaway-bench train: train one learner per keeper for a budget of simulated hours (docs/training.md).
defaults:
  - train_schema
  - task: 3v2
  - algorithm: sarsa
  - _self_

budget:
  sim_hours: 40.0   # simulated hours (cycles / 36000, spec §3.2); the paper's 3v2 protocol (§15.1)
  episodes: null    # or a number of episodes; the first budget reached stops the run
agents: null        # independent (one learner per keeper) | shared (one for all keepers); null: the learner's default
teammates: null     # null: every keeper learns. Else keeper 1 learns beside fixed keepers 2..n (§15.2 S6): a benchmark
                    # policy (handcoded, ...), pretrained:<hours> (this config with every keeper learning for <hours>,
                    # trained first into <run>/teammates/, then frozen), or a train run folder (its saved agents, frozen)
init_from: null     # null: learn from scratch. Else start from another task's learners (§15.2 S7 mapping, sarsa): a train
                    # run folder, or <task>:<hours> (this config on configs/task/<task>.yaml's players and region for
                    # <hours>, trained first into <run>/source/); each variable takes its source variable's tile width
seed: 0
out: null           # run folder; default outputs/train/<task id>/<algorithm>/<date>_<time>
progress: true
checkpoint_every_sim_hours: 5.0
resume: null        # a train run folder: continue from its checkpoint (its own config is used)
fused: null         # sarsa: simulator and learners in one numba loop where it runs (task.physics=rcss; same episodes and weights as false); true requires it
eval_every_sim_hours: null  # e.g. 5: frozen evaluation (greedy, no learning) every 5 simulated hours
eval_episodes: 100  # episodes per evaluation, always on the same evaluation fields (evaluations.parquet)
eval_fields: null   # ... split over this many fields (see-phase draws; null: 20, or eval_episodes if fewer);
                    # training itself is one field
logger: none        # none | tensorboard: live curves (episode durations, window mean, frozen evaluations, cycles/s, the learner's own losses) into <run>/tensorboard/
