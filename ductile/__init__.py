"""ductile: tetrahedral finite-element brittle and ductile fracture.

A reference implementation of O'Brien & Hodgins (1999) and O'Brien,
Bargteil & Hodgins (2002). Modules, each named for what it holds:

``element``     pure batched kernels, one function per formula of docs/method.md
``plasticity``  the ductile model's plastic-strain update
``physics``     one batched evaluation chaining the kernels
``material``    validated material parameters and presets
``mesh``        :class:`TetMesh`, validation and topology
``meshing``     gmsh front end (box, cylinder, sphere, .geo)
``io``          meshio import/export, VTU series
``oracle``      JSON element and fracture oracles for other implementations
"""

__version__ = "0.1.0"

__all__ = ["Material", "preset", "TetMesh", "MeshError", "__version__"]

#: The package's own names, imported on first use: ``import ductile`` (and the command line's
#: start) then loads no numpy, so a Ctrl-C in the first moments reaches the command's handler.
_LAZY = {"Material": "material", "preset": "material", "TetMesh": "mesh", "MeshError": "mesh"}


def __getattr__(name: str):
    import importlib

    if name in _LAZY:
        return getattr(importlib.import_module(f".{_LAZY[name]}", __name__), name)
    try:  # ductile.material etc. after a bare `import ductile`, as when this file imported them
        return importlib.import_module(f".{name}", __name__)
    except ModuleNotFoundError as e:
        if e.name != f"{__name__}.{name}":
            raise
    raise AttributeError(f"module 'ductile' has no attribute {name!r}")
