"""Wall time of one 3v2 Sarsa trial (spec §12, §15.1): `python benchmarks/bench_sarsa.py [sim_hours=40]
[perception=full,unrestricted] [seed=0] [fused=true]`.

Runs `keepaway-bench train` on one core into a temporary folder for each perception mode (``fused=true``:
simulator and learners in one numba loop; ``false``: one Python call per decision) and prints the wall
time, simulated cycles per second, episodes and the last-1000-episode mean.
"""

from __future__ import annotations

import json
import os
import sys
import tempfile
import time

import numba

from keepaway_bench.cli import main as cli
from keepaway_bench.options import parse_options
from keepaway_bench.task import ConfigError, TaskSpec


def main(args: list[str]) -> int:
    try:
        opts = parse_options(args, {"sim_hours": "40", "perception": "full,unrestricted", "seed": "0",
                                    "fused": "true"}, "bench_sarsa")
    except ConfigError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    numba.set_num_threads(1)
    print(f"keepaway-bench sarsa trial: {TaskSpec().task_id}/{TaskSpec().profile} (v{TaskSpec().version}), {opts['sim_hours']} simulated hours, seed {opts['seed']}, "
          f"fused={opts['fused']}, one core of {os.cpu_count()}")
    # compile / load the kernels outside the timing
    with tempfile.TemporaryDirectory() as d:
        cli(["train", "task.perception=full", "budget.sim_hours=null", "budget.episodes=5", "progress=false",
             f"fused={opts['fused']}", f"out={d}/warm"])
        for mode in opts["perception"].split(","):
            out = f"{d}/{mode}"
            t0 = time.perf_counter()
            rc = cli(["train", f"task.perception={mode}", f"budget.sim_hours={opts['sim_hours']}",
                      f"seed={opts['seed']}", "progress=false", f"fused={opts['fused']}", f"out={out}"])
            wall = time.perf_counter() - t0
            if rc != 0:
                return rc
            meta = json.loads(open(f"{out}/run.json").read())
            print(f"{meta['task']}: {wall:.1f} s wall, {meta['cycles'] / wall:,.0f} cycles/s, "
                  f"{meta['episodes']} episodes, last-1000 mean {meta['summary_last_window']['mean_s']:.2f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
