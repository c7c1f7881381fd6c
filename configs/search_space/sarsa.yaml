# keepaway-bench optimize: the search space of sarsa (configs/algorithm/sarsa.yaml, spec §12).
# Source: no published search; the spec's defaults (§12.2, appendix A.5: alpha 0.125, lambda 0, epsilon
# 0.01) with a range of 4-10x around each, and lambda above 0 (AB05's abstract mentions a variable lambda,
# spec §12.2's notes).
# Each entry: float: [low, high] | int: [low, high] (with log: true for a log scale) | choices: [...].
alpha: {float: [0.02, 0.5], log: true}
lam: {choices: [0.0, 0.25, 0.5, 0.75]}
epsilon: {float: [0.001, 0.1], log: true}
