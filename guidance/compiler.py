"""The compiler settings shared by every kernel of ``guidance`` and ``envs``.

Kernels are compiled with numba (``njit``) on first use and cached on disk
(``cache=True``), so only the first run on a machine pays the compilation. Settings:

* ``error_model="numpy"``: a division by zero gives inf/NaN as in numpy instead of
  raising ``ZeroDivisionError``; the public wrappers check their input, so kernels
  never see such values from a user.
* no ``fastmath``: IEEE semantics, no reassociation or fused multiply-add, so a
  spacecraft gives the same bits alone and in a batch, serial or parallel.

Cache location. numba checks a cached kernel against its own source file only, not
against the files of the kernels it calls and inlines, so an edit to
``guidance/kinematics.py`` would leave stale compiled env steps in place. The cache
therefore lives in a directory named by a hash of every kernel source file of both
packages: ``$NUMBA_CACHE_DIR/attitude-gym-<hash>`` if ``NUMBA_CACHE_DIR`` is set, else
``$XDG_CACHE_HOME`` (default ``~/.cache``) ``/attitude-gym/numba-<hash>``. Any edit gives
a fresh directory, and a read-only install still caches.

Two layers use these decorators. Per-spacecraft kernels take and return tuples of
floats (a vector is a 3-tuple, a matrix a 3-tuple of row 3-tuples) and allocate
nothing; they hold the formulas, once each. Batch kernels loop them over ``(N, 3)``
arrays for the public, checked functions; the envs call the per-spacecraft kernels
from one fused step kernel.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

import numba

__all__ = ["CACHE_DIR", "jit", "jit_inline", "jit_parallel"]

_PACKAGES = (Path(__file__).resolve().parent, Path(__file__).resolve().parent.parent / "envs")


def _source_hash() -> str:
    digest = hashlib.sha256()
    for package in _PACKAGES:
        for path in sorted(package.rglob("*.py")):  # envs/actuators too
            digest.update(str(path.relative_to(package)).encode())
            digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


def _cache_dir() -> Path:
    tag = _source_hash()
    if os.environ.get("NUMBA_CACHE_DIR"):
        return Path(os.environ["NUMBA_CACHE_DIR"]) / f"attitude-gym-{tag}"
    base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    return base / "attitude-gym" / f"numba-{tag}"


#: Where the compiled kernels of this source tree are cached.
CACHE_DIR = _cache_dir()
numba.config.CACHE_DIR = str(CACHE_DIR)

jit = numba.njit(cache=True, error_model="numpy", nogil=True)
"""Decorator for a serial kernel."""

jit_parallel = numba.njit(cache=True, error_model="numpy", nogil=True, parallel=True)
"""Decorator for a batch kernel whose ``numba.prange`` loop runs on all cores."""

jit_inline = numba.njit(cache=True, error_model="numpy", nogil=True, inline="always")
"""Decorator for a per-spacecraft kernel of the env step that takes arrays: numba inlines it into its callers.

LLVM leaves such kernels as calls, and a call passes every array as its fields (nine for a 2-D one): some 20 ns a
call, paid by every spacecraft for every such kernel of the step (``envs.step``'s phases). With them, and the
guidance, orbit and noise kernels they call, inlined, a vector-env step at N = 16384 takes 0.76-0.78x the CPU
time (one thread), with the same IEEE operations, so the same bits (``bench/bitcheck.py``). A kernel called with
``*args`` cannot be inlined this way (``envs.dynamics._load_lane`` stays a call)."""
