"""The benchmark policies the compiled loop runs itself (spec §11): their codes and kernels.

``engine.advance(world, policy)`` takes one of the codes below. With ``POLICY_EXTERNAL`` the loop
stops at every keeper decision and an agent outside the simulator answers; with a native code the
keepers decide inside the loop, and fields stop only at episode ends. The hand-coded policy's three
parameters are slots of the parameter array (``params.HC_*``, written by ``params.build``). The agent
classes that wrap these kernels for the other interfaces are in ``keepaway_bench.algorithms.baselines``.
"""

from __future__ import annotations

from .kernel import kernel
from .params import HC_DIST_WEIGHT, HC_HOLD_DISTANCE, HC_HOLD_SCORE
from .world import RNG_POLICY, randint

POLICY_EXTERNAL = 0
POLICY_RANDOM = 1
POLICY_ALWAYS_HOLD = 2
POLICY_HANDCODED = 3
NATIVE_POLICIES = (POLICY_RANDOM, POLICY_ALWAYS_HOLD, POLICY_HANDCODED)


@kernel
def handcoded_action(s, n, m, hold_distance, dist_weight, hold_score):
    """HandCodedAgent::handCoded (§11): hold unless a teammate's lane scores above hold_score."""
    if s[n] > hold_distance:  # d(K1, T1)
        return 0
    best = 0
    best_score = hold_score
    for i in range(1, n):  # action i passes to K(i+1)
        score = dist_weight * s[2 * n + 2 * m - 2 + i] + s[3 * n + 2 * m - 3 + i]  # minD, minA
        if score > best_score:
            best = i
            best_score = score
    return best


@kernel
def native_action(prm, policy, rng, b, s, n, m):
    """The action of native policy ``policy`` for state vector ``s`` on field b (§11): a uniform draw
    from the field's policy stream, the hand-coded rule with prm's HC_* parameters, or hold."""
    if policy == POLICY_RANDOM:
        return randint(rng, b, RNG_POLICY, n)
    if policy == POLICY_HANDCODED:
        return handcoded_action(s, n, m, prm[HC_HOLD_DISTANCE], prm[HC_DIST_WEIGHT], prm[HC_HOLD_SCORE])
    return 0
