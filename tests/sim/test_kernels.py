"""The compiled functions without numba's runtime (sim/kernel.py, issue 18): every compiled function of the
simulator and of the Sarsa learners is a kernel except the few that allocate, and no kernel returns an
array (a caller with the runtime would release a reference it was never given)."""

import importlib
import inspect
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from numba import types
from numba.core.registry import CPUDispatcher

SIM_MODULES = ["behaviours", "engine", "geom", "kernel", "native_policy", "perception", "physics", "referee",
               "skills", "state_vector", "world"]
LEARNER_MODULES = ["keepaway_bench.algorithms.sarsa.agent", "keepaway_bench.algorithms.sarsa.tiles",
                   "keepaway_bench.algorithms.sarsa.fused"]
# the functions that allocate (the work space) and the loops over fields that call them
ALLOCATING = {"work_space", "run_field", "_advance_serial", "_advance_parallel"}


def dispatchers():
    """(qualified name, dispatcher) of every compiled function defined in the simulator and the learners."""
    names = [f"keepaway_bench.sim.{m}" for m in SIM_MODULES] + LEARNER_MODULES
    out = []
    for name in names:
        mod = importlib.import_module(name)
        for attr, obj in vars(mod).items():
            if isinstance(obj, CPUDispatcher) and inspect.getmodule(obj.py_func) is mod:
                out.append((f"{name}.{attr}", obj))
    return out


def is_kernel(d) -> bool:
    return d.targetoptions.get("_nrt") is False


def holds_array(t) -> bool:
    if isinstance(t, types.Array):
        return True
    if isinstance(t, types.BaseTuple):
        return any(holds_array(x) for x in t.types)
    if isinstance(t, types.Optional):
        return holds_array(t.type)
    return False


def test_every_compiled_function_but_the_allocating_ones_is_a_kernel():
    found = dispatchers()
    assert len(found) > 120
    plain = sorted(name for name, d in found if not is_kernel(d))
    assert [name.rsplit(".", 1)[1] for name in plain] == sorted(ALLOCATING)


# Functions loaded from numba's cache record no signatures of the kernels they call, so the return types are
# read in a fresh process with an empty cache (and no LLVM optimisation: typing is the same, compiling faster).
COMPILE_AND_LIST = """
import json, sys
sys.path.insert(0, sys.argv[1])
import test_kernels as tk
from keepaway_bench.cli import main
from keepaway_bench.sim import engine
from keepaway_bench.sim.native_policy import POLICY_HANDCODED, POLICY_RANDOM
from keepaway_bench.sim.world import World, field_seeds
from keepaway_bench.task import TaskSpec
for mode in ("full", "unrestricted", "narrow"):
    w = World(TaskSpec(perception=mode), field_seeds(0, 2))
    engine.reset(w)
    for policy in (POLICY_HANDCODED, POLICY_RANDOM):
        engine.advance(w, policy)
assert main(["train", "task.perception=full", "budget.sim_hours=null", "budget.episodes=3", "progress=false",
             "out=" + sys.argv[2]]) == 0
print(json.dumps([[name, str(sig.return_type), tk.holds_array(sig.return_type)]
                  for name, d in tk.dispatchers() if tk.is_kernel(d) for sig in d.nopython_signatures]))
"""


def test_no_compiled_kernel_returns_an_array(tmp_path):
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache"), "NUMBA_OPT": "0"}
    out = subprocess.run([sys.executable, "-c", COMPILE_AND_LIST, str(Path(__file__).parent), str(tmp_path / "run")],
                         env=env, capture_output=True, text=True, check=True)
    rows = json.loads(out.stdout.strip().splitlines()[-1])
    assert [(name, t) for name, t, array in rows if array] == []
    assert len({name for name, _, _ in rows}) > 100  # the runs above compiled most kernels


def test_a_kernel_refuses_to_allocate():
    from numba.core.errors import NumbaError

    from keepaway_bench.sim.kernel import kernel

    @kernel
    def allocates(n):
        return np.zeros(n).sum()

    with pytest.raises(NumbaError, match="NRT required but not enabled|Only accept returning of array"):
        allocates(3)

