"""Do committed runs still give the same episodes? The before/after check of every speed change (issue 18).

    python benchmarks/check_identical.py [runs=<folder>,<folder>,...]

Reruns each committed run folder from the config its run.json records (``keepaway-bench eval`` or
``train``, into a temporary folder) and compares the episodes table with the committed one: every
episode's start, end, duration and end reason (and field, for evaluations). The default sample is the
nine benchmark-policy runs of results/v1/fidelity (3 policies x 3 perception modes, 2000 episodes on 20
fields each) and one Sarsa trial per noisy and full mode of results/v1/sarsa_3v2 (40 simulated hours).
Prints one line per run; exit code 1 if any run differs.
"""

from __future__ import annotations

import json
import sys
import tempfile
import time
from pathlib import Path

import pandas as pd

from keepaway_bench.experiment.evaluate import run_eval
from keepaway_bench.experiment.train import run_train
from keepaway_bench.options import parse_options
from keepaway_bench.task import ConfigError

SAMPLE = [f"results/v1/fidelity/{mode}/{policy}" for mode in ("full", "unrestricted", "narrow")
          for policy in ("random", "always_hold", "handcoded")]
SAMPLE += ["results/v1/sarsa_3v2/full/seed0", "results/v1/sarsa_3v2/unrestricted/seed0"]
COLUMNS = ("field", "field_episode", "episode", "start", "end", "duration", "reason")


def same_episodes(run: Path, out: Path) -> tuple[bool, int]:
    """Rerun ``run`` into ``out``; (its episodes equal the committed ones, number of episodes)."""
    meta = json.loads((run / "run.json").read_text())
    cfg = {**meta["config"], "out": str(out), "progress": False}
    (run_train if meta["command"] == "train" else run_eval)(cfg)
    a, b = pd.read_parquet(out / "episodes.parquet"), pd.read_parquet(run / "episodes.parquet")
    cols = [c for c in COLUMNS if c in a.columns and c in b.columns]
    return a[cols].reset_index(drop=True).equals(b[cols].reset_index(drop=True)), len(b)


def main(args: list[str]) -> int:
    try:
        opts = parse_options(args, {"runs": ",".join(SAMPLE)}, "check_identical")
        runs = [Path(r) for r in opts["runs"].split(",") if r]
        missing = [r for r in runs if not (r / "run.json").is_file()]
        if missing:
            raise ConfigError(f"check_identical: runs: {missing[0]} has no run.json; allowed: committed run folders")
    except ConfigError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    differ = 0
    with tempfile.TemporaryDirectory() as d:
        for k, run in enumerate(runs):
            t0 = time.perf_counter()
            same, n = same_episodes(run, Path(d) / str(k))
            differ += not same
            print(f"{run}: {n} episodes, {'same' if same else 'DIFFERENT'} ({time.perf_counter() - t0:.1f} s)", flush=True)
    print(f"{len(runs) - differ} of {len(runs)} runs give the same episodes")
    return 1 if differ else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
