"""How the time loops' per-step kernels are compiled: without numba's reference counts.

numba's runtime (NRT) counts references to every array: each binding of an array to a
variable (an argument of an inlined function, a view, a struct's field taken out) adds an
atomic increment and decrement (``NRT_incref``, ``NRT_decref``, calls into the runtime that
LLVM cannot remove). Where such a binding sits inside the step loop it is paid at every step.
Counted with uprobes on the kernels built ahead of time (``rackdyn simulate``, default case):
the flexible track's contact rows made 61 increments a step, its stencil 10, the lumped
track's loop 23; each increment and decrement costs about 4 ns on the machine the benchmarks
run on. A kernel that allocates nothing and keeps no array beyond its call needs no counts:
:data:`NO_REFERENCE_COUNTS` compiles it without them (numba's ``_nrt`` option). Such a kernel
cannot allocate (``np.empty`` and the like do not compile without the runtime), so the loops
allocate their work arrays in a caller compiled with it and pass them in.

Measured alternately in one process on a mid-run chunk, CPU time, least of 15 or 25, the
same bits of every state and record: the flexible step 5.81 against 5.00 us (the contact rows
and the stencil without counts), the lumped step 1.130 against 0.993 us.

``_nrt`` is numba's internal option (numba 0.6x, the flag its own pre-runtime code used); a
numba release without it fails at import, in every test.
"""

from __future__ import annotations

__all__ = ["NO_REFERENCE_COUNTS"]

#: njit options of a kernel compiled without reference counts (see the module docstring).
NO_REFERENCE_COUNTS = {"_nrt": False}
