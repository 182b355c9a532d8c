"""The numba decorators of every kernel, stated once.

* ``cache=True``: compiled once per machine, loaded from ``__pycache__`` afterwards;
* ``nogil=True``: a batch of steps releases the GIL, so a node's executor keeps serving ROS;
* ``fastmath=False``: IEEE arithmetic, so runs are bit-identical on one machine;
* ``error_model="numpy"``: a float division by zero gives inf/NaN as numpy does instead of
  raising ``ZeroDivisionError`` from inside a kernel. The steppers treat a non-finite trial as
  a failed Newton step (retried with a shorter step, then a :class:`~drill_sim.errors.SolverError`
  that names the cause), which a Python exception out of numba would bypass. It also drops
  the per-division zero checks.
"""

from __future__ import annotations

import numba

kernel = numba.njit(cache=True, nogil=True, fastmath=False, error_model="numpy")
# small per-point helpers, inlined into their loops (a call per contact point would cost more than its body)
inline_kernel = numba.njit(cache=True, nogil=True, fastmath=False, error_model="numpy", inline="always")

__all__ = ["inline_kernel", "kernel"]
