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


def test_profile_perf_sums_samples_per_function_named_by_gdb_or_perf(capsys):
    """profile_perf's accounting: perf's samples per address, numba's addresses named by gdb's answers
    (ABI tags and arguments dropped), the C library's by perf, the rest "unnamed"; bad options exit 2."""
    perf = _benchmark_module("profile_perf")
    counts = perf.count_addresses("7f01 [unknown]\n7f01 [unknown]\n7f02 __sincos_fma\n7f03 [unknown]\n7f04 [unknown]\n")
    assert counts == {("7f01", "[unknown]"): 2, ("7f02", "__sincos_fma"): 1, ("7f03", "[unknown]"): 1,
                      ("7f04", "[unknown]"): 1}
    names = perf.gdb_names("[New LWP 1]\n@@7f01keepaway_bench::sim::skills::_reach_error[abi:v144][abi:c8tJ]"
                           "(Array<double, 1, C, mutable, aligned>, UniTuple) ()\n@@7f03No symbol matches 0x7f03.\n"
                           "@@7f04keepaway_bench::sim::skills::_reach_error[abi:v144](double) + 12 in section .text\n")
    assert names == {"7f01": "keepaway_bench::sim::skills::_reach_error", "7f04": "keepaway_bench::sim::skills::_reach_error"}
    assert perf.shares(counts, names) == [("keepaway_bench::sim::skills::_reach_error", 0.6), ("__sincos_fma", 0.2),
                                          ("unnamed", 0.2)]
    assert perf.main(["perception=blurry"]) == 2
    assert "profile_perf: perception: 'blurry' is not allowed; allowed: full, unrestricted, narrow" in capsys.readouterr().err
    assert perf.main(["seconds=0"]) == 2
    assert "profile_perf: seconds: 0 is not allowed; allowed: integers >= 1" in capsys.readouterr().err


def test_count_calls_rejects_bad_options(capsys):
    calls = _benchmark_module("count_calls")
    assert calls.main(["perception=blurry"]) == 2
    assert "count_calls: perception: 'blurry' is not allowed; allowed: full, unrestricted, narrow" in capsys.readouterr().err
    assert calls.main(["cycles=0"]) == 2
    assert "count_calls: cycles: 0 is not allowed; allowed: integers >= 1" in capsys.readouterr().err


def test_count_calls_counts_the_library_calls_of_a_few_cycles(capsys):
    """The kernels run as Python (NUMBA_DISABLE_JIT) with the math module counted: a short run has sqrt and
    atan2 calls by caller, and the perception tables build without numba too."""
    calls = _benchmark_module("count_calls")
    assert calls.main(["perception=unrestricted", "cycles=40", "top=5"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("unrestricted: calls per cycle over 40 cycles: sqrt ")
    assert re.search(r"atan2 [1-9]", out) and len(out.splitlines()) == 6
