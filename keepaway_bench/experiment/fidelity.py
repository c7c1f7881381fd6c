"""The README fidelity table: benchmark policies beside the reference numbers of spec §16.

    python -m keepaway_bench.experiment.fidelity [episodes=2000] [seed=0] [out=results/fidelity]

Runs `keepaway-bench eval` for random, always_hold and handcoded on 3v2-20x20/classic/full and
writes a Markdown table (results/fidelity/fidelity.md) built from the run folders.
"""

from __future__ import annotations

import json
import shutil
import sys
from pathlib import Path

from .config import compose_config, to_container
from .evaluate import run_eval

# spec §16, R8: aabayomi/keepaway FS logs (different fork, newer server; not comparable)
REFERENCE_R8 = {"random": "6.6 / 6.4, 3% o", "always_hold": "16.7 / 12.3, 25% o", "handcoded": "32.9 / 24.8, 28% o"}
POLICIES = ("random", "always_hold", "handcoded")


def main(args: list[str]) -> int:
    opts = {"episodes": "2000", "seed": "0", "out": "results/fidelity"}
    for a in args:
        k, _, v = a.partition("=")
        if k not in opts:
            print(f"error: {a!r} is not allowed; allowed: episodes=, seed=, out=", file=sys.stderr)
            return 2
        opts[k] = v
    root = Path(opts["out"])
    rows = []
    for name in POLICIES:
        run_dir = root / name
        if run_dir.exists():
            shutil.rmtree(run_dir)
        cfg = to_container(compose_config("eval", [f"algorithm={name}", f"episodes={opts['episodes']}",
                                                   f"seed={opts['seed']}", f"out={run_dir}", "progress=false"]))
        _, s = run_eval(cfg)
        rows.append((name, s))
    task = json.loads((root / POLICIES[0] / "run.json").read_text())["task"]
    lines = [
        f"Configuration `{task}`, {opts['episodes']} episodes per policy, seed {opts['seed']}; "
        f"command: `python -m keepaway_bench.experiment.fidelity episodes={opts['episodes']} seed={opts['seed']}`.",
        "",
        "| policy | mean (s) | 95% CI | median (s) | sd (s) | out / taken | reference R8 mean / median (s), out |",
        "|---|---|---|---|---|---|---|",
    ]
    for name, s in rows:
        lines.append(f"| {name} | {s.mean_s:.2f} | ±{s.ci95_s:.2f} | {s.median_s:.2f} | {s.sd_s:.2f} | "
                     f"{100 * s.frac_out:.0f}% / {100 * s.frac_taken:.0f}% | {REFERENCE_R8[name]} |")
    text = "\n".join(lines) + "\n"
    (root / "fidelity.md").write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
