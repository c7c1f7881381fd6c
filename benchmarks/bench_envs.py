"""Decisions per second through each environment interface, random actions, 3v2 20x20 full (the default task).

    python benchmarks/bench_envs.py [decisions=30000] [batch=256] [perception=full] [profile=false]

Prints one line per interface: the gymnasium env (one core), the PettingZoo AEC and parallel envs,
the batched VectorEnv (B fields, numba threads on all cores) and the SB3 VecEnv over it, with
simulated cycles per second beside the decisions per second. ``profile=true`` also runs each interface
once more under cProfile and prints the simulation's share of its time (the engine's compiled kernels;
cProfile slows the Python around them, so the share is a lower bound).
"""

from __future__ import annotations

import cProfile
import os
import pstats
import sys
import time
from typing import Callable

import numba
import numpy as np

from keepaway_bench.envs import KeepawayEnv, KeepawayVectorEnv, aec_env, parallel_env
from keepaway_bench.envs.sb3_vec_env import KeepawaySB3VecEnv
from keepaway_bench.options import bool_option, parse_options
from keepaway_bench.task import ConfigError, TaskSpec


def _timed(run: Callable[[], tuple[int, int]]) -> tuple[float, float]:
    """run() -> (decisions, cycles); returns both per wall second."""
    t0 = time.perf_counter()
    decisions, cycles = run()
    dt = time.perf_counter() - t0
    return decisions / dt, cycles / dt


def gym_env(perception: str, decisions: int) -> tuple[int, int]:
    env = KeepawayEnv(perception=perception)
    rng = np.random.default_rng(0)
    _, info = env.reset(seed=0)
    start = info["cycle"]
    cycles = 0
    for _ in range(decisions):
        _, _, term, trunc, info = env.step(int(rng.integers(3)))
        if term or trunc:
            cycles += info["cycle"] - start
            _, info = env.reset()
            start = info["cycle"]
    return decisions, cycles + info["cycle"] - start


def aec(perception: str, decisions: int) -> tuple[int, int]:
    env = aec_env(perception=perception)
    rng = np.random.default_rng(0)
    env.reset(seed=0)
    done = 0
    while done < decisions:
        if not env.agents:
            env.reset()
            continue
        _, _, term, trunc, _ = env.last()
        env.step(None if term or trunc else int(rng.integers(3)))
        done += not (term or trunc)
    return done, int(env._field.game.world.fi[0, 0])


def parallel(perception: str, decisions: int) -> tuple[int, int]:
    env = parallel_env(perception=perception)
    rng = np.random.default_rng(0)
    _, infos = env.reset(seed=0)
    done = 0
    while done < decisions:
        if not env.agents:
            _, infos = env.reset()
        acts = {a: int(rng.integers(3)) for a in env.agents}
        done += sum(infos[a]["deciding"] for a in env.agents)
        _, _, _, _, infos = env.step(acts)
    return done, int(env._field.game.world.fi[0, 0])


def vector(perception: str, decisions: int, batch: int, sb3: bool) -> tuple[int, int]:
    venv = KeepawayVectorEnv(batch, perception=perception)
    rng = np.random.default_rng(0)
    steps = max(1, decisions // batch)
    if sb3:
        env = KeepawaySB3VecEnv(venv)
        env.seed(0)
        env.reset()
        for _ in range(steps):
            env.step(rng.integers(3, size=batch))
    else:
        venv.reset(seed=0)
        for _ in range(steps):
            venv.step(rng.integers(3, size=batch))
    return steps * batch, int(venv.game.world.fi[:, 0].sum())


def simulation_share(run: Callable[[], tuple[int, int]]) -> float:
    """The share of run()'s time under cProfile spent in the engine's compiled kernels."""
    prof = cProfile.Profile()
    t0 = time.perf_counter()
    prof.enable()
    run()
    prof.disable()
    wall = time.perf_counter() - t0
    sim = sum(cum for (file, _, func), (_, _, _, cum, _) in pstats.Stats(prof).stats.items()  # type: ignore[attr-defined]
              if func in ("_advance_serial", "_advance_parallel") and file.replace("\\", "/").endswith("sim/engine.py"))
    return sim / wall


def main(args: list[str]) -> int:
    try:
        opts = parse_options(args, {"decisions": "30000", "batch": "256", "perception": "full", "profile": "false"},
                             "bench_envs")
        profile = bool_option("bench_envs", "profile", opts["profile"])
    except ConfigError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    n, batch, mode = int(opts["decisions"]), int(opts["batch"]), opts["perception"]
    print(f"keepaway-bench env speed: {TaskSpec(perception=mode).name}, random actions; {os.cpu_count()} cores, "
          f"numba {numba.__version__} ({numba.config.NUMBA_NUM_THREADS} threads)")
    runs: list[tuple[str, Callable[[int], tuple[int, int]]]] = [
        ("gymnasium KeepawayEnv, one core", lambda k: gym_env(mode, k)),
        ("PettingZoo AEC, one core", lambda k: aec(mode, k)),
        ("PettingZoo parallel, one core", lambda k: parallel(mode, k)),
        (f"KeepawayVectorEnv B={batch}", lambda k: vector(mode, 4 * k, batch, sb3=False)),
        (f"SB3 VecEnv over it, B={batch}", lambda k: vector(mode, 4 * k, batch, sb3=True)),
    ]
    for name, run in runs:
        run(200)  # compile or load the kernels outside the timing
        d, c = _timed(lambda: run(n))
        share = f"   simulation {100 * simulation_share(lambda: run(n)):.0f}% (cProfile)" if profile else ""
        print(f"{name:34s} {d:12,.0f} decisions/s {c:12,.0f} cycles/s{share}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
