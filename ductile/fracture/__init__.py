"""Fracture: detection, local remeshing, topology and fragments.

* ``model``: :class:`FractureModel`, the separation-tensor criterion, event
  processing and the fracture event log
* ``remesh``: one fracture event: edge bisection, node replication,
  snapping and the quality bound (:func:`remesh.split_node`)
* ``topology``: the incremental element/face topology the remesher keeps
* ``fragments``: connected pieces, crack faces and the run's fracture files
"""

from .model import FractureModel

__all__ = ["FractureModel"]
