"""Compiled kernels: the one decorator every hot loop of the batched core uses.

The batched core is numpy over arrays shaped ``(B, ...)``. Where a step would otherwise make dozens of
temporaries per element (pairwise CPA over ``B x N x N`` entities, point-to-polygon distances, the Fossen
forces of every vessel), the work is one numba kernel that loops over the batch in compiled code: the same
arithmetic, element by element, with no Python on the path and no temporaries.

Conventions of every kernel:

* ``njit`` compiles in nopython mode with ``cache=True`` (compiled once per machine, kept beside the source in
  ``__pycache__``), ``nogil=True`` and ``error_model="numpy"`` (a division by zero gives inf/nan as in numpy
  instead of raising). No ``fastmath``: results do not depend on the batch size or on reassociation, so sim
  ``k`` of a batch stays bit-identical to a one-sim world.
* Kernels take C-contiguous float64/bool/int64 arrays and write into preallocated outputs; the numpy-facing
  function beside each kernel keeps the documented signature and does the conversions.
* Each kernel has an independent numpy reference in ``tests/`` that it is checked against.

Set ``NUMBA_DISABLE_JIT=1`` to run the kernels as plain Python (slow, but steppable in a debugger).

Cache trap (numba 0.68): a cached kernel is reused while *its own* source file is unchanged. A kernel that calls
a compiled helper from another module (``trg`` calls ``colregs.geometry.cpa_pair``, ``tasks.perception`` calls
``tasks.geometry.point_polygon``) keeps the old helper after an edit of that module: after editing a helper,
delete the ``__pycache__`` folders (``find usv_mj -name __pycache__ -exec rm -r {} +``) or touch the callers.
A fresh clone compiles everything once, on first use (about 10 s in all).
"""

from __future__ import annotations

import numba

#: Decorator of every compiled kernel (see the module docstring for the conventions).
njit = numba.njit(cache=True, nogil=True, error_model="numpy")

#: Decorator of small scalar helpers that kernels call per element: the same options, and inlined into the
#: caller (numba IR), since an LLVM-level call per vessel would cost more than the helper's own work.
njit_inline = numba.njit(cache=True, nogil=True, error_model="numpy", inline="always")
