"""How much an evaluation's fields differ (docs/evaluation.md, spec §7.2): one table row per eval run folder.

    python -m keepaway_bench.analysis.field_spread <eval run folder> [<eval run folder> ...]

Columns: configuration and policy, the mean with its 95% interval over the field means, the range of
the field means, their sd, and the sd they would have if the fields differed only by their episodes
(the root mean square of each field's standard error, sd of its episodes / sqrt(its episodes)). A
between-field sd well above the last column is the see-phase draw's effect.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np
import pandas as pd

from ..task import CYCLES_PER_SECOND, ConfigError
from ..stats import mean_ci

HEADER = ("| configuration | policy | mean (95% CI over fields) | fields | field means, min-max | between-field sd | "
          "sd expected without a field effect |\n|---|---|---|---|---|---|---|")


def spread(run_dir: Path) -> dict[str, float | int | str]:
    """The field statistics (seconds) of one eval run folder; ConfigError for a folder without fields."""
    try:
        meta = json.loads((run_dir / "run.json").read_text())
        df = pd.read_parquet(run_dir / "episodes.parquet")
    except (OSError, ValueError) as e:
        raise ConfigError(f"field_spread: {str(run_dir)!r} is not a run folder ({type(e).__name__})") from None
    if "field" not in df.columns or df["field"].nunique() < 2:
        raise ConfigError(f"field_spread: {str(run_dir)!r} has no episodes on two or more fields; allowed: an "
                          "evaluation's run folder")
    g = df.groupby("field")["duration"]
    means = g.mean().to_numpy() / CYCLES_PER_SECOND
    mean, half = mean_ci(means)
    within = math.sqrt(float(np.mean((g.std(ddof=1) / CYCLES_PER_SECOND) ** 2 / g.size())))
    return {"task": str(meta.get("task")), "algorithm": str(meta.get("algorithm")), "fields": len(means),
            "mean_s": float(df["duration"].mean()) / CYCLES_PER_SECOND, "ci95_s": half, "min_s": float(means.min()),
            "max_s": float(means.max()), "field_sd_s": float(means.std(ddof=1)), "expected_sd_s": within}


def main(args: list[str]) -> int:
    if not args:
        print("error: field_spread: give one or more eval run folders", file=sys.stderr)
        return 2
    try:
        rows = [spread(Path(a)) for a in args]
    except ConfigError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    print(HEADER)
    for r in rows:
        print(f"| {r['task']} | {r['algorithm']} | {r['mean_s']:.2f} ({r['mean_s'] - r['ci95_s']:.2f}-"
              f"{r['mean_s'] + r['ci95_s']:.2f}) | {r['fields']} | {r['min_s']:.2f}-{r['max_s']:.2f} | "
              f"{r['field_sd_s']:.2f} s | {r['expected_sd_s']:.2f} s |")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
