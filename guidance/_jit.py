"""The compiler settings shared by every kernel of ``guidance`` and ``envs``.

Kernels are compiled with numba (``njit``) on first use and cached on disk
(``cache=True``, in ``__pycache__`` next to the source, or ``NUMBA_CACHE_DIR``), so
only the first import on a machine pays the compilation. Settings:

* ``error_model="numpy"``: a division by zero gives inf/NaN as in numpy instead of
  raising ``ZeroDivisionError``; the public wrappers check their input, so kernels
  never see such values from a user.
* no ``fastmath``: IEEE semantics, no reassociation or fused multiply-add, so a
  spacecraft gives the same bits alone and in a batch, serial or parallel.

Two layers use them. Per-spacecraft kernels take and return tuples of floats
(a vector is a 3-tuple, a matrix a 3-tuple of row 3-tuples) and allocate nothing;
they hold the formulas, once each. Batch kernels loop them over ``(N, 3)`` arrays
for the public, checked functions; the envs call the per-spacecraft kernels from
one fused step kernel.
"""

from __future__ import annotations

import numba

__all__ = ["jit", "jit_parallel"]

jit = numba.njit(cache=True, error_model="numpy", nogil=True)
"""Decorator for a serial kernel."""

jit_parallel = numba.njit(cache=True, error_model="numpy", nogil=True, parallel=True)
"""Decorator for a batch kernel whose ``numba.prange`` loop runs on all cores."""
