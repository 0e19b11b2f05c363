"""Oracles for other implementations: JSON in, JSON out.

* ``element``: per-element kernels (:func:`ductile.oracle.element.element_oracle`);
* ``separation``: per-node separation tensors of a mesh
  (:func:`ductile.oracle.separation.separation_oracle`);
* ``fracture``: one fracture event (:func:`ductile.oracle.fracture.fracture_oracle`);
* ``trace``: a step-level trace of a small simulation, ductile's own step
  (:func:`ductile.oracle.trace.trace_oracle`; ``_trace_compare``: its per-step floors, the
  numbering-free step-by-step comparison and the replay cases);
* ``cohesive``: the cohesive law of crack face pairs (:func:`ductile.oracle.cohesive.cohesive_oracle`;
  ``_cohesive_compare``: its floors and comparison);
* ``compare``: two outputs under the tolerance rule, fracture outputs canonically
  (``_fracture_check``: the strict checks of a fracture output; ``_fracture_compare``:
  the numbering-free comparison; ``_floors``: the floor terms the rules share);
* ``conform``: ``ductile oracle conform``, certify another implementation (golden files
  and the seeded cases of ``cases``);
* ``_json``: the strict JSON reading, checking and writing they share;
* ``_schema``: the strict validator of the schema subset their schemas use.

The command line is :mod:`ductile.cli.oracle`; the contracts are in
``docs/oracle-element.md``, ``docs/oracle-separation.md``, ``docs/oracle-fracture.md``, ``docs/oracle-cohesive.md``,
``docs/oracle-tolerance.md``, ``docs/oracle-conform.md`` and ``ductile/schemas/``.
"""

from ..errors import OracleInputError
from ._json import read_json, schema_path, write_json
from .element import element_oracle
from .fracture import fracture_oracle
from .separation import separation_oracle

__all__ = ["OracleInputError", "element_oracle", "fracture_oracle", "separation_oracle", "read_json", "write_json",
           "schema_path"]
