"""`keepaway-bench bench`: its options and its speed figures per perception mode."""

import re

from keepaway_bench.cli import main


def test_bench_rejects_unknown_option(capsys):
    assert main(["bench", "speed=fast"]) == 2
    assert "bench: 'speed=fast' is not allowed" in capsys.readouterr().err


def test_bench_prints_single_and_batch_figures_per_perception_mode(capsys):
    assert main(["bench", "cycles=3000", "batch=4", "compile=false"]) == 0
    out = capsys.readouterr().out
    lines = [line for line in out.splitlines() if "cycles/s" in line]
    assert [line.split(":")[0] for line in lines] == [f"3v2-20x20/modern/{m}/v1" for m in ("full", "unrestricted", "narrow")]
    for line in lines:
        figures = re.findall(r"([\d,]+) cycles/s", line)
        assert len(figures) == 2 and all(float(f.replace(",", "")) > 0 for f in figures)
    assert "the cost of a full-perception cycle" in lines[1] and "the cost" in lines[2]
    assert main(["bench", "perception=blurry"]) == 2
    assert "perception='blurry' is unknown" in capsys.readouterr().err
