"""The keepaway state variables, 4n + 2m - 3 values from one keeper's beliefs (spec §10).

Order (0-based): d(K1,C); d(K1,Ki) i=2..n; d(K1,Tj) j=1..m; d(Ki,C); d(Tj,C);
min_j d(Ki,Tj); min_j ang(Ki,K1,Tj). K1 is the deciding keeper (§17, Q7); the other keepers
and the takers are sorted by increasing believed distance from K1, ties to the lower number.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .sim.geom import angle_between, norm
from .sim.skills import usable
from .task import ConfigError


@njit(cache=True, error_model="numpy")
def sort_by_distance(pl, k, first, count, exclude, out):
    """Indices of [first, first+count) minus exclude into out, by distance from player k (stable)."""
    c = 0
    for q in range(first, first + count):
        if q == exclude:
            continue
        d = norm(pl[q, 0] - pl[k, 0], pl[q, 1] - pl[k, 1])
        i = c
        while i > 0:
            p = out[i - 1]
            if norm(pl[p, 0] - pl[k, 0], pl[p, 1] - pl[k, 1]) > d:
                out[i] = p
                i -= 1
            else:
                break
        out[i] = q
        c += 1
    return c


@njit(cache=True, error_model="numpy")
def state_vector(pl, age, k, n, m, out, order):
    """Fill out (4n+2m-3,) with keeper k's state variables; False if a player is not usable (§10).

    order (n + m,) receives the ordering: order[0] = k, order[1..n-1] the other keepers,
    order[n..n+m-1] the takers.
    """
    for q in range(n + m):
        if q != k and not usable(age, q):
            return False
    order[0] = k
    sort_by_distance(pl, k, 0, n, k, order[1:n])
    sort_by_distance(pl, k, n, m, -1, order[n:n + m])
    x1, y1 = pl[k, 0], pl[k, 1]
    out[0] = norm(x1, y1)
    for i in range(1, n):
        q = order[i]
        out[i] = norm(pl[q, 0] - x1, pl[q, 1] - y1)
        out[n + m + i - 1] = norm(pl[q, 0], pl[q, 1])
    for j in range(m):
        q = order[n + j]
        out[n + j] = norm(pl[q, 0] - x1, pl[q, 1] - y1)
        out[2 * n + m - 1 + j] = norm(pl[q, 0], pl[q, 1])
    for i in range(1, n):
        q = order[i]
        dmin = math.inf
        amin = math.inf
        for j in range(m):
            t = order[n + j]
            d = norm(pl[q, 0] - pl[t, 0], pl[q, 1] - pl[t, 1])
            if d < dmin:
                dmin = d
            a = angle_between(pl[q, 0], pl[q, 1], x1, y1, pl[t, 0], pl[t, 1])
            if a < amin:
                amin = a
        out[2 * n + 2 * m - 2 + i] = dmin
        out[3 * n + 2 * m - 3 + i] = amin
    return True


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
