"""Simulator throughput: `python benchmarks/bench_sim.py [cycles=300000] [batch=64] [compile=true]`.

The same report as `keepaway-bench bench`.
"""

import sys

from keepaway_bench.bench import main

if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
