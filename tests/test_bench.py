"""`keepaway-bench bench`: its options and its speed figures per perception mode."""

import re

from keepaway_bench.cli import main


def test_bench_rejects_unknown_option(capsys):
    assert main(["bench", "speed=fast"]) == 2
    assert "bench: 'speed=fast' is not allowed" in capsys.readouterr().err


def test_bench_prints_single_and_batch_figures_per_perception_mode_and_backend(capsys):
    assert main(["bench", "cycles=3000", "pymunk_cycles=500", "batch=4", "compile=false"]) == 0
    out = capsys.readouterr().out
    lines = [line for line in out.splitlines() if "cycles/s" in line]
    modes = ("full", "unrestricted", "narrow")
    assert [line.split(":")[0] for line in lines] == ([f"3v2-20x20/modern/{m}/v1" for m in modes]
                                                      + [f"3v2-20x20/modern/{m}/v1/pymunk" for m in modes])
    assert all("the cost of an rcss cycle" in line for line in lines[3:])
    for line in lines:
        figures = re.findall(r"([\d,]+) cycles/s", line)
        assert len(figures) == 2 and all(float(f.replace(",", "")) > 0 for f in figures)
    assert "the cost of a full-perception cycle" in lines[1] and "the cost" in lines[2]
    assert main(["bench", "perception=blurry"]) == 2
    assert "perception='blurry' is unknown" in capsys.readouterr().err
    assert main(["bench", "physics=box2d"]) == 2
    assert "physics='box2d' is unknown; allowed: rcss, pymunk" in capsys.readouterr().err
    assert main(["bench", "pymunk_cycles=0"]) == 2
    assert "bench: pymunk_cycles: '0' is not allowed" in capsys.readouterr().err
