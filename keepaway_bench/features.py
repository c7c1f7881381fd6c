"""The keepaway state variables by name (spec §10): names, the groups of §10's table, the input
subsets of the state-variable study (§15.2 S4) and the transfer mapping between team sizes (§15.2 S7).

The compiled kernels that compute the vector are in ``keepaway_bench.sim.state_vector``.
"""

from __future__ import annotations

import numpy as np
from .sim.state_vector import state_vector
from .task import ConfigError


def feature_names(n: int, m: int) -> list[str]:
    """Human-readable names of the state variables in order (§10)."""
    names = ["d(K1,C)"]
    names += [f"d(K1,K{i})" for i in range(2, n + 1)]
    names += [f"d(K1,T{j})" for j in range(1, m + 1)]
    names += [f"d(K{i},C)" for i in range(2, n + 1)]
    names += [f"d(T{j},C)" for j in range(1, m + 1)]
    names += [f"minD(K{i})" for i in range(2, n + 1)]
    names += [f"minA(K{i})" for i in range(2, n + 1)]
    return names


def feature_groups(n: int, m: int) -> dict[str, list[int]]:
    """The 7 groups of state variables of §10's table, by name, with their indices (spec §15.2 S4)."""
    k, t = list(range(n - 1)), list(range(m))
    return {"k1_center": [0],
            "k1_keepers": [1 + i for i in k],
            "k1_takers": [n + j for j in t],
            "keepers_center": [n + m + i for i in k],
            "takers_center": [2 * n + m - 1 + j for j in t],
            "lane_dist": [2 * n + 2 * m - 1 + i for i in k],
            "lane_angle": [3 * n + 2 * m - 2 + i for i in k]}


def transfer_variable_map(source: tuple[int, int], target: tuple[int, int]) -> np.ndarray:
    """Spec §15.2 S7: for each state variable of the target task (n, m), the source task's variable of
    the same group whose weights it takes; the index within a group is min(index, the source group's
    last index) (K4 -> K3, T3 -> T2)."""
    src, tgt = feature_groups(*source), feature_groups(*target)
    out = np.zeros(4 * target[0] + 2 * target[1] - 3, dtype=np.int64)
    for name, indices in tgt.items():
        for i, v in enumerate(indices):
            out[v] = src[name][min(i, len(src[name]) - 1)]
    return out


RANDOM_INPUT = -1  # an input of select_state_vars that is an irrelevant variable drawn at every decision


def select_state_vars(n: int, m: int, spec: str) -> np.ndarray:
    """The inputs of a learner's state-variable subset (spec §15.2 S4), as indices into the §10 vector,
    RANDOM_INPUT for an irrelevant variable: ``all``; ``handcoded5`` (the hand-coded policy's d(K1,T1),
    minD(Ki), minA(Ki): 1 + 2(n - 1) variables); ``drop:<group>`` (all but one group of
    :func:`feature_groups`); ``all+rand<k>`` (all and k irrelevant variables)."""
    groups = feature_groups(n, m)
    everything = list(range(4 * n + 2 * m - 3))
    allowed = f"all, handcoded5, drop:<group> ({', '.join(groups)}), all+rand<k> (k >= 1)"
    if spec == "all":
        inputs = everything
    elif spec == "handcoded5":
        inputs = [n] + groups["lane_dist"] + groups["lane_angle"]
    elif isinstance(spec, str) and spec.startswith("drop:") and spec[5:] in groups:
        inputs = [i for i in everything if i not in groups[spec[5:]]]
    elif isinstance(spec, str) and spec.startswith("all+rand") and spec[8:].isdigit() and int(spec[8:]) >= 1:
        inputs = everything + [RANDOM_INPUT] * int(spec[8:])
    else:
        raise ConfigError(f"state_vars: {spec!r} is not allowed; allowed: {allowed}")
    return np.array(inputs, dtype=np.int64)


def state_of_positions(keepers: np.ndarray, takers: np.ndarray, k: int = 0) -> np.ndarray:
    """State vector of keeper k for given true positions (full perception); for tests and tools."""
    keepers = np.asarray(keepers, dtype=np.float64)
    takers = np.asarray(takers, dtype=np.float64)
    n, m = len(keepers), len(takers)
    pl = np.zeros((n + m, 6))
    pl[:n, :2] = keepers
    pl[n:, :2] = takers
    out = np.zeros(4 * n + 2 * m - 3)
    order = np.zeros(n + m, dtype=np.int64)
    ok = state_vector(pl, np.zeros((n + m + 1, 2), dtype=np.int64), k, n, m, out, order)
    if not ok:
        raise ValueError("state vector unavailable: a player is not usable")
    return out
