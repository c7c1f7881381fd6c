"""How often a simulated cycle calls each of the C library's costly functions, and from where (issue 18):
`python benchmarks/count_calls.py [perception=full] [cycles=3000] [task=3v2] [top=20]`.

Runs one field of hand-coded keepers with every kernel as plain Python (NUMBA_DISABLE_JIT=1, in a child
process; about a minute per 3,000 cycles) and with the ``math`` module of the simulator's modules replaced
by one that counts sqrt, sin, cos, atan2, log, exp and asin by the calling function (and, for atan2 and
sqrt, which reach the library through geom.direction and geom.norm, by its caller). Prints calls per
cycle. The counts are those of the compiled code, which runs the same functions on the same numbers;
LLVM may merge a cos and a sin of the same angle into one sincos.
"""

from __future__ import annotations

import os
import subprocess
import sys

from keepaway_bench.bench import SCALING_TASKS
from keepaway_bench.options import choice_option, int_option, parse_options
from keepaway_bench.task import PERCEPTIONS, ConfigError

TASKS = SCALING_TASKS

RUNNER = '''
import collections, math, sys, types
from keepaway_bench.sim import behaviours, engine, geom, perception, physics, referee, skills, state_vector
from keepaway_bench.task import TaskSpec
from keepaway_bench.sim.world import World, field_seeds, CYCLE
from keepaway_bench.sim.native_policy import POLICY_HANDCODED
COUNTED = ("sqrt", "sin", "cos", "atan2", "log", "exp", "asin")
VIA_HELPER = {"sqrt": "norm", "atan2": "direction", "sin": "unit_vector", "cos": "unit_vector"}
calls = collections.Counter()
counting = types.ModuleType("math")
for name in dir(math):
    setattr(counting, name, getattr(math, name))
def counted(name):
    f = getattr(math, name)
    def call(*args):
        frame = sys._getframe(1)
        caller = frame.f_code.co_name
        if caller == VIA_HELPER.get(name):
            caller = f"{frame.f_back.f_code.co_name} (via {caller})"
        calls[(name, caller)] += 1
        return f(*args)
    return call
for name in COUNTED:
    setattr(counting, name, counted(name))
for module in (behaviours, engine, geom, perception, physics, referee, skills, state_vector):
    if hasattr(module, "math"):
        module.math = counting
mode, cycles, top, n, m, L, W = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4]), int(sys.argv[5]), float(sys.argv[6]), float(sys.argv[7])
w = World(TaskSpec(perception=mode, keepers=n, takers=m, length=L, width=W), field_seeds(0, 1))
engine.reset(w)
while int(w.fi[0, CYCLE]) < cycles:
    engine.advance(w, POLICY_HANDCODED, until=cycles)
done = int(w.fi[0, CYCLE])
totals = collections.Counter()
for (name, _), c in calls.items():
    totals[name] += c
print(f"{mode}: calls per cycle over {done:,} cycles: " + ", ".join(f"{k} {totals[k] / done:.1f}" for k in COUNTED))
for (name, caller), c in calls.most_common(top):
    print(f"  {name:6s} {caller:48s} {c / done:8.2f}")
'''


def main(args: list[str]) -> int:
    try:
        opts = parse_options(args, {"perception": "full", "cycles": "3000", "task": "3v2", "top": "20"}, "count_calls")
        choice_option("count_calls", "perception", opts["perception"], PERCEPTIONS)
        choice_option("count_calls", "task", opts["task"], TASKS)
        cycles = int_option("count_calls", "cycles", opts["cycles"], lo=1)
        top = int_option("count_calls", "top", opts["top"], lo=1)
    except ConfigError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    env = {**os.environ, "NUMBA_DISABLE_JIT": "1"}
    out = subprocess.run([sys.executable, "-W", "ignore", "-c", RUNNER, opts["perception"], str(cycles), str(top),
                          *map(str, TASKS[opts["task"]])], env=env, capture_output=True, text=True)
    if out.returncode != 0:
        print(f"error: count_calls: the run failed: {out.stderr.strip().splitlines()[-1:]}", file=sys.stderr)
        return 2
    print(out.stdout, end="")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
