"""Where a simulated cycle's time goes, per kernel (issue 18): `python benchmarks/profile_sim.py
[perception=full,unrestricted,narrow] [cycles=500000] [task=3v2] [package=<folder>]`.

numba's compiled code has no symbols a sampling profiler can read, so this script profiles an
instrumented copy: it copies the installed ``keepaway_bench`` package into a temporary folder, inserts
CPU time-stamp-counter reads (LLVM's readcyclecounter) around the kernels of one cycle
(engine.play_field, behaviours.keeper_command / taker_command, skills.intercept / get_open_point),
runs one field of hand-coded keepers there in a fresh process with its own numba cache, and prints each
kernel's share of the cycle and its ticks per cycle. Every insertion point is checked, so a change to
those functions stops the script with the anchor it no longer finds instead of a wrong profile. The
copy runs the same episodes; the counters cost a few percent, so its cycles/s are not the benchmark's.
``package``: the keepaway_bench folder to profile (default: the one imported), e.g. that of a `git worktree`
of an earlier revision, for a before/after comparison.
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
from keepaway_bench.bench import SCALING_TASKS
from keepaway_bench.options import int_option, parse_options
from keepaway_bench.task import PERCEPTIONS, ConfigError

TASKS = SCALING_TASKS

TSC = '''from llvmlite import ir
from numba.core import cgutils, types
from numba.extending import intrinsic


@intrinsic
def rdtsc(typingctx):
    def codegen(context, builder, signature, args):
        fn = cgutils.get_or_insert_function(builder.module, ir.FunctionType(ir.IntType(64), []), "llvm.readcyclecounter")
        return builder.call(fn, [])
    return types.int64(), codegen
'''

# (file, anchor, replacement): prof[i] accumulates ticks of section i, prof[COUNT] counts cycles
EDITS = [
    ("sim/engine.py", "from .world import (", "from .tsc import rdtsc\nfrom .world import ("),
    ("sim/engine.py", "seen, phase):\n    \"\"\":func:`play_field` on a fresh :func:`work_space`.\"\"\"\n"
     "    play_field(b, prm, players, ball, fi, ff, kbook, mem, rng, decide, obs, actions, policy, until,\n"
     "               bpl, bball, bage, kpred, msg, seen, phase, work_space(prm))\n",
     "seen, phase, prof):\n    play_field(b, prm, players, ball, fi, ff, kbook, mem, rng, decide, obs, actions, policy, until,\n"
     "               bpl, bball, bage, kpred, msg, seen, phase, work_space(prm), prof)\n"),
    ("sim/engine.py", "bpl, bball, bage, kpred, msg, seen, phase, work):\n    \"\"\"Run field b",
     "bpl, bball, bage, kpred, msg, seen, phase, work, prof):\n    \"\"\"Run field b"),
    ("sim/engine.py", "                if noisy:\n                    update_world_models(",
     "                t0 = rdtsc()\n                if noisy:\n                    update_world_models("),
    ("sim/engine.py", "                                        rep, matched, memo[0])\n                waiting = False",
     "                                        rep, matched, memo[0], prof)\n                t1 = rdtsc()\n"
     "                prof[0] += t1 - t0\n                waiting = False"),
    ("sim/engine.py", "                            actions[b, k] = native_action(prm, policy, rng, b, obs[b, k], n, m)\n"
     "            fi[b, PENDING] = 0\n",
     "                            actions[b, k] = native_action(prm, policy, rng, b, obs[b, k], n, m)\n"
     "                prof[1] += rdtsc() - t1\n            fi[b, PENDING] = 0\n"),
    ("sim/engine.py", "                fill_open_grid(prm, pl, grid)  # and one get-open grid (the ball views do not enter it)\n",
     "                t2 = rdtsc()\n                fill_open_grid(prm, pl, grid)\n                t2 = rdtsc() - t2\n"
     "                prof[2] += t2\n                prof[13] += t2\n"),
    ("sim/engine.py", "                if q < n:\n                    c, neck = keeper_command(prm, plq, blq, ageq, mb, kb, q, t, decide[b, q], "
     "actions[b, q], mq,\n                                             order, grid)\n                    decide[b, q] = DECIDE_NONE\n                else:\n"
     "                    c, neck = taker_command(prm, plq, blq, ageq, mb, q, t, mq)\n                if noisy:\n"
     "                    after_command(b, prm, q, c, bpl, bball, bage, kpred, msg, seen)\n",
     "                t3 = rdtsc()\n                if q < n:\n                    c, neck = keeper_command(prm, plq, blq, ageq, mb, kb, q, "
     "t, decide[b, q], actions[b, q], mq, order, grid, prof)\n                    decide[b, q] = DECIDE_NONE\n"
     "                    t4 = rdtsc()\n                    prof[2] += t4 - t3\n                else:\n"
     "                    c, neck = taker_command(prm, plq, blq, ageq, mb, q, t, mq, prof)\n"
     "                    t4 = rdtsc()\n                    prof[3] += t4 - t3\n                if noisy:\n"
     "                    after_command(b, prm, q, c, bpl, bball, bage, kpred, msg, seen)\n"
     "                prof[4] += rdtsc() - t4\n"),
    ("sim/engine.py", "            physics.step(rng, b, prm, pl, bl, cmds, scratch)\n",
     "            t5 = rdtsc()\n            physics.step(rng, b, prm, pl, bl, cmds, scratch)\n            prof[5] += rdtsc() - t5\n"),
    ("sim/engine.py", "        # the cycle after the objects moved (§5.2)",
     "        t6 = rdtsc()\n        # the cycle after the objects moved (§5.2)"),
    ("sim/engine.py", "        reason = referee.judge(b, prm, players, ball, fi)\n",
     "        reason = referee.judge(b, prm, players, ball, fi)\n        prof[6] += rdtsc() - t6\n        prof[COUNT] += 1\n"),
    ("sim/engine.py", "bpl, bball, bage, kpred, msg, seen, phase, active):\n    for b in range(players.shape[0]):\n        if active[b]:\n"
     "            run_field(b, prm, players, ball, fi, ff, kbook, mem, rng, decide, obs, actions, policy, until,\n"
     "                      bpl, bball, bage, kpred, msg, seen, phase)\n",
     "bpl, bball, bage, kpred, msg, seen, phase, active, prof):\n    for b in range(players.shape[0]):\n        if active[b]:\n"
     "            run_field(b, prm, players, ball, fi, ff, kbook, mem, rng, decide, obs, actions, policy, until,\n"
     "                      bpl, bball, bage, kpred, msg, seen, phase, prof)\n"),
    ("sim/engine.py", "    fn = _advance_parallel if parallel else _advance_serial\n",
     "    fn = _advance_serial\n"),
    ("sim/engine.py", "    if w.pymunk is None:\n        fn(*args, active)\n        return\n",
     "    if w.pymunk is None:\n        fn(*args, active, PROF)\n        return\n"),
    ("sim/engine.py", "        fn(*args, moving)\n", "        fn(*args, moving, PROF)\n"),
    ("sim/engine.py", "\n@kernel\ndef _reset_all(",
     "\nCOUNT = 40\nPROF = np.zeros(64, dtype=np.int64)\n\n\n@kernel\ndef _reset_all("),
    ("sim/behaviours.py", "from .state_vector import", "from .tsc import rdtsc\nfrom .state_vector import"),
    ("sim/behaviours.py", "decision, action, memo, order, grid):", "decision, action, memo, order, grid, prof):"),
    ("sim/behaviours.py", "def taker_command(prm, pl, bl, age, mem, x, t, memo):", "def taker_command(prm, pl, bl, age, mem, x, t, memo, prof):"),
    ("sim/behaviours.py", "\n    f, _ = fastest(prm, pl, bl, age, k, True, memo)\n",
     "\n    t0 = rdtsc()\n    f, _ = fastest(prm, pl, bl, age, k, True, memo)\n    prof[10] += rdtsc() - t0\n"),
    ("sim/behaviours.py", "\n        w, _ = fastest(prm, pl, bl, age, x, True, memo)\n",
     "\n        t0 = rdtsc()\n        w, _ = fastest(prm, pl, bl, age, x, True, memo)\n        prof[10] += rdtsc() - t0\n"),
    ("sim/behaviours.py", "\n            c = mark_most_open(prm, pl, bl, age, x, w)\n",
     "\n            t0 = rdtsc()\n            c = mark_most_open(prm, pl, bl, age, x, w)\n            prof[14] += rdtsc() - t0\n"),
    ("sim/behaviours.py", "intercept(prm, pl, bl, age, mem, k, t)", "intercept(prm, pl, bl, age, mem, k, t, prof)"),
    ("sim/behaviours.py", "intercept(prm, pl, bl, age, mem, x, t)", "intercept(prm, pl, bl, age, mem, x, t, prof)"),
    ("sim/behaviours.py", "get_open(prm, pl, bl, age, k, f, memo, grid)", "get_open(prm, pl, bl, age, k, f, memo, grid, prof)"),
    ("sim/behaviours.py", "        fill_open_grid(prm, pl, grid)\n",
     "        t0 = rdtsc()\n        fill_open_grid(prm, pl, grid)\n        prof[13] += rdtsc() - t0\n"),
    ("sim/perception.py", "\nimport math\n", "\nimport math\n\nfrom .tsc import rdtsc\n"),
    ("sim/perception.py", "rep,\n                        matched, memo):", "rep,\n                        matched, memo, prof):"),
    ("sim/perception.py", "\n            see(b, prm, players[b], ball[b], p, rng, rep)\n",
     "\n            t0 = rdtsc()\n            see(b, prm, players[b], ball[b], p, rng, rep)\n            prof[20] += rdtsc() - t0\n"),
    ("sim/perception.py", "\n        _predict(prm, p, n, pl, bl, age, kpred[b, p], need_fastest, memo)\n",
     "\n        t0 = rdtsc()\n        _predict(prm, p, n, pl, bl, age, kpred[b, p], need_fastest, memo)\n        prof[21] += rdtsc() - t0\n"),
    ("sim/perception.py", "\n            _hear(b, prm, p, n, rng, msg, pl, bl, age)\n",
     "\n            t0 = rdtsc()\n            _hear(b, prm, p, n, rng, msg, pl, bl, age)\n            prof[22] += rdtsc() - t0\n"),
    ("sim/perception.py", "\n            _apply_see(p, n, rep, pl, bl, age, matched, prm[PLAYER_SPEED_MAX] if v1 else 0.0)\n",
     "\n            t0 = rdtsc()\n            _apply_see(p, n, rep, pl, bl, age, matched, prm[PLAYER_SPEED_MAX] if v1 else 0.0)\n"
     "            prof[23] += rdtsc() - t0\n"),
    ("sim/skills.py", "\nimport math\n", "\nimport math\n\nfrom .tsc import rdtsc\n"),
    ("sim/skills.py", "def get_open_point(prm, pl, bl, age, me, f, memo, grid):",
     "def get_open_point(prm, pl, bl, age, me, f, memo, grid, prof):"),
    ("sim/skills.py", "    c = cycles_to_object(prm, pl, bl, age, me, f, memo)\n    fx, fy = ball_after(bl, c)\n",
     "    t0 = rdtsc()\n    c = cycles_to_object(prm, pl, bl, age, me, f, memo)\n    t1 = rdtsc()\n    prof[12] += t1 - t0\n"
     "    fx, fy = ball_after(bl, c)\n"),
    ("sim/skills.py", "    if not found:\n        return 0.0, 0.0\n    return best_x, best_y\n",
     "    prof[13] += rdtsc() - t1\n    if not found:\n        return 0.0, 0.0\n    return best_x, best_y\n"),
    ("sim/skills.py", "def get_open(prm, pl, bl, age, me, f, memo, grid):\n    st = state_of(pl, me)\n"
     "    gx, gy = get_open_point(prm, pl, bl, age, me, f, memo, grid)",
     "def get_open(prm, pl, bl, age, me, f, memo, grid, prof):\n    st = state_of(pl, me)\n"
     "    gx, gy = get_open_point(prm, pl, bl, age, me, f, memo, grid, prof)"),
    ("sim/skills.py", "def intercept(prm, pl, bl, age, mem, me, t_now):", "def intercept(prm, pl, bl, age, mem, me, t_now, prof):"),
    ("sim/skills.py", "    close = close_intercept(prm, pl, bl, age, me, ux, uy)\n"
     "    cmd = intercept_search(prm, pl, bl, mem, me, t_now, close, ux, uy)\n",
     "    t0 = rdtsc()\n    close = close_intercept(prm, pl, bl, age, me, ux, uy)\n    t1 = rdtsc()\n"
     "    cmd = intercept_search(prm, pl, bl, mem, me, t_now, close, ux, uy)\n    prof[15] += t1 - t0\n"
     "    prof[16] += rdtsc() - t1\n"),
]

SECTIONS = [(0, "world models (noisy modes: sense, hear, update)"), (1, "state vectors and decisions"),
            (2, "keeper commands"), (3, "taker commands"), (4, "after_command (noisy modes) and command copy"),
            (5, "physics"), (6, "referee")]
DETAIL = [(20, "world models: see (the sensor model)"), (21, "world models: predict"), (22, "world models: hear"),
          (23, "world models: apply the see"), (10, "fastest (keepers, and takers that mark)"), (15, "close_intercept"), (16, "intercept_search"),
          (12, "get_open: cycles_to_object"), (13, "get_open: the 5x5 grid (and its fill)"), (14, "mark_most_open")]

RUNNER = '''
import json, sys
import numpy as np
from keepaway_bench.task import TaskSpec
from keepaway_bench.sim import engine
from keepaway_bench.sim.world import World, field_seeds, CYCLE
from keepaway_bench.sim.native_policy import POLICY_HANDCODED
mode, cycles, n, m, L, W = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4]), float(sys.argv[5]), float(sys.argv[6])
w = World(TaskSpec(perception=mode, keepers=n, takers=m, length=L, width=W), field_seeds(0, 1))
engine.reset(w)
engine.advance(w, POLICY_HANDCODED)
engine.PROF[:] = 0
start = int(w.fi[:, CYCLE].sum())
while int(w.fi[:, CYCLE].sum()) - start < cycles:
    engine.advance(w, POLICY_HANDCODED)
print(json.dumps(engine.PROF.tolist()))
'''


def instrumented_copy(root: Path, package: Path | None = None) -> Path:
    """``package`` (default: the imported keepaway_bench) copied under ``root`` with the counters inserted;
    ConfigError naming a missing anchor."""
    pkg = root / "keepaway_bench"
    shutil.copytree(package or Path(keepaway_bench.__file__).parent, pkg, ignore=shutil.ignore_patterns("__pycache__"))
    (pkg / "sim" / "tsc.py").write_text(TSC)
    for rel, anchor, new in EDITS:
        f = pkg / rel
        text = f.read_text()
        if text.count(anchor) != 1:
            raise ConfigError(f"profile_sim: {rel}: the anchor {anchor.splitlines()[0]!r} is found "
                              f"{text.count(anchor)} times, not once; update benchmarks/profile_sim.py")
        f.write_text(text.replace(anchor, new))
    return root


def profile(root: Path, mode: str, cycles: int, task: str) -> list[int]:
    env = {**os.environ, "PYTHONPATH": str(root), "NUMBA_CACHE_DIR": str(root / "numba_cache")}
    out = subprocess.run([sys.executable, "-c", RUNNER, mode, str(cycles), *map(str, TASKS[task])], env=env,
                         capture_output=True, text=True, check=True, cwd=root)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main(args: list[str]) -> int:
    try:
        opts = parse_options(args, {"perception": ",".join(PERCEPTIONS), "cycles": "500000", "task": "3v2",
                                    "package": ""}, "profile_sim")
        package = Path(opts["package"]) if opts["package"] else None
        if package is not None and not (package / "sim" / "engine.py").is_file():
            raise ConfigError(f"profile_sim: package: {package} has no sim/engine.py; allowed: a keepaway_bench folder")
        cycles = int_option("profile_sim", "cycles", opts["cycles"], lo=1000)
        modes = opts["perception"].split(",")
        if any(m not in PERCEPTIONS for m in modes):
            raise ConfigError(f"profile_sim: perception: {opts['perception']!r}; allowed: {', '.join(PERCEPTIONS)}")
        if opts["task"] not in TASKS:
            raise ConfigError(f"profile_sim: task: {opts['task']!r} is not allowed; allowed: {', '.join(TASKS)}")
        with tempfile.TemporaryDirectory() as d:
            root = instrumented_copy(Path(d), package)
            for mode in modes:
                prof = profile(root, mode, cycles, opts["task"])
                n_cycles = prof[40]
                total = sum(prof[i] for i, _ in SECTIONS)
                print(f"{opts['task']} {mode}: {n_cycles:,} cycles of hand-coded keepers, {total / n_cycles:,.0f} ticks "
                      "per cycle (time-stamp counter)")
                for i, name in SECTIONS + DETAIL:
                    indent = "    " if (i, name) in DETAIL else "  "
                    print(f"{indent}{name:48s} {100 * prof[i] / total:5.1f}%  {prof[i] / n_cycles:8,.0f} ticks/cycle")
    except ConfigError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
