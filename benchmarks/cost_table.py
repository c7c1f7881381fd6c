"""The cost table a user plans with (issue 18): simulated cycles per second and the wall time of one Sarsa
trial, for 3v2 / 4v3 / 5v4, each perception mode, and batches of B = 1, 16, 64, 256 fields.

    python benchmarks/cost_table.py [tasks=3v2,4v3,5v4] [perception=full,unrestricted,narrow]
        [batch=1,16,64,256] [cycles=300000] [sarsa_hours=40] [out=]

Tasks on the regions of the paper's scaling study (3v2 20x20, 4v3 30x30, 5v4 35x35), the default profile
and dynamics. Cycles per second: hand-coded keepers on the native path, B = 1 on one core, larger
batches over all cores (numba prange), after the kernels are compiled. Sarsa: one fused trial of
``sarsa_hours`` simulated hours on one core (``keepaway-bench train``, seed 0; 0 skips the column). The
Markdown table goes to stdout, and with ``out=<file>`` also to that file.
"""

from __future__ import annotations

import contextlib
import io
import os
import sys
import tempfile
import time

import numba

from keepaway_bench.bench import SCALING_TASKS, cycles_per_second
from keepaway_bench.cli import main as cli
from keepaway_bench.options import float_option, int_option, parse_options
from keepaway_bench.task import PERCEPTIONS, ConfigError, TaskSpec

TASKS = SCALING_TASKS


def sarsa_trial_seconds(task: str, mode: str, hours: float) -> float:
    """Wall time of one fused Sarsa trial of ``hours`` on one core (kernels compiled before the timing)."""
    n, m, side, _ = TASKS[task]
    over = [f"task.keepers={n}", f"task.takers={m}", f"task.length={side}", f"task.width={side}",
            f"task.perception={mode}", "progress=false", "seed=0"]
    numba.set_num_threads(1)
    try:
        with tempfile.TemporaryDirectory() as d, contextlib.redirect_stdout(io.StringIO()):
            cli(["train", *over, "budget.sim_hours=null", "budget.episodes=3", f"out={d}/warm"])
            t0 = time.perf_counter()
            if cli(["train", *over, f"budget.sim_hours={hours}", f"out={d}/run"]) != 0:
                raise RuntimeError(f"cost_table: the Sarsa trial of {task} {mode} failed")
            return time.perf_counter() - t0
    finally:
        numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)


def main(args: list[str]) -> int:
    try:
        opts = parse_options(args, {"tasks": ",".join(TASKS), "perception": ",".join(PERCEPTIONS),
                                    "batch": "1,16,64,256", "cycles": "300000", "sarsa_hours": "40", "out": ""},
                             "cost_table")
        tasks = opts["tasks"].split(",")
        modes = opts["perception"].split(",")
        for key, values, allowed in (("tasks", tasks, TASKS), ("perception", modes, PERCEPTIONS)):
            bad = [v for v in values if v not in allowed]
            if bad:
                raise ConfigError(f"cost_table: {key}: {bad[0]!r} is not allowed; allowed: {', '.join(allowed)}")
        batches = [int_option("cost_table", "batch", b, lo=1) for b in opts["batch"].split(",")]
        cycles = int_option("cost_table", "cycles", opts["cycles"], lo=1000)
        hours = float_option("cost_table", "sarsa_hours", opts["sarsa_hours"])
        if hours < 0:
            raise ConfigError(f"cost_table: sarsa_hours: {hours:g} is not allowed; allowed: a number >= 0")
    except ConfigError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    head = [f"B={b} ({'1 core' if b == 1 else f'{os.cpu_count()} cores'})" for b in batches]
    sarsa_col = [f"Sarsa {hours:g} h (s)"] if hours > 0 else []
    lines = [f"Simulated cycles per second, hand-coded keepers, {TaskSpec().profile} profile, version "
             f"{TaskSpec().version}; {os.cpu_count()} cores, numba {numba.__version__}. "
             f"Command: `python benchmarks/cost_table.py {' '.join(args)}`.".replace(" `.", "`."), "",
             "| task | perception | " + " | ".join(head + sarsa_col) + " |",
             "|---|---|" + "---|" * (len(head) + len(sarsa_col))]
    print("\n".join(lines), flush=True)
    for task in tasks:
        n, m, side, _ = TASKS[task]
        for mode in modes:
            spec = TaskSpec(keepers=n, takers=m, length=side, width=side, perception=mode)
            cells = [f"{cycles_per_second(spec, b, cycles * (1 if b == 1 else 2), parallel=b > 1):,.0f}"
                     for b in batches]
            if hours > 0:
                cells.append(f"{sarsa_trial_seconds(task, mode, hours):.1f}")
            row = f"| {task} {side:g}x{side:g} | {mode} | " + " | ".join(cells) + " |"
            lines.append(row)
            print(row, flush=True)
    if opts["out"]:
        with open(opts["out"], "w") as f:
            f.write("\n".join(lines) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
