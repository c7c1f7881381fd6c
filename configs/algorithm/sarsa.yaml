# Tile-coding SMDP Sarsa(lambda), spec §12 (learning-code-0.1 LinearSarsaAgent, keepaway-0.6 defaults)
name: sarsa
alpha: 0.125          # step size, split over the active tiles of an action (416 in 3v2)
gamma: 1.0            # the only value upstream supports
lam: 0.0              # lambda; traces decay only at the keeper's own decisions
epsilon: 0.01         # exploration
trace_cutoff: 0.01    # traces below this are dropped
max_traces: 100000    # a full trace list raises the cutoff by 10% until there is room
memory: 1048576       # 2^20 weights per keeper; a full memory stops the run (§12.1)
tilings: 32           # per state variable
tile_widths: keepaway06  # keepaway06 (upstream integer division) | linear | a list of widths
learning: true        # false: greedy actions, no updates
state_vars: all       # inputs (§15.2 S4): all | handcoded5 | drop:<group> | all+rand<k>; groups: k1_center,
                      # k1_keepers, k1_takers, keepers_center, takers_center, lane_dist, lane_angle
random_range: null    # all+rand<k>: irrelevant inputs drawn U(0, random_range) each decision; null: region length
