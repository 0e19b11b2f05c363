"""The package's import graph (:mod:`..studies.import_graph`): no cycles, the command line at the edge."""

from __future__ import annotations

from ..registry import Check, Context, Outcome, case
from ..studies.import_graph import argparse_outside_cli, cycles, draw, layers, module_graph


@case("import_graph", "the package's import graph, read from its source: no cycles, argparse only in ductile/cli",
      checks=[Check("cycles", 0, "a cycle means two modules share a responsibility and cannot be read, tested "
                                 "or replaced one at a time; every import counts, lazy ones and imports by name included"),
              Check("argparse_outside_cli", 0, "the command line is an edge of the package: library modules "
                                               "take arguments, never parse them")],
      quick=True)
def import_graph(ctx: Context) -> Outcome:
    graph = module_graph()
    found = cycles(graph)
    argp = argparse_outside_cli()
    details = {"modules": len(graph), "edges": sum(len(d) for d in graph.values()),
               "cycles": [" -> ".join(c) for c in found], "argparse_outside_cli": argp}
    fig = None
    if not found:
        level = layers(graph)
        details["layers"] = {str(k): sorted(m for m in level if level[m] == k) for k in sorted(set(level.values()))}
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(14, 9))
        draw(graph, ax)
        ax.set_title(f"ductile: {len(graph)} modules, {details['edges']} imports, no cycles "
                     f"(edge: importer -> imported)")
    return Outcome({"cycles": len(found), "argparse_outside_cli": len(argp)}, details, fig)
