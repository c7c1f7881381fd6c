"""The decorator of the simulator's compiled functions (docs/speed.md, "What changed": the kernels
run without numba's runtime).

``kernel`` is numba's ``njit`` with the on-disk cache, numpy's error model (a division by zero gives
inf or nan, as in C) and without numba's runtime (NRT, ``_nrt=False``). With the runtime, every call
that passes an array increments and decrements the array's reference count with atomic instructions,
and these calls took 43-47% of the samples of a `full` run (perf, numba 0.68.1). A kernel therefore
must not allocate (numba refuses to compile one that does: "NRT required but not enabled") and must
not return an array, since a caller with the runtime would release a reference it was never given
(tests/sim/test_kernels.py checks every compiled kernel's return type). The few functions that
allocate (engine.work_space, and the loops that call it) keep plain ``njit``.

``inline_kernel`` is a kernel that numba inlines into its callers (``inline="always"``), for the few small
functions called tens of times per cycle where the call itself cost more than their work (docs/speed.md,
"What changed"); inlining larger ones made the simulator slower and its compilation longer.
"""

from numba import njit

kernel = njit(cache=True, error_model="numpy", _nrt=False)
inline_kernel = njit(cache=True, error_model="numpy", _nrt=False, inline="always")
# the Sarsa learners' kernels (algorithms/sarsa) keep Python's error model: a division by zero raises
learner_kernel = njit(cache=True, _nrt=False)
