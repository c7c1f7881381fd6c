"""Where a fused Sarsa trial's time goes (issue 18): the simulation or the learners.

    python benchmarks/profile_sarsa.py [sim_hours=20] [perception=full]

Like ``profile_sim.py``, this profiles an instrumented copy of the package (time-stamp-counter reads
inserted into ``algorithms/sarsa/fused.py``, every insertion point checked): one 3v2 Sarsa trial of
``sim_hours`` simulated hours on one core (``keepaway-bench train``, seed 0, the fused path), split into
the simulation (``play_field`` between two decision points) and the keepers' learners (their inputs,
tile coding, Q-values, updates and traces at each decision). The copy plays the same episodes as the
package; the counters cost a little, so its wall time is a little longer than the benchmark's.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import keepaway_bench
import keepaway_bench.algorithms
import keepaway_bench.configs
from keepaway_bench.options import float_option, parse_options
from keepaway_bench.task import PERCEPTIONS, ConfigError

sys.path.insert(0, str(Path(__file__).resolve().parent))
from profile_sim import TSC  # noqa: E402  (the benchmarks folder is not a package)

FUSED = "algorithms/sarsa/fused.py"
# (anchor, replacement) in FUSED: prof[0] the simulation's ticks, prof[1] the learners'
EDITS = [
    ("from .agent import", "from .tsc import rdtsc\nfrom .agent import"),
    ("max_episodes, out, decisions):", "max_episodes, out, decisions, prof):"),
    ("    while True:\n        play_field(0,", "    while True:\n        t0 = rdtsc()\n        play_field(0,"),
    ("        if fi[0, EVENT] == EV_DECISION:\n            t = fi[0, CYCLE]",
     "        t1 = rdtsc()\n        prof[0] += t1 - t0\n        if fi[0, EVENT] == EV_DECISION:\n            t = fi[0, CYCLE]"),
    ("                    decisions[0] += 1\n", "                    decisions[0] += 1\n            prof[1] += rdtsc() - t1\n"),
    ("             decisions)\n", "             decisions, PROF)\n"),
    ("def train_fused(", "PROF = np.zeros(2, dtype=np.int64)\n\n\ndef train_fused("),
]

CLOCK = '''

from numba import njit


@njit
def ticks():
    return rdtsc()
'''

RUNNER = '''
import json, sys, time
from keepaway_bench.cli import main
import keepaway_bench.algorithms.sarsa.fused as fused
from keepaway_bench.algorithms.sarsa.tsc import ticks
hours, mode, d = sys.argv[1], sys.argv[2], sys.argv[3]
over = ["train", f"task.perception={mode}", "seed=0", "progress=false"]
main([*over, "budget.sim_hours=null", "budget.episodes=5", f"out={d}/warm"])  # compile and import first
fused.PROF[:] = 0
t0, k0 = time.perf_counter(), ticks()
main([*over, f"budget.sim_hours={hours}", f"out={d}/run"])
wall, rate = time.perf_counter() - t0, (ticks() - k0) / (time.perf_counter() - t0)
run = json.load(open(f"{d}/run/run.json"))
print(json.dumps({"wall": wall, "rate": rate, "prof": fused.PROF.tolist(), "decisions": run["decisions"],
                  "cycles": run["cycles"]}))
'''


def instrumented_copy(root: Path) -> Path:
    """The package, its algorithms and configs copied under ``root`` with the counters inserted;
    ConfigError naming a missing anchor."""
    pkg = root / "keepaway_bench"
    skip = shutil.ignore_patterns("__pycache__")
    shutil.copytree(Path(keepaway_bench.__file__).parent, pkg, ignore=skip)
    for name, module in (("algorithms", keepaway_bench.algorithms), ("configs", keepaway_bench.configs)):
        shutil.rmtree(pkg / name, ignore_errors=True)
        shutil.copytree(Path(module.__file__).parent, pkg / name, ignore=skip)
    (pkg / "algorithms" / "sarsa" / "tsc.py").write_text(TSC + CLOCK)
    f = pkg / FUSED
    text = f.read_text()
    for anchor, new in EDITS:
        if text.count(anchor) != 1:
            raise ConfigError(f"profile_sarsa: {FUSED}: the anchor {anchor.splitlines()[0]!r} is found "
                              f"{text.count(anchor)} times, not once; update benchmarks/profile_sarsa.py")
        text = text.replace(anchor, new)
    f.write_text(text)
    return root


def main(args: list[str]) -> int:
    try:
        opts = parse_options(args, {"sim_hours": "20", "perception": "full"}, "profile_sarsa")
        hours = float_option("profile_sarsa", "sim_hours", opts["sim_hours"], above=0)
        if opts["perception"] not in PERCEPTIONS:
            raise ConfigError(f"profile_sarsa: perception: {opts['perception']!r} is not allowed; "
                              f"allowed: {', '.join(PERCEPTIONS)}")
        with tempfile.TemporaryDirectory() as d:
            root = instrumented_copy(Path(d) / "pkg")
            env = {**os.environ, "PYTHONPATH": str(root), "NUMBA_CACHE_DIR": str(root / "numba_cache"),
                   "NUMBA_NUM_THREADS": "1"}
            out = subprocess.run([sys.executable, "-c", RUNNER, str(hours), opts["perception"], d], env=env,
                                 capture_output=True, text=True, check=True, cwd=d)
    except ConfigError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    r = json.loads(out.stdout.strip().splitlines()[-1])
    sim, learn = r["prof"]
    total = sim + learn
    tick_us = 1e6 / r["rate"]  # microseconds per tick, the counter's rate over the trial
    print(f"3v2 {opts['perception']} Sarsa trial, {hours:g} simulated hours (seed 0, fused, one core): "
          f"{r['wall']:.1f} s wall, {r['cycles']:,} cycles, {r['decisions']:,} decisions; "
          f"{100 * total * tick_us / 1e6 / r['wall']:.0f}% of the wall time in the fused loop")
    print(f"  simulation (play_field)  {100 * sim / total:5.1f}%  {sim / r['cycles']:8,.0f} ticks/cycle     "
          f"{tick_us * sim / r['cycles']:6.2f} us/cycle")
    print(f"  learners (the decisions) {100 * learn / total:5.1f}%  {learn / r['decisions']:8,.0f} ticks/decision  "
          f"{tick_us * learn / r['decisions']:6.2f} us/decision")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
