# SB3 DQN (configs/algorithm/dqn.yaml) with the settings keepaway-bench optimize found on 3v2 20x20 full
# (modern, version 1): the best of 16 trials (TPE, median pruner) of 10 simulated hours each, seed 100,
# trial 6 of results/v1/study/optimize/dqn (its frozen evaluation after 10 h: 23.39 s), made with
#   keepaway-bench optimize algorithm=dqn task.perception=full trials=16 budget.sim_hours=10 out=results/v1/study/optimize/dqn
# The search space is configs/search_space/dqn.yaml; gradient_steps was not searched (dqn.yaml's).
# target_update_interval 1 copies the online network into the target network at every update.
name: dqn
learning_rate: 0.00020438179122452682
buffer_size: 100000
learning_starts: 5000
batch_size: 128
gamma: 0.99
train_freq: 16
gradient_steps: 1
target_update_interval: 1
exploration_decisions: 50000
exploration_final_eps: 0.126944521360781
net_arch: [256, 256]
