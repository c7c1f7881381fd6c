# @package _global_
# compare (beyond AB05): the learners study at a smaller budget, each trial ending with a frozen evaluation of
# its final agents (greedy, no learning, 1000 episodes on the evaluation fields; evaluations.parquet, the
# leaderboard's "<learner> (frozen eval)" rows).
#   keepaway-bench train -m +study=compare
#   keepaway-bench eval -m +study=benchmarks task.perception=full seed=0,1,2 episodes=1000   # the benchmark policies
#   keepaway-bench leaderboard <the two sweep folders>
# 3v2 20x20 (the default task), full perception, 3 seeds x 10 simulated hours per learner.
defaults:
  - learners

hydra:
  sweeper:
    params:
      seed: range(3)

budget:
  sim_hours: 10

eval_every_sim_hours: 10
eval_episodes: 1000
