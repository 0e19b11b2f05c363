"""``ductile mesh``: make meshes with gmsh (box, cylinder, sphere, .geo)."""

from __future__ import annotations

import argparse

from .. import meshing
from ..mesh import TetMesh


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``mesh`` subcommand."""
    p = sub.add_parser("mesh", help="make a tetrahedral mesh with gmsh")
    kinds = p.add_subparsers(dest="kind", metavar="KIND", required=True)
    b = kinds.add_parser("box", help="axis-aligned box")
    b.add_argument("--size", type=float, nargs=3, required=True, metavar=("LX", "LY", "LZ"))
    b.add_argument("--origin", type=float, nargs=3, default=(0.0, 0.0, 0.0), metavar=("X", "Y", "Z"))
    c = kinds.add_parser("cylinder", help="circular cylinder along an axis")
    c.add_argument("--radius", type=float, required=True)
    c.add_argument("--length", type=float, required=True)
    c.add_argument("--axis", choices="xyz", default="x")
    s = kinds.add_parser("sphere", help="ball")
    s.add_argument("--radius", type=float, required=True)
    s.add_argument("--center", type=float, nargs=3, default=(0.0, 0.0, 0.0))
    g = kinds.add_parser("geo", help="any gmsh .geo file")
    g.add_argument("file")
    for k in (b, c, s, g):
        k.add_argument("--h", type=float, required=k is not g, help="target element size [m]")
        k.add_argument("-o", "--output", required=True, help="output file (.msh keeps physical groups; .vtu, ...)")
        k.add_argument("--force", action="store_true",
                       help=f"mesh even when the element estimate is above {meshing.MAX_ELEMENTS:,} tetrahedra "
                            f"(refused otherwise, before gmsh starts)")
        k.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    # the same refusal and the same --force as `ductile run` (docs/scenes.md, "Planning and
    # refusals"): the estimate is checked before gmsh starts; --force lifts the limit
    with meshing.element_limit(None if args.force else meshing.MAX_ELEMENTS):
        m = _make(args)
    q = m.quality()
    print(f"{args.output}: {m.n_nodes} nodes, {m.n_elements} tetrahedra, volume {m.volumes().sum():.6g} m^3, "
          f"quality min {q.min():.3g} mean {q.mean():.3g}; node sets: {', '.join(sorted(m.node_sets)) or 'none'}")
    return 0


def _make(args: argparse.Namespace) -> TetMesh:
    """The mesh the arguments describe (meshed, and written to ``args.output``)."""
    if args.kind == "box":
        m = meshing.box(args.size, args.h, args.origin, output=args.output)
    elif args.kind == "cylinder":
        m = meshing.cylinder(args.radius, args.length, args.h, axis="xyz".index(args.axis), output=args.output)
    elif args.kind == "sphere":
        m = meshing.sphere(args.radius, args.h, args.center, output=args.output)
    else:
        m = meshing.from_geo(args.file, args.h, output=args.output)
    return m
