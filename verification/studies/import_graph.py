"""The import graph of the ``ductile`` package, read from its source: edges, cycles and a drawing.

Every ``import`` counts, including the lazy ones inside functions, so a cycle
hidden behind a function-level import is found too; so do the imports by
name (``importlib.import_module``): in a file that calls it, every string
constant naming a module of the package is an edge (the command and oracle
tables hold their modules' names so).

Run: ``python -m ductile_verification.studies.import_graph [-o FIGURE.png]``
(prints the modules layer by layer and any cycle).
"""

from __future__ import annotations

import argparse
import ast
import sys
from pathlib import Path
from typing import Any


def package_dir() -> Path:
    """The source directory of the installed ``ductile`` package."""
    import ductile

    return Path(ductile.__file__).resolve().parent


def _module_name(path: Path, root: Path) -> str:
    parts = list(path.relative_to(root).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def modules(pkg: Path | None = None) -> dict[str, Path]:
    """Module name -> source file for every ``.py`` file of the package."""
    pkg = pkg or package_dir()
    return {_module_name(p, pkg.parent): p for p in sorted(pkg.rglob("*.py"))}


def imports(path: Path, mods: dict[str, Path], root: Path) -> set[str]:
    """Modules of ``mods`` that the file at ``path`` imports (relative imports resolved)."""
    name = _module_name(path, root)
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    top = name.split(".")[0]
    out: set[str] = set()
    tree = ast.parse(path.read_text(encoding="utf-8"), str(path))
    by_name = any(isinstance(n, ast.Attribute | ast.Name) and getattr(n, "attr", getattr(n, "id", None))
                  == "import_module" for n in ast.walk(tree))
    for node in ast.walk(tree):
        if by_name and isinstance(node, ast.Constant) and isinstance(node.value, str) and node.value in mods:
            out.add(node.value)
        elif isinstance(node, ast.Import):
            out.update(a.name for a in node.names if a.name.split(".")[0] == top)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[:len(base) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            if target.split(".")[0] != top:
                continue
            for a in node.names:  # "from pkg import module" imports the module
                sub = f"{target}.{a.name}"
                out.add(sub if sub in mods else target)
    return {m for m in out if m in mods and m != name}


def module_graph(pkg: Path | None = None) -> dict[str, set[str]]:
    """Module -> the package's modules it imports."""
    pkg = pkg or package_dir()
    mods = modules(pkg)
    return {m: imports(p, mods, pkg.parent) for m, p in mods.items()}


def argparse_outside_cli(pkg: Path | None = None) -> list[str]:
    """``file:line`` of every import of argparse in a module outside ``ductile.cli`` (should be none)."""
    pkg = pkg or package_dir()
    out = []
    for name, path in modules(pkg).items():
        if name == "ductile.cli" or name.startswith("ductile.cli."):
            continue
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if (isinstance(node, ast.Import) and any(a.name == "argparse" for a in node.names)) or (
                    isinstance(node, ast.ImportFrom) and node.module == "argparse"):
                out.append(f"{path.relative_to(pkg.parent)}:{node.lineno}")
    return out


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Import cycles found by a depth-first search (each as the path that closes it); empty if none."""
    state: dict[str, int] = {}
    found: list[list[str]] = []

    def visit(m: str, stack: list[str]) -> None:
        state[m] = 1
        for t in sorted(graph[m]):
            if state.get(t) == 1:
                found.append(stack[stack.index(t):] + [t] if t in stack else [m, t])
            elif t not in state:
                visit(t, stack + [t])
        state[m] = 2

    for m in sorted(graph):
        if m not in state:
            visit(m, [m])
    return found


def layers(graph: dict[str, set[str]]) -> dict[str, int]:
    """Layer of each module: 0 imports nothing of the package, else 1 + the highest layer it imports.

    Defined for an acyclic graph only (raises ``ValueError`` on a cycle).
    """
    if cycles(graph):
        raise ValueError("the import graph has cycles: " + "; ".join(" -> ".join(c) for c in cycles(graph)))
    level: dict[str, int] = {}

    def depth(m: str) -> int:
        if m not in level:
            level[m] = 1 + max((depth(t) for t in graph[m]), default=-1)
        return level[m]

    for m in graph:
        depth(m)
    return level


def draw(graph: dict[str, set[str]], ax: Any) -> None:
    """Draw the graph on a matplotlib axis: one row per layer (layer 0 at the bottom), one colour per
    subpackage; an edge goes from the importing module down to the imported one."""
    level = layers(graph)
    rows: dict[int, list[str]] = {}
    for m in sorted(graph, key=lambda m: (m.count("."), m)):
        rows.setdefault(level[m], []).append(m)
    pos = {}
    for k, names in rows.items():
        for i, m in enumerate(names):
            pos[m] = ((i + 0.5) / len(names), k + (0.25 if i % 2 else 0.0))
    groups = sorted({m.split(".")[1] if m.count(".") >= 1 and m.split(".")[1] in
                     ("fracture", "output", "oracle", "cli", "sweep") else "kernels and core" for m in graph})
    cmap = dict(zip(groups, ["#4c72b0", "#dd8452", "#55a868", "#c44e52", "#8172b3", "#937860"], strict=False))

    def group(m: str) -> str:
        part = m.split(".")[1] if m.count(".") >= 1 else ""
        return part if part in cmap else "kernels and core"

    for m, deps in graph.items():
        for t in deps:
            (x0, y0), (x1, y1) = pos[m], pos[t]
            ax.annotate("", xy=(x1, y1), xytext=(x0, y0),
                        arrowprops={"arrowstyle": "-|>", "lw": 0.4, "color": cmap[group(m)], "alpha": 0.35,
                                    "shrinkA": 7, "shrinkB": 7})
    for m, (x, y) in pos.items():
        ax.text(x, y, m.removeprefix("ductile.") or "ductile", ha="center", va="center", fontsize=6.5,
                bbox={"boxstyle": "round,pad=0.25", "fc": "white", "ec": cmap[group(m)], "lw": 1.0})
    for g, c in cmap.items():
        ax.plot([], [], "s", color=c, label=g)
    ax.legend(loc="upper left", fontsize=7, frameon=False, ncol=len(cmap))
    ax.set_xlim(-0.02, 1.02)
    ax.set_ylim(-0.6, max(rows) + 1.0)
    ax.set_yticks(sorted(rows))
    ax.set_ylabel("layer (0: imports nothing of ductile)")
    ax.set_xticks([])
    for side in ("top", "right", "bottom"):
        ax.spines[side].set_visible(False)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("-o", "--out", default=None, help="write the drawing to this file")
    args = ap.parse_args(argv)
    graph = module_graph()
    found = cycles(graph)
    if found:
        print("cycles:", "; ".join(" -> ".join(c) for c in found))
        return 1
    level = layers(graph)
    for k in sorted(set(level.values())):
        print(k, " ".join(sorted(m for m in level if level[m] == k)))
    if args.out:
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(14, 9))
        draw(graph, ax)
        fig.savefig(args.out, dpi=130, bbox_inches="tight")
    return 0


if __name__ == "__main__":
    sys.exit(main())
