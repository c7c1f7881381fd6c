"""Issue 18's speed targets, each measured now and, with ``base=<git revision>``, before (same machine, same run).

    python benchmarks/speed_targets.py [base=<revision>] [repeats=3] [only=<name>,...]

Every figure is one measurement in a fresh process (numba's kernels loaded from its cache, compiled
outside the timing), repeated ``repeats`` times, the runs of the current tree and of ``base`` taking
turns; the median is printed, and with ``base`` the median and range of the ratios now/base of the runs
taken one after the other (the machine's speed drifts between runs; a ratio of neighbours drifts less). ``base`` is checked out with `git worktree` into a temporary folder and
imported from there (the same Python and packages). Names (``only=``):

  sim_full / sim_unrestricted / sim_narrow  simulator, hand-coded keepers, 3v2 20x20, one field on one core
                                            (cycles/s; targets 250,000 / 150,000 / 150,000)
  batch_full        a batch of 64 fields on all cores over one field on one core, full (target 1.8x)
  sarsa_full / sarsa_unrestricted   wall time of one 40-simulated-hour 3v2 Sarsa trial, fused path,
                                    one core (s; targets at most 10 / 15)
  gym               gymnasium env, random actions, full, one core (decisions/s; target 25,000)
  vector            KeepawayVectorEnv B=256 on all cores, random actions, full (cycles/s; target 400,000)

Not measured here: the framework learners' share of time outside the network (issue 18's fourth target).
"""

from __future__ import annotations

import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

from keepaway_bench.options import int_option, parse_options
from keepaway_bench.task import ConfigError

REPO = Path(__file__).resolve().parents[1]

SIM = '''
import sys, time, numba
from keepaway_bench.task import TaskSpec
from keepaway_bench.sim import engine
from keepaway_bench.sim.world import World, field_seeds, CYCLE
from keepaway_bench.sim.native_policy import POLICY_HANDCODED
def cps(mode, batch, parallel, cycles):
    w = World(TaskSpec(perception=mode), field_seeds(0, batch)); engine.reset(w)
    engine.advance(w, POLICY_HANDCODED, parallel=parallel)
    s = int(w.fi[:, CYCLE].sum()); t0 = time.perf_counter()
    while int(w.fi[:, CYCLE].sum()) - s < cycles:
        engine.advance(w, POLICY_HANDCODED, parallel=parallel)
    return (int(w.fi[:, CYCLE].sum()) - s) / (time.perf_counter() - t0)
'''

SNIPPETS = {
    "sim_full": SIM + "print(cps('full', 1, False, 600000))",
    "sim_unrestricted": SIM + "print(cps('unrestricted', 1, False, 300000))",
    "sim_narrow": SIM + "print(cps('narrow', 1, False, 300000))",
    "batch_full": SIM + "one = cps('full', 1, False, 600000); print(cps('full', 64, True, 1200000) / one)",
    "sarsa_full": '''
import sys, tempfile, time, numba
numba.set_num_threads(1)
from keepaway_bench.cli import main
with tempfile.TemporaryDirectory() as d:
    main(["train", "task.perception=full", "budget.sim_hours=null", "budget.episodes=5", "progress=false", f"out={d}/w"])
    t0 = time.perf_counter()
    assert main(["train", "task.perception=MODE", "budget.sim_hours=40", "seed=0", "progress=false", f"out={d}/r"]) == 0
    print(time.perf_counter() - t0)
''',
    "gym": '''
import time
import numpy as np
from keepaway_bench.envs import KeepawayEnv
env = KeepawayEnv(perception="full"); rng = np.random.default_rng(0); env.reset(seed=0)
def run(k):
    for _ in range(k):
        _, _, term, trunc, _ = env.step(int(rng.integers(3)))
        if term or trunc:
            env.reset()
run(500); t0 = time.perf_counter(); run(50000); print(50000 / (time.perf_counter() - t0))
''',
    "vector": '''
import time
import numpy as np
from keepaway_bench.envs import KeepawayVectorEnv
venv = KeepawayVectorEnv(256, perception="full"); rng = np.random.default_rng(0); venv.reset(seed=0)
for _ in range(20):
    venv.step(rng.integers(3, size=256))
c0 = int(venv.game.world.fi[:, 0].sum()); t0 = time.perf_counter()
for _ in range(400):
    venv.step(rng.integers(3, size=256))
print((int(venv.game.world.fi[:, 0].sum()) - c0) / (time.perf_counter() - t0))
''',
}
_SARSA = SNIPPETS.pop("sarsa_full")
SNIPPETS = {**{k: v for k, v in SNIPPETS.items() if k.startswith(("sim", "batch"))},
            "sarsa_full": _SARSA.replace("MODE", "full"), "sarsa_unrestricted": _SARSA.replace("MODE", "unrestricted"),
            "gym": SNIPPETS["gym"], "vector": SNIPPETS["vector"]}
TARGETS = {"sim_full": (250000, "cycles/s", ">="), "sim_unrestricted": (150000, "cycles/s", ">="),
           "sim_narrow": (150000, "cycles/s", ">="), "batch_full": (1.8, "x", ">="),
           "sarsa_full": (10, "s", "<="), "sarsa_unrestricted": (15, "s", "<="),
           "gym": (25000, "decisions/s", ">="), "vector": (400000, "cycles/s", ">=")}


def shadow(tree: Path, into: Path) -> Path:
    """A folder to put on PYTHONPATH that imports ``tree``'s package as installed (keepaway_bench with its
    algorithms/ and configs/ subpackages, which pyproject.toml maps from the repository root)."""
    pkg = into / "keepaway_bench"
    pkg.mkdir(parents=True)
    for entry in (tree / "keepaway_bench").iterdir():
        (pkg / entry.name).symlink_to(entry)
    for sub in ("algorithms", "configs"):
        if not (pkg / sub).exists():
            (pkg / sub).symlink_to(tree / sub)
    return into


def measure(name: str, path: Path) -> float:
    env = {**os.environ, "PYTHONPATH": str(path)}
    out = subprocess.run([sys.executable, "-c", SNIPPETS[name]], env=env, capture_output=True, text=True, cwd=path)
    if out.returncode != 0:
        raise RuntimeError(f"{name} in {path}: {out.stderr.strip().splitlines()[-1] if out.stderr.strip() else out.returncode}")
    return float(out.stdout.strip().splitlines()[-1])


def _fmt(v: float, unit: str) -> str:
    return f"{v:,.2f} {unit}" if unit in ("x", "s") else f"{v:,.0f} {unit}"


def main(args: list[str]) -> int:
    try:
        opts = parse_options(args, {"base": "", "repeats": "3", "only": ",".join(SNIPPETS)}, "speed_targets")
        repeats = int_option("speed_targets", "repeats", opts["repeats"], lo=1)
        names = [n for n in opts["only"].split(",") if n]
        bad = [n for n in names if n not in SNIPPETS]
        if bad:
            raise ConfigError(f"speed_targets: only: {bad[0]!r} is not allowed; allowed: {', '.join(SNIPPETS)}")
    except ConfigError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=REPO, capture_output=True, text=True).stdout.strip()
    dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=REPO, capture_output=True,
                           text=True).stdout.strip()
    with tempfile.TemporaryDirectory() as d:
        trees = {f"now ({commit}{' + changes' if dirty else ''})": shadow(REPO, Path(d) / "now")}
        if opts["base"]:
            wt = Path(d) / "base_tree"
            subprocess.run(["git", "worktree", "add", "--detach", str(wt), opts["base"]], cwd=REPO, check=True,
                           capture_output=True)
            trees[f"base ({opts['base']})"] = shadow(wt, Path(d) / "base")
        try:
            print(f"issue 18 speed targets; {os.cpu_count()} cores; median of {repeats} runs each, taking turns"
                  + ("; now/base: the median (and range) of the ratios of the runs taken together" if len(trees) > 1 else ""))
            print(f"{'target':20s} " + " ".join(f"{label:>26s}" for label in trees)
                  + (f" {'now/base':>20s}" if len(trees) > 1 else "") + "   target")
            for name in names:
                runs: dict[str, list[float]] = {label: [] for label in trees}
                for _ in range(repeats):
                    for label, path in trees.items():
                        runs[label].append(measure(name, path))
                value, unit, sense = TARGETS[name]
                cells = [_fmt(statistics.median(v), unit) for v in runs.values()]
                if len(runs) > 1:
                    now_runs, base_runs = runs.values()
                    ratios = sorted(a / b for a, b in zip(now_runs, base_runs))
                    cells.append(f"{statistics.median(ratios):.3f} ({ratios[0]:.2f}-{ratios[-1]:.2f})")
                now = statistics.median(next(iter(runs.values())))
                met = now >= value if sense == ">=" else now <= value
                print(f"{name:20s} " + " ".join(f"{c:>26s}" for c in cells[:len(trees)])
                      + "".join(f" {c:>20s}" for c in cells[len(trees):])
                      + f"   {sense} {_fmt(value, unit)} ({'met' if met else 'not met'})", flush=True)
        finally:
            if opts["base"]:
                subprocess.run(["git", "worktree", "remove", "--force", str(Path(d) / "base_tree")], cwd=REPO,
                               capture_output=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
