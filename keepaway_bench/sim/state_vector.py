"""The keepaway state vector, 4n + 2m - 3 values from one keeper's beliefs, as numba kernels (spec §10).

Order (0-based): d(K1,C); d(K1,Ki) i=2..n; d(K1,Tj) j=1..m; d(Ki,C); d(Tj,C);
min_j d(Ki,Tj); min_j ang(Ki,K1,Tj). K1 is the deciding keeper (§17, Q7); the other keepers
and the takers are sorted by increasing believed distance from K1, ties to the lower number.
The variables' names and groups are in ``keepaway_bench.features``.
"""

import math


from .geom import angle_between, norm
from .kernel import kernel
from .skills import usable


@kernel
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


@kernel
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
