"""Each compiled function's share of the simulator's time, from a sampling profiler (issue 18):
`python benchmarks/profile_perf.py [perception=full] [seconds=15] [task=3v2] [top=25]`.

`perf record` samples a process that runs one field of hand-coded keepers, but it cannot name numba's
compiled code: numba registers its functions with gdb's JIT interface only. So the sampled addresses are
named by attaching gdb to the same process before it ends (`info symbol`), and the samples are summed
per function. A function's share is its own time (self), with what LLVM or numba inlined into it; the C
library's functions (sincos, atan2, exp, log) are named by perf itself. Needs `perf` and `gdb` on PATH and
permission to attach to a child process (root, or kernel.perf_event_paranoid <= 1 and ptrace_scope 0).
Unlike profile_sim.py it runs the package unchanged, so its samples cost the run nothing.
"""

from __future__ import annotations

import collections
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from keepaway_bench.bench import SCALING_TASKS
from keepaway_bench.options import choice_option, int_option, parse_options
from keepaway_bench.task import PERCEPTIONS, ConfigError

TASKS = SCALING_TASKS
RESOLVED = 4000  # the most frequent addresses that gdb names; the rest count as "unnamed"

RUNNER = '''
import sys, time
from keepaway_bench.task import TaskSpec
from keepaway_bench.sim import engine
from keepaway_bench.sim.world import World, field_seeds
from keepaway_bench.sim.native_policy import POLICY_HANDCODED
mode, seconds, n, m, L, W = sys.argv[1], float(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4]), float(sys.argv[5]), float(sys.argv[6])
w = World(TaskSpec(perception=mode, keepers=n, takers=m, length=L, width=W), field_seeds(0, 1))
engine.reset(w)
engine.advance(w, POLICY_HANDCODED)
print("ready", flush=True)
t0 = time.time()
while time.time() - t0 < seconds:
    engine.advance(w, POLICY_HANDCODED)
'''


def count_addresses(perf_script: str) -> collections.Counter:
    """Samples per (address, perf's symbol) from `perf script -F ip,sym` lines."""
    counts: collections.Counter = collections.Counter()
    for line in perf_script.splitlines():
        parts = line.split()
        if parts:
            counts[(parts[0], parts[1] if len(parts) > 1 else "[unknown]")] += 1
    return counts


def gdb_names(gdb_output: str) -> dict[str, str]:
    """Address -> function name from gdb's answers to `echo @@ADDR` + `info symbol 0xADDR`; numba's
    mangled names lose their ABI tags and argument lists."""
    names = {}
    for line in gdb_output.splitlines():
        m = re.match(r"@@([0-9a-f]+)\s*(.*)", line)
        if m and m.group(2) and "No symbol" not in m.group(2):
            names[m.group(1)] = re.sub(r"\[abi[^\]]*\]", "", m.group(2)).split("(")[0].split(" + ")[0].strip()
    return names


def shares(counts: collections.Counter, names: dict[str, str]) -> list[tuple[str, float]]:
    """Each function's share of the samples, largest first."""
    total = sum(counts.values())
    by_function: collections.Counter = collections.Counter()
    for (address, perf_symbol), c in counts.items():
        by_function[names.get(address) or (perf_symbol if perf_symbol != "[unknown]" else "unnamed")] += c
    return [(name, c / total) for name, c in by_function.most_common()]


def main(args: list[str]) -> int:
    try:
        opts = parse_options(args, {"perception": "full", "seconds": "15", "task": "3v2", "top": "25"}, "profile_perf")
        choice_option("profile_perf", "perception", opts["perception"], PERCEPTIONS)
        choice_option("profile_perf", "task", opts["task"], TASKS)
        seconds = int_option("profile_perf", "seconds", opts["seconds"], lo=1)
        top = int_option("profile_perf", "top", opts["top"], lo=1)
        missing = [tool for tool in ("perf", "gdb") if shutil.which(tool) is None]
        if missing:
            raise ConfigError(f"profile_perf: {missing[0]} is not on PATH; it needs perf and gdb")
    except ConfigError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    child = subprocess.Popen([sys.executable, "-c", RUNNER, opts["perception"], str(seconds + 120),
                              *map(str, TASKS[opts["task"]])], stdout=subprocess.PIPE, text=True)
    try:
        if child.stdout is None or child.stdout.readline().strip() != "ready":
            print("error: profile_perf: the simulator process did not start", file=sys.stderr)
            return 2
        with tempfile.TemporaryDirectory() as d:
            data = Path(d) / "perf.data"
            rec = subprocess.run(["perf", "record", "-F", "2000", "-p", str(child.pid), "-o", str(data), "--",
                                  "sleep", str(seconds)], capture_output=True, text=True)
            if rec.returncode != 0 or not data.is_file():
                print(f"error: profile_perf: perf record failed: {rec.stderr.strip().splitlines()[-1:]}", file=sys.stderr)
                return 2
            script = subprocess.run(["perf", "script", "-i", str(data), "-F", "ip,sym"], capture_output=True,
                                    text=True).stdout
            counts = count_addresses(script)
            commands = Path(d) / "gdb.cmd"
            # `echo` without a newline: gdb's answer follows on the same line, as gdb_names reads it
            commands.write_text("".join(f"echo @@{a}\ninfo symbol 0x{a}\n" for (a, _), _ in counts.most_common(RESOLVED)))
            gdb = subprocess.run(["gdb", "-p", str(child.pid), "-batch", "-x", str(commands)], capture_output=True,
                                 text=True)
            names = gdb_names(gdb.stdout)
    finally:
        child.kill()
        child.wait()
    total = sum(counts.values())
    print(f"{opts['task']} {opts['perception']}: {total:,} samples over {seconds} s (perf, 2000 Hz), "
          f"{time.strftime('%Y-%m-%d %H:%M')}; self time per function")
    for name, share in shares(counts, names)[:top]:
        print(f"  {100 * share:6.2f}%  {name}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
