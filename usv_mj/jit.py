"""Compiled kernels: the one decorator every hot loop of the batched core uses.

The batched core is numpy over arrays shaped ``(B, ...)``. Where a step would otherwise make dozens of
temporaries per element (pairwise CPA over ``B x N x N`` entities, point-to-polygon distances, the Fossen
forces of every vessel), the work is one numba kernel that loops over the batch in compiled code: the same
arithmetic, element by element, with no Python on the path and no temporaries.

Conventions of every kernel:

* ``njit`` compiles in nopython mode with ``cache=True`` (compiled once per machine and source version, see
  "Cache key" below), ``nogil=True`` and ``error_model="numpy"`` (a division by zero gives inf/nan as in numpy
  instead of raising). No ``fastmath``: results do not depend on the batch size or on reassociation, so sim
  ``k`` of a batch stays bit-identical to a one-sim world.
* Kernels take C-contiguous float64/bool/int64 arrays and write into preallocated outputs; the numpy-facing
  function beside each kernel keeps the documented signature and does the conversions.
* Each kernel has an independent numpy reference in ``tests/`` that it is checked against.

Set ``NUMBA_DISABLE_JIT=1`` to run the kernels as plain Python (slow, but steppable in a debugger).

Cache key: numba reuses a cached kernel while *its own* source file is unchanged (its index stores that file's
modification time and size), so a kernel calling a compiled helper from another module would keep the old helper
after an edit of that module. The cache folder is therefore keyed by the source of every kernel module:
:func:`configure_cache` points ``numba.config.CACHE_DIR`` at ``<base>/<key>``, the key a hash of every module of
the package that imports this one (and of this one), so an edit of any kernel module, helper or caller, starts a
fresh cache and kernels call shared helpers (:mod:`usv_mj.geometry`) freely. The base is ``$NUMBA_CACHE_DIR``
when set, else ``usv_mj/__pycache__/numba``; the few most recent keys are kept, older ones removed. A fresh
clone (or an edit of a kernel module) compiles everything once, on first use (about 10 s in all).
"""

from __future__ import annotations

import hashlib
import os
import shutil
from pathlib import Path

import numba

PACKAGE_DIR = Path(__file__).resolve().parent
#: Cache folders (keys) kept beside the current one; older ones are removed.
KEPT_CACHES = 4
_MARKER = b"usv_mj.jit import"


def kernel_sources_key(package_dir: Path = PACKAGE_DIR) -> str:
    """Hash (16 hex digits) of the path and source of every module under ``package_dir`` that compiles kernels
    (imports from this module), and of this module: it changes whenever a kernel or a helper it calls changes."""
    digest = hashlib.sha256()
    for path in sorted(Path(package_dir).rglob("*.py")):
        source = path.read_bytes()
        if _MARKER in source or path.resolve() == Path(__file__).resolve():
            digest.update(path.relative_to(package_dir).as_posix().encode() + b"\0" + source + b"\0")
    return digest.hexdigest()[:16]


def configure_cache(package_dir: Path = PACKAGE_DIR, base: Path | None = None) -> Path:
    """Point numba's on-disk cache at ``base / kernel_sources_key(package_dir)`` (kernels decorated from now on
    use it) and remove all but the :data:`KEPT_CACHES` most recently used other keys; returns the folder."""
    if base is None:
        base = Path(os.environ["NUMBA_CACHE_DIR"]) if os.environ.get("NUMBA_CACHE_DIR") else (
            Path(package_dir) / "__pycache__" / "numba")
    folder = Path(base) / kernel_sources_key(package_dir)
    try:
        folder.mkdir(parents=True, exist_ok=True)
        os.utime(folder)  # most recently used
    except OSError:  # a read-only install: numba keeps its own cache locations
        return folder
    numba.config.CACHE_DIR = str(folder)
    try:
        others = sorted((p for p in Path(base).iterdir() if p.is_dir() and p != folder),
                        key=lambda p: p.stat().st_mtime, reverse=True)
    except OSError:  # another process pruned at the same time
        others = []
    for stale in others[KEPT_CACHES:]:
        shutil.rmtree(stale, ignore_errors=True)
    return folder


if not os.environ.get("NUMBA_THREADING_LAYER"):
    numba.config.THREADING_LAYER = "workqueue"

CACHE_DIR = configure_cache()
"""The cache folder of this process's kernels."""

#: Decorator of every compiled kernel (see the module docstring for the conventions).
njit = numba.njit(cache=True, nogil=True, error_model="numpy")

#: Decorator of the few kernels whose outer loop over the batch runs on every core (``numba.prange``): the
#: same options plus ``parallel=True``. Each iteration writes only its own sim's outputs and nothing is reduced
#: across sims, so the results are bit-identical to the serial loop whatever the thread count. The threading
#: layer is numba's ``workqueue`` (unless ``NUMBA_THREADING_LAYER`` says otherwise): it is fork-safe, so worker
#: processes forked after a parallel kernel ran do not hang (GNU OpenMP's layer is not), but it must not be
#: entered from two Python threads at once. ``NUMBA_NUM_THREADS`` (default: the CPU count) sets the threads.
njit_parallel = numba.njit(cache=True, nogil=True, error_model="numpy", parallel=True)

#: Decorator of small scalar helpers that kernels call per element: the same options, and inlined into the
#: caller (numba IR), since an LLVM-level call per vessel would cost more than the helper's own work.
njit_inline = numba.njit(cache=True, nogil=True, error_model="numpy", inline="always")
