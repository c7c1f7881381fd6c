"""Speed report: simulated cycles per second (spec §14.2 throughput; docs/speed.md).

3v2 20x20, the default task (TaskSpec(): modern physics, version 1), hand-coded keepers (native policy path), for each perception mode (§7.1):
  * B = 1 field on one core;
  * a batch of B fields spread over all cores (numba prange);
  * the cost of one cycle relative to `full` perception (B = 1);
  * the first-call compile time, measured in a fresh process with an empty numba cache;
  * with physics=pymunk (in the default list), the same for the pymunk backend (task.physics=pymunk,
    docs/physics.md), over ``pymunk_cycles`` cycles: its pymunk step runs in Python, one field after
    another, so a batch gains only in the compiled part.
"""

from __future__ import annotations

import os
import platform
import subprocess
import sys
import tempfile
import time

import numba
import numpy as np

from .options import parse_options
from .sim import engine
from .sim.native_policy import POLICY_HANDCODED
from .sim.world import CYCLE, World, field_seeds
from .task import PERCEPTIONS, PHYSICS_BACKENDS, ConfigError, TaskSpec

# the tasks of the paper's scaling study, (keepers, takers, length, width), for the benchmark scripts
SCALING_TASKS = {"3v2": (3, 2, 20.0, 20.0), "4v3": (4, 3, 30.0, 30.0), "5v4": (5, 4, 35.0, 35.0)}

_COMPILE_SNIPPET = (
    "import time; t0 = time.time();"
    "from keepaway_bench.task import TaskSpec; from keepaway_bench.sim import engine;"
    "from keepaway_bench.sim.world import World, field_seeds;"
    "from keepaway_bench.sim.native_policy import POLICY_HANDCODED;"
    "w = World(TaskSpec(perception='full'), field_seeds(0, 1)); engine.reset(w); engine.advance(w, POLICY_HANDCODED);"
    "print(time.time() - t0)"
)


def compile_seconds() -> float:
    """Import + first advance in a new process whose numba cache is empty."""
    with tempfile.TemporaryDirectory() as d:
        env = dict(os.environ, NUMBA_CACHE_DIR=d)
        out = subprocess.run([sys.executable, "-c", _COMPILE_SNIPPET], env=env, capture_output=True, text=True,
                             check=True)
        return float(out.stdout.strip().splitlines()[-1])


def cycles_per_second(task: TaskSpec, batch: int, cycles: int, parallel: bool, seed: int = 0) -> float:
    """Run fields until together they simulated at least ``cycles``; return cycles per wall second."""
    w = World(task, field_seeds(seed, batch))
    engine.reset(w)
    engine.advance(w, POLICY_HANDCODED, parallel=parallel)  # compile / load outside the timing
    start = int(w.fi[:, CYCLE].sum())
    t0 = time.perf_counter()
    while int(w.fi[:, CYCLE].sum()) - start < cycles:
        engine.advance(w, POLICY_HANDCODED, parallel=parallel)
    return (int(w.fi[:, CYCLE].sum()) - start) / (time.perf_counter() - t0)


def main(args: list[str]) -> int:
    opts = parse_options(args, {"cycles": "300000", "batch": "64", "compile": "true",
                                "perception": ",".join(PERCEPTIONS), "physics": ",".join(PHYSICS_BACKENDS),
                                "pymunk_cycles": "60000"}, "bench")
    counts = {}
    for name in ("cycles", "batch", "pymunk_cycles"):
        try:
            counts[name] = int(opts[name])
        except ValueError:
            counts[name] = 0
        if counts[name] < 1:
            raise ConfigError(f"bench: {name}: {opts[name]!r} is not allowed; allowed: integers >= 1")
    batch = counts["batch"]
    modes = opts["perception"].split(",")
    for mode in modes:
        if mode not in PERCEPTIONS:
            raise ConfigError(f"bench: perception={mode!r} is unknown; allowed: {', '.join(PERCEPTIONS)} "
                              "(comma-separated)")
    backends = opts["physics"].split(",")
    for physics in backends:
        if physics not in PHYSICS_BACKENDS:
            raise ConfigError(f"bench: physics={physics!r} is unknown; allowed: {', '.join(PHYSICS_BACKENDS)} "
                              "(comma-separated)")
    base = TaskSpec()
    threads = numba.config.NUMBA_NUM_THREADS
    print(f"keepaway-bench speed report: {base.task_id}/{base.profile}, hand-coded keepers")
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
          f"numba {numba.__version__} ({threads} threads), numpy {np.__version__}")
    if opts["compile"].lower() in ("1", "true", "yes"):
        print(f"first call (import + compile, empty cache): {compile_seconds():.1f} s")
    one: dict[tuple[str, str], float] = {}
    for physics in backends:
        cycles = counts["pymunk_cycles" if physics == "pymunk" else "cycles"]
        for mode in modes:
            task = TaskSpec(perception=mode, physics=physics)
            one[physics, mode] = cycles_per_second(task, 1, cycles, parallel=False)
            many = cycles_per_second(task, batch, cycles * 2, parallel=True)
            line = (f"{task.name}: B=1, one core {one[physics, mode]:,.0f} cycles/s; "
                    f"B={batch}, {threads} threads {many:,.0f} cycles/s")
            if (physics, "full") in one and mode != "full":
                line += f"; {one[physics, 'full'] / one[physics, mode]:.2f}x the cost of a full-perception cycle"
            if physics != "rcss" and ("rcss", mode) in one:
                line += f"; {one['rcss', mode] / one[physics, mode]:.1f}x the cost of an rcss cycle"
            print(line)
    return 0
