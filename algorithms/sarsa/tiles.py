"""Single-variable tile coding with a collision-free hashed memory (spec §12.1).

Each state variable v is tiled on its own with T tilings (32 by default): x = s_v / w_v, q = floor(T x),
and tiling j's active tile is c_j = q - ((q - j) mod T) (floor-mod, as in tiles2.cc). A tile (c_j, j, v)
is hashed to a slot of a table (a power of two >= ``memory // n_actions`` slots, of which at most
``memory // n_actions`` are used); the slot holds one weight per action, so the tuple (c_j, j, action, v)
names exactly one of at most ``memory`` weights and weights are never shared between actions or
variables. Distinct tiles get distinct slots (open addressing with a stored key,
like upstream's "safe" collision table); when the table is full, :func:`active_tiles` fails and the
run must stop.
"""

from __future__ import annotations

import math

import numpy as np

from keepaway_bench.sim.kernel import learner_kernel
from keepaway_bench.sim.world import mix64
from keepaway_bench.task import ConfigError, TaskSpec

EMPTY = 0
_S32 = np.uint64(32)
_KEY_OFFSET = 1 << 24  # c_j + offset > 0 for |c_j| < 2^24 (distances / width, times 32)


@learner_kernel
def tile_key(c, j, v):
    """A positive int64 naming tile c of tiling j (< 64) of variable v (< 64)."""
    return ((c + _KEY_OFFSET) * 64 + j) * 64 + v + 1


@learner_kernel
def slot_of(table, key, hash_seed, used, insert=True):
    """The table slot of ``key``, inserted if new (double hashing; the slot count is a power of 2).
    used (2,) = (tiles stored, capacity); -1 if the key is new and the capacity is reached, or if it
    is new and ``insert`` is False (a frozen learner only reads: a new tile's weights are 0)."""
    size = table.shape[0]
    h = mix64(np.uint64(key) ^ hash_seed)
    slot = np.int64(h & np.uint64(size - 1))
    step = np.int64((h >> _S32) & np.uint64(size - 1)) | 1  # odd: the probe visits every slot
    for _ in range(size):
        k = table[slot]
        if k == key:
            return slot
        if k == EMPTY:
            if not insert or used[0] >= used[1]:
                return -1
            table[slot] = key
            used[0] += 1
            return slot
        slot = (slot + step) & (size - 1)
    return -1


NO_TILE = np.iinfo(np.int64).min  # a tile coordinate no state has: an empty entry of a learner's tile cache


@learner_kernel
def active_tiles(s, widths, tilings, table, hash_seed, used, out, insert=True, cache=None):
    """Fill out (V * tilings,) with the slots of the active tiles of state s; False if memory is full.
    ``insert`` False (a frozen learner): a tile not in the table gets slot -1 (weights 0) and the
    table is not changed, so learners that share a table read it in any order with the same result.

    ``cache`` (V * tilings,): the tile coordinate c of each entry of ``out`` from the learner's previous
    call (NO_TILE: none). A stored tile never moves (slots are only added), so where c is unchanged and
    out holds a slot, that slot is the answer without hashing; between two decisions a variable that moves
    by d tile widths / tilings changes only d of its tilings' tiles. The same slots as without it."""
    for v in range(s.shape[0]):
        q = np.int64(math.floor(tilings * (s[v] / widths[v])))
        for j in range(tilings):
            c = q - ((q - j) % tilings)
            i = v * tilings + j
            if cache is not None and cache[i] == c and out[i] >= 0:
                continue
            slot = slot_of(table, tile_key(c, j, v), hash_seed, used, insert)
            if slot < 0 and insert:
                return False
            out[i] = slot
            if cache is not None:
                cache[i] = c
    return True


@learner_kernel
def copy_tiles(src_table, src_theta, a_src, dst_table, dst_theta, a_dst, hash_seed, used, var_map, scale):
    """Spec §15.2 S7: every stored tile (c, j, v) of the source becomes tile (c, j, v') of each target
    variable v' with var_map[v'] == v (same coordinate and tiling), and target action a takes the
    source's action min(a, a_src - 1), scaled by ``scale``. False if the target memory fills up."""
    for slot in range(src_table.shape[0]):
        key = src_table[slot]
        if key == EMPTY:
            continue
        k = key - 1  # tile_key's inverse
        v = k % 64
        j = (k // 64) % 64
        c = k // 4096 - _KEY_OFFSET
        for vt in range(var_map.shape[0]):
            if var_map[vt] != v:
                continue
            t = slot_of(dst_table, tile_key(c, j, vt), hash_seed, used)
            if t < 0:
                return False
            for a in range(a_dst):
                dst_theta[t * a_dst + a] = scale * src_theta[slot * a_src + min(a, a_src - 1)]
    return True


def tile_widths(task: TaskSpec, rule: str | list = "keepaway06") -> np.ndarray:
    """Tile widths of the 4n+2m-3 state variables (§12.1), in the §10 order.

    ``keepaway06`` reproduces upstream's C++ integer division (the default); ``linear`` uses real
    division; a list gives the widths explicitly.
    """
    n, m = task.keepers, task.takers
    if isinstance(rule, (list, tuple, np.ndarray)):
        w = np.asarray(rule, dtype=np.float64)
        if w.shape != (task.n_features,) or not np.all(np.isfinite(w)) or np.any(w <= 0):
            raise ConfigError(f"tile_widths: {list(rule)!r} is not allowed; expected {task.n_features} positive numbers")
        return w
    if rule not in ("keepaway06", "linear"):
        raise ConfigError(f"tile_widths: {rule!r} is unknown; allowed: keepaway06, linear, or a list of widths")

    def div(a: int, b: int) -> float:
        return float(math.trunc(a / b)) if rule == "keepaway06" else a / b  # C++ int division truncates to 0

    keeper = [2.0 + div(i - 1, n - 2) for i in range(1, n)]
    taker = [3.0 + div(j - 1, m - 1) for j in range(m)]
    widths = [2.0] + keeper + taker + keeper + [3.0] * m + [4.0] * (n - 1) + [10.0] * (n - 1)
    return np.array(widths, dtype=np.float64)
