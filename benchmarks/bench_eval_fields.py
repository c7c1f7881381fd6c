"""Wall time of an evaluation on one field and on many (docs/evaluation.md): `python benchmarks/bench_eval_fields.py
[episodes=4000] [fields=1,20] [perception=unrestricted] [sarsa_hours=2]`.

For each field count: `keepaway-bench eval` of the hand-coded keepers (the compiled loop), then of a Sarsa
team trained for ``sarsa_hours`` simulated hours (`eval run=`, frozen, one Python call per decision),
each into a temporary folder; prints wall time and simulated cycles per second. The kernels are compiled
(or loaded from the cache) before the timing. numba uses every core (the fields run in parallel).
"""

from __future__ import annotations

import json
import os
import sys
import tempfile
import time

from keepaway_bench.cli import main as cli
from keepaway_bench.options import parse_options
from keepaway_bench.task import ConfigError, TaskSpec


def timed(args: list[str], out: str) -> str:
    t0 = time.perf_counter()
    if cli([*args, "progress=false", f"out={out}"]) != 0:
        raise SystemExit(2)
    wall = time.perf_counter() - t0
    meta = json.loads(open(f"{out}/run.json").read())
    s = meta["summary"]
    return (f"{wall:6.1f} s wall, {meta['cycles'] / wall:9,.0f} cycles/s, mean {s['mean_s']:.2f} s "
            f"(±{s['ci95_s']:.2f}, {s['fields']} field{'s' if s['fields'] > 1 else ''})")


def main(args: list[str]) -> int:
    try:
        opts = parse_options(args, {"episodes": "4000", "fields": "1,20", "perception": "unrestricted",
                                    "sarsa_hours": "2"}, "bench_eval_fields")
    except ConfigError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    mode, n = opts["perception"], opts["episodes"]
    print(f"keepaway-bench eval: {TaskSpec(perception=mode).name}, {n} episodes, {os.cpu_count()} cores")
    with tempfile.TemporaryDirectory() as d:
        train = f"{d}/train"
        cli(["train", f"task.perception={mode}", f"budget.sim_hours={opts['sarsa_hours']}", "progress=false",
             f"out={train}"])
        for f in ("1", "2"):  # compile both engine paths outside the timing
            cli(["eval", f"task.perception={mode}", "episodes=4", f"fields={f}", "progress=false", f"out={d}/w{f}"])
            cli(["eval", f"run={train}", "episodes=4", f"fields={f}", "progress=false", f"out={d}/s{f}"])
        for f in opts["fields"].split(","):
            hc = timed(["eval", f"task.perception={mode}", "algorithm=handcoded", f"episodes={n}", f"fields={f}"],
                       f"{d}/hc{f}")
            print(f"handcoded, {f:>3} fields: {hc}")
            sarsa = timed(["eval", f"run={train}", f"episodes={n}", f"fields={f}"], f"{d}/sarsa{f}")
            print(f"sarsa ({opts['sarsa_hours']} h, frozen), {f:>3} fields: {sarsa}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
