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


def _benchmark_module(name):
    import importlib.util
    from pathlib import Path

    path = Path(__file__).parents[1] / "benchmarks" / f"{name}.py"
    spec = importlib.util.spec_from_file_location(f"benchmarks_{name}", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_profilers_find_every_anchor_in_the_current_code(tmp_path):
    """profile_sim and profile_sarsa instrument a copy of the package by replacing anchors; each anchor is
    found exactly once in the current code (a change that moves one breaks the profiler, not the profile)."""
    sim = _benchmark_module("profile_sim")
    root = sim.instrumented_copy(tmp_path / "sim")
    engine = (root / "keepaway_bench" / "sim" / "engine.py").read_text()
    assert engine.count("rdtsc()") >= 8 and "PROF = np.zeros(64" in engine
    sarsa = _benchmark_module("profile_sarsa")
    root = sarsa.instrumented_copy(tmp_path / "sarsa")
    assert "rdtsc" in "".join(p.read_text() for p in (root / "keepaway_bench").rglob("*.py"))
