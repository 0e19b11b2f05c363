"""The formulas of docs/method.md, each written once, per element and component-indexed.

Every kernel here is a plain Python function that reads and fills arrays
indexed **components first**: a 3x3 tensor is ``t[i, j]``, the nodal
positions of an element are ``P[a, i]`` (the paper's 3x4 matrix ``P``),
shape gradients ``B[i, b]`` (4x3), nodal forces ``f[i, a]`` (4x3), eigenvalues
``w[k]`` and eigenvectors as columns ``V[a, k]``. Two drivers run the same
function objects (:mod:`ductile.backends`):

* the numpy driver (:mod:`ductile.backends.numpy_driver`, the reference)
  passes component-first views of stacks, ``(3, 3, m)``, ``(3, 4, m)``, ...:
  each entry ``t[i, j]`` is then an ``(m,)`` vector and every line of a
  kernel is one vector operation over the elements;
* the numba driver (:mod:`ductile.backends.numba_driver`) registers every
  kernel with :func:`numba.extending.register_jitable` when it is imported
  and calls them, compiled, with the ``(3, 3)`` blocks of one element: the
  same text, the same operations in the same order, so both drivers give the
  same bits (where a transcendental function of numpy and of the C library
  could round differently, :mod:`ductile.kernels.ops` says so).

Rules a kernel keeps so that both readings are the same computation:

* branch only on loop indices and on Python flags (``if i == j``,
  ``if viscous``), never on data: a data-dependent choice is
  :func:`ops.where` (both sides are evaluated; an unused side may divide by
  zero: the error model of :mod:`ops` makes that harmless and silent);
* a local bound to an array entry is a *view* in the numpy driver: every
  expression reading an entry is evaluated before that entry is written
  (compute the new values into locals, then store);
* outputs and scratch arrays are arguments (no allocation inside a kernel);
* only :mod:`ops` is imported: this package never imports numba, so the
  numpy path does not pay numba's import.

The eigensolver (:mod:`ductile.kernels.eigen`) has one fallback rule for
both drivers: where the closed form is not trusted the driver runs
:func:`ductile.kernels.eigen.fallback_eigh` on those elements only (numpy:
the flagged subset; numba: a branch per element), the same kernel text.

Modules: :mod:`ops`, :mod:`geometry` (§4.1-4.4), :mod:`elastic` (§4.5-4.9),
:mod:`plasticity` (§8), :mod:`eigen` (§5.2), :mod:`separation` (§5.4),
:mod:`stability` (§10.3-10.5, §10.9).
"""

from . import eigen, elastic, geometry, ops, plasticity, separation, stability

__all__ = ["ops", "geometry", "elastic", "plasticity", "eigen", "separation", "stability", "KERNEL_MODULES"]

#: The modules whose ``__all__`` functions are kernels (what the numba driver registers).
KERNEL_MODULES = (geometry, elastic, plasticity, eigen, separation, stability)
