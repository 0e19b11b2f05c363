"""The few elementwise operations the kernels use, for both drivers.

On the numpy driver the arguments are ``(m,)`` arrays (or scalars) and these
are the numpy functions; the numba driver compiles the kernels with scalar
arguments, where the numpy ufuncs (``sqrt``, ``arccos``, ...) work on
scalars as they are, and registers scalar implementations of
:func:`where`, :func:`not_` and :func:`any_` (the three numpy functions that
return arrays, not scalars, or have no scalar form in numba).

Floating-point error model, fixed here once: IEEE arithmetic. A division by
zero gives ``inf``/``NaN``, never an exception, and never a warning: the
numpy driver runs the kernels under :func:`ieee`, the numba driver
compiles them with ``error_model="numpy"`` (:data:`NUMBA_ERROR_MODEL`).
Non-finite results are found afterwards by the checks that name the element.

Rounding: ``+ - * /``, ``sqrt`` and :func:`matmul`'s fused multiply-adds are correctly rounded in
both drivers;
``arccos``, ``cos`` and ``hypot`` are numpy's on the numpy driver and the C
library's (through LLVM) on the numba driver: where those two round
differently the drivers differ by that one ulp, propagated (see the tests).
"""

from __future__ import annotations

import numpy as np

__all__ = ["matmul", "where", "not_", "any_", "sqrt", "arccos", "cos", "hypot", "copysign", "isfinite", "minimum",
           "maximum", "ieee", "NUMBA_ERROR_MODEL"]

#: numba's error model for the compiled kernels (the same IEEE results).
NUMBA_ERROR_MODEL = "numpy"

sqrt = np.sqrt
arccos = np.arccos
cos = np.cos
hypot = np.hypot
copysign = np.copysign
isfinite = np.isfinite
#: NaN-propagating minimum and maximum (``np.minimum``/``np.maximum`` semantics on both drivers).
minimum = np.minimum
maximum = np.maximum


def ieee() -> np.errstate:
    """numpy's error state while kernels run: IEEE results, no warnings (``with ops.ieee(): ...``)."""
    return np.errstate(all="ignore")


def matmul(A, B, out):
    """``out[a, b] = sum_k A[a, k] B[k, b]``, summed as a forward chain of fused multiply-adds
    ``c = fma(A[a, k], B[k, b], c)`` from ``c = 0`` (k = 0, 1, ...).

    numpy: :func:`numpy.matmul` on the element-first views, i.e. BLAS ``dgemm``, which is that
    chain (measured bit for bit with OpenBLAS; the reference results, the golden files among them,
    were computed so: at rest ``F = P B`` is ``I`` plus rounding, and that rounding is what the
    strain, the forces and the separation eigenvalues of a body at rest are made of). numba: the
    chain written out with the ``llvm.fma`` intrinsic (correctly rounded on every target).
    """
    np.matmul(np.moveaxis(A, -1, 0), np.moveaxis(B, -1, 0), out=np.moveaxis(out, -1, 0))


def where(cond, a, b):
    """``a`` where ``cond`` else ``b`` (both evaluated)."""
    return np.where(cond, a, b)


def not_(cond):
    """Logical not (never ``~``: on a numba bool it is an integer complement)."""
    return np.logical_not(cond)


def any_(cond) -> bool:
    """Whether any element has ``cond`` (a Python bool)."""
    return bool(np.any(cond))
